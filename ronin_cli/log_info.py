"""``ronin info LOG``: what the readers make of an IMU log, before anything is predicted.

Every phone app has its own clocks, axes, signs and units; this prints what was read (format,
reader notes), the clock (absolute start, duration, rate, gaps), the sensors' magnitudes, which
orientation ``--orientation auto`` would use and why (and whether it would take a steady yaw drift
out against the magnetometer), how the phone was held (face up, upright, face down), the
magnetometer's field steadiness, and
the ground truth, so a user can check a new app's export in one command.
"""

from __future__ import annotations

import datetime as dt

import numpy as np

from ronin_cli.core.metrics import path_length
from ronin_cli.core.orientation import auto_orientation, judge_device_orientation
from ronin_cli.core.resample import resample_log
from ronin_cli.imulog import UNIX_AFTER_S, GroundTruth, ImuLog


def _clock(log: ImuLog) -> list[str]:
    steps = np.diff(log.time_s)
    start = (dt.datetime.fromtimestamp(log.t0_s, dt.timezone.utc).isoformat(timespec="milliseconds")
             if log.t0_s >= UNIX_AFTER_S else f"{log.t0_s:.3f} s on the device's own clock (no absolute time)")
    return [f"  start: {start}",
            f"  duration: {log.time_s[-1]:.1f} s, {log.time_s.shape[0]:,} samples, median rate "
            f"{1.0 / float(np.median(steps)):.1f} Hz, largest gap {float(steps.max()) * 1e3:.0f} ms"]


def _sensors(log: ImuLog) -> list[str]:
    gyro = np.linalg.norm(log.gyro_rad_s, axis=1)
    acc = np.linalg.norm(log.acc_m_s2, axis=1)
    still = int(np.argmin(np.convolve(gyro, np.ones(100) / 100, mode="valid"))) if gyro.shape[0] > 100 else 0
    bias = log.gyro_rad_s[still:still + 100].mean(axis=0)
    lines = [f"  gyro: |w| median {np.median(gyro):.2f} rad/s, 99th percentile {np.percentile(gyro, 99):.2f} rad/s; "
             f"stillest second's mean {np.degrees(np.linalg.norm(bias)):.2f} deg/s (an upper bound on its bias)",
             f"  acceleration: |a| median {np.median(acc):.2f} m/s^2 (gravity included: about 9.8)"]
    if log.mag_uT is None:
        lines.append("  magnetometer: none")
    else:
        field = np.linalg.norm(log.mag_uT, axis=1)
        lines.append(f"  magnetometer: |B| median {np.median(field):.1f} uT, std {field.std():.1f} uT "
                     "(steady fields are 2-3 uT; office floors 10-12 uT)")
    return lines


def _orientation(log: ImuLog) -> list[str]:
    rate = 1.0 / float(np.median(np.diff(log.time_s)))
    uniform = resample_log(log, min(max(rate, 20.0), 200.0))
    if log.quat_wxyz is None:
        lines = ["  orientation: none in the log: --orientation auto runs the AHRS (gyro + accelerometer)"]
    else:
        trusted, note = judge_device_orientation(uniform)
        note = note.removeprefix("orientation: ")
        lines = [f"  orientation: the log's own; --orientation auto would use {'it' if trusted else 'the AHRS'}: "
                 f"{note}"]
    drift = auto_orientation(uniform)[2] if uniform.mag_uT is not None else None
    if drift is not None:   # what auto's drift step makes of the field (core.mag_drift)
        lines.append(f"  yaw drift against the magnetometer (--orientation auto): {drift.reason}"
                     + ("" if drift.applied else "; the yaw is left as it is"))
    return lines


def _pose(log: ImuLog) -> list[str]:
    """How the phone was held, from its own orientation: the screen normal's angle from up."""
    if log.quat_wxyz is None:
        return []
    q = log.quat_wxyz / np.linalg.norm(log.quat_wxyz, axis=1, keepdims=True)
    # the world z of the device z axis: 1 - 2 (x^2 + y^2) for a device -> world quaternion
    tilt_deg = np.degrees(np.arccos(np.clip(1.0 - 2.0 * (q[:, 1] ** 2 + q[:, 2] ** 2), -1.0, 1.0)))
    up, down = float(np.mean(tilt_deg < 60)), float(np.mean(tilt_deg > 120))
    return [f"  pose: screen {np.median(tilt_deg):.0f} deg from up (median); face up {up:.0%}, upright "
            f"{1 - up - down:.0%}, face down {down:.0%} of the samples"]


def _ground_truth(log: ImuLog, gps: GroundTruth | None) -> list[str]:
    if log.ground_truth is None and gps is not None:
        return [f"  ground truth: GPS, {gps.time_s.shape[0]:,} fixes over {gps.time_s[-1] - gps.time_s[0]:.0f} s, "
                f"{path_length(gps.pos_m[:, :2]):.0f} m (ronin evaluate PRED --gt {log.source})"]
    if log.ground_truth is None:
        problem = log.ground_truth_problem()
        return [f"  ground truth: {'unusable: ' + problem if problem else 'none'}"]
    gt = log.ground_truth
    return [f"  ground truth: {gt.time_s.shape[0]:,} positions over {gt.time_s[-1] - gt.time_s[0]:.1f} s, "
            f"{path_length(gt.pos_m[:, :2]):.1f} m of travel"]


def describe_log(log: ImuLog, gps: GroundTruth | None = None) -> list[str]:
    """The lines ``ronin info`` prints for a read, validated log (``gps``: the GPS fixes its
    recording carries beside it, when it has them)."""
    lines = [f"log: {log.source}", f"  format: {log.format}"]
    lines += _clock(log) + _sensors(log) + _orientation(log) + _pose(log) + _ground_truth(log, gps)
    lines += [f"  note: {n}" for n in log.notes]
    return lines
