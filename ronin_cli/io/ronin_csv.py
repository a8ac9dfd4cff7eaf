"""The project's own documented CSV formats ("ronin CSV").

IMU log: header row ``time_s,gyro_x,gyro_y,gyro_z,acc_x,acc_y,acc_z[,qw,qx,qy,qz][,mag_x,mag_y,mag_z]``:
time in seconds (any origin), gyro in rad/s and acceleration in m/s^2 including gravity, both in
the device frame; optional device orientation quaternion (device -> gravity-aligned world, z up)
and magnetometer (µT, device frame; for ``--orientation ahrs-mag``).

Ground truth: header row ``time_s,x_m,y_m[,z_m]`` on the same clock as the IMU log.

Trajectory (what ``ronin predict`` writes): ``time_s,x_m,y_m,vx_m_s,vy_m_s[,heading_rad]``.
"""

from __future__ import annotations

import numpy as np

from ronin_cli.errors import RoninError
from ronin_cli.imulog import GroundTruth, ImuLog
from ronin_cli.io.table import read_numeric_csv
from ronin_cli.io.validate import check_finite, check_time, check_time_units

IMU_COLUMNS = ["time_s", "gyro_x", "gyro_y", "gyro_z", "acc_x", "acc_y", "acc_z"]
QUAT_COLUMNS = ["qw", "qx", "qy", "qz"]
GROUND_TRUTH_COLUMNS = ["time_s", "x_m", "y_m", "z_m"]
MAG_COLUMNS = ["mag_x", "mag_y", "mag_z"]
GT_COLUMNS = ["time_s", "x_m", "y_m"]
TRAJECTORY_COLUMNS = ["time_s", "x_m", "y_m", "vx_m_s", "vy_m_s"]
SIGMA_COLUMNS = ["sigma_vx_m_s", "sigma_vy_m_s", "sigma_x_m", "sigma_y_m"]   # a model with a covariance
CORR_COLUMNS = ["corr_vx_vy", "corr_x_y"]   # the ellipses' tilt: correlation of the x and y errors


def streamed_columns(columns: list[str], orientation: str | None, path: str) -> tuple[list[str], str]:
    """For a ronin CSV read row by row (``ronin stream``, ``predict --chunked``): the columns to
    take, in order (IMU, then the quaternion when there is one), and the orientation source:
    ``device`` / ``ahrs`` / ``auto`` as asked (``auto`` without a quaternion is ``ahrs``), or for
    None the log's quaternion when it has one."""
    missing = [c for c in IMU_COLUMNS if c not in columns]
    if missing:
        raise RoninError(f"the header lacks {', '.join(missing)} (it reads {','.join(columns)[:80]!r})", path=path,
                         hint=f"A ronin CSV starts with the line {','.join(IMU_COLUMNS + QUAT_COLUMNS)} "
                              "(the quaternion optional); other apps' logs go through `ronin predict` "
                              "without --chunked")
    has_quat = all(c in columns for c in QUAT_COLUMNS)
    if orientation is None:
        mode = "device" if has_quat else "ahrs"
    else:
        mode = orientation if has_quat or orientation != "auto" else "ahrs"
    if mode == "device" and not has_quat:
        raise RoninError("--orientation device needs qw,qx,qy,qz columns", path=path)
    return IMU_COLUMNS + (QUAT_COLUMNS if has_quat else []), mode


def _require_columns(columns: list[str], required: list[str], path: str, what: str) -> None:
    missing = [c for c in required if c not in columns]
    if missing:
        raise RoninError(
            f"missing column(s) {', '.join(missing)} for a {what}",
            path=path, hint=f"Expected a header row with {','.join(required)}",
        )


def read_ronin_csv(path: str) -> ImuLog:
    """Read an IMU log in the ronin CSV format (see module docstring)."""
    notes: list[str] = []
    columns, data = read_numeric_csv(path, header=True, notes=notes)
    _require_columns(columns, IMU_COLUMNS, path, "ronin CSV IMU log "
                     "(optional qw,qx,qy,qz for the orientation)")
    col = {name: i for i, name in enumerate(columns)}
    has_quat = _all_or_none(col, QUAT_COLUMNS, path, "quaternion")
    has_mag = _all_or_none(col, MAG_COLUMNS, path, "magnetometer")
    used = IMU_COLUMNS + (QUAT_COLUMNS if has_quat else []) + (MAG_COLUMNS if has_mag else [])
    values = data[:, [col[c] for c in used]]
    check_finite("the log", values, used, path)
    time_abs = values[:, 0]
    q_end = 11 if has_quat else 7
    return ImuLog(
        source=path,
        format="ronin-csv",
        t0_s=float(time_abs[0]),
        time_s=time_abs - time_abs[0],
        gyro_rad_s=values[:, 1:4].copy(),
        acc_m_s2=values[:, 4:7].copy(),
        quat_wxyz=values[:, 7:11].copy() if has_quat else None,
        mag_uT=values[:, q_end:q_end + 3].copy() if has_mag else None,
        notes=tuple(notes),
    )


def _all_or_none(col: dict[str, int], names: list[str], path: str, what: str) -> bool:
    present = [c for c in names if c in col]
    if present and len(present) < len(names):
        missing = [c for c in names if c not in col]
        raise RoninError(f"a partly given {what}: {','.join(present)} without {','.join(missing)}",
                         path=path, hint=f"Give all of {','.join(names)} or none")
    return bool(present)


def read_ground_truth_csv(path: str) -> tuple[float, GroundTruth]:
    """Read a ``time_s,x_m,y_m[,z_m]`` file; returns (absolute t0 of the file, GroundTruth)."""
    columns, data = read_numeric_csv(path, header=True)
    _require_columns(columns, GT_COLUMNS, path, "ground-truth CSV (optional z_m)")
    col = {name: i for i, name in enumerate(columns)}
    used = GT_COLUMNS + (["z_m"] if "z_m" in col else [])
    values = data[:, [col[c] for c in used]]
    check_finite("the ground truth", values, used, path)
    check_time(values[:, 0], path)   # (its unit is checked against the trajectory's span when scored)
    pos = np.zeros((values.shape[0], 3))
    pos[:, : values.shape[1] - 1] = values[:, 1:]
    return float(values[0, 0]), GroundTruth(time_s=values[:, 0] - values[0, 0], pos_m=pos)


def read_trajectory_csv(path: str) -> tuple[np.ndarray, np.ndarray]:
    """Read a trajectory written by ``ronin predict``: returns (time_s (N,), xy_m (N, 2))."""
    columns, data = read_numeric_csv(path, header=True)
    _require_columns(columns, ["time_s", "x_m", "y_m"], path, "trajectory CSV")
    col = {name: i for i, name in enumerate(columns)}
    values = data[:, [col["time_s"], col["x_m"], col["y_m"]]]
    check_finite("the trajectory", values, ["time_s", "x_m", "y_m"], path)
    check_time(values[:, 0], path)
    check_time_units(values[:, 0], path)
    return values[:, 0], values[:, 1:3]


def write_imu_csv(path: str, time_s: np.ndarray, gyro_rad_s: np.ndarray, acc_m_s2: np.ndarray,
                  quat_wxyz: np.ndarray | None = None, mag_uT: np.ndarray | None = None,
                  fmt: str | list[str] = "%.7f") -> str:
    """Write an IMU log in the ronin CSV format (atomically); returns ``path``."""
    from ronin_cli.io.writers import atomic_output

    columns = list(IMU_COLUMNS) + (QUAT_COLUMNS if quat_wxyz is not None else []) + \
        (MAG_COLUMNS if mag_uT is not None else [])
    parts = [time_s[:, None], gyro_rad_s, acc_m_s2] + [a for a in (quat_wxyz, mag_uT) if a is not None]
    with atomic_output(path) as handle:
        np.savetxt(handle, np.concatenate(parts, axis=1), fmt=fmt, delimiter=",", header=",".join(columns),
                   comments="")
    return path


def write_ground_truth_csv(path: str, time_s: np.ndarray, pos_m: np.ndarray, fmt: str = "%.4f") -> str:
    """Write ``time_s,x_m,y_m,z_m`` (atomically); returns ``path``."""
    from ronin_cli.io.writers import atomic_output

    with atomic_output(path) as handle:
        np.savetxt(handle, np.concatenate([time_s[:, None], pos_m], 1), fmt=fmt, delimiter=",",
                   header=",".join(GROUND_TRUTH_COLUMNS), comments="")
    return path
