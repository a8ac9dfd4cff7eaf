"""Checks every reader runs on what it read, so that bad logs fail early with a useful message.

Each check raises :class:`RoninError` naming the file, what is wrong (with the row where it
helps) and how to fix it.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np
from scipy.spatial.transform import Rotation

from ronin_cli.errors import RoninError
from ronin_cli.imulog import GRAVITY_M_S2, ImuLog

# Phones clip their gyros at 2000 deg/s = 35 rad/s; walking rarely exceeds 10 rad/s. A 99th
# percentile above this is a log written in deg/s.
GYRO_DEG_S_SUSPECT_RAD_S = 25.0
QUAT_NORM_TOLERANCE = 1e-2
# Far beyond any phone (accelerometers clip at 16 g = 157 m/s^2, gyros at 2000 deg/s = 35 rad/s):
# a value past these is a corrupt cell, not motion.
MAX_ACC_M_S2 = 1000.0
MAX_GYRO_RAD_S = 200.0
MIN_RATE_HZ = 20.0      # below this the networks' windows (and step detection) see aliased gait
WARN_RATE_HZ = 50.0


def check_finite(name: str, values: np.ndarray, columns: list[str], path: str,
                 first_row: int = 1) -> None:
    """Raise if ``values`` (N, C) holds NaN or inf; names the first bad row (1-based) and column."""
    bad = ~np.isfinite(values)
    if bad.any():
        rows, cols = np.nonzero(bad)
        count = int(bad.sum())
        raise RoninError(
            f"{name} has {count} NaN/inf value(s), first at data row {int(rows[0]) + first_row} "
            f"column '{columns[int(cols[0])]}'",
            path=path,
            hint="Remove or repair those rows (a logger dropout usually shows as empty cells)",
        )


def check_time(time_s: np.ndarray, path: str, first_row: int = 1) -> None:
    """Raise unless timestamps are strictly increasing."""
    if time_s.shape[0] < 2:
        return
    dt = np.diff(time_s)
    dup = np.nonzero(dt == 0)[0]
    back = np.nonzero(dt < 0)[0]
    if back.size:
        i = int(back[0])
        raise RoninError(
            f"timestamps go backwards at data row {i + 1 + first_row} "
            f"({time_s[i]:.6f} s then {time_s[i + 1]:.6f} s; {back.size} place(s) in all)",
            path=path, hint="Sort the rows by time or fix the logger's clock",
        )
    if dup.size:
        i = int(dup[0])
        raise RoninError(
            f"duplicated timestamp {time_s[i]:.6f} s at data rows {i + first_row} and "
            f"{i + 1 + first_row} ({dup.size} duplicate(s) in all)",
            path=path, hint="Drop the duplicated rows",
        )


def check_time_units(time_s: np.ndarray, path: str) -> None:
    """Raise when the median time step says the column is in ms, µs or ns, not seconds.

    At 5-5000 Hz a step is 0.2 ms-0.2 s in seconds, 0.2-200 in ms, 200-2e5 in µs, 2e5-2e8 in ns:
    the ranges do not overlap, so the step names the unit.
    """
    if time_s.shape[0] < 3:
        return
    step = float(np.median(np.diff(time_s)))
    for unit, per_second in (("milliseconds", 1e3), ("microseconds", 1e6), ("nanoseconds", 1e9)):
        if per_second / 5000.0 <= step < per_second / 5.0:
            raise RoninError(
                f"the time column steps by {step:g} per sample: that is {unit} at "
                f"{per_second / step:.0f} Hz, not seconds", path=path,
                hint=f"Divide the time column by {per_second:g}")


def check_rate(time_s: np.ndarray, path: str) -> list[str]:
    """Raise below ``MIN_RATE_HZ``; a note below ``WARN_RATE_HZ``."""
    if time_s.shape[0] < 3:
        return []
    rate = 1.0 / float(np.median(np.diff(time_s)))
    if rate < MIN_RATE_HZ:
        raise RoninError(f"the log is sampled at {rate:.1f} Hz; at least {MIN_RATE_HZ:g} Hz is needed "
                         f"(a walking step lasts about 0.5 s)", path=path,
                         hint="Record at 50-200 Hz (phyphox: raise the rate; Sensor Logger: 100 Hz)")
    if rate < WARN_RATE_HZ:
        return [f"warning: sampled at {rate:.0f} Hz, under {WARN_RATE_HZ:g} Hz: expect worse results"]
    return []


def find_gaps(time_s: np.ndarray, min_gap_s: float) -> list[tuple[float, float]]:
    """(start_s, length_s) of every interval between samples longer than ``min_gap_s``."""
    dt = np.diff(time_s)
    idx = np.nonzero(dt > min_gap_s)[0]
    return [(float(time_s[i]), float(dt[i])) for i in idx]


def check_gaps(time_s: np.ndarray, path: str, max_gap_s: float) -> list[str]:
    """Raise on gaps longer than ``max_gap_s``; return notes about short gaps that get interpolated."""
    long_gaps = find_gaps(time_s, max_gap_s)
    if long_gaps:
        listed = ", ".join(f"{length:.2f} s at t={start:.2f} s" for start, length in long_gaps[:5])
        more = f" and {len(long_gaps) - 5} more" if len(long_gaps) > 5 else ""
        raise RoninError(
            f"{len(long_gaps)} gap(s) longer than {max_gap_s:g} s in the timestamps: {listed}{more}",
            path=path,
            hint="Split the log at the gaps, or raise the limit with --max-gap",
        )
    nominal = float(np.median(np.diff(time_s))) if time_s.shape[0] > 1 else 0.0
    short = find_gaps(time_s, 2.5 * nominal) if nominal > 0 else []
    if short:
        return [f"{len(short)} short gap(s) (longest {max(g for _, g in short):.3f} s) interpolated"]
    return []


def check_plausible(gyro_rad_s: np.ndarray, acc_m_s2: np.ndarray, path: str) -> None:
    """Raise on a value no phone can measure (names the row) and on a gyro that reads exactly 0."""
    for name, values, limit, unit in (("acceleration", acc_m_s2, MAX_ACC_M_S2, "m/s^2"),
                                      ("gyro", gyro_rad_s, MAX_GYRO_RAD_S, "rad/s")):
        norm = np.linalg.norm(values, axis=1)
        bad = np.nonzero(norm > limit)[0]
        if bad.size:
            i = int(bad[0])
            raise RoninError(f"{name} magnitude {norm[i]:.3g} {unit} at data row {i + 1} is beyond any "
                             f"phone's sensor ({bad.size} row(s) over {limit:g} {unit})", path=path,
                             hint="Repair or drop the corrupt rows")
    if np.all(gyro_rad_s == 0.0):
        raise RoninError("the gyro reads exactly 0 on every row (a sensor that never started)", path=path,
                         hint="Record again with the gyroscope enabled")


def check_units(gyro_rad_s: np.ndarray, acc_m_s2: np.ndarray, path: str,
                quat_wxyz: np.ndarray | None = None, time_s: np.ndarray | None = None) -> None:
    """Raise when gyro looks like deg/s or acceleration looks like g.

    The accelerometer's typical magnitude is gravity: ~9.8 in m/s^2, ~1 in g. A gyro in deg/s is
    57x too large: either its 99th percentile exceeds any plausible rad/s rate, or, when the log
    has orientations, it disagrees with how fast those orientations turn.
    """
    acc_norm = np.linalg.norm(acc_m_s2, axis=1)
    median_acc = float(np.median(acc_norm))
    # Gravity dominates the mean of any few seconds of a phone's specific force; user acceleration
    # alone averages to nearly nothing.
    k = max(1, min(acc_m_s2.shape[0], 200))
    windows = acc_m_s2[: acc_m_s2.shape[0] // k * k].reshape(-1, k, 3).mean(axis=1)
    mean_norm = float(np.median(np.linalg.norm(windows, axis=1))) if windows.size else median_acc
    if mean_norm < 0.25 * max(median_acc, 1e-9) or (median_acc < 4.0 and mean_norm < 0.3):
        raise RoninError(
            f"the acceleration averages to {mean_norm:.2f} m/s^2 over a few seconds (gravity is "
            f"missing): this is linear acceleration", path=path,
            hint="Use the total acceleration (with gravity), or add the gravity sensor's reading")
    if 0.4 < median_acc < 2.5:
        raise RoninError(
            f"accelerometer magnitude is {median_acc:.2f} (median), which looks like units of g, "
            f"not m/s^2",
            path=path, hint=f"Multiply the acc columns by {GRAVITY_M_S2} (m/s^2 expected)",
        )
    if not 4.0 < median_acc < 25.0:
        raise RoninError(
            f"accelerometer magnitude is {median_acc:.3g} m/s^2 (median); a phone at walking pace "
            f"reads about 9.8",
            path=path,
            hint="The acc columns must be m/s^2 including gravity (not gravity-removed, not g)",
        )
    gyro_norm = np.linalg.norm(gyro_rad_s, axis=1)
    p99 = float(np.percentile(gyro_norm, 99))
    hint = "Multiply the gyro columns by pi/180 (rad/s expected)"
    if p99 > GYRO_DEG_S_SUSPECT_RAD_S:
        raise RoninError(
            f"gyro 99th-percentile magnitude is {p99:.1f}, impossible in rad/s: it looks like deg/s",
            path=path, hint=hint,
        )
    if quat_wxyz is not None and time_s is not None and quat_wxyz.shape[0] > 10:
        ratio = _gyro_to_orientation_rate_ratio(gyro_rad_s, quat_wxyz, time_s)
        if ratio is not None and ratio > 20.0:
            raise RoninError(
                f"gyro turns {ratio:.0f}x faster than the log's orientations do: it looks like "
                f"deg/s", path=path, hint=hint,
            )


def _gyro_to_orientation_rate_ratio(gyro_rad_s, quat_wxyz, time_s) -> float | None:
    rot = Rotation.from_quat(quat_wxyz, scalar_first=True)
    dt = np.diff(time_s)
    rel = (rot[:-1].inv() * rot[1:]).as_rotvec()
    omega = np.linalg.norm(rel, axis=1) / dt
    moving = omega > 0.3
    if moving.sum() < 20:
        return None
    return float(np.median(np.linalg.norm(gyro_rad_s[1:][moving], axis=1)) /
                 np.median(omega[moving]))


def check_quaternions(quat_wxyz: np.ndarray, path: str, first_row: int = 1) -> np.ndarray:
    """Raise when quaternions are far from unit norm; return them renormalised."""
    norm = np.linalg.norm(quat_wxyz, axis=1)
    bad = np.nonzero(np.abs(norm - 1.0) > QUAT_NORM_TOLERANCE)[0]
    if bad.size:
        i = int(bad[0])
        raise RoninError(
            f"orientation quaternions are not normalised: |q| = {norm[i]:.4f} at data row "
            f"{i + first_row} ({bad.size} row(s) off by more than {QUAT_NORM_TOLERANCE})",
            path=path,
            hint="Write unit quaternions in the order qw,qx,qy,qz (device -> world)",
        )
    return quat_wxyz / norm[:, None]


def validate_log(log: ImuLog, max_gap_s: float = 1.0) -> ImuLog:
    """Run every check on a freshly read log; returns it with renormalised quaternions and notes."""
    path = log.source
    if log.n_frames < 2:
        raise RoninError(f"the log has {log.n_frames} sample(s)", path=path,
                         hint="A log needs at least a few seconds of IMU data")
    check_time(log.time_s, path)
    check_time_units(log.time_s, path)
    notes = check_rate(log.time_s, path) + check_gaps(log.time_s, path, max_gap_s)
    quat = log.quat_wxyz
    # a corrupt cell (1e300) overflows the norms below; the checks name it, numpy need not warn
    with np.errstate(over="ignore", invalid="ignore"):
        if quat is not None:
            quat = check_quaternions(quat, path)
        check_units(log.gyro_rad_s, log.acc_m_s2, path, quat, log.time_s)   # systematic (units) first
        check_plausible(log.gyro_rad_s, log.acc_m_s2, path)                  # then single corrupt cells
        if quat is not None:
            check_world_is_up(log.acc_m_s2, quat, path)
    return replace(log, quat_wxyz=quat, notes=log.notes + tuple(notes))


def check_world_is_up(acc_m_s2: np.ndarray, quat_wxyz: np.ndarray, path: str,
                      max_error_deg: float = 25.0) -> None:
    """Raise unless the specific force rotated into the orientation's world points up (on average):
    an inverted quaternion, a world upside down or a wrong accelerometer sign all fail here."""
    world = Rotation.from_quat(quat_wxyz, scalar_first=True).apply(acc_m_s2).mean(axis=0)
    error = float(np.degrees(np.arccos(np.clip(world[2] / max(np.linalg.norm(world), 1e-9), -1.0, 1.0))))
    if error > max_error_deg:
        raise RoninError(
            f"the orientation's world is not gravity-aligned: gravity rotated into it points {error:.0f} "
            f"deg from up", path=path,
            hint="The quaternion must be qw,qx,qy,qz rotating device -> world, and the acceleration "
                 "+9.8 m/s^2 up at rest (iOS exports negate it); or use --orientation ahrs")
