"""Fusing a drifting trajectory with absolute fixes: filter, smoother, the fix readers, --fuse."""

import math

import numpy as np
import pytest
from click.testing import CliRunner

from ronin_cli.cli import cli
from ronin_cli.core.align import fit_rigid_2d
from ronin_cli.core.fusion import ACCURACY_TO_SIGMA, Fixes, fuse


@pytest.fixture(scope="module")
def drifting():
    """A simulated walk's truth, and a "network" trajectory of it: 15 % short, turned 40 deg and
    drifting 1 deg a minute, with errors correlated over 2 s."""
    from ronin_cli.simulate import SimConfig, simulate_walk

    seq = simulate_walk(SimConfig(duration_s=480.0, rate_hz=50.0, seed=7))
    t, gt = seq.time_s, seq.body_pos_m[:, :2]
    v_true = np.gradient(gt, t, axis=0)
    rng = np.random.default_rng(0)
    k = 50
    smooth = np.stack([np.convolve(v_true[:, c], np.ones(k) / k, mode="same") for c in range(2)], 1)
    theta = math.radians(40.0) + math.radians(1.0) * t / 60.0
    noise = np.stack([np.convolve(rng.normal(0, 1.0, t.shape[0]), np.ones(100) / 10.0, mode="same") * 0.1
                      for _ in range(2)], 1)
    turned = np.stack([np.cos(theta) * smooth[:, 0] - np.sin(theta) * smooth[:, 1],
                       np.sin(theta) * smooth[:, 0] + np.cos(theta) * smooth[:, 1]], 1)
    v = 0.85 * turned + noise
    xy = np.cumsum(v * np.diff(t, prepend=t[0])[:, None], axis=0)
    return t, gt, xy, v


def _rms(a, b):
    return float(np.sqrt(np.mean(np.sum((a - b) ** 2, axis=1))))


@pytest.mark.parametrize("every_s", [30.0, 60.0])
def test_fused_error_is_below_both_inputs_and_its_sigma_is_honest(drifting, every_s):
    t, gt, xy, v = drifting
    rng = np.random.default_rng(1)
    idx = np.arange(0, t.shape[0], int(every_s * 50))
    fixes = Fixes(t[idx], gt[idx] + rng.normal(0, 3.0, (idx.shape[0], 2)), np.full(idx.shape[0], 3.0))
    smoothed = fuse(t, xy, v, fixes, sigma_v_m_s=np.full_like(v, 0.1))
    filtered = fuse(t, xy, v, fixes, sigma_v_m_s=np.full_like(v, 0.1), smooth=False)
    rot, shift = fit_rigid_2d(xy, gt)                      # the trajectory at its best rigid fit
    dead_reckoned = _rms(xy @ rot.T + shift, gt)
    between = _rms(np.stack([np.interp(t, fixes.time_s, fixes.xy_m[:, c]) for c in range(2)], 1), gt)
    assert _rms(smoothed.xy_m, gt) < 0.5 * dead_reckoned and _rms(smoothed.xy_m, gt) < between
    assert _rms(smoothed.xy_m, gt) < _rms(filtered.xy_m, gt) < dead_reckoned
    nees = np.mean(np.sum(((smoothed.xy_m - gt) / smoothed.sigma_xy_m) ** 2, axis=1))
    assert 0.4 < nees < 5.0                                   # ideal 2: within a factor ~2 in sigma
    assert smoothed.speed_scale[-1] == pytest.approx(1 / 0.85, abs=0.12)
    assert smoothed.used == idx.shape[0] and smoothed.rejected == 0


def test_an_outlying_fix_is_rejected(drifting):
    t, gt, xy, v = drifting
    idx = np.arange(0, t.shape[0], 1500)
    fix_xy = gt[idx].copy()
    fix_xy[5] += [200.0, 0.0]
    fused = fuse(t, xy, v, Fixes(t[idx], fix_xy, np.full(idx.shape[0], 2.0)))
    assert fused.rejected == 1 and fused.used == idx.shape[0] - 1
    assert _rms(fused.xy_m, gt) < 5.0


def _walk_with_waypoints(tmp_path, duration_s: float, t_offset_s: float, every: int):
    """A simulated walk written as a ronin CSV on a clock starting at ``t_offset_s``, and a waypoint
    CSV of its truth every ``every`` frames (1 m sigma): (seq, times, log path, waypoint path, idx)."""
    from ronin_cli.io.ronin_csv import write_imu_csv
    from ronin_cli.simulate import SimConfig, simulate_walk

    seq = simulate_walk(SimConfig(duration_s=duration_s, rate_hz=100.0, seed=5))
    t = seq.time_s + t_offset_s
    log = tmp_path / "walk.csv"
    write_imu_csv(str(log), t, seq.gyro_rad_s, seq.acc_m_s2, seq.game_rv_wxyz)
    idx = np.arange(0, t.shape[0], every)
    waypoints = tmp_path / "waypoints.csv"
    rows = np.column_stack([t[idx], seq.body_pos_m[idx, :2], np.full(idx.shape[0], 1.0)])
    np.savetxt(waypoints, rows, delimiter=",", header="time_s,x_m,y_m,sigma_m", comments="", fmt="%.6f")
    return seq, t, log, waypoints, idx


def test_predict_fuse_with_a_waypoint_csv(tmp_path):
    seq, t, log, waypoints, idx = _walk_with_waypoints(tmp_path, 240.0, 1000.0, 3000)
    gt = seq.body_pos_m[:, :2]
    plain, fused = tmp_path / "plain.csv", tmp_path / "fused.csv"
    runner = CliRunner()
    a = runner.invoke(cli, ["predict", str(log), "-o", str(plain), "--no-heading", "-q"])
    b = runner.invoke(cli, ["predict", str(log), "-o", str(fused), "--no-heading", "--fuse", str(waypoints)])
    assert a.exit_code == 0 and b.exit_code == 0, a.output + b.output
    assert f"fused with {idx.shape[0]} fixes" in b.output
    x, y = np.loadtxt(plain, delimiter=",", skiprows=1), np.loadtxt(fused, delimiter=",", skiprows=1)
    truth = np.stack([np.interp(y[:, 0], t, gt[:, c]) for c in range(2)], 1)
    rot, shift = fit_rigid_2d(x[:, 1:3], truth)
    # the fusion beats each of its inputs alone: the network's path at its best rigid fit to the
    # truth, and the fixes joined by straight lines (on this walk 4.7 and 4.6 m; fused 2.5 m)
    fixes = np.loadtxt(waypoints, delimiter=",", skiprows=1)
    joined = np.stack([np.interp(y[:, 0], fixes[:, 0], fixes[:, 1 + c]) for c in range(2)], 1)
    alone = min(_rms(x[:, 1:3] @ rot.T + shift, truth), _rms(joined, truth))
    assert _rms(y[:, 1:3], truth) < 0.6 * alone
    header = fused.read_text().splitlines()[0].split(",")
    assert header[-2:] == ["sigma_x_m", "sigma_y_m"]
    bad = runner.invoke(cli, ["predict", str(log), "-o", str(tmp_path / "c.csv"), "--chunked",
                              "--fuse", str(waypoints)])
    assert bad.exit_code != 0 and "--fuse" in bad.output


def test_gps_fixes_take_their_sigma_from_the_reported_accuracy():
    from ronin_cli.io.gps import fixes_to_ground_truth

    t = np.arange(5.0)
    lat, lon = 51.75 + 1e-5 * t, -1.25 + 1e-5 * t
    _, gt = fixes_to_ground_truth("x", t, lat, lon, np.array([3.0, 4.5, 6.0, 3.0, 3.0]), 50.0)
    assert gt.sigma_m is not None and np.allclose(gt.sigma_m, np.array([3.0, 4.5, 6.0, 3.0, 3.0]) * ACCURACY_TO_SIGMA)
    assert ACCURACY_TO_SIGMA == pytest.approx(1 / 1.5096, rel=1e-3)


def test_a_waypoint_csv_is_checked(tmp_path):
    from ronin_cli.errors import RoninError
    from ronin_cli.io.fixes import read_fixes

    path = tmp_path / "w.csv"
    path.write_text("time_s,x_m,y_m,sigma_m\n1,0,0,1\n2,1,0,-1\n")
    with pytest.raises(RoninError, match="sigma_m is not positive"):
        read_fixes(str(path), "log.csv")
    path.write_text("time_s,x_m,y_m,sigma_m\n2,1,0,2\n1,0,0,1\n")
    fixes = read_fixes(str(path), "log.csv")
    assert fixes.time_s.tolist() == [1.0, 2.0] and fixes.sigma_m.tolist() == [1.0, 2.0]


def _push_in(fusion, t, xy, v, sizes, sigma_v=None):
    out, i = [], 0
    for k in sizes:
        s = slice(i, min(i + int(k), t.shape[0]))
        if s.start >= t.shape[0]:
            break
        out.append(fusion.push(t[s], xy[s], v[s], np.ones(s.stop - s.start, bool),
                               None if sigma_v is None else sigma_v[s]))
        i = s.stop
    if i < t.shape[0]:
        out.append(fusion.push(t[i:], xy[i:], v[i:], np.ones(t.shape[0] - i, bool),
                               None if sigma_v is None else sigma_v[i:]))
    out.append(fusion.finish())
    return [np.concatenate([o[c] for o in out]) for c in range(6)]


@pytest.mark.parametrize("end_s", [300.0, 300.04, 300.06, 300.1])
def test_the_streaming_filter_is_the_whole_log_filter_however_the_stream_is_cut(end_s):
    from ronin_cli.core.fusion import StreamingFusion

    rng = np.random.default_rng(1)
    t = 1000.0 + np.arange(0.0, end_s, 0.01)
    v = np.stack([np.cos((t - 1000) / 20), np.sin((t - 1000) / 30)], 1) * 1.1 + rng.normal(0, 0.05, (t.shape[0], 2))
    xy = np.cumsum(v * 0.01, axis=0)
    sigma_v = np.abs(rng.normal(0.1, 0.03, v.shape))
    f_t = 1000.0 + np.arange(-5.0, end_s + 20.0, 15.0)   # fixes before the start and after the end too
    f_xy = (np.stack([np.interp(f_t, t, xy[:, c]) for c in range(2)], 1) @ np.array([[0.8, -0.6], [0.6, 0.8]])
            + rng.normal(0, 1.0, (f_t.shape[0], 2)))
    f_xy[5] += 50.0                                        # an outlier
    fixes = Fixes(f_t, f_xy, np.full(f_t.shape[0], 1.0))
    whole = fuse(t, xy, v, fixes, sigma_v, smooth=False)
    for sizes in ([t.shape[0]], [1] * t.shape[0], rng.integers(1, 300, 500)):
        ft, fxy, fv, _, fsv, fsxy = _push_in(StreamingFusion(fixes), t, xy, v, sizes, sigma_v)
        assert np.array_equal(ft, t)
        assert np.array_equal(fxy, whole.xy_m) and np.array_equal(fv, whole.v_m_s)
        assert np.array_equal(fsxy, whole.sigma_xy_m) and np.allclose(fsv, sigma_v, rtol=1e-12)


def test_the_streaming_filter_waits_for_the_fixes_that_set_its_turn():
    from ronin_cli.core.fusion import StreamingFusion

    t = np.arange(0.0, 60.0, 0.1)
    xy = np.stack([t, np.zeros_like(t)], 1)            # 1 m/s east, in its own world
    v = np.tile([1.0, 0.0], (t.shape[0], 1))
    fixes = Fixes(np.array([2.0, 20.0, 40.0]), np.array([[0.0, 2.0], [0.0, 20.0], [0.0, 40.0]]), np.full(3, 0.5))
    fusion = StreamingFusion(fixes)
    early = fusion.push(t[:150], xy[:150], v[:150], np.ones(150, bool))
    assert early[0].shape[0] == 0 and not fusion.started        # the second fix (18 m on) is at 20 s
    later = fusion.push(t[150:250], xy[150:250], v[150:250], np.ones(100, bool))
    assert fusion.started and later[0].shape[0] == 249            # all held frames, but the newest
    rest = fusion.finish()
    out = np.concatenate([later[1], rest[1]])
    assert np.abs(out[-1] - [0.0, 24.9]).max() < 0.5               # turned north, on the fixes
    with pytest.raises(Exception, match="no fix falls"):
        lone = StreamingFusion(Fixes(np.array([100.0]), np.zeros((1, 2)), np.ones(1)))
        lone.push(t, xy, v, np.ones(t.shape[0], bool))
        lone.finish()


def test_stream_fuse_is_the_whole_log_forward_filter_of_its_rows(tmp_path):
    seq, t, log, waypoints, idx = _walk_with_waypoints(tmp_path, 90.0, 50.0, 1500)
    runner = CliRunner()
    plain = runner.invoke(cli, ["stream", str(log), "--every-frame"])
    fused = runner.invoke(cli, ["stream", str(log), "--every-frame", "--fuse", str(waypoints)])
    assert plain.exit_code == 0 and fused.exit_code == 0, plain.output + fused.output
    assert f"fused with {idx.shape[0]} fixes" in fused.stderr
    a = np.loadtxt(plain.stdout.splitlines()[1:], delimiter=",")
    b = np.loadtxt(fused.stdout.splitlines()[1:], delimiter=",")
    assert fused.stdout.splitlines()[0].endswith("sigma_x_m,sigma_y_m") and a.shape[0] == b.shape[0]
    from ronin_cli.core.fusion import FusionConfig
    from ronin_cli.core.uncertainty import heading_covariances
    from ronin_cli.io.fixes import read_fixes

    # the filter takes the network's own sigmas: the written ones less the heading's drift
    drift_v = heading_covariances(a[:, 0], a[:, 1:3], a[:, 3:5])[0]
    sigma_v = np.sqrt(np.maximum(a[:, 5:7] ** 2 - np.stack([drift_v[:, 0, 0], drift_v[:, 1, 1]], axis=1), 0.0))
    whole = fuse(a[:, 0], a[:, 1:3], a[:, 3:5], read_fixes(str(waypoints), str(waypoints)), sigma_v,
                 FusionConfig(correlation_s=2.0), smooth=False)
    assert np.abs(b[:, 1:3] - whole.xy_m).max() < 1e-4            # the CSV's six decimals
    truth = np.stack([np.interp(b[:, 0], t, seq.body_pos_m[:, c]) for c in range(2)], 1)
    rot, shift = fit_rigid_2d(a[:, 1:3], truth)
    assert _rms(b[:, 1:3], truth) < _rms(a[:, 1:3] @ rot.T + shift, truth)


def test_the_streaming_filter_starts_from_the_fixes_so_far_after_its_longest_wait():
    from ronin_cli.core.fusion import StreamingFusion

    t = np.arange(0.0, 400.0, 0.1)
    xy = np.stack([0.05 * t, np.zeros_like(t)], 1)          # 0.05 m/s: the fixes never span 10 m soon
    v = np.tile([0.05, 0.0], (t.shape[0], 1))
    fixes = Fixes(np.array([5.0, 60.0, 300.0]), np.array([[0.0, 0.25], [0.0, 3.0], [0.0, 15.0]]), np.full(3, 0.2))
    fusion = StreamingFusion(fixes, max_wait_s=120.0)
    before = fusion.push(t[:1200], xy[:1200], v[:1200], np.ones(1200, bool))
    assert before[0].shape[0] == 0 and not fusion.started          # 115 s after the first fix: still waiting
    after = fusion.push(t[1200:1300], xy[1200:1300], v[1200:1300], np.ones(100, bool))
    assert fusion.started and after[0].shape[0] == 1299             # started from the two fixes it has
    assert np.abs(after[1][600] - [0.0, 3.0]).max() < 1.0           # turned north onto them
