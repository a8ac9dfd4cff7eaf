"""Training and export (need torch and onnx: skipped without them)."""

import os
import subprocess
import sys

import numpy as np
import pytest

from ronin_cli.errors import ConfigError

torch = pytest.importorskip("torch")
pytest.importorskip("onnx")

from ronin_cli.simulate import SimConfig, simulate_walk, write_sequence  # noqa: E402
from ronin_training.config import load_config, to_toml  # noqa: E402
from ronin_training.data import PreparedSequence, WindowBank  # noqa: E402
from ronin_training.models import ModelConfig, RoninResNet, build_model, parameter_count  # noqa: E402
from ronin_training.train import load_checkpoint, random_hacf, train  # noqa: E402

REPO = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


@pytest.fixture(scope="module")
def tiny_dataset(tmp_path_factory):
    root = tmp_path_factory.mktemp("simdata")
    for i in range(3):
        seq = simulate_walk(SimConfig(duration_s=30.0, rate_hz=50.0, seed=10 + i))
        write_sequence(seq, str(root), f"s{i}")
    (root / "train.txt").write_text("s0\ns1\n")
    (root / "val.txt").write_text("s2\n")
    return root


def _tiny_config(root, out_dir, arch="resnet", *extra):
    overrides = [f'data.root="{root}"', f'data.train_list="{root / "train.txt"}"',
                 f'data.val_list="{root / "val.txt"}"', "data.rate_hz=50.0",
                 f'data.cache_dir="{root / "cache"}"', f'run.out_dir="{out_dir}"',
                 "optim.epochs=1", "optim.steps_per_epoch=3", "optim.batch_size=8",
                 "model.window=50" if arch == "resnet" else "model.window=80",
                 "data.train_stride=25", "data.val_stride=25",
                 # The simulated phone turns only about the vertical, so the hand-eye frame fit is
                 # poorly conditioned on some walks; these tests check mechanics, not accuracy.
                 "data.max_tilt_residual_deg=180.0", "optim.min_seq_stride=20", "optim.max_seq_stride=40"]
    if arch == "resnet":
        overrides += ["model.base_channels=8", "model.fc_units=16"]
    return load_config(None, tuple(overrides) + tuple(extra), arch)


def test_paper_architectures_sizes():
    resnet = build_model(ModelConfig())
    assert 4.5e6 < parameter_count(resnet) < 4.7e6  # the paper's ~4.6 M
    assert resnet(torch.zeros(3, 6, 200)).shape == (3, 2)
    tcn = build_model(load_config(None, (), "tcn").model)
    assert tcn.receptive_field == 253
    assert tcn(torch.zeros(2, 6, 300)).shape == (2, 300, 2)
    lstm = build_model(load_config(None, (), "lstm").model)
    assert lstm(torch.zeros(2, 6, 120)).shape == (2, 120, 2)


def test_config_defaults_overrides_and_roundtrip(tmp_path):
    cfg = load_config(None, ("optim.lr=3e-3", "model.blocks=[1,1,1,1]"), "lstm")
    assert cfg.optim.batch_size == 72 and cfg.optim.plateau_factor == 0.75  # the paper's lstm values
    assert cfg.optim.lr == 3e-3 and cfg.model.blocks == (1, 1, 1, 1)
    path = tmp_path / "c.toml"
    path.write_text(to_toml(cfg))
    assert load_config(str(path)) == cfg
    with pytest.raises(ConfigError, match="unknown key"):
        load_config(None, ("optim.learning_rate=1",))
    # every key and type checked at load, before any data is read; no torch needed for that
    for bad, fragment in (("optim.lr=1e-4x", "lr must be a number"), ("run.outdir='x'", r"\[run\]"),
                          ("model.blocks=[1,'a']", "list of integers"), ("optim.mirror=1", "true or false"),
                          ("model.arch='gru'", "unknown architecture"),
                          ("optim.precision='fp16'", "precision must be one of fp32, bf16"),
                          ("optim.speed_balance=-0.5", "speed_balance must be between"),
                          ("optim.velocity_loss='l1'", "velocity_loss must be one of mse, split")):
        with pytest.raises(ConfigError, match=fragment):
            load_config(None, (bad,))
    with pytest.raises(ConfigError, match="weights velocity labels"):
        load_config(None, ("optim.speed_balance=0.5",), "heading")
    with pytest.raises(ConfigError, match="predicts no velocity"):
        load_config(None, ('optim.velocity_loss="split"',), "ionet")


def test_window_bank_targets_and_views():
    rng = np.random.default_rng(0)
    seqs = [PreparedSequence(f"s{i}", rng.normal(size=(n, 6)).astype(np.float32),
                             rng.normal(size=(n, 2)).astype(np.float32), ()) for i, n in enumerate((120, 90))]
    bank = WindowBank(seqs, window=40)
    assert np.shares_memory(bank.views, bank.features)
    starts = bank.starts(7)
    assert all(s + 40 <= 120 or 120 <= s <= 120 + 90 - 40 for s in starts)  # never across a boundary
    x, y = bank.batch(starts[:5])
    for k, s in enumerate(starts[:5]):
        np.testing.assert_allclose(x[k], bank.features[s:s + 40].T)
        np.testing.assert_allclose(y[k], np.concatenate([q.velocity for q in seqs])[s:s + 40].mean(0), atol=1e-5)
    np.testing.assert_allclose(bank.target_speed(starts[:5]), np.linalg.norm(y, axis=1), rtol=1e-5)
    _, y_tail = bank.batch(starts[:1], target_span=10)
    np.testing.assert_allclose(y_tail[0], seqs[0].velocity[30:40].mean(0), atol=1e-5)
    parts = bank.part_velocities(starts[:1], 4)     # 4 pieces of 10 frames
    np.testing.assert_allclose(parts[0], seqs[0].velocity[:40].reshape(4, 10, 2).mean(1), atol=1e-5)
    tail_parts = bank.part_velocities(starts[:1], 2, span=10)
    np.testing.assert_allclose(tail_parts[0], seqs[0].velocity[30:40].reshape(2, 5, 2).mean(1), atol=1e-5)


def test_latent_parts_loss_fits_the_parts_and_validates_on_the_span_alone(tiny_dataset):
    """With optim.latent_parts the loss adds the parts' mean velocities; a network whose per-frame
    vectors are all the window's mean scores the whole-span term 0 but not the parts' term, and
    the validation loss stays the whole-span one (comparable across runs)."""
    from ronin_training.train import _validate, task_loss

    config = _tiny_config(tiny_dataset, tiny_dataset / "unused", "lstm", "optim.latent_parts=4")
    rng = np.random.default_rng(1)
    features = rng.normal(size=(300, 6)).astype(np.float32)
    bank = WindowBank([PreparedSequence("s", features, rng.normal(size=(300, 2)).astype(np.float32), ())],
                      window=config.model.window)
    starts = bank.starts(20)
    bank.views = bank.views.copy()
    bank.views[starts, 0, 0] = np.arange(starts.shape[0])   # tag each window (gyro x of its first frame)
    _, y = bank.batch(starts)

    class Oracle(torch.nn.Module):   # every frame says its window's true mean velocity
        def forward(self, x):
            rows = torch.from_numpy(y)[x[:, 0, 0].round().long()]
            return rows[:, None].expand(-1, x.shape[2], 2)

    for bad in (("resnet", "optim.latent_parts=4"), ("lstm", "optim.latent_parts=1"),
                ("lstm", "optim.latent_parts=-2")):
        with pytest.raises(ConfigError, match="latent_parts"):
            load_config(None, bad[1:], bad[0])
    parts_term = float(((bank.part_velocities(starts, 4) - y[:, None]) ** 2).mean())
    assert parts_term > 1e-3
    loss = float(task_loss(Oracle(), bank, starts, config, config.model.window, None))
    np.testing.assert_allclose(loss, parts_term, rtol=1e-4)
    assert _validate(Oracle(), bank, starts, 4, config.model.window, config) < 1e-10


def test_random_hacf_rotates_inputs_and_targets_together():
    x = torch.randn(16, 6, 20)
    y = torch.randn(16, 2)
    xr, yr = random_hacf(x, y, torch.Generator().manual_seed(0))
    torch.testing.assert_close(xr[:, 2], x[:, 2])                                # z untouched
    torch.testing.assert_close(xr[:, 3:5].norm(dim=1), x[:, 3:5].norm(dim=1))    # rotation
    angle_x = torch.atan2(xr[:, 4, 0], xr[:, 3, 0]) - torch.atan2(x[:, 4, 0], x[:, 3, 0])
    angle_y = torch.atan2(yr[:, 1], yr[:, 0]) - torch.atan2(y[:, 1], y[:, 0])
    torch.testing.assert_close(torch.remainder(angle_x - angle_y + np.pi, 2 * np.pi) - np.pi,
                               torch.zeros(16), atol=1e-4, rtol=0)


@pytest.mark.parametrize("arch,extra", [("resnet", ()), ("tcn", ()), ("lstm", ()),
                                        ("resnet", ('model.frame="device_heading"', "optim.speed_augment=1.25",
                                                    "optim.stride_augment=1.3", "optim.heading_dropout=0.5",
                                                    "optim.speed_balance=1.0", 'optim.velocity_loss="split"')),
                                        ("tcn", ('model.frame="device_heading"',)),
                                        ("lstm", ("model.input_norm=true", "optim.grad_clip=1.0")),
                                        ("lstm", ('model.frame="device_heading"', "optim.latent_parts=4",
                                                  "optim.heading_dropout=0.5", "optim.mirror=true",
                                                  "optim.speed_augment=1.8")),
                                        ("ionet", ("model.ionet_units=16", "optim.mirror=true")),
                                        ("resnet", ('optim.precision="bf16"',))])
def test_train_resume_and_export(tiny_dataset, tmp_path, arch, extra):
    from click.testing import CliRunner

    from ronin_cli.cli import cli
    from ronin_export.onnx_export import export_checkpoint

    out = tmp_path / "run"
    train(_tiny_config(tiny_dataset, out, arch, *extra), log=lambda *_: None)
    state = load_checkpoint(str(out / "latest.pt"))
    assert state["epoch"] == 1 and set(state) >= {"config", "model", "optimizer", "scheduler"}
    assert (out / "config.toml").exists()
    # Resume for a second epoch from the saved checkpoint: its own config, the epochs raised.
    second = train(_tiny_config(tiny_dataset, out, arch, *extra), resume=str(out / "latest.pt"),
                   log=lambda *_: None, resume_overrides=("optim.epochs=2",))
    assert load_checkpoint(str(out / "latest.pt"))["config"]["optim"]["epochs"] == 2
    lines = (out / "log.csv").read_text().splitlines()
    assert [ln.split(",")[0] for ln in lines] == ["epoch", "1", "2"]
    assert load_checkpoint(str(out / "latest.pt"))["step"] == 2 * state["step"]
    # Export refuses nothing here and matches PyTorch within 1e-4.
    onnx_path = tmp_path / "m.onnx"
    report = export_checkpoint(second.best_checkpoint, str(onnx_path))
    assert report.max_abs_diff <= 1e-4
    info = CliRunner().invoke(cli, ["info", str(onnx_path)])
    assert f"ronin.architecture: {arch}" in info.output
    result = CliRunner().invoke(cli, ["evaluate", "--gt", str(tiny_dataset / "s2"), "--model", str(onnx_path)])
    assert result.exit_code == 0, result.output
    assert f"ronin-{arch}" in result.output


def test_lstm_input_norm_is_the_constant_affine_map_of_its_inputs():
    from ronin_training.models import build_model

    torch.manual_seed(0)
    plain = build_model(ModelConfig(arch="lstm", window=40, dropout=0.0)).eval()
    normed = build_model(ModelConfig(arch="lstm", window=40, dropout=0.0, input_norm=True)).eval()
    normed.load_state_dict({**plain.state_dict(), "input_shift": normed.input_shift,
                            "input_scale": normed.input_scale})
    x = torch.randn(3, 6, 40)
    x[:, 5] += 9.80665
    by_hand = x.clone()
    by_hand[:, 3:] = by_hand[:, 3:] * 0.5
    by_hand[:, 5] -= 9.80665 * 0.5
    torch.testing.assert_close(normed(x), plain(by_hand), atol=1e-5, rtol=0)


def test_resnet_2d_export_form_matches_1d():
    cfg = ModelConfig(base_channels=8, fc_units=16, window=50)
    from ronin_training.models import resnet_state_1d_to_2d

    m1 = RoninResNet(cfg).eval()
    m2 = RoninResNet(cfg, dims=2).eval()
    m2.load_state_dict(resnet_state_1d_to_2d(m1.state_dict()))
    x = torch.randn(4, 6, 50)
    torch.testing.assert_close(m1(x), m2(x), atol=1e-5, rtol=1e-5)


def test_lstm_exports_its_integration_layer(tiny_dataset, tmp_path):
    """The LSTM's ONNX output is the mean of its per-frame vectors over a fixed window (what the
    latent velocity loss trains), timed as a window mean; the TCN stays per-frame."""
    import onnxruntime as ort

    from ronin_cli.inference.model import load_model
    from ronin_export.onnx_export import export_checkpoint

    out = tmp_path / "run"
    train(_tiny_config(tiny_dataset, out, "lstm"), log=lambda *_: None)
    path = tmp_path / "lstm.onnx"
    export_checkpoint(str(out / "best.pt"), str(path), stride=4)
    info = load_model(str(path)).info
    assert info.output_timing == "window_mean" and not info.dynamic_length and info.window == 80
    net = build_model(load_config(None, ("model.window=80",), "lstm").model)
    net.load_state_dict(load_checkpoint(str(out / "best.pt"))["model"])
    net.eval()
    x = torch.randn(3, 6, 80)
    x[:, 5] += 9.8
    got = ort.InferenceSession(str(path)).run(None, {"imu": x.numpy()})[0]
    assert got.shape == (3, 2)
    with torch.no_grad():
        per_frame = net(x)
    np.testing.assert_allclose(got, per_frame.mean(dim=1).numpy(), atol=1e-5)
    assert np.abs(got - per_frame[:, -20:].mean(dim=1).numpy()).max() > 1e-4  # not the last frames'

def test_mirror_average_is_exactly_mirror_symmetric_and_exports(tiny_dataset, tmp_path):
    """MirrorAverage(f)(M x) = M MirrorAverage(f)(x) for any f; exported, it matches PyTorch; a
    heading or polar model refuses it."""
    import onnxruntime as ort

    from ronin_cli.errors import ExportError
    from ronin_export.onnx_export import export_checkpoint
    from ronin_training.models import MirrorAverage

    net = MirrorAverage(RoninResNet(ModelConfig(base_channels=8, fc_units=16, window=50))).eval()
    x = torch.randn(4, 6, 50)
    flip_in = torch.tensor([-1.0, 1.0, -1.0, 1.0, -1.0, 1.0])[:, None]
    with torch.no_grad():
        torch.testing.assert_close(net(x * flip_in), net(x) * torch.tensor([1.0, -1.0]), atol=1e-6, rtol=1e-5)
        assert (net(x) - net.net(x)).abs().max() > 1e-6   # not the plain network
    out = tmp_path / "run"
    train(_tiny_config(tiny_dataset, out, "resnet"), log=lambda *_: None)
    path = tmp_path / "m.onnx"
    report = export_checkpoint(str(out / "best.pt"), str(path), mirror_average=True)
    assert report.max_abs_diff <= 1e-4
    plain = build_model(load_config(None, ("model.window=50", "model.base_channels=8", "model.fc_units=16"),
                                    "resnet").model)
    plain.load_state_dict(load_checkpoint(str(out / "best.pt"))["model"])
    x = torch.randn(3, 6, 50)
    with torch.no_grad():
        expected = MirrorAverage(plain.eval())(x).numpy()
    np.testing.assert_allclose(ort.InferenceSession(str(path)).run(None, {"imu": x.numpy()})[0], expected, atol=1e-4)
    ionet = tmp_path / "ionet"
    train(_tiny_config(tiny_dataset, ionet, "ionet", "model.ionet_units=16"), log=lambda *_: None)
    with pytest.raises(ExportError, match="velocity models"):
        export_checkpoint(str(ionet / "best.pt"), str(tmp_path / "i.onnx"), mirror_average=True)


DDP_SCRIPT = """
import hashlib, os, sys, torch
from ronin_training.config import load_config
from ronin_training.train import train
cfg = load_config(None, tuple(sys.argv[1:]), "resnet")
result = train(cfg, log=lambda *_: None)
digest = hashlib.sha1(b"".join(p.detach().numpy().tobytes() for p in result.model.parameters())).hexdigest()
with open(os.path.join(cfg.out_dir, f"rank{os.environ['RANK']}.sha1"), "w") as f:
    f.write(digest)
"""


def test_ddp_two_cpu_processes_end_with_identical_weights(tiny_dataset, tmp_path):
    script = tmp_path / "ddp_train.py"
    script.write_text(DDP_SCRIPT)
    out = tmp_path / "ddp"
    cfg_args = [f'data.root="{tiny_dataset}"', f'data.train_list="{tiny_dataset / "train.txt"}"',
                f'data.val_list="{tiny_dataset / "val.txt"}"', "data.rate_hz=50.0",
                f'data.cache_dir="{tiny_dataset / "cache"}"', f'run.out_dir="{out}"', "optim.epochs=1",
                "optim.steps_per_epoch=3", "optim.batch_size=4", "model.window=50",
                "model.base_channels=8", "model.fc_units=16", "data.train_stride=25", "optim.threads=1",
                "data.max_tilt_residual_deg=180.0"]
    env = dict(os.environ, PYTHONPATH=REPO, OMP_NUM_THREADS="1")
    subprocess.run([sys.executable, "-m", "torch.distributed.run", "--nproc_per_node", "2",
                    "--master_port", "29533", str(script), *cfg_args], check=True, env=env,
                   capture_output=True, timeout=300)
    digests = [(out / f"rank{r}.sha1").read_text() for r in (0, 1)]
    assert digests[0] == digests[1]
    assert (out / "best.pt").exists()


def test_mirror_keeps_physics_consistent():
    from ronin_training.train import mirror_and_tilt

    # A window whose velocity target is the integral of its acceleration stays so when mirrored.
    x = torch.randn(64, 6, 30)
    y = x[:, 3:5].mean(dim=2)
    xm, ym = mirror_and_tilt(x, y, torch.Generator().manual_seed(1), mirror=True, tilt_deg=0.0)
    torch.testing.assert_close(ym, xm[:, 3:5].mean(dim=2))
    flipped = (xm[:, 4] != x[:, 4]).any(dim=1)
    assert 10 < int(flipped.sum()) < 54
    # gyro z flips with acc y: a turn to the left becomes a turn to the right
    torch.testing.assert_close(torch.sign(xm[flipped, 2]), -torch.sign(x[flipped, 2]))
    torch.testing.assert_close(xm[:, 3], x[:, 3])


def test_tilt_is_a_rotation_of_both_triads():
    from ronin_training.train import mirror_and_tilt

    x = torch.randn(16, 6, 10)
    y = torch.randn(16, 2)
    xt, yt = mirror_and_tilt(x, y, torch.Generator().manual_seed(2), mirror=False, tilt_deg=5.0)
    torch.testing.assert_close(xt[:, :3].norm(dim=1), x[:, :3].norm(dim=1))
    torch.testing.assert_close(xt[:, 3:].norm(dim=1), x[:, 3:].norm(dim=1))
    torch.testing.assert_close(yt, y)
    assert (xt - x).abs().max() > 1e-3


def test_init_starts_a_new_run_from_other_weights(tiny_dataset, tmp_path):
    first = train(_tiny_config(tiny_dataset, tmp_path / "a"), log=lambda *_: None)
    cfg = _tiny_config(tiny_dataset, tmp_path / "b", "resnet", "optim.steps_per_epoch=1", "optim.lr=0.0",
                       'model.dropout_placement="last"')
    second = train(cfg, init=first.best_checkpoint, log=lambda *_: None)
    # lr = 0: the new run's weights are exactly the ones it was initialised from (batch-norm
    # running statistics, which are buffers, do move)
    for p, q in zip(first.model.parameters(), second.model.parameters()):
        torch.testing.assert_close(p, q)


def test_average_of_identical_checkpoints_is_the_checkpoint(tiny_dataset, tmp_path):
    from ronin_training.average import average_checkpoints

    out = tmp_path / "run"
    result = train(_tiny_config(tiny_dataset, out), log=lambda *_: None)
    epoch_file = str(out / "epoch_001.pt")
    averaged = average_checkpoints([epoch_file, epoch_file], bn_batches=2, log=lambda *_: None)
    for name, value in result.model.named_parameters():
        torch.testing.assert_close(averaged["model"][name], value.detach())
    assert np.isfinite(averaged["val_loss"])


def test_batch_norm_reestimation_draws_the_training_inputs_it_is_told(tiny_dataset, tmp_path):
    from ronin_training.average import average_checkpoints

    out = tmp_path / "run"
    train(_tiny_config(tiny_dataset, out, "resnet", "optim.speed_augment=1.8", "optim.heading_dropout=0.5",
                       'model.frame="device_heading"'), log=lambda *_: None)
    first = str(out / "epoch_001.pt")
    stats = {}
    for inputs in ("plain", "training", "training-no-replay"):
        state = average_checkpoints([first], bn_batches=2, bn_inputs=inputs, log=lambda *_: None)["model"]
        stats[inputs] = state["stem.1.running_var"]
    # each option changes what the first layer sees (augmentations; the replay's up to 1.8^2 acceleration)
    assert not torch.allclose(stats["plain"], stats["training-no-replay"])
    assert not torch.allclose(stats["training"], stats["training-no-replay"])
    with pytest.raises(ValueError, match="bn_inputs"):
        average_checkpoints([first], bn_batches=1, bn_inputs="replayed")


def test_averaged_statistics_are_the_mean_of_the_checkpoints_and_need_no_passes(tiny_dataset, tmp_path):
    from ronin_training.average import average_checkpoints

    out = tmp_path / "run"
    train(_tiny_config(tiny_dataset, out, "resnet", "optim.epochs=2"), log=lambda *_: None)
    first, second = str(out / "epoch_001.pt"), str(out / "epoch_002.pt")
    states = [torch.load(p, map_location="cpu", weights_only=False)["model"] for p in (first, second)]
    key = "stem.1.running_var"
    assert not torch.allclose(states[0][key], states[1][key])   # the second epoch moved them
    state = average_checkpoints([first, second], bn_inputs="averaged", log=lambda *_: None)["model"]
    torch.testing.assert_close(state[key], (states[0][key] + states[1][key]) / 2)
    # re-estimated statistics come from new passes, not from either checkpoint
    reestimated = average_checkpoints([first, second], bn_batches=2, log=lambda *_: None)["model"]
    assert not torch.allclose(reestimated[key], state[key])


def test_train_records_each_command_in_its_run_folder(tiny_dataset, tmp_path):
    from click.testing import CliRunner

    from ronin_cli.cli import cli

    out = tmp_path / "run"
    overrides = [f'data.root={tiny_dataset}', f'data.train_list={tiny_dataset / "train.txt"}',
                 f'data.val_list={tiny_dataset / "val.txt"}', "data.rate_hz=50.0",
                 f'data.cache_dir={tiny_dataset / "cache"}', f"run.out_dir={out}", "optim.epochs=1",
                 "optim.steps_per_epoch=2", "optim.batch_size=8", "model.window=50", "model.base_channels=8",
                 "model.fc_units=16", "data.train_stride=25", "data.val_stride=25",
                 "data.max_tilt_residual_deg=180.0"]
    failed = CliRunner().invoke(cli, ["train", "--arch", "resnet", *[w for o in overrides for w in ("--set", o)],
                                      "--set", f"data.train_list={tmp_path / 'missing.txt'}"])
    assert failed.exit_code != 0 and not (out / "train_command.txt").exists()   # a failed start is no stage
    first = CliRunner().invoke(cli, ["train", "--arch", "resnet", *[w for o in overrides for w in ("--set", o)]])
    assert first.exit_code == 0, first.output
    second = CliRunner().invoke(cli, ["train", "--resume", str(out / "latest.pt"), "--set", "optim.epochs=2"])
    assert second.exit_code == 0, second.output
    lines = (out / "train_command.txt").read_text().splitlines()
    assert len(lines) == 2
    assert lines[0].startswith("ronin train --arch resnet --set ") and f"run.out_dir={out}" in lines[0]
    assert lines[1] == f"ronin train --set optim.epochs=2 --resume {out / 'latest.pt'}"


def test_resume_refuses_to_change_data_or_model(tmp_path):
    from click.testing import CliRunner

    from ronin_cli.cli import cli

    ckpt = tmp_path / "latest.pt"
    ckpt.write_bytes(b"not read: the refusal comes first")
    result = CliRunner().invoke(cli, ["train", "--resume", str(ckpt), "--set", "model.window=100"])
    assert result.exit_code != 0 and "only --set optim" in result.output


def test_stretched_batch_replays_the_motion_faster():
    # A walk along x at 1 m/s with a 2 Hz bounce: replayed 1.25x faster it is 1.25 m/s with the
    # bounce at 2.5 Hz and 1.25^2 its amplitude; gravity stays 9.80665 on z.
    rate, n, w = 100.0, 2000, 100
    t = np.arange(n) / rate
    features = np.zeros((n, 6), np.float32)
    features[:, 5] = 9.80665 + np.sin(2 * np.pi * 2.0 * t)
    features[:, 0] = 0.3 * np.cos(2 * np.pi * 2.0 * t)
    velocity = np.tile([1.0, 0.0], (n, 1)).astype(np.float32)
    bank = WindowBank([PreparedSequence("s", features, velocity, ())], window=w)
    starts = np.array([500, 900])
    x1, y1 = bank.stretched_batch(starts, np.array([1.0, 1.0]))
    x0, y0 = bank.batch(starts)
    np.testing.assert_allclose(x1, x0, atol=1e-4)
    np.testing.assert_allclose(y1, y0, atol=1e-5)
    x, y = bank.stretched_batch(starts, np.array([1.25, 0.8]))
    np.testing.assert_allclose(y, [[1.25, 0.0], [0.8, 0.0]], atol=1e-5)
    centre = starts + 0.5 * (w - 1)
    tk = (centre[0] + (np.arange(w) - 0.5 * (w - 1)) * 1.25) / rate
    np.testing.assert_allclose(x[0, 5], 9.80665 + 1.25 ** 2 * np.sin(2 * np.pi * 2.0 * tk), atol=5e-3)
    np.testing.assert_allclose(x[0, 0], 1.25 * 0.3 * np.cos(2 * np.pi * 2.0 * tk), atol=5e-3)
    # longer steps at the same cadence: the horizontal motion x 1.3, the bounce and the turn rates kept
    features[:, 2] = 0.2 * np.sin(2 * np.pi * 0.5 * t)
    turning = WindowBank([PreparedSequence("s", features, velocity, ())], window=w)
    xs, ys = turning.stretched_batch(starts, np.array([1.0, 1.25]), stride=np.array([1.3, 1.2]))
    plain, _ = turning.stretched_batch(starts, np.array([1.0, 1.25]))
    np.testing.assert_allclose(ys, [[1.3, 0.0], [1.25 * 1.2, 0.0]], atol=1e-5)
    np.testing.assert_allclose(xs[:, 3:5], plain[:, 3:5] * np.array([1.3, 1.2])[:, None, None], atol=1e-5)
    np.testing.assert_allclose(xs[:, [0, 1, 2, 5]], plain[:, [0, 1, 2, 5]], atol=1e-6)
    # near a sequence end the span moves inward instead of crossing it
    xe, ye = bank.stretched_batch(np.array([n - w]), np.array([1.25]))
    assert np.all(np.isfinite(xe)) and ye[0, 0] == pytest.approx(1.25, abs=1e-5)
    # parts: at speed 1 the parts of batch(); replayed, each part's velocity scales with it
    ramp = np.stack([np.linspace(0.5, 1.5, n), np.zeros(n)], axis=1).astype(np.float32)
    ramp_bank = WindowBank([PreparedSequence("r", features, ramp, ())], window=w)
    _, yp = ramp_bank.stretched_batch(starts, np.array([1.0, 1.0]), parts=4)
    np.testing.assert_allclose(yp[:, 0], ramp_bank.batch(starts)[1], atol=1e-5)
    np.testing.assert_allclose(yp[:, 1:], ramp_bank.part_velocities(starts, 4), atol=1e-5)
    _, ys = ramp_bank.stretched_batch(starts, np.array([1.5, 1.5]), parts=4)
    assert ys.shape == (2, 5, 2)
    # the parts (frame-rounded: 37 or 38 of the 150 replayed frames) average to the span
    np.testing.assert_allclose(ys[:, 1:].mean(axis=1), ys[:, 0], atol=1e-3)
    assert np.all(np.diff(ys[:, 1:, 0], axis=1) > 0)                          # the ramp, faster


def test_progress_and_messages_go_to_the_callbacks_only(tiny_dataset, tmp_path, capsys):
    from ronin_training.train import Progress

    messages, reports = [], []
    train(_tiny_config(tiny_dataset, tmp_path / "run"), log=messages.append, progress=reports.append)
    captured = capsys.readouterr()
    assert captured.err == "" and captured.out == ""
    assert any(m.startswith("epoch 1: train") for m in messages)
    assert reports and all(isinstance(r, Progress) for r in reports)
    assert reports[-1].batch == reports[-1].batches == 3 and np.isfinite(reports[-1].loss)
    assert "epoch 1/1 batch 3/3" in reports[-1].line()


def test_export_int8_and_mobile(tiny_dataset, tmp_path):
    import onnxruntime as ort
    from click.testing import CliRunner

    from ronin_cli.cli import cli

    out = tmp_path / "run"
    result = train(_tiny_config(tiny_dataset, out, "resnet"), log=lambda *_: None, progress=None)
    fp32, int8 = tmp_path / "fp32.onnx", tmp_path / "int8.onnx"
    assert CliRunner().invoke(cli, ["export", result.best_checkpoint, "-o", str(fp32)]).exit_code == 0
    done = CliRunner().invoke(cli, ["export", result.best_checkpoint, "-o", str(int8), "--int8", "--calibrate-on",
                                    str(tiny_dataset), "--calibrate-list", str(tiny_dataset / "train.txt"),
                                    "--calibration-windows", "64", "--mobile", "--direction-span", "10"])
    assert done.exit_code == 0, done.output
    a = ort.InferenceSession(str(fp32), providers=["CPUExecutionProvider"])
    b = ort.InferenceSession(str(int8), providers=["CPUExecutionProvider"])
    meta = b.get_modelmeta().custom_metadata_map
    assert "uint8 activations" in meta["ronin.quantization"] and meta["ronin.architecture"] == "resnet"
    assert meta["ronin.direction_span_s"] == "10" and "ronin.direction_span_s" not in (
        a.get_modelmeta().custom_metadata_map)     # recorded only when asked
    assert any(n.op_type in ("QuantizeLinear", "QLinearConv") for n in __import__("onnx").load(str(int8)).graph.node)
    rng = np.random.default_rng(0)
    x = rng.normal(0, 1, (16, 6, 50)).astype(np.float32)
    x[:, 5] += 9.8
    ya, yb = a.run(None, {"imu": x})[0], b.run(None, {"imu": x})[0]
    assert np.abs(ya - yb).max() < 0.1 * (np.abs(ya).max() + 0.1)   # quantised, not broken
    mobile = ort.InferenceSession(str(tmp_path / "int8.ort"), providers=["CPUExecutionProvider"])
    np.testing.assert_allclose(mobile.run(None, {"imu": x})[0], yb, atol=1e-5)
    assert mobile.get_modelmeta().custom_metadata_map["ronin.direction_span_s"] == "10"
    assert (tmp_path / "int8.required_operators.config").exists()
    refused = CliRunner().invoke(cli, ["export", result.best_checkpoint, "-o", str(tmp_path / "x.onnx"), "--int8"])
    assert refused.exit_code != 0 and "--calibrate-on" in refused.output


def test_mixed_in_dataset_joins_training_only(tiny_dataset, tmp_path):
    other = tmp_path / "other"
    seq = simulate_walk(SimConfig(duration_s=20.0, rate_hz=50.0, seed=99, placements=("pocket",)))
    write_sequence(seq, str(other), "p0")
    (other / "train.txt").write_text("p0\n")
    lines: list[str] = []
    train(_tiny_config(tiny_dataset, tmp_path / "plain"), log=lines.append)
    plain = [ln for ln in lines if "train frames" in ln][0]
    lines.clear()
    train(_tiny_config(tiny_dataset, tmp_path / "mixed", "resnet", f'data.mix_root="{other}"',
                       f'data.mix_train_list="{other / "train.txt"}"'), log=lines.append)
    mixed = [ln for ln in lines if "train frames" in ln][0]
    assert "2 train / 1 val" in plain and "3 train / 1 val" in mixed
    frames = [int(s.split()[-3].replace(",", "")) for s in (plain, mixed)]
    assert frames[1] - frames[0] == seq.time_s.shape[0]  # the mixed-in walk's frames, nothing else
    # a missing list is refused before any data is read, with its path
    with pytest.raises(ConfigError, match="nope.txt: no such sequence list"):
        train(_tiny_config(tiny_dataset, tmp_path / "bad", "resnet", f'data.mix_root="{other}"',
                           f'data.mix_train_list="{other / "nope.txt"}"'), log=lambda *_: None)
    with pytest.raises(ConfigError, match="go together"):
        train(_tiny_config(tiny_dataset, tmp_path / "bad", "resnet", f'data.mix_root="{other}"'),
              log=lambda *_: None)


def test_bf16_precision_runs_the_forward_in_bfloat16_and_keeps_fp32_weights():
    from ronin_training.train import training_precision

    torch.manual_seed(0)
    model = RoninResNet(ModelConfig(base_channels=8, fc_units=16, window=50))
    model.eval()
    x = torch.randn(4, 6, 50)
    with training_precision("bf16"):
        low = model(x)
    with training_precision("fp32"):
        full = model(x)
    assert low.dtype == torch.bfloat16 and full.dtype == torch.float32
    assert all(p.dtype == torch.float32 for p in model.parameters())
    # bfloat16 keeps 8 bits of mantissa: the same outputs to about 1 %
    torch.testing.assert_close(low.float(), full, rtol=0.05, atol=0.02)
