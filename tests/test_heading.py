"""The body-heading path: dataset simulation, heading metrics, the heading network end to end."""

import json
import os

import numpy as np
import pandas as pd
import pytest

from ronin_cli.evaluate import heading_metrics
from ronin_cli.simulate import simulate_dataset


def test_heading_metrics_rotate_the_network_and_align_the_baseline_on_5_s():
    t = np.arange(0, 60, 0.1)
    gt = np.sin(t / 5) * 2
    pred = gt + 1.0                     # a constant yaw between the two worlds
    device = gt + 1.0 + np.radians(30.0) * (t > 20)   # off by 30 deg after 20 s
    h = heading_metrics(t, gt, np.angle(np.exp(1j * pred)), device, phone_to_gt_yaw_rad=-1.0,
                        alignment="recorded")
    assert h.mae_deg == pytest.approx(0.0, abs=1e-6) and h.mse == pytest.approx(0.0, abs=1e-9)
    assert h.baseline_mae_deg == pytest.approx(30.0 * np.mean(t > 20), rel=1e-6)
    assert h.alignment == "recorded"
    # The network is not re-aligned on its first seconds: a wrong frame yaw shows in full.
    wrong = heading_metrics(t, gt, pred, None, phone_to_gt_yaw_rad=-1.0 + np.radians(10.0))
    assert wrong.mae_deg == pytest.approx(10.0, rel=1e-6) and wrong.baseline_mae_deg is None


def test_recorded_frame_yaw_survives_reading_and_resampling(tmp_path):
    from ronin_cli.core.resample import resample_log
    from ronin_cli.io import read_log
    from ronin_cli.simulate import SimConfig, simulate_walk, write_sequence

    seq = simulate_walk(SimConfig(duration_s=20.0, rate_hz=100.0, seed=4))
    write_sequence(seq, str(tmp_path), "walk", csv=False)
    log = resample_log(read_log(str(tmp_path / "walk")), 50.0)
    assert log.ground_truth.phone_world_yaw_rad == pytest.approx(seq.yaw_offset_rad)
    # Its sign: it takes tracker-world vectors into the game-rotation-vector world (at t = 0,
    # before any drift, the phone's x axis in both worlds differs by exactly that yaw).
    from scipy.spatial.transform import Rotation

    x_game = Rotation.from_quat(seq.game_rv_wxyz[0], scalar_first=True).apply([1.0, 0.0, 0.0])
    x_world = Rotation.from_quat(seq.device_quat_wxyz[0], scalar_first=True).apply([1.0, 0.0, 0.0])
    yaw = np.arctan2(x_game[1], x_game[0]) - np.arctan2(x_world[1], x_world[0])
    assert np.angle(np.exp(1j * (yaw - log.ground_truth.phone_world_yaw_rad))) == pytest.approx(0.0, abs=1e-9)


def test_simulated_dataset_splits_by_subject(tmp_path):
    split = simulate_dataset(str(tmp_path), subjects=5, minutes=12, seed=2, rate_hz=50.0,
                             sequence_minutes=(0.6, 1.0))
    subject = lambda name: name.split("_")[0]  # noqa: E731
    unseen = {subject(n) for n in split.test_unseen}
    assert unseen and not unseen & {subject(n) for n in split.train + split.val + split.test_seen}
    assert {subject(n) for n in split.test_seen} <= {subject(n) for n in split.train}
    for name in ("train", "val", "test_seen", "test_unseen"):
        listed = (tmp_path / f"{name}.txt").read_text().split()
        assert sorted(listed) == sorted(getattr(split, name))
    assert os.path.exists(tmp_path / split.train[0] / "data.hdf5")


def test_heading_loss_ignores_windows_that_start_still():
    torch = pytest.importorskip("torch")
    from ronin_training.train import heading_loss

    out = torch.zeros(2, 5, 2)
    target = torch.ones(2, 5, 2)
    still = heading_loss(out, target, torch.tensor([0.0, 0.05]))
    assert float(still) == 0.0
    moving = heading_loss(out, target, torch.tensor([0.5, 0.0]))
    assert float(moving) == pytest.approx(1.0 + 1.0)  # MSE 1 + normalisation |1 - 0|


def test_heading_network_trains_exports_and_runs(tmp_path):
    pytest.importorskip("torch")
    pytest.importorskip("onnx")
    from click.testing import CliRunner

    from ronin_cli.cli import cli
    from ronin_export.onnx_export import export_checkpoint
    from ronin_training.config import load_config
    from ronin_training.train import train

    root = tmp_path / "data"
    split = simulate_dataset(str(root), subjects=3, minutes=3, seed=4, rate_hz=50.0, sequence_minutes=(0.5, 0.6))
    config = load_config(None, (f'data.root="{root}"', f'data.train_list="{root / "train.txt"}"',
                                f'data.val_list="{root / "train.txt"}"', "data.rate_hz=50.0",
                                f'data.cache_dir="{root / "cache"}"', f'run.out_dir="{tmp_path / "run"}"',
                                "model.window=100", "data.train_stride=50", "data.val_stride=100",
                                "optim.epochs=1", "optim.steps_per_epoch=2", "optim.batch_size=4"), "heading")
    result = train(config, log=lambda *_: None)
    onnx_path = tmp_path / "heading.onnx"
    report = export_checkpoint(result.best_checkpoint, str(onnx_path))
    assert report.max_abs_diff <= 1e-4
    info = CliRunner().invoke(cli, ["info", str(onnx_path)])
    assert "ronin.task: heading" in info.output and "output heading" in info.output
    sequence = root / split.test_unseen[0]
    out = tmp_path / "traj.csv"
    predicted = CliRunner().invoke(cli, ["predict", str(sequence), "-o", str(out), "--method", "pdr",
                                         "--heading-model", str(onnx_path)])
    assert predicted.exit_code == 0, predicted.output
    traj = pd.read_csv(out)
    assert "heading_rad" in traj.columns and np.all(np.abs(traj.heading_rad) <= np.pi + 1e-9)
    scored = CliRunner().invoke(cli, ["evaluate", "--gt", str(sequence), "--method", "pdr",
                                      "--heading-model", str(onnx_path)])
    assert scored.exit_code == 0, scored.output
    assert "hdg MAE" in scored.output


def test_heading_uses_the_trajectorys_own_orientation_at_another_rate(sim_files, tmp_path):
    """A heading model at 50 Hz beside a 100 Hz trajectory, on a log without an orientation (AHRS):
    the heading must live in the trajectory's world, i.e. come from that same AHRS pass."""
    from dataclasses import replace

    from ronin_cli.core.input_frames import world_frame_features
    from ronin_cli.core.resample import resample_log
    from ronin_cli.io import read_log
    from ronin_cli.predict import PredictConfig, choose_orientation, predict
    from tests.conftest import make_onnx_model

    # A stand-in heading model: its (sin, cos) are the world-frame acceleration x, y.
    model = make_onnx_model(tmp_path / "h.onnx", kind="per_frame_acc", window=100, rate=50.0, stride=25,
                            meta_overrides={"task": "heading", "architecture": "heading"})
    log = replace(read_log(sim_files["csv"]), quat_wxyz=None)
    traj = predict(log, PredictConfig(method="pdr", heading=model, rate_hz=100.0))
    uniform = resample_log(log, traj.rate_hz)
    quat, note = choose_orientation(uniform, "auto")
    assert "AHRS" in note
    features = world_frame_features(uniform.gyro_rad_s, uniform.acc_m_s2, quat)
    expected = np.arctan2(features[:, 3], features[:, 4])
    error = np.angle(np.exp(1j * (traj.heading_rad[::2] - expected[::2])))
    assert np.max(np.abs(error)) < 1e-4


def test_simulate_keeps_to_the_placements_asked_for(tmp_path):
    from click.testing import CliRunner

    from ronin_cli.cli import cli

    out = tmp_path / "sim"
    result = CliRunner().invoke(cli, ["simulate", "-o", str(out), "--subjects", "2", "--minutes", "6", "--rate",
                                      "50", "--seed", "3", "--placement", "swing", "--placement", "pocket", "-q"])
    assert result.exit_code == 0, result.output
    used = set()
    for name in os.listdir(out):
        if (out / name / "info.json").exists():
            info = json.loads((out / name / "info.json").read_text())
            used |= {p["placement"] for p in info["placements"]}
    assert used == {"swing", "pocket"}  # 6 minutes re-grip often enough to use both, and nothing else
    bad = CliRunner().invoke(cli, ["simulate", "-o", str(tmp_path / "x"), "--placement", "handbag"])
    assert bad.exit_code == 2 and "handbag" in bad.output
