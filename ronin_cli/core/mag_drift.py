"""A steady yaw drift of the orientation, measured against the magnetometer and taken out.

A phone's attitude without the magnetometer (iOS attitude, Android game rotation vector, the gyro-
only AHRS) turns in yaw wherever its gyro keeps a vertical bias: on some OxIOD walks by half a
degree to a degree a second, from start to end, and the path turns with it. The magnetic field does
not turn: seen in the drifting orientation's world, its horizontal direction turns at minus that
rate. Indoors the field is disturbed from place to place, so only a drift that the whole walk
agrees on is taken out:

- the samples where the field looks like the earth's (its magnitude within 15 % of the walk's
  median, its inclination within 8 deg of the median, the phone turning slower than 1.5 rad/s);
- the rate ``b`` that makes the detrended field direction most constant (the mean resultant
  length ``R(b)`` of ``exp(i (psi - b t))``, on a 0.01 deg/s grid within +-2 deg/s);
- taken out only when it explains much of the field's wander (``R(b) - R(0)`` at least 0.10, a
  drift of about 100 deg or more over the walk) and both halves of the walk, fitted alone, turn
  the same way at a third of ``b`` or more. On OxIOD's office floors (a disturbed field, no
  drift) most walks hold under 60 s of such field and the rest gain at most 0.02; on the five
  Vicon-room walks that drift by 0.55-1.1 deg/s the rate is found to within 0.05 deg/s
  (``benchmarks/mag_drift_check.py``).

A log whose orientation is magnetometer-referenced (Android's rotation vector) shows no drift and is
left as it is. A magnetometer that reads a constant offset of its own in the device frame (hard
iron, an uncalibrated sensor) would turn with the phone and mimic a drift on a walk that circles
steadily; the offset is estimated first from how the reading turns against the orientation's own
rotation (``hard_iron_uT``) and taken off.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.spatial.transform import Rotation

MAX_RATE_DEG_S = 2.0
RATE_STEP_DEG_S = 0.01
MAGNITUDE_TOLERANCE = 0.15
INCLINATION_TOLERANCE_DEG = 8.0
MAX_TURN_RAD_S = 1.5
MIN_GAIN = 0.10          # R(b) - R(0)
MIN_HALF_SHARE = 1.0 / 3.0
MIN_FIELD_S = 60.0       # seconds of earth-like field samples
HARD_IRON_RIDGE = 0.1    # regularises the offset where the phone hardly turns (then it does not matter)
SAMPLE_S = 0.5           # the field is compared every half second,
MAX_SAMPLES = 4000       # or more sparsely on a long log (bounded work: samples x rates)


@dataclass(frozen=True)
class MagDrift:
    """rate_rad_s: the orientation's yaw drift (world z, counter-clockwise positive) that was
    measured; applied: whether it was taken out; r, r0: the field direction's mean resultant
    length with and without it; halves_rad_s: the rate fitted on each half; field_s: seconds of
    earth-like field; reason: why it was or was not applied."""

    rate_rad_s: float
    applied: bool
    r: float
    r0: float
    halves_rad_s: tuple[float, float]
    field_s: float
    reason: str
    hard_iron_uT: tuple[float, float, float] = (0.0, 0.0, 0.0)


def _best_rate(t: np.ndarray, psi: np.ndarray, rates: np.ndarray) -> tuple[float, float, float]:
    """(rate, R(rate), R(0)) of the detrended direction ``psi - rate t`` (rad) over the grid."""
    phasor = np.exp(1j * psi)
    resultant = np.abs(np.exp(-1j * np.outer(rates, t)) @ phasor) / t.shape[0]
    k = int(np.argmax(resultant))
    return float(rates[k]), float(resultant[k]), float(resultant[int(np.argmin(np.abs(rates)))])


def hard_iron_uT(rotation: Rotation, mag_uT: np.ndarray) -> np.ndarray:
    """(3,) device-frame offset of a magnetometer, uT, from (K,) device -> world rotations and the
    (K, 3) readings at the same samples. A world-fixed field ``e`` reads ``m = h + R^T e``, so
    between neighbouring samples ``m1 - D^T m0 = (I - D^T) h`` with ``D = R0^-1 R1`` the phone's own
    turn: least squares over all neighbours, ridge-regularised (a phone that never turns leaves
    ``h`` unseen and harmless)."""
    turn = (rotation[:-1].inv() * rotation[1:]).as_matrix()                  # (K-1, 3, 3)
    back = np.transpose(turn, (0, 2, 1))                                    # D^T
    a = np.eye(3)[None] - back
    b = mag_uT[1:] - np.einsum("kij,kj->ki", back, mag_uT[:-1])
    lhs = np.einsum("kji,kjl->il", a, a) + HARD_IRON_RIDGE * np.eye(3)
    rhs = np.einsum("kji,kj->i", a, b)
    return np.linalg.solve(lhs, rhs)


def measure_mag_drift(time_s: np.ndarray, quat_wxyz: np.ndarray, mag_uT: np.ndarray,
                      gyro_rad_s: np.ndarray) -> MagDrift:
    """The yaw drift of an (N, 4) device -> world orientation on the (N,) uniform clock ``time_s``
    (s), judged by the (N, 3) device-frame magnetometer (uT; its own offset estimated and taken
    off first) and gyro (rad/s)."""
    step = max(1, int(round(SAMPLE_S / float(np.median(np.diff(time_s))))), time_s.shape[0] // MAX_SAMPLES)
    idx = np.arange(0, time_s.shape[0], step)
    rotation = Rotation.from_quat(quat_wxyz[idx], scalar_first=True)
    reading = mag_uT[idx]
    offset = hard_iron_uT(rotation, reading) if idx.shape[0] > 2 else np.zeros(3)
    iron = (float(offset[0]), float(offset[1]), float(offset[2]))
    field = rotation.apply(reading - offset)
    magnitude = np.linalg.norm(field, axis=1)
    horizontal = np.hypot(field[:, 0], field[:, 1])
    inclination = np.degrees(np.arctan2(field[:, 2], horizontal))
    earthlike = ((np.abs(magnitude / max(float(np.median(magnitude)), 1e-9) - 1.0) < MAGNITUDE_TOLERANCE)
                 & (np.abs(inclination - np.median(inclination)) < INCLINATION_TOLERANCE_DEG)
                 & (np.linalg.norm(gyro_rad_s[idx], axis=1) < MAX_TURN_RAD_S) & (horizontal > 1e-3))
    t = time_s[idx][earthlike] - time_s[0]
    psi = np.arctan2(field[earthlike, 1], field[earthlike, 0])
    field_s = float(t.shape[0] * step * np.median(np.diff(time_s)))
    if field_s < MIN_FIELD_S or t.shape[0] < 8:
        return MagDrift(0.0, False, float("nan"), float("nan"), (0.0, 0.0), field_s,
                        f"{field_s:.0f} s of earth-like magnetic field, under {MIN_FIELD_S:.0f} s", iron)
    n = int(round(MAX_RATE_DEG_S / RATE_STEP_DEG_S))
    rates = np.radians(np.arange(-n, n + 1) * RATE_STEP_DEG_S)
    rate, r, r0 = _best_rate(t, psi, rates)
    half = t.shape[0] // 2
    first = _best_rate(t[:half], psi[:half], rates)[0]
    second = _best_rate(t[half:], psi[half:], rates)[0]
    deg = math.degrees(rate)
    agree = all(h * rate > 0 and abs(h) >= MIN_HALF_SHARE * abs(rate) for h in (first, second))
    if r - r0 < MIN_GAIN:
        reason = f"no steady drift against the magnetometer ({deg:+.2f} deg/s would raise its R by {r - r0:.2f})"
        return MagDrift(rate, False, r, r0, (first, second), field_s, reason, iron)
    if not agree:
        reason = (f"the walk's halves disagree on the drift ({math.degrees(first):+.2f}, {math.degrees(second):+.2f} "
                  f"deg/s against {deg:+.2f}): a disturbed field")
        return MagDrift(rate, False, r, r0, (first, second), field_s, reason, iron)
    return MagDrift(rate, True, r, r0, (first, second), field_s,
                    f"a yaw drift of {deg:+.2f} deg/s taken out (measured against the magnetometer on "
                    f"{field_s:.0f} s of earth-like field, R {r0:.2f} -> {r:.2f})", iron)


def remove_yaw_drift(time_s: np.ndarray, quat_wxyz: np.ndarray, rate_rad_s: float) -> np.ndarray:
    """(N, 4) orientation turned about world z by ``-rate (t - t0)``: the drift taken out."""
    turn = Rotation.from_rotvec(np.outer(-rate_rad_s * (time_s - time_s[0]), [0.0, 0.0, 1.0]))
    out = (turn * Rotation.from_quat(quat_wxyz, scalar_first=True)).as_quat(scalar_first=True)
    return out * np.where(np.sum(out * quat_wxyz, axis=1, keepdims=True) < 0, -1.0, 1.0)   # the input's signs
