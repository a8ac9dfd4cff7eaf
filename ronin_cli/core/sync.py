"""Clock offset between an IMU log and its ground truth, from the turns both of them see.

Both the phone's gyro and the ground-truth tracker see the same turns about the vertical: the
world-frame yaw rate of the phone (gyro rotated by the device orientation) and the yaw rate of
the tracked body (from its quaternions, or from the direction of travel when the ground truth has
positions only) are the same signal when the two clocks agree. The lag that maximises their
cross-correlation is the ground truth's delay. Measured on OxIOD: most sequences are within one
sample, a few lag by 0.6 s, five by 13-25 s.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.spatial.transform import Rotation


@dataclass(frozen=True)
class ClockOffset:
    """lag_s: how late the ground truth is (its row i belongs to the IMU at time t_i - lag_s);
    positive means the ground truth lags. correlation: normalised peak (0..1), confidence of the
    measurement; second_best: the best correlation more than 1 s away from the peak."""

    lag_s: float
    correlation: float
    second_best: float
    source: str   # "orientation" or "travel direction"

    @property
    def reliable(self) -> bool:
        """A clear peak: OxIOD's phone-mounted trackers give 0.7-1.0 with the next best 0.3-0.65
        away from it; a tracker on the body of a simulated walker (the phone swings, changes
        hands, turns in a bag) about 0.36 against 0.2; unrelated walks no clear peak."""
        return self.correlation >= 0.3 and self.correlation - self.second_best >= 0.1


def yaw_rate_from_quats(quat_wxyz: np.ndarray, rate_hz: float) -> np.ndarray:
    """(N,) world-frame angular rate about z (rad/s) of a body with (N, 4) body->world quats."""
    rot = Rotation.from_quat(quat_wxyz, scalar_first=True)
    step = (rot[1:] * rot[:-1].inv()).as_rotvec()[:, 2] * rate_hz
    return np.concatenate([step[:1], step])


def yaw_rate_from_travel(pos_xy_m: np.ndarray, rate_hz: float, min_speed_m_s: float = 0.3,
                         smooth_s: float = 0.5) -> np.ndarray:
    """(N,) turn rate (rad/s) of the direction of travel; 0 where slower than ``min_speed_m_s``."""
    k = max(1, int(smooth_s * rate_hz))
    kernel = np.ones(k) / k
    v = np.gradient(pos_xy_m, axis=0) * rate_hz
    v = np.stack([np.convolve(v[:, i], kernel, mode="same") for i in range(2)], axis=1)
    heading = np.unwrap(np.arctan2(v[:, 1], v[:, 0]))
    rate = np.gradient(heading) * rate_hz
    rate[np.linalg.norm(v, axis=1) < min_speed_m_s] = 0.0
    return rate


def _lowpass(x: np.ndarray, rate_hz: float, width_s: float = 0.3) -> np.ndarray:
    k = max(1, int(width_s * rate_hz))
    return np.convolve(x, np.ones(k) / k, mode="same")


def estimate_clock_offset(imu_yaw_rate: np.ndarray, gt_yaw_rate: np.ndarray, rate_hz: float,
                          max_lag_s: float = 30.0, source: str = "orientation") -> ClockOffset:
    """The ground truth's delay against the IMU, from (N,) yaw rates on one uniform clock.

    First on rates smoothed over 0.3 s (a tracker on the phone sees every turn of it); when that
    is not reliable, over 2 s, which keeps only the walker's turns (a tracker on the body does not
    see the phone swing or change hands). The lag is resolved to a fraction of a sample by a
    parabola through the correlation peak.
    """
    fine = _clock_offset(imu_yaw_rate, gt_yaw_rate, rate_hz, max_lag_s, source, 0.3)
    if fine.reliable:
        return fine
    coarse = _clock_offset(imu_yaw_rate, gt_yaw_rate, rate_hz, max_lag_s, source, 2.0)
    return coarse if coarse.reliable else fine


def _clock_offset(imu_yaw_rate, gt_yaw_rate, rate_hz, max_lag_s, source, smooth_s) -> ClockOffset:
    a = _lowpass(np.clip(imu_yaw_rate, -6.0, 6.0), rate_hz, smooth_s)
    b = _lowpass(np.clip(gt_yaw_rate, -6.0, 6.0), rate_hz, smooth_s)
    a = a - a.mean()
    b = b - b.mean()
    n = a.shape[0]
    size = 1 << int(np.ceil(np.log2(2 * n)))
    corr = np.fft.irfft(np.fft.rfft(b, size) * np.conj(np.fft.rfft(a, size)), size)
    max_lag = min(int(max_lag_s * rate_hz), n // 2)
    lags = np.arange(-max_lag, max_lag + 1)
    values = corr[lags % size]
    # Normalise by the overlap's energy so that long lags are not favoured or penalised.
    ea = np.concatenate([[0.0], np.cumsum(a * a)])
    eb = np.concatenate([[0.0], np.cumsum(b * b)])
    # b[i] ~ a[i - lag]: overlap of b over [lag, n) and a over [0, n - lag) for lag >= 0.
    b_energy = np.where(lags >= 0, eb[n] - eb[np.clip(lags, 0, n)], eb[np.clip(n + lags, 0, n)])
    a_energy = np.where(lags >= 0, ea[np.clip(n - lags, 0, n)], ea[n] - ea[np.clip(-lags, 0, n)])
    values = values / np.sqrt(np.maximum(a_energy * b_energy, 1e-12))
    best = int(np.argmax(values))
    peak = float(values[best])
    far = np.abs(lags - lags[best]) > rate_hz
    second = float(values[far].max()) if far.any() else 0.0
    frac = 0.0
    if 0 < best < values.shape[0] - 1:
        y0, y1, y2 = values[best - 1], values[best], values[best + 1]
        denom = y0 - 2 * y1 + y2
        if denom < 0:
            frac = float(np.clip(0.5 * (y0 - y2) / denom, -0.5, 0.5))
    return ClockOffset(lag_s=(lags[best] + frac) / rate_hz, correlation=peak, second_best=second,
                       source=source)
