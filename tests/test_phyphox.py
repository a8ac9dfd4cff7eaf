"""phyphox exports: the same simulated walk in the app's layouts reads as the ronin CSV."""

import numpy as np
import pandas as pd
import pytest

from ronin_cli.errors import RoninError
from ronin_cli.io import detect_format, read_log
from ronin_cli.io.phyphox import write_phyphox
from ronin_cli.predict import PredictConfig, predict


@pytest.fixture(scope="module")
def walk(sim_files):
    return read_log(sim_files["csv"])


def _pdr(log):
    return predict(log, PredictConfig(method="pdr", heading="off", orientation="ahrs")).xy_m


@pytest.mark.parametrize("sep,zipped", [(",", False), ("\t", True), (";", False)])
def test_export_settings_read_as_the_same_walk(walk, tmp_path, sep, zipped):
    out = str(tmp_path / ("exp.zip" if zipped else "exp"))
    write_phyphox(walk, out, sep=sep)
    assert detect_format(out) == "phyphox"
    log = read_log(out)
    assert log.quat_wxyz is None and log.format == "phyphox"
    np.testing.assert_allclose(log.gyro_rad_s, walk.gyro_rad_s, atol=1e-6)
    np.testing.assert_allclose(log.acc_m_s2, walk.acc_m_s2, atol=1e-5)
    np.testing.assert_allclose(_pdr(log), _pdr(walk), atol=1e-6)


def test_short_headers_and_a_5hz_export(walk, tmp_path):
    out = tmp_path / "exp"
    write_phyphox(walk, str(out))
    gyro = pd.read_csv(out / "Gyroscope.csv")
    gyro.columns = ["t", "x", "y", "z"]
    gyro.to_csv(out / "Gyroscope.csv", index=False)
    np.testing.assert_allclose(read_log(str(out)).gyro_rad_s, walk.gyro_rad_s, atol=1e-6)
    slow = tmp_path / "slow"
    write_phyphox(walk, str(slow))
    for name in ("Gyroscope.csv", "Accelerometer.csv"):
        frame = pd.read_csv(slow / name)
        frame.iloc[::20].to_csv(slow / name, index=False)
    with pytest.raises(RoninError, match="at least 20 Hz"):
        read_log(str(slow))


def test_linear_acceleration_only(walk, tmp_path):
    out = tmp_path / "exp"
    write_phyphox(walk, str(out))
    (out / "Accelerometer.csv").rename(out / "Linear Acceleration.csv")
    with pytest.raises(RoninError, match="linear acceleration"):
        read_log(str(out), "phyphox")


def test_gps_on_experiment_time_is_put_on_the_logs_unix_clock(walk, tmp_path):
    """phyphox writes Location.csv on experiment time (from 0); the IMU log gets UNIX time from
    meta/time.csv, and so must the GPS, whether the export or its Location.csv is passed."""
    from dataclasses import replace

    from ronin_cli.io import read_ground_truth

    out = tmp_path / "exp"
    write_phyphox(replace(walk, t0_s=1_700_000_000.0), str(out))
    t = np.arange(0.0, 40.0, 1.0)
    pd.DataFrame({"Time (s)": t, "Latitude (°)": 51.75 + 1e-5 * t, "Longitude (°)": -1.25,
                  "Height (m)": 70.0, "Velocity (m/s)": 1.0, "Direction (°)": 0.0,
                  "Horizontal Accuracy (m)": 4.0, "Vertical Accuracy (m)": 3.0}).to_csv(out / "Location.csv",
                                                                                           index=False)
    log = read_log(str(out))
    assert log.t0_s == pytest.approx(1_700_000_000.0)
    for gt_path in (out, out / "Location.csv"):
        t0, gt = read_ground_truth(str(gt_path))
        assert t0 == pytest.approx(1_700_000_000.0)
        assert any("phyphox experiment time" in n for n in gt.notes)
    (out / "meta" / "time.csv").unlink()          # no start time: left on its own clock
    assert read_ground_truth(str(out / "Location.csv"))[0] == pytest.approx(0.0)


def test_a_clock_mismatch_says_which_side_is_unix_time(tmp_path):
    from ronin_cli.errors import RoninError as Error
    from ronin_cli.evaluate import _no_overlap

    error = _no_overlap(np.array([1.7e9, 1.7e9 + 60]), np.array([0.0, 60.0]), "t.csv")
    assert isinstance(error, Error)
    assert "trajectory is on UNIX time and the ground truth on a clock from 0" in str(error)
    assert "meta/time.csv" in str(error)
