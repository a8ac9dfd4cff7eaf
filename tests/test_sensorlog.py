"""SensorLog (iOS app) exports: the same simulated walk in the app's wide CSV reads as the ronin CSV."""

from dataclasses import replace

import numpy as np
import pandas as pd
import pytest
from click.testing import CliRunner

from ronin_cli.cli import cli
from ronin_cli.core.input_frames import to_world
from ronin_cli.errors import RoninError
from ronin_cli.io import detect_format, read_ground_truth, read_log
from ronin_cli.io.gps import latlon_to_east_north_m
from ronin_cli.io.sensorlog import write_sensorlog

UNIX_T0 = 1_700_000_000.0


@pytest.fixture(scope="module")
def walk(sim_files):
    log = read_log(sim_files["csv"])
    return replace(log, t0_s=UNIX_T0)


@pytest.mark.parametrize("sep,rows_per_sample", [(",", 1), (";", 3), ("\t", 2), ("|", 1)])
def test_device_motion_reads_as_the_same_walk(walk, tmp_path, sep, rows_per_sample):
    path = write_sensorlog(walk, str(tmp_path / "log.csv"), rows_per_sample=rows_per_sample, sep=sep)
    assert detect_format(path) == "sensorlog"
    log = read_log(path)
    np.testing.assert_allclose(log.time_s, walk.time_s, atol=2e-6)
    np.testing.assert_allclose(log.gyro_rad_s, walk.gyro_rad_s, atol=1e-6)
    np.testing.assert_allclose(log.acc_m_s2, walk.acc_m_s2, atol=1e-5)
    # the iOS sign undone: the specific force points up in the world of the app's attitude
    assert np.mean(to_world(log.acc_m_s2, log.quat_wxyz)[:, 2]) == pytest.approx(9.8, abs=0.3)
    assert abs(log.t0_s - UNIX_T0) < 2e-3          # loggingTime is written to the millisecond
    assert any("repeated sample" in n for n in log.notes) == (rows_per_sample > 1)
    assert not any("no UTC offset" in n for n in log.notes)


def test_logging_time_without_a_utc_offset_is_read_as_utc_and_said(walk, tmp_path):
    path = tmp_path / "log.csv"
    write_sensorlog(walk, str(path))
    frame = pd.read_csv(path, dtype=str)
    frame["loggingTime(txt)"] = frame["loggingTime(txt)"].str[:-6]           # drop "+01:00"
    frame.to_csv(tmp_path / "naive.csv", index=False)
    log = read_log(str(tmp_path / "naive.csv"))
    assert abs(log.t0_s - (UNIX_T0 + 3600.0)) < 2e-3                        # local time taken as UTC
    assert any("no UTC offset" in n for n in log.notes)


def test_attitude_from_euler_angles_or_inverted_quaternion(walk, tmp_path):
    path = tmp_path / "log.csv"
    write_sensorlog(walk, str(path))
    reference = read_log(str(path))
    frame = pd.read_csv(path, dtype=str)
    frame.drop(columns=[c for c in frame.columns if c.startswith("motionQuaternion")]).to_csv(
        tmp_path / "euler.csv", index=False)
    euler = read_log(str(tmp_path / "euler.csv"))
    dots = np.abs(np.sum(euler.quat_wxyz * reference.quat_wxyz, axis=1))
    assert dots.min() > 1 - 1e-9 and any("yaw / pitch / roll" in n for n in euler.notes)
    inverse = frame.copy()
    for axis in "XYZ":                              # the conjugate: world -> device
        column = f"motionQuaternion{axis}(R)"
        inverse[column] = (-inverse[column].astype(float)).astype(str)
    inverse.to_csv(tmp_path / "inverse.csv", index=False)
    inverted = read_log(str(tmp_path / "inverse.csv"))
    assert np.abs(np.sum(inverted.quat_wxyz * reference.quat_wxyz, axis=1)).min() > 1 - 1e-9
    assert any("inverted" in n for n in inverted.notes)


def test_raw_sensors_without_device_motion(walk, tmp_path):
    path = write_sensorlog(walk, str(tmp_path / "raw.csv"), device_motion=False)
    log = read_log(path)
    assert log.quat_wxyz is None and any("AHRS" in n for n in log.notes)
    np.testing.assert_allclose(log.acc_m_s2, walk.acc_m_s2, atol=1e-5)
    # the accelerometer on its own, later-starting, half-rate clock: interpolated onto the gyro's
    frame = pd.read_csv(path, dtype=str)
    times = frame["accelerometerTimestamp_sinceReboot(s)"].astype(float)
    later = frame.copy()
    for c in [c for c in frame.columns if c.startswith("accelerometer")]:
        later[c] = frame[c].where(np.arange(len(frame)) % 2 == 0).ffill()    # 50 Hz: each sample twice
    later.loc[:99, [c for c in frame.columns if c.startswith("accelerometer")]] = ""   # none in the first second
    later.to_csv(tmp_path / "later.csv", index=False)
    slow = read_log(str(tmp_path / "later.csv"))
    assert slow.time_s[-1] == pytest.approx(walk.time_s[-1] - 1.0, abs=1e-6)    # from row 100 on
    assert any("without a sample" in n for n in slow.notes) and any("repeated" in n for n in slow.notes)
    assert np.median(np.abs(slow.acc_m_s2 - walk.acc_m_s2[100:100 + slow.n_frames])) < 0.2
    assert times.is_monotonic_increasing


def test_gps_columns_are_the_ground_truth_on_the_log_clock(walk, sim_files, tmp_path):
    lat0, lon0 = 51.7520, -1.2577
    gt_t0, gt = read_ground_truth(sim_files["gt"])
    assert gt_t0 == read_log(sim_files["csv"]).t0_s == 0.0     # the walk's clock: UNIX_T0 in the export
    step = slice(None, None, 100)                                      # 1 Hz fixes
    per_m = latlon_to_east_north_m(np.array([lat0, lat0 + 1e-3]), np.array([lon0, lon0 + 1e-3]))[1]
    fixes = (UNIX_T0 + gt.time_s[step], lat0 + gt.pos_m[step, 1] / per_m[1] * 1e-3,
             lon0 + gt.pos_m[step, 0] / per_m[0] * 1e-3)
    path = write_sensorlog(walk, str(tmp_path / "log.csv"), rows_per_sample=2, gps=fixes)
    t0, truth = read_ground_truth(path)
    assert t0 == pytest.approx(UNIX_T0, abs=1e-3) and truth.time_s.shape[0] == fixes[0].shape[0]
    np.testing.assert_allclose(truth.pos_m[:, :2], gt.pos_m[step, :2] - gt.pos_m[0, :2], atol=1e-3)
    # before the first fix the app writes zeros: not a fix at 1970 on the equator
    frame = pd.read_csv(path, dtype=str)
    location = [c for c in frame.columns if c.startswith("location")]
    frame.loc[:299, location] = "0"
    frame.to_csv(tmp_path / "late_fix.csv", index=False)
    late_t0, late = read_ground_truth(str(tmp_path / "late_fix.csv"))
    # rows 0-299 are the first 1.5 s (2 rows a sample): the fix of 0 s is gone, the one of 1 s stays
    assert late_t0 == pytest.approx(UNIX_T0 + 1.0, abs=1e-3) and late.time_s.shape[0] == fixes[0].shape[0] - 1
    traj = tmp_path / "t.csv"
    runner = CliRunner()
    predicted = runner.invoke(cli, ["predict", path, "-o", str(traj), "--method", "pdr", "--no-heading", "-q"])
    assert predicted.exit_code == 0, predicted.output
    scored = runner.invoke(cli, ["evaluate", str(traj), "--gt", path])
    assert scored.exit_code == 0, scored.output
    assert "sparse ground truth" in scored.output or "GPS" in scored.output


def test_sensorlog_errors_name_what_is_missing(walk, tmp_path):
    path = tmp_path / "log.csv"
    write_sensorlog(walk, str(path))
    frame = pd.read_csv(path, dtype=str)
    frame.drop(columns=[c for c in frame.columns if c.startswith("motionGravity")]).to_csv(
        tmp_path / "nogravity.csv", index=False)
    with pytest.raises(RoninError, match="device-motion columns"):
        read_log(str(tmp_path / "nogravity.csv"))
    with pytest.raises(RoninError, match="holds no GPS columns"):
        read_ground_truth(str(path))
    text = frame.copy()
    text.loc[500, "motionRotationRateX(rad/s)"] = "abc"
    text.to_csv(tmp_path / "text.csv", index=False)
    with pytest.raises(RoninError, match="non-numeric value 'abc' in column 'motionRotationRateX"):
        read_log(str(tmp_path / "text.csv"))
    cut = tmp_path / "cut.csv"          # stopped mid-write, in the middle of a number
    cut.write_text(path.read_text() + path.read_text().splitlines()[5][:140].rsplit(",", 1)[0] + ",-")
    log = read_log(str(cut))
    assert log.n_frames == frame.shape[0] and any("cut short" in n for n in log.notes)
    broken = frame.copy()
    broken.loc[300:, "motionTimestamp_sinceReboot(s)"] = (broken.loc[300:, "motionTimestamp_sinceReboot(s)"]
                                                          .astype(float) - 100.0).astype(str)
    broken.to_csv(tmp_path / "back.csv", index=False)
    result = CliRunner().invoke(cli, ["predict", str(tmp_path / "back.csv"), "-o", str(tmp_path / "t.csv"),
                                      "--method", "pdr", "--no-heading"])
    assert result.exit_code != 0 and "go backwards" in result.output and "Traceback" not in result.output


def test_the_raw_gyros_bias_note(tmp_path):
    """Without device motion, SensorLog's gyro is Core Motion's raw one: its bias is measured where
    the phone is still, or the notes say it could not be."""
    from ronin_cli.core.gyro_bias import remove_still_bias, still_bias_rad_s

    rng = np.random.default_rng(1)
    t = np.arange(1000) * 0.01
    gyro = rng.normal(0, 0.003, (1000, 3)) + [0.02, 0.0, -0.01]
    acc = np.tile([0.0, 0.0, 9.81], (1000, 1)) + rng.normal(0, 0.01, (1000, 3))
    gyro[500:] += np.sin(t[500:, None] * 7.0)                        # picked up and walked away
    bias, seconds = still_bias_rad_s(t, gyro, acc)
    np.testing.assert_allclose(bias, [0.02, 0.0, -0.01], atol=5e-4)
    assert seconds == pytest.approx(5.0)
    fixed, note = remove_still_bias(t, gyro, acc, "gyroRotation")
    assert "5 s of stillness, removed" in note
    moving, note = remove_still_bias(t[500:], gyro[500:], acc[500:], "gyroRotation")
    assert moving is gyro[500:] or np.array_equal(moving, gyro[500:])
    assert "never still" in note
