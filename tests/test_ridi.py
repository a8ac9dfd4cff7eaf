"""RIDI: features, training on small simulated walks, the ONNX graph against its numpy reference."""

import numpy as np
import pytest

pytest.importorskip("sklearn")
pytest.importorskip("onnx")

from ronin_cli.simulate import SimConfig, simulate_walk, write_sequence  # noqa: E402
from ronin_training.config import load_config  # noqa: E402
from ronin_training.ridi import RidiParameters, placement_of, train_ridi, window_features  # noqa: E402


def test_placements_from_oxiod_names():
    assert placement_of("test_multi-attachments_handbag") == "handbag"
    assert placement_of("pocket_data1_seq5") == "pocket"
    assert placement_of("trolley_data2_seq3") == "trolley"
    assert placement_of("running_data1_seq6") == "running"
    for name in ("large_scale_floor1_seq2", "multi_users_user2_seq4", "handheld_data1_seq2"):
        assert placement_of(name) == "handheld"


def test_features_are_samples_means_and_covariance():
    rng = np.random.default_rng(0)
    x = rng.normal(size=(3, 6, 40))
    x[:, 5] += 9.80665
    f = window_features(x, 10)
    assert f.shape == (3, 6 * 4 + 6 + 21)
    np.testing.assert_allclose(f[:, 0], x[:, 0, 0])
    np.testing.assert_allclose(f[:, 24:30], x.mean(axis=2) - [0, 0, 0, 0, 0, 9.80665], atol=1e-12)
    np.testing.assert_allclose(f[1, 30], np.var(x[1, 0]))                      # cov[0, 0]
    np.testing.assert_allclose(f[1, 31], np.mean((x[1, 0] - x[1, 0].mean()) * (x[1, 1] - x[1, 1].mean())))


@pytest.fixture(scope="module")
def ridi_run(tmp_path_factory):
    root = tmp_path_factory.mktemp("ridi")
    names = {"handheld_a": ("reading",), "pocket_b": ("pocket",), "handheld_c": ("reading",),
             "pocket_d": ("pocket",)}
    for i, (name, placements) in enumerate(names.items()):
        seq = simulate_walk(SimConfig(duration_s=40.0, rate_hz=50.0, seed=40 + i, placements=placements))
        write_sequence(seq, str(root), name)
    (root / "train.txt").write_text("handheld_a\npocket_b\nhandheld_c\n")
    (root / "val.txt").write_text("pocket_d\n")
    config = load_config(None, (f'data.root="{root}"', f'data.train_list="{root / "train.txt"}"',
                                f'data.val_list="{root / "val.txt"}"', "data.rate_hz=50.0",
                                f'data.cache_dir="{root / "cache"}"', f'run.out_dir="{root / "run"}"',
                                "model.window=50", "model.ridi_subsample=5", "model.ridi_rff=64",
                                "data.train_stride=5", "data.val_stride=10",
                                "data.max_tilt_residual_deg=180.0"), "ridi")
    return root, train_ridi(config, log=lambda *_: None)


def test_train_export_and_evaluate(ridi_run, tmp_path):
    from click.testing import CliRunner

    from ronin_cli.cli import cli
    from ronin_export.ridi_onnx import export_ridi

    root, path = ridi_run
    params = RidiParameters.load(path)
    assert params.placements == ("handheld", "pocket")
    assert set(params.report["validation_mse_by_C"]) == {"0.01", "0.1", "1.0", "10.0"}
    onnx_path = tmp_path / "ridi.onnx"
    report = export_ridi(path, str(onnx_path))
    assert report.max_abs_diff <= 1e-3
    info = CliRunner().invoke(cli, ["info", str(onnx_path)])
    assert "ronin.architecture: ridi" in info.output and "ronin.placements: handheld,pocket" in info.output
    result = CliRunner().invoke(cli, ["evaluate", "--gt", str(root / "pocket_d"), "--model", str(onnx_path)])
    assert result.exit_code == 0, result.output
    assert "ronin-ridi" in result.output


def test_onnx_graph_matches_the_reference_on_its_own_training_windows(ridi_run):
    import onnxruntime as ort

    from ronin_export.ridi_onnx import build_graph

    _, path = ridi_run
    params = RidiParameters.load(path)
    session = ort.InferenceSession(build_graph(params).SerializeToString(), providers=["CPUExecutionProvider"])
    rng = np.random.default_rng(3)
    x = rng.normal(0, 2, (32, 6, params.window)).astype(np.float32)
    x[:, 5] += 9.8
    want_v, want_p = params.predict(x)
    got_v, got_p = session.run(None, {"imu": x})
    assert (got_p == want_p).mean() > 0.9
    same = got_p == want_p
    np.testing.assert_allclose(got_v[same], want_v[same], atol=1e-3)
