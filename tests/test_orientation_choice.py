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


def _drifting_with_field(drift_deg_s: float, seconds: float = 200.0, field_turn_deg=None,
                         seed=1) -> tuple[ImuLog, Rotation]:
    """A turning phone whose device orientation drifts in yaw at ``drift_deg_s`` (its yaw still
    follows its gyro: a bias the phone did not remove), with a magnetometer reading the earth's
    field (40 uT, 60 deg down), optionally turned by ``field_turn_deg(t)`` (a disturbed building).
    Returns the log and the true orientation."""
    log = _turning_log(n=int(seconds * 100), seed=seed)
    true = Rotation.from_quat(log.quat_wxyz, scalar_first=True)
    t = log.time_s
    drifted = Rotation.from_euler("z", np.radians(drift_deg_s) * t[:, None]) * true
    turn = np.zeros_like(t) if field_turn_deg is None else np.radians(field_turn_deg(t))
    incl = np.radians(-60.0)
    world = 40.0 * np.column_stack([np.cos(incl) * np.cos(turn), np.cos(incl) * np.sin(turn),
                                    np.full_like(t, np.sin(incl))])
    mag = true.inv().apply(world) + np.random.default_rng(seed).normal(0, 0.5, world.shape)
    return replace(log, quat_wxyz=drifted.as_quat(scalar_first=True), mag_uT=mag), true


def _yaw_error_deg(quat: np.ndarray, true: Rotation) -> np.ndarray:
    return np.degrees((Rotation.from_quat(quat, scalar_first=True) * true.inv()).as_rotvec()[:, 2])


def test_a_steady_yaw_drift_is_measured_against_the_magnetometer_and_taken_out():
    from ronin_cli.core.mag_drift import measure_mag_drift

    log, true = _drifting_with_field(0.8)
    drift = measure_mag_drift(log.time_s, log.quat_wxyz, log.mag_uT, log.gyro_rad_s)
    assert drift.applied and np.degrees(drift.rate_rad_s) == pytest.approx(0.8, abs=0.02)
    quat, note = choose_orientation(log, "auto")
    assert "device's own" in note and "yaw drift of +0.80 deg/s taken out" in note
    assert abs(_yaw_error_deg(log.quat_wxyz, true)[-1]) > 150              # 0.8 deg/s for 200 s
    assert np.abs(_yaw_error_deg(quat, true)).max() < 4.0
    # asked for a source by name, the orientation is that source's, drift and all
    assert choose_orientation(log, "device")[0] is log.quat_wxyz


def test_no_drift_a_disturbed_field_or_a_short_log_leave_the_orientation_alone():
    from ronin_cli.core.mag_drift import measure_mag_drift

    steady, _ = _drifting_with_field(0.0)
    quat, note = choose_orientation(steady, "auto")
    assert quat is steady.quat_wxyz and "drift" not in note
    # a field that turns one way in one part of the building and back in another
    disturbed, _ = _drifting_with_field(0.0, field_turn_deg=lambda t: 80.0 * np.sin(2 * np.pi * t / 200.0))
    d = measure_mag_drift(disturbed.time_s, disturbed.quat_wxyz, disturbed.mag_uT, disturbed.gyro_rad_s)
    assert not d.applied
    assert choose_orientation(disturbed, "auto")[0] is disturbed.quat_wxyz
    short, _ = _drifting_with_field(0.8, seconds=40.0)
    d = measure_mag_drift(short.time_s, short.quat_wxyz, short.mag_uT, short.gyro_rad_s)
    assert not d.applied and "under 60 s" in d.reason


def test_a_magnetometers_own_offset_is_not_taken_for_drift_on_a_walk_that_circles():
    from ronin_cli.core.mag_drift import hard_iron_uT, measure_mag_drift

    rate, n = 100.0, 30000
    t = np.arange(n) / rate
    yaw = np.radians(1.2) * t + 0.3 * np.sin(2 * np.pi * t / 7)      # round a track, swaying
    true = Rotation.from_euler("ZX", np.column_stack([yaw, 0.2 * np.sin(2 * np.pi * 0.9 * t)]))
    step = (true[:-1].inv() * true[1:]).as_rotvec() * rate
    gyro = np.vstack([step, step[-1:]])
    incl = np.radians(-60.0)
    offset = np.array([48.0, 36.0, -18.0])                             # uncalibrated: 63 uT of its own
    mag = true.inv().apply(np.tile(40.0 * np.array([np.cos(incl), 0.0, np.sin(incl)]), (n, 1))) + offset
    found = hard_iron_uT(true[::50], mag[::50])
    assert np.linalg.norm(found[:2] - offset[:2]) < 5.0                 # the turning axes see it
    steady = measure_mag_drift(t, true.as_quat(scalar_first=True), mag, gyro)
    assert not steady.applied, steady.reason                            # it turns with the phone: no drift
    drifting = Rotation.from_euler("z", np.radians(1.0) * t[:, None]) * true
    d = measure_mag_drift(t, drifting.as_quat(scalar_first=True), mag, gyro)
    assert d.applied and np.degrees(d.rate_rad_s) == pytest.approx(1.0, abs=0.1)
