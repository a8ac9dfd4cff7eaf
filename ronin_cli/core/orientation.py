"""Device orientation when a log has none: an AHRS (imufusion) on gyro + accelerometer.

imufusion's conventions: gyro in deg/s, accelerometer in g, magnetometer in any unit; ENU world
(z up), quaternion w,x,y,z of device -> world. Its yaw origin is arbitrary without the
magnetometer, which is all the heading-agnostic frame needs.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ronin_cli.imulog import GRAVITY_M_S2


@dataclass(frozen=True)
class AhrsConfig:
    gain: float = 0.5                     # imufusion's default complementary gain
    acceleration_rejection_deg: float = 10.0
    magnetic_rejection_deg: float = 20.0  # measured on OxIOD (see shared README)
    rejection_timeout_s: float = 5.0
    gyroscope_range_deg_s: float = 2000.0


def estimate_orientation(time_s: np.ndarray, gyro_rad_s: np.ndarray, acc_m_s2: np.ndarray,
                         mag_uT: np.ndarray | None = None,
                         config: AhrsConfig = AhrsConfig()) -> np.ndarray:
    """(N, 4) w,x,y,z device -> world quaternions from (N, 3) gyro, accelerometer [, magnetometer].

    ``time_s`` must be uniform (resample first). With ``mag_uT`` the yaw follows magnetic north;
    without it the yaw is the gyro's integral, which drifts with the gyro bias.
    """
    import imufusion

    rate_hz = 1.0 / float(np.median(np.diff(time_s)))
    settings = imufusion.AhrsSettings()
    settings.convention = imufusion.CONVENTION_ENU
    settings.gain = config.gain
    settings.gyroscope_range = config.gyroscope_range_deg_s
    settings.acceleration_rejection = config.acceleration_rejection_deg
    settings.magnetic_rejection = config.magnetic_rejection_deg if mag_uT is not None else 0.0
    settings.rejection_timeout = config.rejection_timeout_s
    settings.sample_rate = rate_hz
    ahrs = imufusion.Ahrs()
    ahrs.set_settings(settings)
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
