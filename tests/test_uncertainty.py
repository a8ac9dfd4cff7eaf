"""Learned velocity covariance: the head grafted into the ONNX file, the runtime's sigmas, and the
calibration figures (coverage, NEES)."""

import math

import numpy as np
import pytest
from click.testing import CliRunner

from ronin_cli.cli import cli
from ronin_cli.core.uncertainty import position_covariance, uncertainty_metrics
from ronin_cli.inference.metadata import PREFIX, ModelMetadata


def _hidden_layer_model(path, window=50, units=8, seed=0):
    """A tiny velocity model ending as the ResNet does: hidden Gemm + Relu, then the velocity Gemm."""
    import onnx
    from onnx import TensorProto, helper, numpy_helper

    rng = np.random.default_rng(seed)
    w_h = rng.normal(0, 0.05, (units, 6 * window)).astype(np.float32)
    w_o = rng.normal(0, 0.3, (2, units)).astype(np.float32)
    nodes = [helper.make_node("Flatten", ["imu"], ["flat"]),
             helper.make_node("Gemm", ["flat", "w_h", "b_h"], ["hidden_pre"], transB=1),
             helper.make_node("Relu", ["hidden_pre"], ["hidden"]),
             helper.make_node("Gemm", ["hidden", "w_o", "b_o"], ["velocity"], transB=1)]
    inits = [numpy_helper.from_array(w_h, "w_h"), numpy_helper.from_array(np.full(units, 0.1, np.float32), "b_h"),
             numpy_helper.from_array(w_o, "w_o"), numpy_helper.from_array(np.zeros(2, np.float32), "b_o")]
    graph = helper.make_graph(nodes, "hidden", [helper.make_tensor_value_info("imu", TensorProto.FLOAT,
                                                                               ["batch", 6, window])],
                              [helper.make_tensor_value_info("velocity", TensorProto.FLOAT, ["batch", 2])],
                              initializer=inits)
    model = helper.make_model(graph, opset_imports=[helper.make_opsetid("", 17)])
    props = ModelMetadata(task="velocity", architecture="test-hidden", sample_rate_hz=100.0, window=window,
                          stride=5, frame="hacf", output_timing="window_mean", version="0",
                          training_data="none (test)").to_props()
    for key, value in props.items():
        model.metadata_props.add(key=key, value=value)
    onnx.save(model, str(path))
    return str(path)


def _head(units_in=8, units=4, seed=1):
    from ronin_export.covariance_head import CovarianceHead

    rng = np.random.default_rng(seed)
    return CovarianceHead(w1=rng.normal(0, 0.5, (units, units_in)), b1=rng.normal(0, 0.1, units),
                          w2=rng.normal(0, 0.5, (2, units)), b2=np.array([-3.0, -2.0]))


def test_a_grafted_head_leaves_the_velocity_bits_and_adds_its_log_variance(tmp_path):
    import onnxruntime as ort

    from ronin_cli.inference.model import load_model
    from ronin_export.covariance_head import graft_covariance_head, with_hidden_output
    from ronin_training.covariance import head_log_var

    plain = _hidden_layer_model(tmp_path / "plain.onnx")
    head = _head()
    withcov = str(tmp_path / "cov.onnx")
    graft_covariance_head(plain, head, withcov, note="test head")
    x = np.random.default_rng(2).normal(0, 1, (7, 6, 50)).astype(np.float32)
    a = ort.InferenceSession(plain, providers=["CPUExecutionProvider"]).run(None, {"imu": x})[0]
    b, log_var = ort.InferenceSession(withcov, providers=["CPUExecutionProvider"]).run(None, {"imu": x})
    assert np.array_equal(a, b)
    serialized, name = with_hidden_output(plain)
    hidden = ort.InferenceSession(serialized, providers=["CPUExecutionProvider"]).run([name], {"imu": x})[0]
    assert np.allclose(log_var, head_log_var(head, hidden), atol=1e-5)
    info = load_model(withcov).info
    assert info.covariance_name == "velocity_log_var" and load_model(plain).info.covariance_name is None
    graft_covariance_head(withcov, head, withcov)   # refitted in place: one head, not two
    assert len([o for o in __import__("onnx").load(withcov).graph.output]) == 2


def test_the_covariance_key_is_checked():
    props = ModelMetadata(task="velocity", architecture="x", sample_rate_hz=100.0, window=10, stride=5,
                          frame="hacf", output_timing="window_mean", version="0", training_data="t").to_props()
    assert ModelMetadata.from_props({**props, PREFIX + "covariance": "log_var"}).covariance == "log_var"
    with pytest.raises(ValueError, match="covariance 'full'"):
        ModelMetadata.from_props({**props, PREFIX + "covariance": "full"})
    with pytest.raises(ValueError, match="window-mean velocity models only"):
        ModelMetadata.from_props({**props, PREFIX + "covariance": "log_var", PREFIX + "output_timing": "per_frame"})


def test_a_heading_frame_covariance_turns_with_its_velocity():
    from ronin_cli.inference.runner import _world_covariance

    log_var = np.log(np.array([[4.0, 1.0], [0.25, 9.0]]))
    yaw = np.array([0.3, -2.0])
    cov = _world_covariance(log_var, yaw)
    for k in range(2):
        r = np.array([[math.cos(yaw[k]), -math.sin(yaw[k])], [math.sin(yaw[k]), math.cos(yaw[k])]])
        assert np.allclose(cov[k], r @ np.diag(np.exp(log_var[k])) @ r.T)


def test_predict_writes_sigmas_that_grow_with_time(tmp_path, sim_files):
    from ronin_export.covariance_head import graft_covariance_head

    model = str(tmp_path / "cov.onnx")
    graft_covariance_head(_hidden_layer_model(tmp_path / "plain.onnx"), _head(), model)
    out = tmp_path / "traj.csv"
    result = CliRunner().invoke(cli, ["predict", sim_files["csv"], "-o", str(out), "--model", model,
                                      "--orientation", "device", "--no-heading"])
    assert result.exit_code == 0, result.output
    assert "uncertainty: the model's learned velocity covariance" in result.output
    header = out.read_text().splitlines()[0].split(",")
    assert header[-6:] == ["sigma_vx_m_s", "sigma_vy_m_s", "sigma_x_m", "sigma_y_m", "corr_vx_vy", "corr_x_y"]
    rows = np.loadtxt(out, delimiter=",", skiprows=1)
    assert (rows[:, 5:7] > 0).all() and rows[0, 7] == 0.0
    assert (np.abs(rows[:, 9:11]) <= 1.0).all() and np.abs(rows[:, 9]).max() > 0.01
    assert np.all(np.diff(rows[:, 7]) >= 0) and rows[-1, 7] > rows[len(rows) // 4, 7]
    plain = tmp_path / "plain_traj.csv"
    CliRunner().invoke(cli, ["predict", sim_files["csv"], "-o", str(plain), "--model", str(tmp_path / "plain.onnx"),
                             "--orientation", "device", "--no-heading", "-q"])
    assert np.array_equal(np.loadtxt(plain, delimiter=",", skiprows=1), rows[:, :5])   # the mean is untouched


def test_position_variance_adds_the_velocity_variance_times_its_correlation_time():
    t = np.arange(0, 10.01, 0.01)
    cov = np.zeros((t.shape[0], 2, 2))
    cov[:, 0, 0], cov[:, 1, 1] = 0.04, 0.01
    p = position_covariance(t, cov, correlation_s=2.0)
    assert p[-1, 0, 0] == pytest.approx(0.04 * 2.0 * 10.0) and p[-1, 1, 1] == pytest.approx(0.01 * 2.0 * 10.0)


def _circle_walk():
    """A 10-minute walk round a 50-m circle at 0.1 s: times, positions, the window (2 s) and the
    true window velocities."""
    t = np.arange(0, 600, 0.1)
    gt = np.stack([np.cos(0.01 * t) * 50, np.sin(0.01 * t) * 50], axis=1)
    window = 2.0
    v_true = np.stack([np.interp(t + 1, t, gt[:, c]) - np.interp(t - 1, t, gt[:, c]) for c in range(2)], 1) / window
    return t, gt, window, v_true


def test_calibration_figures_are_ideal_for_errors_drawn_from_the_predicted_gaussian():
    rng = np.random.default_rng(3)
    t, gt, window, v_true = _circle_walk()
    sigma_v = np.full((t.shape[0], 2), 0.1)
    v = v_true + rng.normal(0, 0.1, v_true.shape)
    sigma_xy = np.repeat(0.2 * np.sqrt(t)[:, None], 2, axis=1)   # zero at the start, as a walk's
    xy = gt + rng.normal(0, 1.0, gt.shape) * sigma_xy
    m = uncertainty_metrics(t, v, sigma_v, xy, sigma_xy, t, gt, 0.0, window)
    assert m is not None
    assert m.v_inside_1_sigma == pytest.approx(0.393, abs=0.03) and m.v_inside_2_sigma == pytest.approx(0.865, abs=0.03)
    assert m.position_nees == pytest.approx(2.0, rel=0.1)
    assert m.v_nll == pytest.approx(2 * np.log(0.1) + 1.0, abs=0.05)   # sum log sigma + E[z^2] / 2
    overconfident = uncertainty_metrics(t, v, sigma_v / 3, xy, sigma_xy / 3, t, gt, 0.0, window)
    assert overconfident is not None and overconfident.v_inside_1_sigma < 0.15 and overconfident.position_nees > 10
    wide = uncertainty_metrics(t, v, sigma_v * 3, xy, sigma_xy * 3, t, gt, 0.0, window)
    assert wide is not None and wide.v_inside_2_sigma > 0.99
    assert min(overconfident.v_nll, wide.v_nll) > m.v_nll + 0.5   # the proper score: neither too narrow nor too wide


def test_a_fitted_head_follows_the_residuals_spread():
    pytest.importorskip("torch")
    from ronin_training.covariance import coverage, fit_head, head_log_var

    rng = np.random.default_rng(4)
    hidden = rng.uniform(0, 1, (4000, 6)).astype(np.float32)
    sigma = 0.02 + 0.3 * hidden[:, :1]                        # the spread grows with the first feature
    residual = rng.normal(0, 1, (4000, 2)) * sigma
    head = fit_head(hidden[:3000], residual[:3000], epochs=400)
    log_var = head_log_var(head, hidden[3000:])
    one, two = coverage(log_var, residual[3000:])
    assert one == pytest.approx(0.393, abs=0.05) and two == pytest.approx(0.865, abs=0.05)
    predicted = np.exp(0.5 * log_var[:, 0])
    assert np.corrcoef(predicted, sigma[3000:, 0])[0, 1] > 0.9


@pytest.mark.parametrize("span_s", [0.0, 3.0])   # without and with the direction fusion holding rows back
def test_stream_and_chunked_give_the_sigmas_predict_gives(tmp_path, sim_files, span_s):
    import ronin_cli.chunked as chunked_module
    from ronin_cli.io import read_log
    from ronin_cli.predict import PredictConfig, predict
    from ronin_cli.streaming import StreamingPredictor
    from ronin_export.covariance_head import graft_covariance_head

    model = str(tmp_path / "cov.onnx")
    graft_covariance_head(_hidden_layer_model(tmp_path / "plain.onnx"), _head(), model)
    log = read_log(sim_files["csv"])
    traj = predict(log, PredictConfig(method="model", model=model, orientation="device", heading="off", threads=1,
                                      direction_span_s=span_s))
    stream = StreamingPredictor(model, orientation="device", direction_span_s=span_s)
    t = log.t0_s + log.time_s
    parts = [stream.push(t[i:i + 37], log.gyro_rad_s[i:i + 37], log.acc_m_s2[i:i + 37], log.quat_wxyz[i:i + 37])
             for i in range(0, t.shape[0], 37)] + [stream.finish()]
    parts = [p for p in parts if len(p)]
    sigma_v = np.concatenate([p.sigma_v_m_s for p in parts])
    sigma_xy = np.concatenate([p.sigma_xy_m for p in parts])
    corr = np.concatenate([p.corr_m for p in parts])
    assert sigma_v.shape == traj.sigma_v_m_s.shape
    assert np.abs(sigma_v - traj.sigma_v_m_s).max() < 1e-9 and np.abs(sigma_xy - traj.sigma_xy_m).max() < 1e-9
    assert np.abs(corr[:, 0] - traj.corr_v).max() < 1e-9 and np.abs(corr[:, 1] - traj.corr_xy).max() < 1e-9
    out = tmp_path / "chunked.csv"
    chunked_module.predict_csv_chunked(sim_files["csv"], str(out), model, "device", chunk_rows=500,
                                       direction_span_s=span_s)
    assert out.read_text().splitlines()[0].endswith("sigma_vx_m_s,sigma_vy_m_s,sigma_x_m,sigma_y_m,corr_vx_vy,corr_x_y")
    rows = np.loadtxt(out, delimiter=",", skiprows=1)
    assert np.abs(rows[:, 5:7] - traj.sigma_v_m_s).max() <= 2e-6
    assert np.abs(rows[:, 7:9] - traj.sigma_xy_m).max() <= 2e-6
    assert np.abs(rows[:, 9] - traj.corr_v).max() <= 2e-6 and np.abs(rows[:, 10] - traj.corr_xy).max() <= 2e-6


def test_stream_without_sigmas_writes_the_same_rows_less_their_columns(sim_files):
    from click.testing import CliRunner

    from ronin_cli.cli import cli

    runner = CliRunner()
    with_sigmas = runner.invoke(cli, ["stream", sim_files["csv"], "--orientation", "device"])
    without = runner.invoke(cli, ["stream", sim_files["csv"], "--orientation", "device", "--no-sigmas"])
    assert with_sigmas.exit_code == 0 and without.exit_code == 0, with_sigmas.output + without.output
    a, b = with_sigmas.stdout.splitlines(), without.stdout.splitlines()
    assert a[0].endswith("sigma_x_m,sigma_y_m,corr_vx_vy,corr_x_y") and b[0] == "time_s,x_m,y_m,vx_m_s,vy_m_s"
    assert len(a) == len(b) and all(x.split(",")[:5] == y.split(",") for x, y in zip(a[1:], b[1:]))


def test_the_heading_drift_streams_as_it_sums_whole():
    from ronin_cli.core.uncertainty import HeadingDrift, heading_covariances

    rng = np.random.default_rng(4)
    t = np.arange(0.0, 120.0, 0.01)
    v = np.stack([np.cos(t / 15), np.sin(t / 25)], 1) + rng.normal(0, 0.1, (t.shape[0], 2))
    xy = np.cumsum(v * 0.01, axis=0)
    whole_v, whole_xy = heading_covariances(t, xy, v)
    drift, parts, i = HeadingDrift(), [], 0
    for k in rng.integers(1, 700, 100):
        parts.append(drift.add_covariances(t[i:i + k], xy[i:i + k], v[i:i + k]))
        i += k
    parts.append(drift.add_covariances(t[i:], xy[i:], v[i:]))
    assert np.allclose(np.concatenate([p[0] for p in parts]), whole_v, rtol=1e-12, atol=0)
    assert np.allclose(np.concatenate([p[1] for p in parts]), whole_xy, rtol=1e-9, atol=1e-12)
    # a straight walk at 1 m/s: the random walk's share grows as q t^3 / 3 sideways, none along it
    line_t = np.arange(0.0, 100.0, 0.01)
    line = np.stack([line_t, np.zeros_like(line_t)], 1)
    ahead = np.tile([1.0, 0.0], (line_t.shape[0], 1))
    _, pos = heading_covariances(line_t, line, ahead, sigma0_rad=0.0, walk_rad2_per_s=1e-3, rate_sd_rad_s=0.0)
    assert pos[-1, 0, 0] == pytest.approx(0.0, abs=1e-9)
    assert pos[-1, 1, 1] == pytest.approx(1e-3 * 100.0 ** 3 / 3, rel=1e-3)
    # ... and a constant drift rate b: sideways b t^2 / 2, variance rate_sd^2 t^4 / 4; the velocity's (rate_sd t)^2
    vel, pos = heading_covariances(line_t, line, ahead, sigma0_rad=0.0, walk_rad2_per_s=0.0, rate_sd_rad_s=0.01)
    assert pos[-1, 0, 0] == pytest.approx(0.0, abs=1e-9)
    assert pos[-1, 1, 1] == pytest.approx(1e-4 * 100.0 ** 4 / 4, rel=1e-3)
    assert vel[-1, 1, 1] == pytest.approx((0.01 * line_t[-1]) ** 2, rel=1e-9) and vel[-1, 0, 0] == 0.0


def test_an_evaluated_walk_keeps_its_sigmas_for_the_report(sim_files, tmp_path):
    from ronin_cli.evaluate import evaluate_log_path
    from ronin_cli.predict import PredictConfig

    result, traj = evaluate_log_path(sim_files["hdf5_dir"], PredictConfig(method="model", heading="off"), "first5m")
    assert traj.sigma_xy_m is not None
    sigma = result.track_sigma_xy_m
    assert sigma is not None and sigma.shape == result.aligned_track_m.shape and np.all(sigma[-1] > sigma[1])
    corr = result.track_corr_xy
    assert corr is not None and corr.shape == sigma.shape[:1] and np.all(np.abs(corr) <= 1.0)
    pdr, _ = evaluate_log_path(sim_files["hdf5_dir"], PredictConfig(method="pdr", heading="off"), "first5m")
    assert pdr.track_sigma_xy_m is None
    pytest.importorskip("matplotlib")
    from ronin_cli.report import plot_sequence

    plot_sequence(str(tmp_path / "walk.png"), result)
    assert (tmp_path / "walk.png").stat().st_size > 0


def test_the_heading_drifts_covariance_matches_monte_carlo():
    from ronin_cli.core.uncertainty import heading_covariances

    dt = 0.05
    t = np.arange(0.0, 60.0, dt)
    v = np.stack([np.cos(t / 9), np.sin(t / 7)], 1)          # a curving walk: all of the cross terms matter
    xy = np.cumsum(v * dt, axis=0)
    q, rate_sd, sigma0 = 2e-3, np.radians(0.2), np.radians(3.0)
    vel, pos = heading_covariances(t, xy, v, sigma0_rad=sigma0, walk_rad2_per_s=q, rate_sd_rad_s=rate_sd)
    assert np.allclose(np.einsum("nij,nj->ni", vel, v), 0.0, atol=1e-12)   # a heading error moves v across only
    # Monte Carlo: the same walk turned by a heading error sigma0 + random walk + steady drift
    rng = np.random.default_rng(11)
    runs = 4000
    d = (rng.normal(0, sigma0, (runs, 1)) + np.cumsum(rng.normal(0, np.sqrt(q * dt), (runs, t.shape[0])), axis=1)
         + rng.normal(0, rate_sd, (runs, 1)) * t)
    err_v = d[:, :, None] * np.stack([-v[:, 1], v[:, 0]], 1)[None]         # d J v, small-angle
    err_p = np.cumsum(err_v * dt, axis=1)
    for k in (400, t.shape[0] - 1):
        assert np.allclose(np.cov(err_p[:, k].T), pos[k], rtol=0.12, atol=0.02 * np.abs(pos[k]).max())
        assert np.allclose(np.cov(err_v[:, k].T), vel[k], rtol=0.12, atol=0.02 * np.abs(vel[k]).max())


def test_coverage_is_measured_in_the_whole_ellipse_not_its_axes():
    from ronin_cli.core.uncertainty import sigmas_and_correlation

    rng = np.random.default_rng(5)
    t, gt, window, v_true = _circle_walk()
    # errors mostly along one tilted line (a heading error's), a little across it
    along = np.array([np.cos(0.6), np.sin(0.6)])
    cov = 0.04 * np.outer(along, along) + 0.0004 * np.eye(2)
    v = v_true + rng.multivariate_normal([0.0, 0.0], cov, t.shape[0])
    sigma, corr = sigmas_and_correlation(np.repeat(cov[None], t.shape[0], axis=0))
    sigma_xy = np.repeat(0.2 * np.sqrt(t)[:, None], 2, axis=1)
    xy = gt + rng.normal(0, 1.0, gt.shape) * sigma_xy
    whole = uncertainty_metrics(t, v, sigma, xy, sigma_xy, t, gt, 0.0, window, corr_v=corr,
                                corr_xy=np.zeros(t.shape[0]))
    axes = uncertainty_metrics(t, v, sigma, xy, sigma_xy, t, gt, 0.0, window)
    assert whole is not None and axes is not None
    assert whole.v_inside_1_sigma == pytest.approx(0.393, abs=0.03)
    assert whole.v_inside_2_sigma == pytest.approx(0.865, abs=0.03)
    assert axes.v_inside_1_sigma > 0.48                     # the axis-aligned box reads a calibrated line as too wide
    assert whole.v_nll < axes.v_nll


def test_ellipse_axes_are_the_covariances_eigenvectors():
    from ronin_cli.core.uncertainty import ellipse_axes, sigmas_and_correlation

    turn = 0.7
    r = np.array([[np.cos(turn), -np.sin(turn)], [np.sin(turn), np.cos(turn)]])
    cov = r @ np.diag([9.0, 1.0]) @ r.T
    sigma, corr = sigmas_and_correlation(cov[None])
    major, minor, angle = ellipse_axes(sigma, corr)
    assert major[0] == pytest.approx(3.0) and minor[0] == pytest.approx(1.0) and angle[0] == pytest.approx(turn)
