import numpy as np
import pytest

from ronin_cli.errors import RoninError
from ronin_cli.inference.model import load_model
from ronin_cli.inference.runner import predict_per_frame, run_windows, window_starts
from tests.conftest import make_onnx_model


def _features(n=600, seed=0):
    rng = np.random.default_rng(seed)
    return rng.normal(size=(n, 6)).astype(np.float32)


def test_metadata_is_read(tmp_path):
    model = load_model(make_onnx_model(tmp_path / "m.onnx", window=50, stride=7))
    assert model.info.window == 50 and model.info.stride == 7
    assert model.info.output_timing == "window_mean"
    assert model.info.metadata["ronin.training_data"] == "none (test)"


def test_window_mean_model_runs_exactly(tmp_path):
    model = load_model(make_onnx_model(tmp_path / "m.onnx", window=50))
    feats = _features()
    starts = window_starts(feats.shape[0], 50, 5)
    out = run_windows(model, feats, starts, batch_size=7)  # batches that do not divide evenly
    expected = np.stack([feats[s:s + 50, 3:5].mean(axis=0) for s in starts])
    np.testing.assert_allclose(out, expected, atol=1e-6)


def test_outputs_placed_at_window_centres(tmp_path):
    model = load_model(make_onnx_model(tmp_path / "m.onnx", window=50))
    n = 400
    t = np.arange(n) / 100.0
    feats = np.zeros((n, 6), dtype=np.float32)
    feats[:, 3] = t  # a ramp: the window mean equals the value at the window centre
    v = predict_per_frame(model, t, feats, stride=5)
    inside = slice(25, n - 25)
    np.testing.assert_allclose(v[inside, 0], t[inside], atol=1e-5)
    assert v[0, 0] == pytest.approx(t[:50].mean(), abs=1e-5)  # held before the first centre


def test_per_frame_model_stitches_every_frame(tmp_path):
    model = load_model(make_onnx_model(tmp_path / "p.onnx", kind="per_frame_acc", window=40, stride=10))
    for n in (40, 41, 133, 400):
        feats = _features(n)
        t = np.arange(n) / 100.0
        for stride in (1, 10, 13, 40):
            v = predict_per_frame(model, t, feats, stride=stride, batch_size=4)
            np.testing.assert_allclose(v, feats[:, 3:5], atol=1e-6, err_msg=f"n={n} stride={stride}")


def test_log_shorter_than_window(tmp_path):
    model = load_model(make_onnx_model(tmp_path / "m.onnx", window=50))
    with pytest.raises(RoninError, match="shorter than one model window"):
        predict_per_frame(model, np.arange(30) / 100.0, _features(30))
    fixed = load_model(make_onnx_model(tmp_path / "f.onnx", kind="per_frame_acc", window=50))
    with pytest.raises(RoninError, match="shorter than one model window"):
        predict_per_frame(fixed, np.arange(30) / 100.0, _features(30))


def test_per_frame_model_with_a_dynamic_time_axis_runs_a_short_log_whole(tmp_path):
    model = load_model(make_onnx_model(tmp_path / "d.onnx", kind="per_frame_acc", window=50, dynamic_time=True))
    assert model.info.dynamic_length
    feats = _features(30)
    np.testing.assert_allclose(predict_per_frame(model, np.arange(30) / 100.0, feats), feats[:, 3:5], atol=1e-6)


@pytest.mark.parametrize("drop", ["window", "frame", "training_data"])
def test_not_a_ronin_model(tmp_path, drop):
    path = make_onnx_model(tmp_path / "bad.onnx", drop_keys=(drop,))
    with pytest.raises(RoninError, match=f"not a ronin model: metadata lacks ronin.{drop}"):
        load_model(path)


def test_garbage_file_is_not_a_model(tmp_path):
    path = tmp_path / "junk.onnx"
    path.write_bytes(b"this is not protobuf at all" * 10)
    with pytest.raises(RoninError, match="not a ronin model"):
        load_model(str(path))


def test_model_metadata_round_trips_and_validates():
    from ronin_cli.inference.metadata import ModelMetadata

    meta = ModelMetadata(task="velocity", architecture="resnet", sample_rate_hz=100.0, window=200, stride=10,
                         frame="device_heading", output_timing="window_mean", version="1", training_data="x",
                         parameters=42, orientation="auto", extra=(("quantization", "none"),))
    props = meta.to_props()
    assert props["ronin.window"] == "200" and props["ronin.frame"] == "device_heading"
    assert ModelMetadata.from_props(props) == meta
    for key, value, fragment in (("ronin.window", "0", "window"), ("ronin.task", "speed", "task"),
                                 ("ronin.sample_rate_hz", "inf", "sample_rate_hz")):
        with pytest.raises(ValueError, match=fragment):
            ModelMetadata.from_props({**props, key: value})


@pytest.mark.parametrize("frames", [1000, 1037])
def test_per_frame_outputs_stitch_the_same_whatever_the_batch(frames):
    """The per-frame stitch runs batch by batch (bounded memory): one window a batch gives the
    same result as every window in one, with and without a final window flush with the end."""
    from ronin_cli.inference.model import load_model
    from ronin_cli.inference.runner import predict_per_frame
    from ronin_cli.shipped import shipped_model_path

    path = shipped_model_path("tcn")
    if path is None:
        pytest.skip("no TCN shipped")
    model = load_model(path, threads=1)
    rng = np.random.default_rng(3)
    t = np.arange(frames) / 100.0
    features = rng.normal(0, 1, (frames, 6)).astype(np.float32)
    features[:, 5] += 9.8
    quat = np.tile([1.0, 0.0, 0.0, 0.0], (frames, 1))
    whole = predict_per_frame(model, t, features, batch_size=4096, quat_wxyz=quat)
    one = predict_per_frame(model, t, features, batch_size=1, quat_wxyz=quat)
    np.testing.assert_allclose(one, whole, atol=1e-6)   # batch sizes may block the GEMMs differently
    assert np.isfinite(whole).all()
