"""IONet's polar displacement: targets, integration, the frame contract, the augmentation."""

import numpy as np
import pytest

from ronin_cli.core.polar import motion_heading_rad, polar_velocity
from ronin_cli.errors import ConfigError
from ronin_cli.inference.metadata import ModelMetadata


def _circle(rate_hz=100.0, seconds=60.0, speed=1.2, turn_rad_s=0.3):
    t = np.arange(0, seconds, 1 / rate_hz)
    psi = 0.4 + turn_rad_s * t
    v = speed * np.stack([np.cos(psi), np.sin(psi)], 1)
    return t, psi, v


def test_motion_heading_follows_the_walk_and_holds_when_still():
    t, psi, v = _circle()
    v[3000:3500] = 0.0  # five seconds standing
    heading = motion_heading_rad(v, 100.0)
    inside = slice(200, 2800)
    np.testing.assert_allclose(heading[inside], psi[inside], atol=0.02)  # unwrapped, past 2 pi
    assert heading[-1] > 2 * np.pi
    still = heading[3100:3400]
    assert np.ptp(still) < 1e-9                                   # held, not noise
    invalid = np.ones(t.shape[0], bool)
    invalid[:1000] = False
    held = motion_heading_rad(v, 100.0, invalid)
    assert np.ptp(held[:1000]) < 1e-9 and abs(np.angle(np.exp(1j * (held[0] - psi[1000])))) < 0.05  # back-filled


def test_polar_integration_rebuilds_the_circle_at_any_stride():
    rate = 100.0
    t, psi, v = _circle(rate)
    heading = motion_heading_rad(v, rate)
    window = 200
    paths = []
    for stride in (10, 200):
        starts = np.arange(0, t.shape[0] - window + 1, stride)
        cum = np.concatenate([[[0, 0]], np.cumsum(v, 0)])
        mean_v = (cum[starts + window] - cum[starts]) / window
        dl = np.linalg.norm(mean_v, axis=1) * window / rate
        dpsi = heading[starts + window - 1] - heading[starts]
        centre = 0.5 * (t[starts] + t[starts + window - 1])
        vel, h = polar_velocity(t, centre, dl, dpsi, window, rate, psi[0])
        assert np.abs(np.linalg.norm(vel, axis=1)[300:-300] - 1.2).max() < 0.02
        # the turn rate integrates to the heading; the smoothing's edges cost ~0.06 rad at each end
        assert np.abs(h - psi)[300:-300].max() < 0.07
        assert abs((h[-1] - h[0]) - (psi[-1] - psi[0])) < 0.13
        paths.append(np.cumsum(vel, 0) / rate)
    assert np.abs(paths[0] - paths[1]).max() < 0.5   # the stride does not change the path


def test_polar_contract_is_checked_in_metadata_and_config():
    base = dict(task="polar", architecture="ionet", sample_rate_hz=100.0, window=200, stride=10,
                frame="device", output_timing="window_mean", version="1", training_data="x")
    assert ModelMetadata.from_props(ModelMetadata(**base).to_props()).task == "polar"
    for change in ({"frame": "hacf"}, {"output_timing": "per_frame"}, {"task": "velocity"}):
        with pytest.raises(ValueError):
            ModelMetadata.from_props(ModelMetadata(**{**base, **change}).to_props())
    from ronin_training.config import load_config

    assert load_config(None, (), "ionet").model.frame == "device"
    with pytest.raises(ConfigError, match="does not fit"):
        load_config(None, ('model.frame="hacf"',), "ionet")
    with pytest.raises(ConfigError, match="does not fit"):
        load_config(None, ('model.frame="device"',), "resnet")
    with pytest.raises(ConfigError, match="frame must be one of"):
        load_config(None, ('model.frame="north"',), "resnet")


def test_mirror_device_is_a_reflection_of_the_walk():
    torch = pytest.importorskip("torch")
    from scipy.spatial.transform import Rotation

    from ronin_training.train import mirror_device

    # A device turning at w about its own axis, accelerating along a: reflect across the device's
    # y-z plane (M = diag(-1, 1, 1)); a vector maps by M, a pseudovector by det(M) M = -M.
    rng = np.random.default_rng(0)
    x = torch.from_numpy(rng.normal(size=(64, 6, 5)).astype(np.float32))
    y = torch.from_numpy(rng.normal(size=(64, 2)).astype(np.float32))
    xm, ym = mirror_device(x, y, torch.Generator().manual_seed(0))
    flipped = (ym[:, 1] != y[:, 1]).numpy()
    assert 10 < flipped.sum() < 54
    m = np.diag([-1.0, 1.0, 1.0])
    np.testing.assert_allclose(xm[flipped, 3:].numpy(), np.einsum("ij,bjt->bit", m, x[flipped, 3:].numpy()), atol=1e-6)
    np.testing.assert_allclose(xm[flipped, :3].numpy(), np.einsum("ij,bjt->bit", -m, x[flipped, :3].numpy()), atol=1e-6)
    np.testing.assert_allclose(ym[flipped, 0].numpy(), y[flipped, 0].numpy())
    np.testing.assert_allclose(ym[flipped, 1].numpy(), -y[flipped, 1].numpy())
    # the turn about the world vertical changes sign: check on a device lying at a random tilt
    rot = Rotation.random(random_state=1)
    up_device = rot.inv().apply([0, 0, 1.0])
    w = np.array([0.1, -0.3, 0.7])
    assert np.sign(w @ up_device) == -np.sign((-m @ w) @ (m @ up_device))
