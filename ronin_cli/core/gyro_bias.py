"""A raw gyro's bias, measured where the phone lies still.

Phone apps log either the OS's calibrated rotation rate (bias removed) or the raw gyroscope
(Sensor Logger's ``GyroscopeUncalibrated.csv``, SensorLog's ``gyroRotation`` without device
motion), whose bias of 0.2-2 deg/s turns the AHRS's yaw by 10-100 deg a minute. Where the phone
is still (most recordings start and end so: the user taps start, then picks the phone up), the
gyro reads its bias alone: the mean over every still second is taken off the whole log.
"""

from __future__ import annotations

import numpy as np
from numpy.lib.stride_tricks import sliding_window_view

# A still second: every gyro axis varies less than this (rad/s; a phone's noise is ~0.003,
# a hand holding it still ~0.02) and the accelerometer's magnitude less than this (m/s^2).
STILL_GYRO_STD_RAD_S = 0.01
STILL_ACC_STD_M_S2 = 0.05
MIN_STILL_S = 1.0


def still_bias_rad_s(time_s: np.ndarray, gyro_rad_s: np.ndarray,
                     acc_m_s2: np.ndarray) -> tuple[np.ndarray | None, float]:
    """((3,) bias rad/s or None, seconds of stillness it was measured on) from (N,) s, (N, 3) gyro
    and accelerometer samples. None when the log is still for under ``MIN_STILL_S``."""
    if time_s.shape[0] < 4:
        return None, 0.0
    rate_hz = 1.0 / float(np.median(np.diff(time_s)))
    window = max(4, int(round(rate_hz)))
    if gyro_rad_s.shape[0] < window:
        return None, 0.0
    gyro_w = sliding_window_view(gyro_rad_s, window, axis=0)[::window]            # (W, 3, window)
    acc_w = sliding_window_view(np.linalg.norm(acc_m_s2, axis=1), window)[::window]   # (W, window)
    still = (gyro_w.std(axis=2).max(axis=1) < STILL_GYRO_STD_RAD_S) & (acc_w.std(axis=1) < STILL_ACC_STD_M_S2)
    seconds = float(still.sum()) * window / rate_hz
    if seconds < MIN_STILL_S:
        return None, seconds
    return gyro_w[still].mean(axis=(0, 2)), seconds


def remove_still_bias(time_s: np.ndarray, gyro_rad_s: np.ndarray, acc_m_s2: np.ndarray,
                      source: str) -> tuple[np.ndarray, str]:
    """(N, 3) gyro less its still-period bias, and the note saying what was done (``source``
    names the raw gyro in it)."""
    bias, seconds = still_bias_rad_s(time_s, gyro_rad_s, acc_m_s2)
    if bias is None:
        return gyro_rad_s, (f"gyro: {source} is raw (bias not removed) and the phone is never still for "
                            f"{MIN_STILL_S:g} s to measure it: the heading may drift")
    return gyro_rad_s - bias, (f"gyro: {source} is raw: bias {np.degrees(bias)[0]:+.2f}, {np.degrees(bias)[1]:+.2f}, "
                               f"{np.degrees(bias)[2]:+.2f} deg/s (x, y, z) measured over {seconds:.0f} s of "
                               "stillness, removed")
