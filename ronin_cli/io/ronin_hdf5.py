"""The RoNIN dataset layout: ``data.hdf5`` with an optional ``info.json`` beside it.

Groups used: ``synced/time`` (s), ``synced/gyro_uncalib`` (or ``synced/gyro``, rad/s),
``synced/acce`` (m/s^2 incl. gravity), optional ``synced/magnet`` (µT), ``synced/game_rv``
(device orientation, quaternion w,x,y,z; Android's game rotation vector), and when present
``pose/tango_pos`` (m), ``pose/tango_ori`` (quaternion w,x,y,z) and ``pose/body_heading`` (rad,
this project's simulator). ``info.json`` calibration, when present: ``gyro = gyro_uncalib - imu_init_gyro_bias``,
``acc = imu_acce_scale * (acce - imu_acce_bias)``; identity otherwise. A file without ``pose/`` is
a valid input to ``ronin predict``.
"""

from __future__ import annotations

import json
import os

import numpy as np

from ronin_cli.errors import RoninError
from ronin_cli.imulog import GT_UNUSABLE, GroundTruth, ImuLog
from ronin_cli.io.table import require_file
from ronin_cli.io.validate import check_finite

HDF5_MAGIC = b"\x89HDF\r\n\x1a\n"


def resolve_paths(path: str) -> tuple[str, str | None]:
    """(data.hdf5, info.json or None) for a sequence folder or an HDF5 file."""
    data_path = os.path.join(path, "data.hdf5") if os.path.isdir(path) else path
    require_file(data_path)
    info_path = os.path.join(os.path.dirname(os.path.abspath(data_path)), "info.json")
    return data_path, info_path if os.path.exists(info_path) else None


def read_info(info_path: str | None) -> dict:
    """The ``info.json`` beside a RoNIN sequence as a dict ({} when there is none)."""
    if info_path is None:
        return {}
    try:
        with open(info_path, encoding="utf-8") as handle:
            info = json.load(handle)
    except (OSError, json.JSONDecodeError, UnicodeDecodeError) as exc:
        raise RoninError(f"cannot read info.json ({str(exc).splitlines()[0][:120]})", path=info_path) from None
    if not isinstance(info, dict):
        raise RoninError("info.json must hold a JSON object", path=info_path)
    return info


def _vector(info: dict, key: str, default: float, info_path: str | None) -> np.ndarray:
    raw = info.get(key, [default] * 3)
    try:
        value = np.asarray(raw, dtype=np.float64).reshape(-1)
    except (TypeError, ValueError):
        raise RoninError(f"'{key}' must be 3 numbers, got {str(raw)[:60]}", path=info_path) from None
    if value.shape != (3,) or not np.isfinite(value).all():
        raise RoninError(f"'{key}' must be 3 finite numbers, got {str(raw)[:60]}", path=info_path)
    return value


# A dataset may declare any size; reading one far larger than its file is refused before it is
# allocated (compression rarely exceeds 50x on IMU data).
MAX_EXPANSION = 50.0


def _dataset(group, key: str, path: str, width: int | None) -> np.ndarray:
    """A numeric dataset as float64, checked before it is read: kind, declared size, shape."""
    import h5py

    where = f"{group.name.rstrip('/')}/{key}"
    try:
        item = group[key]
    except (KeyError, OSError, ValueError) as exc:   # dangling soft link, missing external file
        raise RoninError(f"{where} cannot be opened ({str(exc).splitlines()[0][:100]})", path=path) from None
    if not isinstance(item, h5py.Dataset):
        raise RoninError(f"{where} is a group, expected a dataset", path=path)
    if item.dtype.kind not in "fiu":
        raise RoninError(f"{where} has dtype {item.dtype}, expected numbers", path=path)
    limit = max(1 << 30, MAX_EXPANSION * os.path.getsize(path))
    if item.size * 8 > limit:
        raise RoninError(f"{where} declares {item.size * 8 / 2**30:.1f} GiB, far more than the file holds",
                         path=path, hint="The file is corrupt or truncated")
    try:
        value = np.asarray(item[()], dtype=np.float64)
    except (OSError, ValueError, TypeError) as exc:
        raise RoninError(f"{where} cannot be read ({str(exc).splitlines()[0][:100]})", path=path) from None
    if width is None:
        value = value.reshape(-1)
    elif value.ndim != 2 or value.shape[1] != width:
        raise RoninError(f"{where} has shape {value.shape}, expected (N, {width})", path=path)
    if value.shape[0] == 0:
        raise RoninError(f"{where} is empty", path=path)
    return value


def read_ronin_hdf5(path: str) -> ImuLog:
    """Read a RoNIN-format sequence (see module docstring)."""
    import h5py

    data_path, info_path = resolve_paths(path)
    with open(data_path, "rb") as handle:
        if handle.read(8) != HDF5_MAGIC:
            raise RoninError("is not an HDF5 file", path=data_path)
    info = read_info(info_path)
    try:
        return _read(h5py, data_path, info, info_path)
    except OSError as exc:  # truncated or otherwise unreadable file
        raise RoninError(f"cannot read the HDF5 file ({str(exc).splitlines()[0][:120]})", path=data_path) from None


def _read(h5py, data_path: str, info: dict, info_path: str | None) -> ImuLog:
    with h5py.File(data_path, "r") as f:
        if "synced" not in f or not isinstance(f["synced"], h5py.Group):
            raise RoninError(
                f"HDF5 file has no 'synced' group (groups: {', '.join(sorted(f.keys())) or 'none'})",
                path=data_path, hint="Expected the RoNIN layout: synced/time, synced/gyro_uncalib "
                "or synced/gyro, synced/acce, synced/game_rv")
        synced = f["synced"]
        gyro_key = "gyro_uncalib" if "gyro_uncalib" in synced else "gyro"
        missing = [k for k in ("time", gyro_key, "acce") if k not in synced]
        if missing:
            raise RoninError(
                f"HDF5 group 'synced' lacks {', '.join('synced/' + m for m in missing)}",
                path=data_path, hint="Expected synced/time, synced/gyro_uncalib (or synced/gyro), "
                "synced/acce and optionally synced/game_rv")
        time_abs = _dataset(synced, "time", data_path, None)
        gyro = _dataset(synced, gyro_key, data_path, 3)
        acc = _dataset(synced, "acce", data_path, 3)
        quat = _dataset(synced, "game_rv", data_path, 4) if "game_rv" in synced else None
        mag = _dataset(synced, "magnet", data_path, 3) if "magnet" in synced else None
        gt = None
        gt_problem = None     # the IMU is still a log to predict when its pose/ is unusable
        if "pose" in f and isinstance(f["pose"], h5py.Group) and "tango_pos" in f["pose"]:
            pose = f["pose"]
            try:
                gt_pos = _dataset(pose, "tango_pos", data_path, 3)
                gt_ori = _dataset(pose, "tango_ori", data_path, 4) if "tango_ori" in pose else None
                heading = _dataset(pose, "body_heading", data_path, None) if "body_heading" in pose else None
                gt = (gt_pos, gt_ori, heading)
            except RoninError as exc:
                gt_problem = exc.detail
    n = time_abs.shape[0]
    for name, arr, width in (("synced/" + gyro_key, gyro, 3), ("synced/acce", acc, 3),
                             ("synced/game_rv", quat, 4), ("synced/magnet", mag, 3)):
        if arr is not None and arr.shape != (n, width):
            raise RoninError(f"{name} has shape {arr.shape}, expected ({n}, {width}) to match "
                             f"synced/time", path=data_path)
    check_finite("synced/time", time_abs[:, None], ["time"], data_path)
    check_finite("synced/" + gyro_key, gyro, ["x", "y", "z"], data_path)
    check_finite("synced/acce", acc, ["x", "y", "z"], data_path)
    if quat is not None:
        check_finite("synced/game_rv", quat, ["w", "x", "y", "z"], data_path)
    if mag is not None:
        check_finite("synced/magnet", mag, ["x", "y", "z"], data_path)

    notes = [f"RoNIN HDF5 ({gyro_key})"]
    if gyro_key == "gyro_uncalib":
        gyro = gyro - _vector(info, "imu_init_gyro_bias", 0.0, info_path)
    acc = _vector(info, "imu_acce_scale", 1.0, info_path) * (
        acc - _vector(info, "imu_acce_bias", 0.0, info_path))
    notes.append("calibration from info.json applied" if info_path and any(
        k in info for k in ("imu_init_gyro_bias", "imu_acce_bias", "imu_acce_scale"))
        else "no calibration (identity)")

    ground_truth = None
    if gt is not None:
        try:
            ground_truth = _ground_truth(gt, time_abs, info, info_path, data_path)
        except RoninError as exc:
            gt_problem = exc.detail
    if gt_problem:
        notes.append(f"{GT_UNUSABLE}{gt_problem.rstrip('.')}")
    return ImuLog(
        source=data_path, format="ronin-hdf5", t0_s=float(time_abs[0]),
        time_s=time_abs - time_abs[0], gyro_rad_s=gyro, acc_m_s2=acc, quat_wxyz=quat, mag_uT=mag,
        ground_truth=ground_truth, notes=tuple(notes),
    )


def _ground_truth(gt: tuple, time_abs: np.ndarray, info: dict, info_path: str | None,
                  data_path: str) -> GroundTruth:
    """The pose/ datasets as ground truth on the log's clock; raises on a shape or value error."""
    gt_pos, gt_ori, heading = gt
    n = time_abs.shape[0]
    if gt_pos.shape != (n, 3):
        raise RoninError(f"pose/tango_pos has shape {gt_pos.shape}, expected ({n}, 3)",
                         path=data_path)
    check_finite("pose/tango_pos", gt_pos, ["x", "y", "z"], data_path)
    if gt_ori is not None:
        if gt_ori.shape[0] != n:
            raise RoninError(f"pose/tango_ori has {gt_ori.shape[0]} rows, expected {n}", path=data_path)
        check_finite("pose/tango_ori", gt_ori, ["w", "x", "y", "z"], data_path)
        with np.errstate(over="ignore"):    # a corrupt 1e200 squares to inf: refused below
            norm = np.linalg.norm(gt_ori, axis=1, keepdims=True)
        zero = np.nonzero(norm[:, 0] < 1e-6)[0]
        if zero.size:
            raise RoninError(f"pose/tango_ori has a zero quaternion at row {int(zero[0]) + 1}", path=data_path)
        huge = np.nonzero(norm[:, 0] > 1e3)[0]
        if huge.size:
            raise RoninError(f"pose/tango_ori row {int(huge[0]) + 1} is no rotation "
                             f"(norm {float(norm[huge[0], 0]):.3g})", path=data_path,
                             hint="Repair or drop the corrupt rows")
        gt_ori = gt_ori / norm
    if heading is not None and heading.shape[0] != n:
        raise RoninError(f"pose/body_heading has {heading.shape[0]} rows, expected {n}", path=data_path)
    yaw = info.get("yaw_offset_rad")
    if yaw is not None and (not isinstance(yaw, (int, float)) or not np.isfinite(yaw)):
        raise RoninError(f"'yaw_offset_rad' must be a number, got {str(yaw)[:40]}", path=info_path)
    return GroundTruth(time_s=time_abs - time_abs[0], pos_m=gt_pos, quat_wxyz=gt_ori,
                       heading_rad=heading, phone_world_yaw_rad=None if yaw is None else float(yaw))


def write_ronin_hdf5(path: str, time_s: np.ndarray, gyro_uncalib_rad_s: np.ndarray, acce_m_s2: np.ndarray,
                     game_rv_wxyz: np.ndarray | None = None, gyro_rad_s: np.ndarray | None = None,
                     tango_pos_m: np.ndarray | None = None, tango_ori_wxyz: np.ndarray | None = None,
                     body_heading_rad: np.ndarray | None = None) -> str:
    """Write ``data.hdf5`` in the RoNIN layout, through a temp file renamed into place."""
    with RoninHdf5Writer(path) as writer:
        writer.append(time_s, gyro_uncalib_rad_s, acce_m_s2, game_rv_wxyz, gyro_rad_s, tango_pos_m, tango_ori_wxyz,
                      body_heading_rad)
    return path


class RoninHdf5Writer:
    """``data.hdf5`` in the RoNIN layout written piece by piece (``append`` the consecutive rows
    of each dataset; the datasets a first piece gives are the file's), through a temp file renamed
    into place when the ``with`` block ends without an error (removed otherwise)."""

    _LAYOUT = (("synced", "time"), ("synced", "gyro_uncalib"), ("synced", "acce"), ("synced", "game_rv"),
               ("synced", "gyro"), ("pose", "tango_pos"), ("pose", "tango_ori"), ("pose", "body_heading"))

    def __init__(self, path: str):
        self.path = path
        folder = os.path.dirname(os.path.abspath(path))
        self._tmp = os.path.join(folder, "." + os.path.basename(path) + ".tmp")
        self._file = None

    def __enter__(self) -> RoninHdf5Writer:
        import h5py

        self._file = h5py.File(self._tmp, "w")
        return self

    def append(self, time_s: np.ndarray, gyro_uncalib_rad_s: np.ndarray, acce_m_s2: np.ndarray,
               game_rv_wxyz: np.ndarray | None = None, gyro_rad_s: np.ndarray | None = None,
               tango_pos_m: np.ndarray | None = None, tango_ori_wxyz: np.ndarray | None = None,
               body_heading_rad: np.ndarray | None = None) -> None:
        """The next (K,) times and their rows, as ``write_ronin_hdf5`` takes them."""
        f = self._file
        assert f is not None, "append inside the with block"
        pose = (tango_pos_m, tango_ori_wxyz, body_heading_rad) if tango_pos_m is not None else (None, None, None)
        values = (time_s, gyro_uncalib_rad_s, acce_m_s2, game_rv_wxyz, gyro_rad_s) + pose
        for (group, name), array in zip(self._LAYOUT, values):
            if array is None:
                continue
            array = np.asarray(array)
            key = f"{group}/{name}"
            if key not in f:
                f.create_dataset(key, data=array, maxshape=(None,) + array.shape[1:],
                                 chunks=(min(max(array.shape[0], 1), 65536),) + array.shape[1:])
                continue
            dataset = f[key]
            start = dataset.shape[0]
            dataset.resize(start + array.shape[0], axis=0)
            dataset[start:] = array

    def __exit__(self, kind, error, trace) -> None:
        assert self._file is not None
        self._file.close()
        if kind is None:
            os.replace(self._tmp, self.path)
        elif os.path.exists(self._tmp):
            os.unlink(self._tmp)
