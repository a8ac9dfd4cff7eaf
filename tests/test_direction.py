"""Walking direction from the device heading plus the network's low-passed offset."""

from dataclasses import replace

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from ronin_cli.core.direction import box_mean, centred_device_heading_rad, fuse_direction
from ronin_cli.errors import RoninError


def _turning_phone(n, rate=100.0, seed=0):
    """A phone tilted 30 deg whose yaw turns 90 deg over the walk and wobbles at the step rate."""
    t = np.arange(n) / rate
    yaw = np.radians(90.0) * t / t[-1] + np.radians(5.0) * np.sin(2 * np.pi * 1.8 * t)
    rot = Rotation.from_euler("zx", np.column_stack([yaw, np.full(n, np.radians(30.0))]))
    return t, yaw, rot.as_quat(scalar_first=True)


def test_box_mean_is_a_centred_mean_shortened_at_the_ends():
    x = np.arange(10, dtype=float)
    out = box_mean(x, 3)
    np.testing.assert_allclose(out[1:-1], x[1:-1])
    assert out[0] == 0.5 and out[-1] == 8.5
    np.testing.assert_allclose(box_mean(x, 1), x)


def test_centred_heading_follows_the_yaw():
    _, yaw, quat = _turning_phone(3000)
    heading = centred_device_heading_rad(quat, 200)
    # the 2 s mean removes the wobble (it is a whole number of steps long only roughly)
    err = np.angle(np.exp(1j * (heading - np.radians(90.0) * np.arange(3000) / 2999)))
    assert np.abs(err[200:-200]).max() < np.radians(1.5)


def test_fusion_keeps_the_speed_and_removes_the_network_direction_noise():
    n, rate = 6000, 100.0
    t, yaw, quat = _turning_phone(n, rate)
    rng = np.random.default_rng(1)
    offset = np.radians(40.0)   # the phone points 40 deg off the walk (a pocket, a turned grip)
    true_dir = centred_device_heading_rad(quat, 200) + offset
    # the network: the right speed, its direction off by noise of 15 deg RMS correlated over 0.3 s
    noise = np.convolve(rng.normal(0, 1, n), np.ones(30) / np.sqrt(30), "same") * np.radians(15.0)
    speed = 1.2 + 0.2 * np.sin(t)
    net = speed[:, None] * np.column_stack([np.cos(true_dir + noise), np.sin(true_dir + noise)])
    fused = fuse_direction(net, quat, rate, 10.0, 200)
    np.testing.assert_allclose(np.linalg.norm(fused, axis=1), speed, rtol=1e-9)
    err_net = np.angle(np.exp(1j * (np.arctan2(net[:, 1], net[:, 0]) - true_dir)))
    err_fused = np.angle(np.exp(1j * (np.arctan2(fused[:, 1], fused[:, 0]) - true_dir)))
    assert np.sqrt(np.mean(err_fused ** 2)) < 0.4 * np.sqrt(np.mean(err_net ** 2))
    # the turn survives: the fused direction turns with the device heading
    fused_dir = np.unwrap(np.arctan2(fused[:, 1], fused[:, 0]))
    turn, true_turn = (fused_dir[5000:5500].mean() - fused_dir[500:1000].mean(),
                       np.unwrap(true_dir)[5000:5500].mean() - np.unwrap(true_dir)[500:1000].mean())
    assert true_turn > np.radians(60) and abs(turn - true_turn) < np.radians(4)


def test_span_zero_and_standing_still_are_safe():
    _, _, quat = _turning_phone(1000)
    net = np.random.default_rng(2).normal(0, 1, (1000, 2))
    np.testing.assert_array_equal(fuse_direction(net, quat, 100.0, 0.0, 200), net)
    still = np.zeros((1000, 2))
    out = fuse_direction(still, quat, 100.0, 5.0, 200)
    assert np.isfinite(out).all() and not out.any()
    assert fuse_direction(np.zeros((0, 2)), quat[:0], 100.0, 5.0, 200).shape == (0, 2)


def test_predict_fuses_only_when_asked_and_says_so(tmp_path, sim_files):
    from ronin_cli.io import read_log
    from ronin_cli.predict import PredictConfig, predict
    from tests.conftest import make_onnx_model

    # answers (1, 0) in its own frame: it walks along each window's device heading, offset 0
    path = make_onnx_model(tmp_path / "c.onnx", kind="constant_x", window=50,
                           meta_overrides={"frame": "device_heading"})
    log = read_log(sim_files["csv"])
    base = PredictConfig(model=str(path), heading="off", orientation="device")
    own = predict(log, replace(base, direction_span_s=0.0))
    fused = predict(log, replace(base, direction_span_s=5.0))
    assert not any("walking direction" in n for n in own.notes)
    assert any("averaged over 5 s" in n for n in fused.notes)
    np.testing.assert_allclose(np.linalg.norm(fused.v_m_s, axis=1), np.linalg.norm(own.v_m_s, axis=1), atol=1e-6)
    diff = np.angle(np.exp(1j * (np.arctan2(fused.v_m_s[:, 1], fused.v_m_s[:, 0])
                                 - np.arctan2(own.v_m_s[:, 1], own.v_m_s[:, 0]))))
    assert np.median(np.abs(diff)) < np.radians(5)


def test_the_model_recommends_its_span_and_the_flag_overrides_it(tmp_path, sim_files):
    from ronin_cli.errors import ModelError
    from ronin_cli.inference.model import load_model
    from ronin_cli.io import read_log
    from ronin_cli.predict import PredictConfig, predict
    from ronin_export.direction_span import set_direction_span
    from tests.conftest import make_onnx_model

    path = make_onnx_model(tmp_path / "c.onnx", kind="constant_x", window=50,
                           meta_overrides={"frame": "device_heading"})
    assert load_model(path).info.direction_span_s == 0.0        # no key: the network's own direction
    set_direction_span(path, 7.5)
    assert load_model(path).info.direction_span_s == 7.5
    log = read_log(sim_files["csv"])
    config = PredictConfig(model=path, heading="off", orientation="device")
    assert any("averaged over 7.5 s" in n for n in predict(log, config).notes)
    assert not any("walking direction" in n for n in predict(log, replace(config, direction_span_s=0.0)).notes)
    assert any("averaged over 3 s" in n for n in predict(log, replace(config, direction_span_s=3.0)).notes)
    # a bad value in a file is a one-line model error naming it
    bad = make_onnx_model(tmp_path / "b.onnx", meta_overrides={"direction_span_s": "-1"})
    with pytest.raises(ModelError, match="direction_span_s"):
        load_model(bad)
    with pytest.raises(RoninError, match="direction_span_s"):
        set_direction_span(path, float("nan"))


@pytest.mark.parametrize("n, frame", [(3000, "device_heading"), (700, "device_heading_flip"), (150, "device_heading")])
def test_streamed_fusion_is_the_whole_log_fusion(n, frame):
    from ronin_cli.core.direction import StreamingDirection
    from ronin_cli.core.input_frames import heading_terms

    _, _, quat = _turning_phone(n, seed=3)
    rng = np.random.default_rng(4)
    net = rng.normal(0, 1, (n, 2)) + np.array([1.0, 0.5])
    whole = fuse_direction(net, quat, 100.0, 4.0, 200, frame)
    terms = heading_terms(quat) if frame == "device_heading_flip" else heading_terms(quat)[:, :1]
    v = net[:, 0] + 1j * net[:, 1]
    stream = StreamingDirection(400, 200, frame)
    out, i, j = [], 0, 0
    while i < n or j < n:      # phasors arrive ahead of the velocities, in uneven pieces
        k = int(rng.integers(1, 90))
        stream.add_phasors(terms[i:i + k])
        i = min(n, i + k)
        if i > 50 or i == n:
            m = int(rng.integers(1, 90))
            top = min(j + m, i)
            times, fused, _, _ = stream.add_velocity(np.arange(j, top) / 100.0, v[j:top], np.zeros(top - j, bool))
            out.append(fused)
            j = top
    out.append(stream.finish(n)[1])
    streamed = np.concatenate(out)
    assert streamed.shape == (n,)
    np.testing.assert_allclose(np.column_stack([streamed.real, streamed.imag]), whole, atol=1e-9)
