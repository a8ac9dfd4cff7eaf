"""``--orientation auto``: the log's own orientation while its yaw follows its own gyro."""

from dataclasses import replace

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from ronin_cli.core.orientation import MAX_YAW_INCONSISTENCY_DEG_S, choose_orientation, yaw_inconsistency_deg_s
from ronin_cli.core.resample import resample_log
from ronin_cli.errors import RoninError
from ronin_cli.imulog import ImuLog


def _turning_log(n=6000, rate=100.0, seed=0) -> ImuLog:
    """A phone turning about the vertical and rocking, with a device orientation that is the
    exact integral of its gyro."""
    rng = np.random.default_rng(seed)
    t = np.arange(n) / rate
    yaw = np.cumsum(np.convolve(rng.normal(0, 0.8, n), np.ones(50) / 50, mode="same")) / rate
    roll = 0.2 * np.sin(2 * np.pi * 0.9 * t)
    rot = Rotation.from_euler("ZX", np.column_stack([yaw, roll]))
    # body-frame angular rate from consecutive orientations
    step = (rot[:-1].inv() * rot[1:]).as_rotvec() * rate
    gyro = np.vstack([step, step[-1:]])
    acc = rot.inv().apply(np.tile([0.0, 0.0, 9.81], (n, 1)))
    return ImuLog(source="synthetic.csv", format="ronin-csv", t0_s=0.0, time_s=t, gyro_rad_s=gyro,
                  acc_m_s2=acc, quat_wxyz=rot.as_quat(scalar_first=True))


def test_a_consistent_orientation_is_kept():
    log = _turning_log()
    score = yaw_inconsistency_deg_s(log.time_s, log.gyro_rad_s, log.quat_wxyz)
    assert score < 0.1
    quat, note = choose_orientation(log, "auto")
    assert quat is log.quat_wxyz
    assert "device's own" in note and "follows its gyro" in note


def test_an_orientation_that_jumps_at_turns_is_replaced_by_the_ahrs():
    log = _turning_log()
    rot = Rotation.from_quat(log.quat_wxyz, scalar_first=True)
    # 30 deg steps of yaw that the gyro never measured, as the iPhone 6 attitude shows at turns
    jumps = np.zeros(log.n_frames)
    for k in (1000, 2500, 4000, 5200):
        jumps[k:] += np.radians(30.0)
    jumped = Rotation.from_euler("z", jumps[:, None]) * rot
    bad = replace(log, quat_wxyz=jumped.as_quat(scalar_first=True))
    score = yaw_inconsistency_deg_s(bad.time_s, bad.gyro_rad_s, bad.quat_wxyz)
    assert score > MAX_YAW_INCONSISTENCY_DEG_S
    quat, note = choose_orientation(resample_log(bad, 100.0), "auto")
    assert "AHRS" in note and "departs from its own gyro" in note
    # the AHRS follows the gyro (its accelerometer correction and start-up leave a little)
    assert yaw_inconsistency_deg_s(bad.time_s, bad.gyro_rad_s, quat) < score / 3
    # asked for explicitly, the device orientation is used anyway
    assert choose_orientation(bad, "device")[0] is bad.quat_wxyz


def test_no_orientation_falls_back_and_unknown_modes_fail():
    log = replace(_turning_log(n=500), quat_wxyz=None)
    assert "the log has no orientation" in choose_orientation(log, "auto")[1]
    with pytest.raises(RoninError, match="no device orientation"):
        choose_orientation(log, "device")
    with pytest.raises(RoninError, match="unknown orientation"):
        choose_orientation(log, "compass")
