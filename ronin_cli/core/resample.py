"""Resampling onto a uniform clock: linear for vectors, Slerp for orientations."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
from scipy.spatial.transform import Rotation, Slerp

from ronin_cli.imulog import GroundTruth, ImuLog


def uniform_grid(t_start_s: float, t_end_s: float, rate_hz: float) -> np.ndarray:
    """(K,) times from ``t_start_s`` every 1/rate_hz seconds, not past ``t_end_s``."""
    count = int(np.floor((t_end_s - t_start_s) * rate_hz + 1e-9)) + 1
    return t_start_s + np.arange(count) / rate_hz


def interp_vectors(t_new: np.ndarray, t: np.ndarray, values: np.ndarray) -> np.ndarray:
    """Linear interpolation of (N, C) values at (K,) times; held constant outside the range."""
    return np.stack([np.interp(t_new, t, values[:, c]) for c in range(values.shape[1])], axis=1)


def slerp_quats_wxyz(t_new: np.ndarray, t: np.ndarray, quat_wxyz: np.ndarray) -> np.ndarray:
    """Spherical linear interpolation of (N, 4) w,x,y,z quaternions at (K,) times (clamped)."""
    slerp = Slerp(t, Rotation.from_quat(quat_wxyz, scalar_first=True))
    return slerp(np.clip(t_new, t[0], t[-1])).as_quat(scalar_first=True)


def interp_angle(t_new: np.ndarray, t: np.ndarray, angle_rad: np.ndarray) -> np.ndarray:
    """Linear interpolation of an angle through its unwrapped values, wrapped to (-pi, pi]."""
    unwrapped = np.interp(t_new, t, np.unwrap(angle_rad))
    return np.angle(np.exp(1j * unwrapped))


def resample_ground_truth(gt: GroundTruth, t_new: np.ndarray) -> GroundTruth:
    return replace(
        gt,
        time_s=t_new,
        pos_m=interp_vectors(t_new, gt.time_s, gt.pos_m),
        quat_wxyz=None if gt.quat_wxyz is None else slerp_quats_wxyz(t_new, gt.time_s, gt.quat_wxyz),
        heading_rad=None if gt.heading_rad is None else interp_angle(t_new, gt.time_s,
                                                                    gt.heading_rad),
    )


def resample_log(log: ImuLog, rate_hz: float) -> ImuLog:
    """The log on a uniform clock at ``rate_hz`` starting at its first sample (short gaps filled)."""
    t_new = uniform_grid(float(log.time_s[0]), float(log.time_s[-1]), rate_hz)
    t = log.time_s
    return replace(
        log,
        time_s=t_new,
        gyro_rad_s=interp_vectors(t_new, t, log.gyro_rad_s),
        acc_m_s2=interp_vectors(t_new, t, log.acc_m_s2),
        quat_wxyz=None if log.quat_wxyz is None else slerp_quats_wxyz(t_new, t, log.quat_wxyz),
        mag_uT=None if log.mag_uT is None else interp_vectors(t_new, t, log.mag_uT),
        ground_truth=None if log.ground_truth is None else resample_ground_truth(log.ground_truth,
                                                                                 t_new),
    )
