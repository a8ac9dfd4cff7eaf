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


def test_predict_fuse_with_a_waypoint_csv(tmp_path):
    from ronin_cli.io.ronin_csv import write_imu_csv
    from ronin_cli.simulate import SimConfig, simulate_walk

    seq = simulate_walk(SimConfig(duration_s=240.0, rate_hz=100.0, seed=5))
    t = seq.time_s + 1000.0
    log = tmp_path / "walk.csv"
    write_imu_csv(str(log), t, seq.gyro_rad_s, seq.acc_m_s2, seq.game_rv_wxyz)
    idx = np.arange(0, t.shape[0], 3000)
    gt = seq.body_pos_m[:, :2]
    waypoints = tmp_path / "waypoints.csv"
    rows = np.column_stack([t[idx], gt[idx], np.full(idx.shape[0], 1.0)])
    np.savetxt(waypoints, rows, delimiter=",", header="time_s,x_m,y_m,sigma_m", comments="", fmt="%.4f")
    plain, fused = tmp_path / "plain.csv", tmp_path / "fused.csv"
    runner = CliRunner()
    a = runner.invoke(cli, ["predict", str(log), "-o", str(plain), "--no-heading", "-q"])
    b = runner.invoke(cli, ["predict", str(log), "-o", str(fused), "--no-heading", "--fuse", str(waypoints)])
    assert a.exit_code == 0 and b.exit_code == 0, a.output + b.output
    assert f"fused with {idx.shape[0]} fixes" in b.output
    x, y = np.loadtxt(plain, delimiter=",", skiprows=1), np.loadtxt(fused, delimiter=",", skiprows=1)
    truth = np.stack([np.interp(y[:, 0], t, gt[:, c]) for c in range(2)], 1)
    rot, shift = fit_rigid_2d(x[:, 1:3], truth)
    assert _rms(y[:, 1:3], truth) < 0.5 * _rms(x[:, 1:3] @ rot.T + shift, truth)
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
