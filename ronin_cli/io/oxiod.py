"""OxIOD (Oxford Inertial Odometry Dataset) sequences.

An IMU file ``imuN.csv`` (no header, 100 Hz) is either
- iPhone, 16 columns: time, attitude roll/pitch/yaw (rad), rotation rate x,y,z (rad/s),
  gravity x,y,z (g), user acceleration x,y,z (g), magnetic field x,y,z (uT); or
- Nexus 5, 10 columns: time, acc x,y,z (m/s^2 incl. gravity), gyro x,y,z (rad/s), mag x,y,z (uT),
  without orientation.
Ground truth beside it (``viN.csv``, ``tangoN.csv`` or ``handN.csv``, 9 columns: two time columns,
translation x,y,z (m), rotation quaternion x,y,z,w) is row-synchronised with the IMU file.

Traps handled here: iOS reports gravity pointing down, so the Android-style specific force is
``-(gravity + user_acc) * g``; the iOS attitude is intrinsic Z-X-Y Euler angles (yaw, pitch, roll)
of device -> world; Vicon-room time columns carry 5 significant digits only, so time is the row
index / 100 whenever the column is not strictly increasing; Tango files have a few extra rows at
the end (truncated to the IMU length); the Nexus gyro reads exact zeros while warming up (dropped).
"""

from __future__ import annotations

import glob
import os
import re

import numpy as np
from scipy.spatial.transform import Rotation

from ronin_cli.errors import RoninError
from ronin_cli.imulog import GRAVITY_M_S2, GT_UNUSABLE, GroundTruth, ImuLog
from ronin_cli.io.table import read_numeric_csv
from ronin_cli.io.validate import check_finite

RATE_HZ = 100.0
IPHONE_COLUMNS = 16
NEXUS_COLUMNS = 10
GT_COLUMNS = 9
GT_PREFIXES = ("vi", "tango", "hand")


def find_sequence_files(path: str) -> tuple[str, str | None]:
    """(imu file, ground-truth file or None) for an OxIOD folder or an ``imuN.csv`` inside one."""
    if os.path.isdir(path):
        imus = sorted(glob.glob(os.path.join(path, "imu*.csv")))
        if len(imus) != 1:
            raise RoninError(
                f"expected exactly one imuN.csv in the folder, found {len(imus)}", path=path,
                hint="Point at one OxIOD sequence folder or at its imuN.csv")
        imu = imus[0]
    else:
        imu = path
    folder = os.path.dirname(os.path.abspath(imu))
    match = re.search(r"imu(\d+)\.csv$", os.path.basename(imu))
    candidates = []
    if match:
        candidates = [os.path.join(folder, f"{p}{match.group(1)}.csv") for p in GT_PREFIXES]
    gt = next((c for c in candidates if os.path.exists(c)), None)
    return imu, gt


def _time_from_column(column: np.ndarray) -> tuple[float, np.ndarray, str | None]:
    """(t0, time since t0, note): the column when it increases strictly, else row / 100 Hz."""
    n = column.shape[0]
    if n > 1 and np.all(np.diff(column) > 0):
        return float(column[0]), column - column[0], None
    rows = np.arange(n) / RATE_HZ
    if n > 1 and abs(np.median(np.diff(column)) - 1 / RATE_HZ) < 0.2 / RATE_HZ:
        # UNIX seconds with 2 decimals (large_scale_*): a usable clock origin, jittery steps.
        return float(column[0]), rows, "time column rounded to 10 ms; time = first stamp + row / 100 Hz"
    return 0.0, rows, "time column carries no information; time = row / 100 Hz"


def iphone_attitude_to_quat_wxyz(roll: np.ndarray, pitch: np.ndarray, yaw: np.ndarray) -> np.ndarray:
    """iOS CoreMotion attitude (rad) -> device->world quaternion (w, x, y, z)."""
    rot = Rotation.from_euler("ZXY", np.stack([yaw, pitch, roll], axis=1))
    return rot.as_quat(scalar_first=True)


def read_oxiod(path: str) -> ImuLog:
    """Read an OxIOD sequence (folder or ``imuN.csv``), with its ground truth when present."""
    imu_path, gt_path = find_sequence_files(path)
    _, data = read_numeric_csv(imu_path, header=False)
    n_cols = data.shape[1]
    names = [f"column {i + 1}" for i in range(n_cols)]
    check_finite("the IMU file", data, names, imu_path)
    notes: list[str] = []
    mag = None
    if n_cols == IPHONE_COLUMNS:
        quat = iphone_attitude_to_quat_wxyz(data[:, 1], data[:, 2], data[:, 3])
        gyro = data[:, 4:7]
        acc = -(data[:, 7:10] + data[:, 10:13]) * GRAVITY_M_S2
        mag = data[:, 13:16]
        device = "iPhone (16 columns)"
        keep = np.ones(data.shape[0], dtype=bool)
    elif n_cols == NEXUS_COLUMNS:
        quat = None
        acc = data[:, 1:4]
        gyro = data[:, 4:7]
        mag = data[:, 7:10]
        device = "Nexus 5 (10 columns, no orientation)"
        # Warm-up rows report exact zeros from the gyro and magnetometer.
        warm = np.nonzero(np.any(gyro != 0.0, axis=1))[0]
        start = int(warm[0]) if warm.size else 0
        keep = np.arange(data.shape[0]) >= start
        if start:
            notes.append(f"dropped {start} warm-up rows with gyro = 0")
    else:
        raise RoninError(
            f"has {n_cols} columns; an OxIOD IMU file has {IPHONE_COLUMNS} (iPhone) or "
            f"{NEXUS_COLUMNS} (Nexus 5)", path=imu_path, hint="Use --format to pick another reader")
    t0, time_s, time_note = _time_from_column(data[:, 0])
    if time_note:
        notes.append(time_note)
    notes.insert(0, f"OxIOD {device}")

    ground_truth = None
    if gt_path is not None:
        try:
            ground_truth = read_oxiod_ground_truth(gt_path, n_rows=data.shape[0], time_s=time_s)
        except RoninError as exc:      # the IMU is still a log to predict
            notes.append(f"{GT_UNUSABLE}{os.path.basename(gt_path)} {exc.detail.rstrip('.')}"
                         + (f" ({exc.hint.rstrip('.')})" if exc.hint else ""))
        if ground_truth is not None:
            gt_quat = ground_truth.quat_wxyz
            ground_truth = GroundTruth(time_s=ground_truth.time_s[keep], pos_m=ground_truth.pos_m[keep],
                                       quat_wxyz=None if gt_quat is None else gt_quat[keep])
            notes.append(f"ground truth from {os.path.basename(gt_path)}")
    time_kept = time_s[keep]
    first = time_kept[0]
    if ground_truth is not None:
        ground_truth = GroundTruth(time_s=ground_truth.time_s - first, pos_m=ground_truth.pos_m,
                                   quat_wxyz=ground_truth.quat_wxyz)
    return ImuLog(
        source=imu_path, format="oxiod", t0_s=t0 + float(first), time_s=time_kept - first,
        gyro_rad_s=gyro[keep].copy(), acc_m_s2=acc[keep].copy(),
        quat_wxyz=None if quat is None else quat[keep], mag_uT=mag[keep].copy(),
        ground_truth=ground_truth, notes=tuple(notes),
    )


def read_oxiod_ground_truth(path: str, n_rows: int | None = None,
                            time_s: np.ndarray | None = None) -> GroundTruth:
    """Read ``viN.csv`` / ``tangoN.csv`` / ``handN.csv``, truncated to ``n_rows`` IMU rows.

    Rows are synchronised with the IMU file, so they take its ``time_s`` (row / 100 Hz when not
    given).
    """
    _, data = read_numeric_csv(path, header=False)
    if data.shape[1] != GT_COLUMNS:
        raise RoninError(f"has {data.shape[1]} columns; OxIOD ground truth has {GT_COLUMNS}",
                         path=path)
    if n_rows is not None:
        if data.shape[0] < n_rows:
            raise RoninError(f"has {data.shape[0]} rows but the IMU file has {n_rows}", path=path,
                             hint="The ground truth must cover every IMU row")
        data = data[:n_rows]
    check_finite("the ground truth", data[:, 2:], ["x", "y", "z", "qx", "qy", "qz", "qw"], path)
    if time_s is None:
        time_s = np.arange(data.shape[0]) / RATE_HZ
    quat_xyzw = data[:, 5:9]
    quat_wxyz = np.concatenate([quat_xyzw[:, 3:4], quat_xyzw[:, :3]], axis=1)
    quat_wxyz /= np.linalg.norm(quat_wxyz, axis=1, keepdims=True)
    return GroundTruth(time_s=np.asarray(time_s, dtype=np.float64), pos_m=data[:, 2:5].copy(),
                       quat_wxyz=quat_wxyz)
