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
