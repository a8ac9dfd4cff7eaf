"""Indoor Location Competition 2.0 traces (Microsoft Research, MIT licence): one phone walk per
``path_data_files/<id>.txt`` file.

Header lines start with ``#`` (``startTime:``, ``SiteID:``, ``FloorName:``, ``Brand:``, the sensors'
names, ``endTime:``); every other line is ``timestamp<TAB>TYPE_...<TAB>values...``, the timestamp in
UNIX milliseconds. Read:

- ``TYPE_ACCELEROMETER x y z accuracy`` (m/s^2, gravity included, Android's sign) and
  ``TYPE_GYROSCOPE x y z accuracy`` (rad/s); where a calibrated stream is missing or empty,
  ``TYPE_ACCELEROMETER_UNCALIBRATED`` / ``TYPE_GYROSCOPE_UNCALIBRATED`` (their first three values:
  the raw reading, the uncalibrated gyro's bias measured where the phone lies still and removed)
- ``TYPE_ROTATION_VECTOR x y z accuracy``: Android's rotation vector, the vector part of the device
  -> world (east-north-up) quaternion; ``w`` is not logged and comes from the unit norm. It is
  magnetometer-referenced, so ``--orientation auto`` replaces it by the AHRS where its yaw leaves
  the gyro's.
- ``TYPE_MAGNETIC_FIELD x y z accuracy`` (uT)
- ``TYPE_WAYPOINT x y``: the surveyed positions of the walk (metres on the floor's map), its
  ground truth, scored at their own times.

Device axes are Android's (x right, y up the screen, z out of it), the project's own. The file's
lines are not in time order (waypoints and radio scans are written late): every sensor is sorted by
its timestamps, repeated timestamps are dropped, and each stream is interpolated onto the
gyroscope's clock.
"""

from __future__ import annotations

import io
import os

import numpy as np

from ronin_cli.core.resample import interp_vectors, slerp_quats_wxyz
from ronin_cli.errors import DataError
from ronin_cli.imulog import GroundTruth, ImuLog

TYPES = ("TYPE_ACCELEROMETER", "TYPE_GYROSCOPE", "TYPE_MAGNETIC_FIELD", "TYPE_ROTATION_VECTOR",
         "TYPE_ACCELEROMETER_UNCALIBRATED", "TYPE_GYROSCOPE_UNCALIBRATED", "TYPE_WAYPOINT")
MIN_WAYPOINTS = 2


def looks_like_indoor_location(path: str) -> bool:
    """A text file whose first lines are the trace header (``#<TAB>startTime:``) or sensor lines
    ``<ms><TAB>TYPE_...``."""
    if not os.path.isfile(path):
        return False
    try:
        with open(path, encoding="utf-8", errors="replace") as handle:
            head = handle.read(4096)
    except OSError:
        return False
    for line in head.splitlines()[:20]:
        cells = line.split("\t")
        if len(cells) >= 2 and cells[0] == "#" and cells[1].startswith(("startTime:", "SiteID:")):
            return True
        if len(cells) >= 3 and cells[1].startswith("TYPE_") and cells[0].isdigit():
            return True
    return False


def _header(text: str) -> dict[str, str]:
    """The ``key:value`` pairs of the ``#`` lines (the first value of a repeated key)."""
    out: dict[str, str] = {}
    for line in text.splitlines():
        if not line.startswith("#"):
            continue
        for cell in line.split("\t")[1:]:
            key, sep, value = cell.partition(":")
            if sep and key and key not in out:
                out[key.strip()] = value.strip()
    return out


def _streams(path: str) -> tuple[dict[str, np.ndarray], dict[str, str]]:
    """Per sensor type, (N, 1 + values) float64 rows sorted by time (ms), repeated times dropped."""
    import pandas as pd

    with open(path, encoding="utf-8", errors="replace") as handle:
        text = handle.read()
    header = _header(text)
    body = "\n".join(ln for ln in text.splitlines() if ln and not ln.startswith("#"))
    if not body:
        raise DataError("holds no sensor lines", path=path)
    frame = pd.read_csv(io.StringIO(body), sep="\t", header=None, names=list(range(12)),
                        dtype={1: str}, engine="c", on_bad_lines="skip", low_memory=False)
    frame = frame[frame[1].isin(TYPES)]
    out: dict[str, np.ndarray] = {}
    width = {"TYPE_WAYPOINT": 2}
    for name, group in frame.groupby(1, sort=False):
        cols = [0] + list(range(2, 2 + width.get(str(name), 3)))
        values = group[cols].apply(pd.to_numeric, errors="coerce").to_numpy(dtype=np.float64)
        values = values[np.isfinite(values).all(axis=1)]
        values = values[np.argsort(values[:, 0], kind="stable")]
        if values.shape[0]:
            values = values[np.concatenate([[True], np.diff(values[:, 0]) > 0])]
        out[str(name)] = values
    return out, header


def _pick(streams: dict[str, np.ndarray], calibrated: str, raw: str, path: str, what: str) -> tuple[np.ndarray, bool]:
    for name, is_raw in ((calibrated, False), (raw, True)):
        values = streams.get(name)
        if values is not None and values.shape[0] >= 2:
            return values, is_raw
    raise DataError(f"has no {what} lines ({calibrated} or {raw})", path=path,
                    hint="The trace needs the accelerometer and the gyroscope")


def read_indoor_location(path: str) -> ImuLog:
    """Read an Indoor Location Competition trace (see the module docstring); its waypoints become
    the log's (sparse) ground truth."""
    streams, header = _streams(path)
    notes = ["Indoor Location Competition 2.0 trace"
             + (f" ({header.get('SiteID', '?')[:8]}.../{header['FloorName']}, {header.get('Brand', '')} "
                f"{header.get('Model', '')})".replace("  ", " ") if "FloorName" in header else "")]
    gyro, gyro_raw = _pick(streams, "TYPE_GYROSCOPE", "TYPE_GYROSCOPE_UNCALIBRATED", path, "gyroscope")
    acc, acc_raw = _pick(streams, "TYPE_ACCELEROMETER", "TYPE_ACCELEROMETER_UNCALIBRATED", path, "accelerometer")
    if acc_raw:
        notes.append("accelerometer: the uncalibrated stream (no calibrated one in the file)")
    t_gyro = gyro[:, 0] / 1000.0
    series = [acc[:, 0] / 1000.0]
    rv = streams.get("TYPE_ROTATION_VECTOR")
    if rv is not None and rv.shape[0] >= 2:
        series.append(rv[:, 0] / 1000.0)
    start = max(t_gyro[0], *(s[0] for s in series))
    end = min(t_gyro[-1], *(s[-1] for s in series))
    inside = (t_gyro >= start) & (t_gyro <= end)
    if inside.sum() < 2:
        raise DataError("the sensors' timestamps do not overlap", path=path)
    t = t_gyro[inside]
    quat = None
    if rv is not None and rv.shape[0] >= 2:
        vec = rv[:, 1:4]
        w = np.sqrt(np.clip(1.0 - np.sum(vec ** 2, axis=1), 0.0, None))
        quat = slerp_quats_wxyz(t, rv[:, 0] / 1000.0, np.column_stack([w, vec]))
        notes.append("orientation: the rotation vector (w from the unit norm; magnetometer-referenced)")
    mag = None
    magnetic = streams.get("TYPE_MAGNETIC_FIELD")
    if magnetic is not None and magnetic.shape[0] >= 2:
        mag = interp_vectors(t, magnetic[:, 0] / 1000.0, magnetic[:, 1:4])
    gyro_rad_s = gyro[inside][:, 1:4].copy()
    acc_m_s2 = interp_vectors(t, acc[:, 0] / 1000.0, acc[:, 1:4])
    if gyro_raw:
        from ronin_cli.core.gyro_bias import remove_still_bias

        gyro_rad_s, bias_note = remove_still_bias(t - t[0], gyro_rad_s, acc_m_s2, "TYPE_GYROSCOPE_UNCALIBRATED")
        notes.append(bias_note)
    log_notes = tuple(notes)
    ground_truth = None
    marks = streams.get("TYPE_WAYPOINT")
    if marks is not None and marks.shape[0] >= MIN_WAYPOINTS:
        ground_truth = _waypoint_truth(marks, float(t[0]))
    return ImuLog(source=path, format="indoor-location", t0_s=float(t[0]), time_s=t - t[0],
                  gyro_rad_s=gyro_rad_s, acc_m_s2=acc_m_s2, quat_wxyz=quat, mag_uT=mag,
                  ground_truth=ground_truth, notes=log_notes)


def _waypoint_truth(marks: np.ndarray, t0_s: float) -> GroundTruth:
    t = marks[:, 0] / 1000.0 - t0_s
    pos = np.column_stack([marks[:, 1:3], np.zeros(t.shape[0])])
    return GroundTruth(time_s=t, pos_m=pos, notes=(f"ground truth: {t.shape[0]} surveyed waypoints "
                                                    "(Indoor Location Competition, map metres)",))


def waypoints(path: str) -> tuple[float, GroundTruth]:
    """(t0 s, ground truth) of a trace's ``TYPE_WAYPOINT`` lines alone, on UNIX seconds."""
    streams, _ = _streams(path)
    marks = streams.get("TYPE_WAYPOINT")
    count = 0 if marks is None else marks.shape[0]
    if marks is None or count < MIN_WAYPOINTS:
        raise DataError(f"has {count} waypoint line(s); scoring needs at least {MIN_WAYPOINTS}", path=path)
    t0 = float(marks[0, 0] / 1000.0)
    return t0, _waypoint_truth(marks, t0)


def write_indoor_location(log: ImuLog, path: str, waypoints_s: np.ndarray | None = None,
                          start_ms: int = 1_574_572_522_274, seed: int = 0,
                          site: str = "5dd3d7732a57a34356595932", floor: str = "F1") -> str:
    """Write ``log`` as a trace in the competition's layout (for tests and examples): the header,
    accelerometer, gyroscope, rotation vector (x, y, z only) and magnetometer lines sharing one
    timestamp per sample (UNIX ms), uncalibrated copies, radio-scan lines between them, and with
    ``waypoints_s`` the ground truth's positions at those times, written late as the app does."""
    rng = np.random.default_rng(seed)
    t_ms = np.round(start_ms + 10 + log.time_s * 1000.0).astype(np.int64)
    lines: list[str] = [f"#\tstartTime:{start_ms}",
                        f"#\tSiteID:{site}\tSiteName:synthetic\tFloorId:{site[:20]}0000\tFloorName:{floor}",
                        "#\tBrand:SIMULATED\tModel:ronin-simulate\tAndroidName:8.1.0\tAPILevel:27\t",
                        "#\ttype:1\tname:Accelerometer\tversion:1\tvendor:ronin\tresolution:0.0024\tpower:0.18"]
    quat = log.quat_wxyz
    if quat is not None:
        quat = quat * np.sign(quat[:, :1] + 1e-12)            # w >= 0: the vector part says it all
    mag = log.mag_uT if log.mag_uT is not None else np.tile([20.0, -5.0, -40.0], (t_ms.shape[0], 1))
    late: list[tuple[int, str]] = []
    if waypoints_s is not None and log.ground_truth is not None:
        gt = log.ground_truth
        for tw in waypoints_s:
            x = float(np.interp(tw, gt.time_s, gt.pos_m[:, 0]))
            y = float(np.interp(tw, gt.time_s, gt.pos_m[:, 1]))
            late.append((int(round(start_ms + 10 + tw * 1000.0)), f"TYPE_WAYPOINT\t{x:.5f}\t{y:.5f}"))
    pending = sorted(late)
    for i, ms in enumerate(t_ms):
        a, g, m = log.acc_m_s2[i], log.gyro_rad_s[i], mag[i]
        lines.append(f"{ms}\tTYPE_ACCELEROMETER\t{a[0]:.7g}\t{a[1]:.7g}\t{a[2]:.7g}\t3")
        lines.append(f"{ms}\tTYPE_MAGNETIC_FIELD\t{m[0]:.7g}\t{m[1]:.7g}\t{m[2]:.7g}\t3")
        lines.append(f"{ms}\tTYPE_GYROSCOPE\t{g[0]:.7g}\t{g[1]:.7g}\t{g[2]:.7g}\t3")
        if quat is not None:
            q = quat[i]
            lines.append(f"{ms}\tTYPE_ROTATION_VECTOR\t{q[1]:.8g}\t{q[2]:.8g}\t{q[3]:.8g}\t3")
        lines.append(f"{ms}\tTYPE_GYROSCOPE_UNCALIBRATED\t{g[0]:.7g}\t{g[1]:.7g}\t{g[2]:.7g}\t0.0\t0.0\t0.0\t3")
        lines.append(f"{ms}\tTYPE_ACCELEROMETER_UNCALIBRATED\t{a[0]:.7g}\t{a[1]:.7g}\t{a[2]:.7g}\t0.0\t0.0\t0.0\t3")
        if i % 97 == 0:
            lines.append(f"{ms - int(rng.integers(50, 900))}\tTYPE_WIFI\tssid\t0e:74:9c:a7:b2:e4\t-55\t5745\t{ms}")
        while pending and pending[0][0] + 400 < ms:       # a waypoint line lands ~0.4 s after its time
            at, text = pending.pop(0)
            lines.append(f"{at}\t{text}")
    lines += [f"{at}\t{text}" for at, text in pending]
    lines.append(f"#\tendTime:{int(t_ms[-1]) + 5}")
    with open(path, "w", encoding="utf-8") as handle:
        handle.write("\n".join(lines) + "\n")
    return path
