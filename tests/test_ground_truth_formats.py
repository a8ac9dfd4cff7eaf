"""GetSensorData logfiles, GPS, TUM, EuRoC and OxIOD ground truth given alone."""

import os

import numpy as np
import pandas as pd
import pytest
from click.testing import CliRunner

from ronin_cli.cli import cli
from ronin_cli.errors import RoninError
from ronin_cli.evaluate import evaluate_trajectory
from ronin_cli.io import detect_format, read_ground_truth, read_log
from ronin_cli.io.getsensordata import write_getsensordata
from ronin_cli.io.gps import latlon_to_east_north_m
from ronin_cli.predict import PredictConfig, predict
from tests.test_readers import _write_oxiod_iphone


@pytest.fixture(scope="module")
def walk(sim_files):
    return read_log(sim_files["hdf5_dir"])


def test_gps_to_metres_on_known_coordinates():
    en = latlon_to_east_north_m(np.array([0.0, 0.001, 0.0]), np.array([0.0, 0.0, 0.001]))
    np.testing.assert_allclose(en[1], [0.0, 110.574], atol=2e-3)    # 0.001 deg of latitude at the equator
    np.testing.assert_allclose(en[2], [111.319, 0.0], atol=2e-3)    # and of longitude
    at60 = latlon_to_east_north_m(np.array([60.0, 60.0]), np.array([10.0, 10.001]))
    assert at60[1, 0] == pytest.approx(55.80, abs=0.01)
    across = latlon_to_east_north_m(np.array([0.0, 0.0]), np.array([179.9995, -179.9995]))
    assert across[1, 0] == pytest.approx(111.319, abs=0.01)         # across the antimeridian


def test_getsensordata_reads_as_the_same_walk_and_scores_at_waypoints(walk, tmp_path):
    path = str(tmp_path / "logfile.txt")
    waypoints = np.arange(2.0, walk.time_s[-1], 7.5)
    write_getsensordata(walk, path, waypoints_s=waypoints)
    assert detect_format(path) == "getsensordata"
    log = read_log(path)
    np.testing.assert_allclose(log.time_s, walk.time_s, atol=1e-5)
    np.testing.assert_allclose(log.gyro_rad_s, walk.gyro_rad_s, atol=1e-6)
    np.testing.assert_allclose(log.acc_m_s2, walk.acc_m_s2, atol=1e-5)
    config = PredictConfig(method="pdr", heading="off", orientation="device")
    np.testing.assert_allclose(predict(log, config).xy_m, predict(walk, config).xy_m, atol=1e-6)
    t0, gt = read_ground_truth(path)
    assert gt.time_s.shape[0] == waypoints.shape[0]
    traj = predict(log, config)
    result = evaluate_trajectory("walk", traj.time_s, traj.xy_m, t0, gt, "full", "pdr")
    assert result.time_s.shape[0] == waypoints.shape[0]          # scored at the waypoints only
    assert any("sparse ground truth" in n for n in result.notes)
    dense = evaluate_trajectory("walk", predict(walk, config).time_s, predict(walk, config).xy_m,
                                walk.t0_s, walk.ground_truth, "full", "pdr")
    assert result.metrics.ate_m == pytest.approx(dense.metrics.ate_m, rel=0.5)
    out = tmp_path / "t.csv"
    run = CliRunner().invoke(cli, ["predict", path, "-o", str(out), "--method", "pdr", "--no-heading", "-q"])
    assert run.exit_code == 0, run.output
    scored = CliRunner().invoke(cli, ["evaluate", str(out), "--gt", path])
    assert scored.exit_code == 0, scored.output
    assert "sparse ground truth" in scored.output


def test_getsensordata_malformed_lines_are_skipped_and_counted(walk, tmp_path):
    path = tmp_path / "logfile.txt"
    write_getsensordata(walk, str(path), waypoints_s=np.array([2.0, 9.0]))
    lines = path.read_text().splitlines()
    first_gyro = next(i for i, line in enumerate(lines) if line.startswith("GYRO"))
    lines[first_gyro + 5:first_gyro + 5] = ["GYRO;abc;1;2", "GYRO;1.0;x;0;0;0;3"]
    path.write_text("\n".join(lines) + "\n")
    log = read_log(str(path))
    np.testing.assert_allclose(log.time_s, walk.time_s, atol=1e-5)
    assert any("skipped 2 malformed GYRO line(s)" in n for n in log.notes)


def test_gps_location_csv_as_ground_truth(walk, tmp_path):
    lat0, lon0 = 51.7520, -1.2577
    gt = walk.ground_truth
    step = slice(None, None, 100)                                    # 1 Hz fixes
    t = walk.t0_s + gt.time_s[step] + 1_700_000_000.0
    per_m = latlon_to_east_north_m(np.array([lat0, lat0 + 1e-3]), np.array([lon0, lon0 + 1e-3]))[1]
    lat = lat0 + gt.pos_m[step, 1] / per_m[1] * 1e-3
    lon = lon0 + gt.pos_m[step, 0] / per_m[0] * 1e-3
    accuracy = np.full(t.shape[0], 4.0)
    accuracy[5] = 65.0
    frame = pd.DataFrame({"time": (t * 1e9).astype(np.int64), "seconds_elapsed": t - t[0], "latitude": lat,
                          "longitude": lon, "altitude": 60.0, "horizontalAccuracy": accuracy})
    path = tmp_path / "Location.csv"
    frame.to_csv(path, index=False)
    t0, read = read_ground_truth(str(path))
    assert read.time_s.shape[0] == t.shape[0] - 1                  # the 65 m fix is dropped
    expected = gt.pos_m[step, :2] - gt.pos_m[0, :2]
    np.testing.assert_allclose(read.pos_m[:, :2], np.delete(expected, 5, axis=0), atol=1e-3)
    assert any("worse than 20 m" in n for n in read.notes) and any("median 4.0 m" in n for n in read.notes)
    assert len(read_ground_truth(str(path), gps_max_accuracy_m=100.0)[1].time_s) == t.shape[0]


def test_tum_and_euroc(walk, sim_files, tmp_path):
    config = ["--method", "pdr", "--no-heading", "-q"]
    csv_out, tum_out = tmp_path / "t.csv", tmp_path / "t.tum"
    for out in (csv_out, tum_out):
        assert CliRunner().invoke(cli, ["predict", sim_files["csv"], "-o", str(out), *config]).exit_code == 0
    scores = []
    for pred in (csv_out, tum_out):
        result = CliRunner().invoke(cli, ["evaluate", str(pred), "--gt", sim_files["gt"], "--json",
                                          str(tmp_path / "s.json")])
        assert result.exit_code == 0, result.output
        scores.append(pd.read_json(tmp_path / "s.json", typ="series")["mean"]["ate_m"])
    assert scores[0] == pytest.approx(scores[1], abs=1e-6)
    gt = walk.ground_truth
    euroc = tmp_path / "data.csv"
    stamps = np.round((walk.t0_s + gt.time_s) * 1e9).astype(np.int64)
    pd.DataFrame({"#timestamp [ns]": stamps, " p_RS_R_x [m]": gt.pos_m[:, 0], " p_RS_R_y [m]": gt.pos_m[:, 1],
                  " p_RS_R_z [m]": gt.pos_m[:, 2], " q_RS_w []": 1.0, " q_RS_x []": 0.0, " q_RS_y []": 0.0,
                  " q_RS_z []": 0.0}).to_csv(euroc, index=False)
    t0, read = read_ground_truth(str(euroc))
    assert t0 == pytest.approx(walk.t0_s, abs=1e-6)
    np.testing.assert_allclose(read.pos_m, gt.pos_m, atol=1e-9)


def test_oxiod_ground_truth_alone_takes_the_imu_clock(tmp_path, sim_sequence):
    folder = _write_oxiod_iphone(str(tmp_path / "large_scale_seq1"), sim_sequence, vicon_time=False,
                                 extra_gt_rows=12)
    out = tmp_path / "t.csv"
    run = CliRunner().invoke(cli, ["predict", os.path.join(folder, "imu1.csv"), "-o", str(out), "--method",
                                   "pdr", "--no-heading", "-q"])
    assert run.exit_code == 0, run.output
    scored = CliRunner().invoke(cli, ["evaluate", str(out), "--gt", os.path.join(folder, "tango1.csv")])
    assert scored.exit_code == 0, scored.output


def test_a_malformed_gps_file_is_one_line(tmp_path):
    path = tmp_path / "Location.csv"
    path.write_text("time,seconds_elapsed,latitude,longitude,altitude,horizontalAccuracy\n"
                    "1700000000000000000,0,51.75,-1.25,60,4\n"
                    "1700000001000000000,1,51.75,-1.25,60,4,EXTRA\n")
    with pytest.raises(RoninError, match="cannot parse as CSV"):
        read_ground_truth(str(path))
