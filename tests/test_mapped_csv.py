"""--columns: a log in any app's layout (names, axis order, signs, clock, units) read by a column map."""

import numpy as np
import pandas as pd
import pytest
from click.testing import CliRunner
from scipy.spatial.transform import Rotation

from ronin_cli.cli import cli
from ronin_cli.errors import RoninError
from ronin_cli.io import read_log
from ronin_cli.io.mapped_csv import PREFIX, ColumnMap

G = 9.80665


@pytest.fixture(scope="module")
def walk(sim_files):
    return read_log(sim_files["csv"])


def _app_layout(walk, path, *, sep=",", decimal="."):
    """The walk as an iOS-style app writes it: ms UNIX clock, acceleration in g with the inertial-force
    sign, gyro in deg/s, axes in z, x, y order, a world -> device quaternion x, y, z, w."""
    q = Rotation.from_quat(walk.quat_wxyz, scalar_first=True).inv().as_quat()     # x, y, z, w
    frame = pd.DataFrame({"Timestamp": np.round(walk.time_s * 1000 + 1.7e12).astype(np.int64),
                          "wz": np.degrees(walk.gyro_rad_s[:, 2]), "wx": np.degrees(walk.gyro_rad_s[:, 0]),
                          "wy": np.degrees(walk.gyro_rad_s[:, 1]),
                          "az": -walk.acc_m_s2[:, 2] / G, "ax": -walk.acc_m_s2[:, 0] / G,
                          "ay": -walk.acc_m_s2[:, 1] / G, "q1": q[:, 0], "q2": q[:, 1], "q3": q[:, 2],
                          "q0": q[:, 3], "note": "ok"})
    frame.to_csv(path, index=False, sep=sep, decimal=decimal)
    return str(path)


SPEC = "time=Timestamp:ms; gyro=wx,wy,wz:deg/s; acc=-ax,-ay,-az:g; quat=q0,q1,q2,q3"


@pytest.mark.parametrize("sep,decimal", [(",", "."), (";", ","), ("\t", ".")])
def test_a_foreign_layout_reads_as_the_walk(walk, tmp_path, sep, decimal):
    path = _app_layout(walk, tmp_path / "app.csv", sep=sep, decimal=decimal)
    log = read_log(path, PREFIX + SPEC)
    assert log.t0_s == pytest.approx(1.7e9)
    np.testing.assert_allclose(log.time_s, walk.time_s, atol=1e-9)
    np.testing.assert_allclose(log.gyro_rad_s, walk.gyro_rad_s, atol=1e-9)
    np.testing.assert_allclose(log.acc_m_s2, walk.acc_m_s2, atol=1e-9)
    # the world -> device quaternion is recognised and inverted
    np.testing.assert_allclose(np.abs(np.sum(log.quat_wxyz * walk.quat_wxyz, axis=1)), 1.0, atol=1e-9)
    assert any("inverted" in n for n in log.notes)
    assert any(n.startswith("columns: time=timestamp in ms") for n in log.notes)


def test_positions_in_a_headerless_file(walk, tmp_path):
    path = tmp_path / "raw.txt"
    data = np.column_stack([walk.time_s * 1e9, walk.acc_m_s2, walk.gyro_rad_s])
    np.savetxt(path, data, delimiter=",", fmt="%.12g")
    log = read_log(str(path), PREFIX + "time=#1:ns; acc=#2,#3,#4; gyro=#5,#6,#7")
    np.testing.assert_allclose(log.gyro_rad_s, walk.gyro_rad_s, atol=1e-9)
    assert log.quat_wxyz is None


def test_the_cli_predicts_with_a_map_and_the_trajectory_matches(walk, sim_files, tmp_path):
    path = _app_layout(walk, tmp_path / "app.csv")
    runner = CliRunner()
    mapped, plain = tmp_path / "m.csv", tmp_path / "p.csv"
    common = ["--method", "pdr", "--no-heading", "-q", "--orientation", "device"]
    assert runner.invoke(cli, ["predict", path, "-o", str(mapped), "--columns", SPEC, *common]).exit_code == 0
    assert runner.invoke(cli, ["predict", sim_files["csv"], "-o", str(plain), *common]).exit_code == 0
    a, b = pd.read_csv(mapped), pd.read_csv(plain)
    np.testing.assert_allclose(a[["x_m", "y_m"]].to_numpy(), b[["x_m", "y_m"]].to_numpy(), atol=1e-6)
    # without the map the layout is refused, and the message says --columns
    result = runner.invoke(cli, ["predict", path, "-o", str(tmp_path / "x.csv"), *common])
    assert result.exit_code != 0 and "--columns" in result.output
    both = runner.invoke(cli, ["predict", path, "-o", str(tmp_path / "x.csv"), "--columns", SPEC,
                               "--format", "ronin-csv", *common])
    assert both.exit_code != 0 and "not both" in both.output


@pytest.mark.parametrize("spec,message", [
    ("gyro=a,b,c; acc=d,e,f", "time missing"),
    ("time=t; gyro=a,b; acc=d,e,f", "gyro takes 3 column"),
    ("time=t:min; gyro=a,b,c; acc=d,e,f", "unknown time unit 'min'"),
    ("time=t; gyro=a,b,c; acc=d,e,f; speed=v", "unknown quantity 'speed'"),
    ("time=t; time=u; gyro=a,b,c; acc=d,e,f", "'time' is given twice"),
    ("time=#1; gyro=a,b,c; acc=d,e,f", "not both"),
    ("time t; gyro=a,b,c; acc=d,e,f", "is not QUANTITY=COLUMNS"),
])
def test_a_bad_map_says_what_is_wrong(spec, message):
    with pytest.raises(RoninError, match=message):
        ColumnMap.parse(spec)


def test_the_file_is_checked_against_the_map(walk, tmp_path):
    path = _app_layout(walk, tmp_path / "app.csv")
    with pytest.raises(RoninError, match=r"no column 'gx' in the header \(timestamp, wz"):
        read_log(path, PREFIX + "time=Timestamp:ms; gyro=gx,wy,wz:deg/s; acc=-ax,-ay,-az:g")
    with pytest.raises(RoninError, match=r"non-numeric .* 'ok' in column note at line 2"):
        read_log(path, PREFIX + "time=Timestamp:ms; gyro=note,wy,wz:deg/s; acc=-ax,-ay,-az:g")
    # a unit left out is caught by the usual checks, with a hint about the map
    with pytest.raises(RoninError, match=r"looks like deg/s.*gyro=X,Y,Z:deg/s"):
        read_log(path, PREFIX + "time=Timestamp:ms; gyro=wx,wy,wz; acc=-ax,-ay,-az:g")
    with pytest.raises(RoninError, match=r"milliseconds.*time=COL:ms"):
        read_log(path, PREFIX + "time=Timestamp; gyro=wx,wy,wz:deg/s; acc=-ax,-ay,-az:g")
    # an acceleration left with the inertial-force sign: the orientation does not turn it up
    with pytest.raises(RoninError, match="not gravity-aligned"):
        read_log(path, PREFIX + "time=Timestamp:ms; gyro=wx,wy,wz:deg/s; acc=ax,ay,az:g; quat=q0,q1,q2,q3")


def test_a_last_line_cut_short_is_dropped(walk, tmp_path):
    path = _app_layout(walk, tmp_path / "app.csv")
    whole = read_log(path, PREFIX + SPEC)
    with open(path, "a") as handle:
        handle.write("1700000120010,0.1,0.2")
    cut = read_log(path, PREFIX + SPEC)
    assert any("cut short" in n for n in cut.notes)
    np.testing.assert_array_equal(cut.gyro_rad_s, whole.gyro_rad_s)


@pytest.mark.parametrize("style", ["iso", "iso_naive", "androsensor", "clock", "clock_colon_ms"])
def test_date_time_clocks(walk, tmp_path, style):
    start = pd.Timestamp("2023-11-14 23:59:00", tz="UTC")       # the log runs across midnight
    stamps = start + pd.to_timedelta(np.round(walk.time_s * 1000), unit="ms")
    text = {"iso": stamps.strftime("%Y-%m-%dT%H:%M:%S.%f").str[:-3] + "Z",
            "iso_naive": stamps.strftime("%Y-%m-%d %H:%M:%S.%f").str[:-3],
            "androsensor": stamps.strftime("%Y-%m-%d %H-%M-%S_%f").str[:-3],
            "clock": stamps.strftime("%H:%M:%S.%f").str[:-3],
            "clock_colon_ms": stamps.strftime("%H:%M:%S:%f").str[:-3]}[style]
    frame = pd.DataFrame({"when": text, "gx": walk.gyro_rad_s[:, 0], "gy": walk.gyro_rad_s[:, 1],
                          "gz": walk.gyro_rad_s[:, 2], "ax": walk.acc_m_s2[:, 0], "ay": walk.acc_m_s2[:, 1],
                          "az": walk.acc_m_s2[:, 2]})
    path = tmp_path / "log.csv"
    frame.to_csv(path, index=False)
    log = read_log(str(path), PREFIX + "time=when:datetime; gyro=gx,gy,gz; acc=ax,ay,az")
    np.testing.assert_allclose(log.time_s, np.round(walk.time_s * 1000) / 1000, atol=1e-6)
    if style.startswith("clock"):
        assert log.t0_s == pytest.approx(23 * 3600 + 59 * 60) and any("times of day" in n for n in log.notes)
    else:
        assert log.t0_s == pytest.approx(start.timestamp())
        assert any("read as UTC" in n for n in log.notes) == (style != "iso")


def test_a_cell_that_is_no_date_time_is_named(walk, tmp_path):
    path = tmp_path / "log.csv"
    frame = pd.DataFrame({"when": ["2023-11-14T10:00:00.000Z"] * 3 + ["soon"], "g": 0.0, "a": 9.8})
    frame.to_csv(path, index=False)
    with pytest.raises(RoninError, match="time 'soon' at line 5 is not a date-time"):
        read_log(str(path), PREFIX + "time=when:datetime; gyro=g,g,g; acc=a,a,a")


def test_a_raw_gyro_has_its_still_bias_removed(tmp_path):
    rng = np.random.default_rng(3)
    time_s = np.arange(0, 10, 0.01)
    moving = time_s >= 4.0
    true_gyro = np.where(moving[:, None], np.sin(time_s)[:, None] * [0.5, -0.3, 1.0], 0.0)
    bias_rad_s = np.array([0.012, -0.02, 0.007])                     # 0.4-1.1 deg/s
    gyro = true_gyro + bias_rad_s + rng.normal(0, 0.002, (time_s.size, 3))
    acc = np.array([0.0, 0.0, 9.81]) + rng.normal(0, 0.01, (time_s.size, 3)) + moving[:, None] * [0.8, 0, 0]
    path = tmp_path / "raw_gyro.txt"
    np.savetxt(path, np.column_stack([time_s, gyro, acc]), delimiter=",", fmt="%.9g")
    raw = read_log(str(path), PREFIX + "time=#1; gyro_raw=#2,#3,#4; acc=#5,#6,#7")
    np.testing.assert_allclose(raw.gyro_rad_s.mean(axis=0), (true_gyro + 0).mean(axis=0), atol=1e-3)
    assert any("gyro_raw is raw: bias +0.69, -1.1" in n and "over 4 s of stillness, removed" in n
               for n in raw.notes), raw.notes
    calibrated = read_log(str(path), PREFIX + "time=#1; gyro=#2,#3,#4; acc=#5,#6,#7")
    np.testing.assert_allclose(calibrated.gyro_rad_s - raw.gyro_rad_s, np.broadcast_to(bias_rad_s, gyro.shape),
                               atol=1e-3)
    with pytest.raises(RoninError, match="not both"):
        read_log(str(path), PREFIX + "time=#1; gyro=#2,#3,#4; gyro_raw=#2,#3,#4; acc=#5,#6,#7")
