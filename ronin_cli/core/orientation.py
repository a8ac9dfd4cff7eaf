"""Device orientation when a log has none: an AHRS (imufusion) on gyro + accelerometer.

imufusion's conventions: gyro in deg/s, accelerometer in g, magnetometer in any unit; ENU world
(z up), quaternion w,x,y,z of device -> world. Its yaw origin is arbitrary without the
magnetometer, which is all the heading-agnostic frame needs.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.spatial.transform import Rotation

from ronin_cli.choices import ORIENTATIONS  # noqa: F401 - re-exported
from ronin_cli.core.mag_drift import MagDrift, measure_mag_drift, remove_yaw_drift
from ronin_cli.core.resample import resample_log
from ronin_cli.errors import RoninError
from ronin_cli.imulog import GRAVITY_M_S2, ImuLog

# The device orientation is trusted while its yaw moves as its own gyro says: the RMS of the
# 1 s mean difference between the orientation's yaw rate and the world-frame gyro z stays
# below this. Measured on OxIOD's 56 iPhone logs: 0.06-0.5 deg/s where the attitude is a clean
# gyro integral (the AHRS then gives the same trajectories), 1-11 deg/s where it jumps at turns
# or drifts on its own (there the AHRS, which follows the gyro, cut PDR's mean ATE from 4.27 m
# to 3.44 m). Reproduced by benchmarks/orientation_choice.py.
MAX_YAW_INCONSISTENCY_DEG_S = 0.5


@dataclass(frozen=True)
class AhrsConfig:
    gain: float = 0.5                     # imufusion's default complementary gain
    acceleration_rejection_deg: float = 10.0
    magnetic_rejection_deg: float = 20.0  # measured on OxIOD (see shared README)
    rejection_timeout_s: float = 5.0
    gyroscope_range_deg_s: float = 2000.0


def ahrs_filter(rate_hz: float, use_magnetometer: bool = False, config: AhrsConfig = AhrsConfig()):
    """A fresh imufusion AHRS with this project's settings at ``rate_hz`` (ENU world): the one
    filter of the whole-log path (``estimate_orientation``) and of the stream (``streaming``)."""
    import imufusion

    settings = imufusion.AhrsSettings()
    settings.convention = imufusion.CONVENTION_ENU
    settings.gain = config.gain
    settings.gyroscope_range = config.gyroscope_range_deg_s
    settings.acceleration_rejection = config.acceleration_rejection_deg
    settings.magnetic_rejection = config.magnetic_rejection_deg if use_magnetometer else 0.0
    settings.rejection_timeout = config.rejection_timeout_s
    settings.sample_rate = rate_hz
    ahrs = imufusion.Ahrs()
    ahrs.set_settings(settings)
    return ahrs


def estimate_orientation(time_s: np.ndarray, gyro_rad_s: np.ndarray, acc_m_s2: np.ndarray,
                         mag_uT: np.ndarray | None = None,
                         config: AhrsConfig = AhrsConfig()) -> np.ndarray:
    """(N, 4) w,x,y,z device -> world quaternions from (N, 3) gyro, accelerometer [, magnetometer].

    ``time_s`` must be uniform (resample first). With ``mag_uT`` the yaw follows magnetic north;
    without it the yaw is the gyro's integral, which drifts with the gyro bias.
    """
    rate_hz = 1.0 / float(np.median(np.diff(time_s)))
    ahrs = ahrs_filter(rate_hz, mag_uT is not None, config)
    gyro_deg_s = np.ascontiguousarray(np.degrees(gyro_rad_s))
    acc_g = np.ascontiguousarray(acc_m_s2 / GRAVITY_M_S2)
    out = np.empty((time_s.shape[0], 4))
    # imufusion's filter is sequential by nature: one library call per sample.
    if mag_uT is None:
        for i in range(time_s.shape[0]):
            ahrs.update_no_magnetometer(gyro_deg_s[i], acc_g[i])
            out[i] = ahrs.get_quaternion()
    else:
        mag = np.ascontiguousarray(mag_uT, dtype=np.float64)
        for i in range(time_s.shape[0]):
            ahrs.update(gyro_deg_s[i], acc_g[i], mag[i])
            out[i] = ahrs.get_quaternion()
    return out / np.linalg.norm(out, axis=1, keepdims=True)


def yaw_inconsistency_deg_s(time_s: np.ndarray, gyro_rad_s: np.ndarray, quat_wxyz: np.ndarray,
                            window_s: float = 1.0, trend_s: float = 20.0) -> float:
    """RMS (deg/s) over 1 s windows of the orientation's own yaw rate minus the world-frame gyro z,
    less its 20 s trend.

    A device orientation that integrates its gyro scores near 0 (noise and interpolation only);
    one that jumps at turns or turns on its own (a reset, a magnetometer correction) scores
    degrees per second. The slow trend is removed so that an orientation which compensates a gyro
    bias the log's raw gyro still carries (Android's game rotation vector beside an uncalibrated
    gyro) is not taken for a jumping one. Uniform ``time_s``: resample first.
    """
    n = time_s.shape[0]
    if n < 3:
        return 0.0
    rate_hz = 1.0 / float(np.median(np.diff(time_s)))
    rot = Rotation.from_quat(quat_wxyz, scalar_first=True)
    yaw_rate = (rot[1:] * rot[:-1].inv()).as_rotvec()[:, 2] * rate_hz
    gyro_z = rot[1:].apply(gyro_rad_s[1:])[:, 2]
    residual = yaw_rate - gyro_z
    k = max(1, min(int(window_s * rate_hz), n - 1))
    mean = np.convolve(residual, np.ones(k) / k, mode="valid")
    w = max(1, min(int(trend_s * rate_hz), mean.shape[0]))
    padded = np.pad(mean, (w // 2, w - 1 - w // 2), mode="edge")
    trend = np.convolve(padded, np.ones(w) / w, mode="valid")
    return float(np.degrees(np.sqrt(np.mean((mean - trend) ** 2))))


def judge_device_orientation(log: ImuLog) -> tuple[bool, str]:
    """Whether ``auto`` takes a resampled log's own orientation (its yaw follows its gyro:
    ``yaw_inconsistency_deg_s`` at most ``MAX_YAW_INCONSISTENCY_DEG_S``), and why."""
    if log.quat_wxyz is None:
        return False, "the log has no orientation"
    score = yaw_inconsistency_deg_s(log.time_s, log.gyro_rad_s, log.quat_wxyz)
    if score <= MAX_YAW_INCONSISTENCY_DEG_S:
        return True, f"orientation: the device's own (its yaw follows its gyro: {score:.2f} deg/s RMS apart)"
    return False, (f"the device orientation's yaw departs from its own gyro by {score:.2f} deg/s RMS, over "
                   f"{MAX_YAW_INCONSISTENCY_DEG_S:g}: it jumps or drifts on its own")


def ahrs_note(reason: str = "", magnetometer: bool = False) -> str:
    """The output note of an AHRS orientation, with its reason ('as asked', why auto chose it)."""
    return f"orientation: estimated by AHRS (imufusion) {'with' if magnetometer else 'without'} magnetometer{reason}"


# A stream (or a log read block by block) is judged on its first minute: enough turns and
# steps to see an attitude that jumps, and a bounded wait and memory.
STREAM_EVIDENCE_S = 60.0


def choose_streamed_orientation(time_s: np.ndarray, gyro_rad_s: np.ndarray, acc_m_s2: np.ndarray,
                                quat_wxyz: np.ndarray | None, rate_hz: float) -> tuple[str, str]:
    """``auto`` for a log seen through its first samples only ((N,) s, (N, 3), (N, 3), (N, 4) or
    None, as logged): ``device`` or ``ahrs`` by :func:`judge_device_orientation` on them
    resampled to ``rate_hz``, and a note saying why."""
    if quat_wxyz is None or time_s.shape[0] < 3:
        return "ahrs", ahrs_note(" (the log has no orientation)")
    log = ImuLog(source="stream", format="stream", t0_s=float(time_s[0]), time_s=time_s - time_s[0],
                 gyro_rad_s=gyro_rad_s, acc_m_s2=acc_m_s2, quat_wxyz=quat_wxyz)
    trusted, note = judge_device_orientation(resample_log(log, rate_hz))
    span = f"judged on its first {time_s[-1] - time_s[0]:.0f} s"
    if trusted:
        return "device", f"{note}, {span}"
    return "ahrs", ahrs_note(f" ({note}; {span})")


def choose_orientation(log: ImuLog, mode: str) -> tuple[np.ndarray, str]:
    """(N, 4) device->world quaternions for a resampled log, and a note saying which source was
    used and why.

    ``auto``: the log's own orientation when it has one and its yaw agrees with its own gyro
    (``yaw_inconsistency_deg_s`` under ``MAX_YAW_INCONSISTENCY_DEG_S``), else the AHRS on gyro +
    accelerometer; then, where the log has a magnetometer, a steady yaw drift that the whole walk's
    field agrees on is taken out (``core.mag_drift``). The magnetometer never steers the yaw
    itself by default: on OxIOD the magnetometer-aided AHRS made PDR worse on 47 of 58 sequences,
    better on 4 (office floors: ATE 2 -> 20-30 m).
    """
    if mode not in ORIENTATIONS:
        raise RoninError(f"unknown orientation source '{mode}'",
                         hint=f"Choose one of {', '.join(ORIENTATIONS)}")
    if mode == "device":
        if log.quat_wxyz is None:
            raise RoninError("the log has no device orientation", path=log.source,
                             hint="Use --orientation ahrs to estimate one from gyro and accelerometer")
        return log.quat_wxyz, "orientation: the device's own (game rotation vector / attitude), as asked"
    if mode == "auto":
        quat, note, _ = auto_orientation(log)
        return quat, note
    use_mag = mode == "ahrs-mag"
    if use_mag and log.mag_uT is None:
        raise RoninError("the log has no magnetometer", path=log.source,
                         hint="Use --orientation ahrs")
    quat = estimate_orientation(log.time_s, log.gyro_rad_s, log.acc_m_s2,
                                log.mag_uT if use_mag else None)
    return quat, ahrs_note("", use_mag)


def auto_orientation(log: ImuLog) -> tuple[np.ndarray, str, MagDrift | None]:
    """``auto`` on a resampled log: ((N, 4) quaternions, note, what the drift step measured or
    None without a magnetometer). ``auto_source``'s orientation, its steady yaw drift taken out
    where ``core.mag_drift`` finds one."""
    quat, note = auto_source(log)
    if log.mag_uT is None:
        return quat, note, None
    drift = measure_mag_drift(log.time_s, quat, log.mag_uT, log.gyro_rad_s)
    if drift.applied:
        quat, note = remove_yaw_drift(log.time_s, quat, drift.rate_rad_s), f"{note}; {drift.reason}"
    return quat, note, drift


def auto_source(log: ImuLog) -> tuple[np.ndarray, str]:
    """``auto``'s source before any drift is taken out: ((N, 4) quaternions, note), the device's own
    orientation where ``judge_device_orientation`` trusts it, else the AHRS."""
    trusted, note = judge_device_orientation(log)
    if trusted:
        assert log.quat_wxyz is not None
        return log.quat_wxyz, note
    quat = estimate_orientation(log.time_s, log.gyro_rad_s, log.acc_m_s2)
    return quat, ahrs_note(f" ({note})")
