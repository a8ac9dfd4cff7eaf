"""The losses that decide the speed a velocity network learns: optim.speed_balance (each label weighted
by its speed's smoothed inverse density) and optim.velocity_loss = "split"."""

from __future__ import annotations

import numpy as np
import pytest

from ronin_training.speed_balance import MAX_WEIGHT, fit_speed_balance

torch = pytest.importorskip("torch")


def _skewed_speeds(rng: np.random.Generator) -> np.ndarray:
    return np.concatenate([rng.normal(0.9, 0.08, 9000), rng.uniform(0.4, 1.8, 1000)]).clip(0.0, 3.0)


def test_rare_speeds_weigh_more_and_the_mean_weight_is_one():
    speeds = _skewed_speeds(np.random.default_rng(0))
    for alpha in (0.5, 1.0):
        balance = fit_speed_balance(speeds, alpha)
        w = balance.weights(speeds)
        assert w.mean() == pytest.approx(1.0, rel=1e-3)
        assert w.max() <= MAX_WEIGHT + 1e-6
        at = balance.weights(np.array([0.5, 0.9, 1.6]))
        assert at[1] < 1.0 < at[0] and at[1] < at[2]
    # the stronger power spreads the weights further
    assert fit_speed_balance(speeds, 1.0).weights(np.array([1.6]))[0] > fit_speed_balance(speeds, 0.5).weights(
        np.array([1.6]))[0]


def test_no_power_is_no_weighting_and_bad_input_is_refused():
    speeds = _skewed_speeds(np.random.default_rng(1))
    np.testing.assert_allclose(fit_speed_balance(speeds, 0.0).weights(speeds), 1.0, rtol=1e-6)
    for bad in (np.array([]), np.array([1.0, np.nan])):
        with pytest.raises(ValueError):
            fit_speed_balance(bad, 0.5)
    with pytest.raises(ValueError):
        fit_speed_balance(speeds, -1.0)


def test_a_balanced_even_sample_weighs_alike():
    speeds = np.random.default_rng(2).uniform(0.5, 1.5, 20000)
    w = fit_speed_balance(speeds, 1.0).weights(np.array([0.7, 1.0, 1.3]))
    np.testing.assert_allclose(w, 1.0, atol=0.1)


def test_the_weighted_loss_is_the_plain_one_without_weights_and_leans_on_rare_windows():
    from ronin_training.train import mean_velocity_error

    rng = np.random.default_rng(3)
    target = torch.from_numpy(rng.normal(0, 1, (64, 2)).astype(np.float32))
    pred = target + torch.from_numpy(rng.normal(0, 0.2, (64, 2)).astype(np.float32))
    plain = torch.nn.functional.mse_loss(pred, target)
    assert float(mean_velocity_error(pred, target, None)) == pytest.approx(float(plain), rel=1e-6)
    even = fit_speed_balance(np.random.default_rng(4).uniform(0, 4, 100000), 0.0)
    assert float(mean_velocity_error(pred, target, even)) == pytest.approx(float(plain), rel=1e-5)
    # an error on the one fast window counts for more once fast windows are rare in the labels
    speeds = target.norm(dim=1).numpy()
    fast = int(np.argmax(speeds))
    wrong = pred.clone()
    wrong[fast] += 1.0
    balance = fit_speed_balance(np.clip(speeds, 0, np.sort(speeds)[-2]), 1.0)
    assert float(mean_velocity_error(wrong, target, balance) - mean_velocity_error(pred, target, balance)) > \
        float(torch.nn.functional.mse_loss(wrong, target) - plain)


def test_balanced_sparse_intervals_weigh_by_their_mean_speed():
    from ronin_training.sparse import SparseTrace, integration_weights, interval_speed_m_s, sparse_loss_of_outputs

    k = 30
    weights = integration_weights(np.arange(0, 16.0, 0.01), np.linspace(0.5, 15.0, k), np.array([1.0, 6.0, 11.0]))
    disp = np.array([[2.5, 0.0], [8.0, 0.0]], np.float32)          # 0.5 then 1.6 m/s
    trace = SparseTrace("t", np.zeros((k, 6, 10), np.float32), np.zeros(k, np.float32), weights, disp,
                        np.array([5.0, 5.0], np.float32))
    np.testing.assert_allclose(interval_speed_m_s(trace), [0.5, 1.6], rtol=1e-6)
    out = torch.full((k, 2), 0.0)
    out[:, 0] = 1.0                                                   # 1 m/s throughout: both intervals off
    plain = float(sparse_loss_of_outputs(out, [trace], "length"))
    slow_rare = fit_speed_balance(np.concatenate([np.full(50, 0.5), np.full(950, 1.6)]), 1.0)
    fast_rare = fit_speed_balance(np.concatenate([np.full(950, 0.5), np.full(50, 1.6)]), 1.0)
    # the slow interval's error (0.25 (m/s)^2) is smaller than the fast one's (0.36)
    assert float(sparse_loss_of_outputs(out, [trace], "length", balance=slow_rare)) < plain < \
        float(sparse_loss_of_outputs(out, [trace], "length", balance=fast_rare))


def test_the_split_velocity_error_keeps_the_speed_where_the_direction_is_uncertain():
    from ronin_training.train import velocity_error

    angles = np.radians(np.linspace(-50, 50, 21))
    targets = torch.from_numpy(np.stack([np.cos(angles), np.sin(angles)], axis=1).astype(np.float32)) * 1.2

    def best_speed(kind):
        speeds = np.linspace(0.6, 1.6, 201)
        losses = [float(velocity_error(torch.tensor([[v, 0.0]]).expand(21, 2), targets, kind).mean())
                  for v in speeds]
        return speeds[int(np.argmin(losses))]

    assert best_speed("mse") < 1.05                                # 1.2 x the mean cosine: short
    assert best_speed("split") == pytest.approx(1.2, abs=0.006)
    # where the direction is right the two are the same error
    pred = targets * 0.7
    np.testing.assert_allclose(velocity_error(pred, targets, "split").numpy(),
                               velocity_error(pred, targets, "mse").numpy(), rtol=1e-5)
