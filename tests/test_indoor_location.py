"""Indoor Location Competition 2.0 traces: the reader, its waypoints as ground truth, the prepare
step. Every trace here is written by the tests from a simulated walk in the competition's layout."""

from __future__ import annotations

import os

import numpy as np
import pytest
from click.testing import CliRunner

from ronin_cli.cli import cli
from ronin_cli.errors import RoninError
from ronin_cli.evaluate import evaluate_trajectory
from ronin_cli.io import detect_format, read_ground_truth, read_log
from ronin_cli.io.indoor_location import write_indoor_location
from ronin_cli.predict import PredictConfig, predict


@pytest.fixture(scope="module")
def walk(sim_files):
    return read_log(sim_files["hdf5_dir"])


def _trace(walk, path, every_s: float = 5.6) -> np.ndarray:
    waypoints = np.arange(1.0, walk.time_s[-1] - 0.5, every_s)
    write_indoor_location(walk, str(path), waypoints_s=waypoints)
    return waypoints


def test_a_trace_reads_as_the_same_walk(walk, tmp_path):
    path = tmp_path / "5dda14979191710006b5720e.txt"
    waypoints = _trace(walk, path)
    assert detect_format(str(path)) == "indoor-location"
    log = read_log(str(path))
    assert log.format == "indoor-location"
    keep = slice(0, log.time_s.shape[0])
    # ms timestamps: the clock is the walk's to half a millisecond
    np.testing.assert_allclose(log.time_s, walk.time_s[keep] - walk.time_s[0], atol=6e-4)
    np.testing.assert_allclose(log.gyro_rad_s, walk.gyro_rad_s[keep], rtol=1e-5, atol=1e-5)
    # the rotation vector's missing w comes back from the unit norm (the quaternion up to sign)
    q, ref = log.quat_wxyz, walk.quat_wxyz[keep]
    np.testing.assert_allclose(np.abs(np.sum(q * ref, axis=1)), 1.0, atol=1e-6)
    assert log.ground_truth is not None
    assert log.ground_truth.time_s.shape[0] == waypoints.shape[0]
    at = np.interp(waypoints, walk.ground_truth.time_s, walk.ground_truth.pos_m[:, 0])
    np.testing.assert_allclose(log.ground_truth.pos_m[:, 0], at, atol=1e-4)


def test_waypoints_written_late_are_scored_at_their_own_times(walk, tmp_path):
    path = tmp_path / "trace.txt"
    waypoints = _trace(walk, path)
    with open(path, encoding="utf-8") as handle:
        lines = [ln for ln in handle.read().splitlines() if "\tTYPE_" in ln]
    stamps = [int(ln.split("\t", 1)[0]) for ln in lines]
    assert any(b < a for a, b in zip(stamps, stamps[1:])), "the layout writes lines out of time order"
    t0, gt = read_ground_truth(str(path))
    log = read_log(str(path))
    config = PredictConfig(method="pdr", heading="off", orientation="device")
    traj = predict(log, config)
    result = evaluate_trajectory("trace", traj.time_s, traj.xy_m, t0, gt, "full", "pdr")
    assert result.time_s.shape[0] == waypoints.shape[0]
    assert any("sparse ground truth" in n for n in result.notes)
    run = CliRunner().invoke(cli, ["evaluate", str(path), "--gt", str(path), "--method", "pdr", "--no-heading", "-q"])
    assert run.exit_code == 0, run.output
    assert "pdr" in run.output


def test_a_trace_with_only_the_uncalibrated_gyro_has_its_bias_removed(walk, tmp_path):
    import dataclasses

    still = walk.time_s < walk.time_s[0] + 3.0            # the phone lies on a table for 3 s
    gyro, acc = walk.gyro_rad_s.copy(), walk.acc_m_s2.copy()
    gyro[still], acc[still] = 0.0, [0.0, 0.0, 9.81]
    resting = dataclasses.replace(walk, gyro_rad_s=gyro, acc_m_s2=acc)
    path = tmp_path / "raw.txt"
    _trace(resting, path)
    bias = np.array([0.012, -0.008, 0.005])
    out = []
    with open(path, encoding="utf-8") as handle:
        for line in handle.read().splitlines():
            cells = line.split("\t")
            if len(cells) > 1 and cells[1] == "TYPE_GYROSCOPE":
                continue
            if len(cells) > 1 and cells[1] == "TYPE_GYROSCOPE_UNCALIBRATED":
                cells[2:5] = [f"{float(v) + b:.7g}" for v, b in zip(cells[2:5], bias)]
            out.append("\t".join(cells))
    path.write_text("\n".join(out) + "\n")
    log = read_log(str(path))
    note = next(n for n in log.notes if "TYPE_GYROSCOPE_UNCALIBRATED is raw" in n)
    assert "measured over" in note, note
    residual = np.mean(log.gyro_rad_s - gyro[:log.gyro_rad_s.shape[0]], axis=0)
    np.testing.assert_allclose(residual, 0.0, atol=1e-4)


def test_a_trace_without_a_gyroscope_or_waypoints_says_so(walk, tmp_path):
    path = tmp_path / "nogyro.txt"
    _trace(walk, path)
    text = path.read_text().splitlines()
    path.write_text("\n".join(ln for ln in text if "GYROSCOPE" not in ln) + "\n")
    with pytest.raises(RoninError, match="no gyroscope lines"):
        read_log(str(path))
    bare = tmp_path / "nowaypoints.txt"
    write_indoor_location(walk, str(bare))
    assert read_log(str(bare)).ground_truth is None
    with pytest.raises(RoninError, match="0 waypoint line"):
        read_ground_truth(str(bare))


def _dataset(walk, root, floors=("site1/F1", "site1/F2", "site2/B1"), per_floor=2) -> None:
    for floor in floors:
        folder = os.path.join(root, "data", floor, "path_data_files")
        os.makedirs(folder, exist_ok=True)
        for k in range(per_floor):
            write_indoor_location(walk, os.path.join(folder, f"5dd{k:021d}.txt"),
                                  waypoints_s=np.arange(1.0, 20.0, 5.6), floor=floor.split("/")[1])
        with open(os.path.join(root, "data", floor, "geojson_map.json"), "w", encoding="utf-8") as handle:
            handle.write('{"type": "FeatureCollection", "features": []}')


@pytest.mark.parametrize("layout", ["folder", "git"])
def test_prepare_copies_traces_lists_maps_and_floor_folds(walk, tmp_path, layout):
    import subprocess

    src = tmp_path / "repo"
    _dataset(walk, str(src))
    if layout == "git":
        env = dict(os.environ, GIT_AUTHOR_NAME="t", GIT_AUTHOR_EMAIL="t@t", GIT_COMMITTER_NAME="t",
                   GIT_COMMITTER_EMAIL="t@t")
        for cmd in (["git", "init", "-q"], ["git", "add", "-A"], ["git", "commit", "-qm", "data"]):
            subprocess.run(cmd, cwd=src, check=True, env=env, capture_output=True)
        bare = tmp_path / "bare.git"
        subprocess.run(["git", "clone", "-q", "--bare", str(src), str(bare)], check=True, capture_output=True)
        src = bare
    out = tmp_path / "prepared"
    run = CliRunner().invoke(cli, ["prepare", "indoor-location", str(src), "-o", str(out), "--folds", "3", "-q"])
    assert run.exit_code == 0, run.output
    assert "6 traces on 3 floors" in run.output
    names = (out / "all.txt").read_text().split()
    assert len(names) == 6 and all((out / n).is_file() for n in names)
    assert sorted(os.listdir(out / "maps")) == ["site1_F1.json", "site1_F2.json", "site2_B1.json"]
    folds = [(out / "folds" / f"fold_{k}.txt").read_text().split() for k in range(3)]
    floors_of = [{n.rsplit("_", 1)[0] for n in fold} for fold in folds]
    assert all(len(f) == 1 for f in floors_of) and len(set.union(*floors_of)) == 3   # a floor in one fold only
    assert set((out / "val.txt").read_text().split()) == set(folds[0])
    log = read_log(str(out / names[0]))
    assert log.ground_truth is not None and log.ground_truth.time_s.shape[0] == 4


def test_prepare_refuses_a_folder_without_traces(tmp_path):
    run = CliRunner().invoke(cli, ["prepare", "indoor-location", str(tmp_path), "-o", str(tmp_path / "o")])
    assert run.exit_code != 0 and "path_data_files" in run.output


def test_alternate_waypoints_fused_score_at_the_others(walk, tmp_path):
    # every other waypoint fused, the rest scoring it: the protocol for sparse ground truths
    from ronin_cli.outage import alternate_fix_rows

    path = tmp_path / "trace.txt"
    _trace(walk, path, every_s=4.0)
    rows = alternate_fix_rows(str(path), PredictConfig(method="pdr"), "pdr")
    assert len(rows) == 1 and rows[0]["fixes"] >= 2 and rows[0]["scored"] >= 2
    assert 0 <= rows[0]["fused_mean_m"] < rows[0]["unfused_fitted_mean_m"]
    short = tmp_path / "short.txt"
    _trace(walk, short, every_s=15.0)                      # fewer than 4 waypoints: no row
    assert alternate_fix_rows(str(short), PredictConfig(method="pdr"), "pdr") == []
