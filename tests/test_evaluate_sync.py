"""``ronin evaluate --sync-gt``: a ground truth that lags its IMU is found, reported and re-paired."""

import os

import h5py
import pytest

from ronin_cli.evaluate import evaluate_log_path
from ronin_cli.predict import PredictConfig
from ronin_cli.simulate import SimConfig, simulate_walk, write_sequence

LAG_S = 3.0


@pytest.fixture(scope="module")
def lagging_sequence(tmp_path_factory):
    seq = simulate_walk(SimConfig(duration_s=120.0, rate_hz=100.0, seed=11, placements=("reading",)))
    out = tmp_path_factory.mktemp("lag")
    _, _, h5, _ = write_sequence(seq, str(out), "walk")
    k = int(LAG_S * 100)
    with h5py.File(h5, "r+") as f:
        for key in ("pose/tango_pos", "pose/tango_ori"):
            values = f[key][()]
            values[k:] = values[:-k].copy()   # every ground-truth row LAG_S late
            values[:k] = values[k]
            f[key][...] = values
    return os.path.dirname(h5)


def test_lag_is_reported_then_removed(lagging_sequence):
    config = PredictConfig(method="pdr", heading="off")
    plain, _ = evaluate_log_path(lagging_sequence, config, "full")   # one fit over the walk: the lag alone differs
    assert plain.gt_lag_s == pytest.approx(LAG_S, abs=0.05)
    assert not plain.gt_lag_removed
    assert any("--sync-gt" in n for n in plain.notes)
    synced, _ = evaluate_log_path(lagging_sequence, config, "full", sync_gt=True)
    assert synced.gt_lag_removed
    assert synced.metrics.ate_m < plain.metrics.ate_m
    assert synced.row()["gt_lag_s"] == pytest.approx(LAG_S, abs=0.05)


def test_waypoints_seconds_apart_are_never_re_paired(lagging_sequence):
    """Waypoints 5 s apart do not resolve the turns: no lag is measured, reported or removed, while
    the same walk's dense ground truth shows its lag."""
    from dataclasses import replace

    from ronin_cli.evaluate import evaluate_log, measure_gt_lag
    from ronin_cli.io import read_log
    from ronin_cli.predict import predict

    log = read_log(lagging_sequence)
    config = PredictConfig(method="pdr", heading="off")
    traj = predict(log, config)
    dense = log.ground_truth
    assert dense is not None
    offset = measure_gt_lag(traj, log.t0_s, dense)
    assert offset is not None and offset.lag_s == pytest.approx(LAG_S, abs=0.05)
    every = 500   # one fix per 5 s at 100 Hz
    waypoints = replace(dense, time_s=dense.time_s[::every], pos_m=dense.pos_m[::every], quat_wxyz=None,
                        heading_rad=None)
    assert measure_gt_lag(traj, log.t0_s, waypoints) is None
    scored, _ = evaluate_log(replace(log, ground_truth=waypoints), "walk", config, "first5m", sync_gt=True)
    assert scored.gt_lag_s is None and not scored.gt_lag_removed
    assert not any("lag" in note for note in scored.notes)
