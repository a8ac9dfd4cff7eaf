import numpy as np
import pytest

from ronin_cli.core.align import align_trajectory, fit_rigid_2d, segment_end
from ronin_cli.core.metrics import ate, heading_errors, position_metrics, rte


def _walk(duration_s=120.0, rate=10.0):
    t = np.arange(int(duration_s * rate) + 1) / rate
    xy = np.stack([np.cos(t / 10) * 8 + 0.5 * t, np.sin(t / 7) * 5], axis=1)
    return t, xy


def test_ate_known_offset():
    t, gt = _walk()
    pred = gt + np.array([3.0, 4.0])
    a, a_dist = ate(pred, gt)
    assert a == pytest.approx(np.sqrt((9 + 16) / 2))
    assert a_dist == pytest.approx(5.0)
    # A constant offset does not change any displacement: RTE is zero.
    r, r_dist = rte(t, pred, gt)
    assert r == pytest.approx(0.0, abs=1e-12) and r_dist == pytest.approx(0.0, abs=1e-12)


def test_rte_constant_drift_over_every_minute():
    t, gt = _walk(duration_s=180.0)
    pred = gt + np.stack([0.01 * t, np.zeros_like(t)], axis=1)  # 1 cm/s drift in x
    r, r_dist = rte(t, pred, gt)
    assert r_dist == pytest.approx(0.6, rel=1e-6)
    assert r == pytest.approx(0.6 / np.sqrt(2), rel=1e-6)


def test_rte_short_sequence_scales_end_point_error():
    t, gt = _walk(duration_s=30.0)
    pred = gt.copy()
    pred[-1] += np.array([1.0, 0.0])  # 1 m end-point error after 30 s
    r, r_dist = rte(t, pred, gt)
    assert r_dist == pytest.approx(2.0)           # doubled to one minute
    assert r == pytest.approx(2.0 / np.sqrt(2))


def test_known_rotation_is_fitted():
    rng = np.random.default_rng(0)
    src = rng.normal(size=(50, 2))
    angle = np.radians(37.0)
    rot = np.array([[np.cos(angle), -np.sin(angle)], [np.sin(angle), np.cos(angle)]])
    dst = src @ rot.T + np.array([2.0, -1.0])
    fitted, trans = fit_rigid_2d(src, dst)
    np.testing.assert_allclose(fitted, rot, atol=1e-12)
    np.testing.assert_allclose(trans, [2.0, -1.0], atol=1e-12)


@pytest.mark.parametrize("mode", ["first5", "first5m", "full"])
def test_rotated_shifted_copy_scores_zero(mode):
    t, gt = _walk()
    angle = np.radians(-120.0)
    rot = np.array([[np.cos(angle), -np.sin(angle)], [np.sin(angle), np.cos(angle)]])
    pred = gt @ rot.T + np.array([10.0, 20.0])
    aligned, info = align_trajectory(t, pred, gt, mode)
    m = position_metrics(t, aligned, gt)
    assert m.ate_m < 1e-9 and m.rte_m < 1e-9
    assert info.rotation_deg == pytest.approx(120.0)


def test_alignment_none_only_moves_the_start():
    t, gt = _walk()
    pred = gt + 5.0
    aligned, info = align_trajectory(t, pred, gt, "none")
    np.testing.assert_allclose(aligned, gt)
    assert info.mode == "none"


def test_first5m_segment_needs_five_metres():
    t = np.arange(0, 60, 0.1)
    xy = np.stack([0.2 * t, np.zeros_like(t)], axis=1)  # 0.2 m/s: 5 m after 25 s
    end = segment_end(t, xy, "first5m")
    assert t[end - 1] == pytest.approx(25.0, abs=0.15)
    assert t[segment_end(t, xy, "first5") - 1] == pytest.approx(5.0)


def test_heading_errors():
    gt = np.zeros(4)
    pred = np.radians([10.0, -10.0, 30.0, -30.0])
    mse, mae = heading_errors(pred, gt)
    assert mae == pytest.approx(20.0)
    expected = np.mean((np.sin(pred)) ** 2 + (np.cos(pred) - 1) ** 2) / 2
    assert mse == pytest.approx(expected)
    # wrap-around: 359 deg vs 1 deg is 2 deg apart
    assert heading_errors(np.radians([359.0]), np.radians([1.0]))[1] == pytest.approx(2.0)


def test_error_decomposition_tells_speed_from_direction():
    import importlib.util
    import os

    from ronin_cli.imulog import GroundTruth

    path = os.path.join(os.path.dirname(os.path.dirname(os.path.abspath(__file__))), "benchmarks",
                        "error_decomposition.py")
    spec = importlib.util.spec_from_file_location("error_decomposition", path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    t = np.arange(0.0, 120.0, 0.1)
    truth = np.stack([np.cumsum(np.cos(0.05 * t)) * 0.1, np.cumsum(np.sin(0.05 * t)) * 0.1], axis=1)  # 1 m/s arc
    gt = GroundTruth(time_s=t, pos_m=np.concatenate([truth, np.zeros((t.size, 1))], axis=1))
    half_speed = module.decompose(t, truth * 0.5, 0.0, gt, "first5m", "slow")
    assert half_speed["path_ratio"] == pytest.approx(0.5, abs=1e-6)
    assert half_speed["ate_m"] > 5 and half_speed["model_speed_true_direction_ate_m"] > 5
    assert half_speed["true_speed_model_direction_ate_m"] < 0.05
    steps = np.diff(truth, axis=0)  # the right speed along a direction that drifts by up to 0.8 rad
    drift = np.linspace(0.0, 0.8, steps.shape[0])
    steps = np.stack([steps[:, 0] * np.cos(drift) - steps[:, 1] * np.sin(drift),
                      steps[:, 0] * np.sin(drift) + steps[:, 1] * np.cos(drift)], axis=1)
    wobbly = np.concatenate([truth[:1], truth[:1] + np.cumsum(steps, axis=0)])
    drifting = module.decompose(t, wobbly, 0.0, gt, "first5m", "drift")
    assert drifting["path_ratio"] == pytest.approx(1.0, abs=1e-6)
    assert drifting["ate_m"] > 5 and drifting["true_speed_model_direction_ate_m"] > 5
    assert drifting["model_speed_true_direction_ate_m"] < 0.05
