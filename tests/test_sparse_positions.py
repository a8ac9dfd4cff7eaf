"""Training on sparse positions: the displacement between waypoint times is the runtime's own
integral of the window velocities, the map's yaw is fitted away, and a run mixes the loss in."""

from __future__ import annotations

import os

import numpy as np
import pytest

torch = pytest.importorskip("torch")

from ronin_cli.core.integrate import integrate_velocity  # noqa: E402
from ronin_cli.io import read_log  # noqa: E402
from ronin_cli.io.indoor_location import write_indoor_location  # noqa: E402
from ronin_cli.simulate import SimConfig, simulate_walk, write_sequence  # noqa: E402
from ronin_training.sparse import (  # noqa: E402
    SparseTrace,
    crop,
    fitted_yaw,
    integration_weights,
    prepare_trace,
    sparse_loss,
)


def test_integration_weights_are_the_runtimes_interpolation_and_trapezoids():
    rng = np.random.default_rng(0)
    t = np.arange(0, 20.0, 0.01)
    centres = np.arange(1.0, 19.0, 0.5)
    v = rng.normal(size=(centres.shape[0], 2))
    per_frame = np.stack([np.interp(t, centres, v[:, c]) for c in range(2)], axis=1)
    xy = integrate_velocity(t, per_frame)
    marks = np.array([2.3, 7.9, 13.1, 18.4])
    want = np.diff(np.stack([np.interp(marks, t, xy[:, c]) for c in range(2)], axis=1), axis=0)
    got = integration_weights(t, centres, marks) @ v
    np.testing.assert_allclose(got, want, atol=1e-4)


def test_the_fitted_yaw_turns_predictions_onto_the_map():
    d = torch.tensor([[3.0, 0.5], [1.0, 4.0], [-2.0, 1.0]])
    angle = 0.7
    c, s = np.cos(angle), np.sin(angle)
    true = torch.stack([c * d[:, 0] - s * d[:, 1], s * d[:, 0] + c * d[:, 1]], dim=1)
    assert float(fitted_yaw(d, true)) == pytest.approx(angle, abs=1e-6)


class _Constant(torch.nn.Module):
    """A 'network' whose output is the velocity it is told, whatever the window."""

    def __init__(self, v):
        super().__init__()
        self.v = torch.nn.Parameter(torch.tensor(v, dtype=torch.float32))

    def forward(self, x):
        return self.v.expand(x.shape[0], 2)


def test_loss_is_zero_for_the_true_walk_in_any_map_yaw_and_learns_the_speed():
    k = 40
    weights = integration_weights(np.arange(0, 21.0, 0.01), np.linspace(0.5, 20.0, k), np.array([1.0, 6.0, 11.0]))
    v = np.array([1.2, 0.0])
    true = (weights @ np.tile(v, (k, 1))).astype(np.float32)          # walking east at 1.2 m/s
    turned = true @ np.array([[0.0, 1.0], [-1.0, 0.0]], dtype=np.float32)   # the map is 90 deg off
    trace = SparseTrace("t", np.zeros((k, 6, 10), np.float32), np.zeros(k, np.float32), weights,
                        turned, np.array([5.0, 5.0], np.float32))
    assert float(sparse_loss(_Constant([1.2, 0.0]), [trace]).detach()) == pytest.approx(0.0, abs=1e-8)
    slow = _Constant([0.6, 0.0])
    loss = sparse_loss(slow, [trace])
    assert float(loss.detach()) == pytest.approx(0.36, rel=1e-3)                 # (1.2 - 0.6)^2 per interval
    loss.backward()
    assert slow.v.grad[0] < 0                                            # the gradient says: faster
    part = crop(trace, 1, 1)
    assert part.dur_s.shape == (1,) and part.windows.shape[0] <= k


def test_the_length_loss_keeps_the_speed_where_the_directions_scatter():
    k = 60
    weights = integration_weights(np.arange(0, 31.0, 0.01), np.linspace(0.5, 30.0, k),
                                  np.array([1.0, 6.0, 11.0, 16.0, 21.0]))
    east = (weights @ np.tile([1.2, 0.0], (k, 1))).astype(np.float32)
    angles = np.radians([0.0, 60.0, -60.0, 0.0])                     # each interval's heading error
    c, s = np.cos(angles), np.sin(angles)
    scattered = np.stack([c * east[:, 0] - s * east[:, 1], s * east[:, 0] + c * east[:, 1]], axis=1)
    trace = SparseTrace("t", np.zeros((k, 6, 10), np.float32), np.zeros(k, np.float32), weights,
                        scattered.astype(np.float32), np.full(4, 5.0, np.float32))

    def best_speed(kind):
        speeds = np.linspace(0.6, 1.6, 101)
        losses = [float(sparse_loss(_Constant([v, 0.0]), [trace], kind).detach()) for v in speeds]
        return speeds[int(np.argmin(losses))]

    assert best_speed("length") == pytest.approx(1.2, abs=0.011)
    assert best_speed("displacement") < 1.05                     # 1.2 x the mean cosine, 0.75: too slow
    assert best_speed("displacement") < best_speed("both") < best_speed("length")
    assert best_speed("split") == pytest.approx(1.2, abs=0.011)    # the direction's term leaves the speed be


def test_the_loss_of_outputs_is_the_loss_of_the_network():
    from ronin_training.sparse import sparse_loss_of_outputs, sparse_windows

    rng = np.random.default_rng(3)
    k = 30
    weights = integration_weights(np.arange(0, 16.0, 0.01), np.linspace(0.5, 15.0, k), np.array([1.0, 6.0, 11.0]))
    traces = [SparseTrace(f"t{i}", rng.normal(size=(k, 6, 10)).astype(np.float32),
                          rng.uniform(-3, 3, k).astype(np.float32), weights,
                          rng.normal(size=(2, 2)).astype(np.float32) * 4, np.array([5.0, 5.0], np.float32))
              for i in range(2)]
    net = torch.nn.Sequential(torch.nn.Flatten(), torch.nn.Linear(60, 2))
    for kind in ("displacement", "length", "both", "split"):
        whole = sparse_loss(net, traces, kind, 25.0)
        parts = sparse_loss_of_outputs(net(sparse_windows(traces)), traces, kind, 25.0)
        assert float(whole.detach()) == pytest.approx(float(parts.detach()), rel=1e-6)


def test_a_bounded_yaw_makes_a_backward_walk_pay():
    k = 40
    weights = integration_weights(np.arange(0, 21.0, 0.01), np.linspace(0.5, 20.0, k), np.array([1.0, 6.0, 11.0]))
    east = (weights @ np.tile([1.2, 0.0], (k, 1))).astype(np.float32)
    trace = SparseTrace("t", np.zeros((k, 6, 10), np.float32), np.zeros(k, np.float32), weights, east,
                        np.array([5.0, 5.0], np.float32))
    backward = _Constant([-1.2, 0.0])
    assert float(sparse_loss(backward, [trace]).detach()) == pytest.approx(0.0, abs=1e-6)     # a free yaw: no cost
    assert float(sparse_loss(backward, [trace], "length").detach()) == pytest.approx(0.0, abs=1e-6)
    bounded = sparse_loss(backward, [trace], "displacement", max_yaw_deg=30.0)
    assert float(bounded.detach()) > 1.0
    bounded.backward()
    assert backward.v.grad[0] < 0                                   # the gradient says: forwards, east
    assert float(sparse_loss(_Constant([1.2, 0.0]), [trace], "both", 30.0).detach()) == pytest.approx(0.0, abs=1e-6)
    split = sparse_loss(backward, [trace], "split", max_yaw_deg=30.0)   # backwards at the right speed: the
    assert float(split.detach()) > 1.0                                   # direction's term alone pays
    assert float(sparse_loss(_Constant([1.2, 0.0]), [trace], "split", 30.0).detach()) == pytest.approx(0.0, abs=1e-6)


def test_a_trace_prepares_windows_weights_and_displacements(sim_files, tmp_path):
    walk = read_log(sim_files["hdf5_dir"])
    path = tmp_path / "site1_F1_5dda14979191710006b5720e.txt"
    marks = np.arange(2.0, walk.time_s[-1] - 3.0, 5.6)
    write_indoor_location(walk, str(path), waypoints_s=marks)
    trace = prepare_trace(str(path), window=200, frame="device_heading", rate_hz=100.0, stride=50)
    assert trace.windows.shape[1:] == (6, 200)
    assert trace.weights.shape == (marks.shape[0] - 1, trace.windows.shape[0])
    np.testing.assert_allclose(trace.dur_s, np.diff(marks), atol=2e-3)
    assert np.all(np.abs(trace.yaw_rad) <= np.pi + 1e-6)


@pytest.mark.parametrize("extra", [("optim.sparse_joint_batch=false",), ('optim.sparse_loss="both"',
                                         "optim.sparse_max_yaw_deg=20.0", 'data.sparse_orientation="device"',
                                         "optim.speed_balance=0.5"),
                                   ('optim.sparse_loss="split"', 'optim.velocity_loss="split"')])
def test_a_run_mixes_sparse_positions_into_the_dense_loss(tmp_path, extra):
    from ronin_training.config import load_config
    from ronin_training.train import train

    dense, sparse = tmp_path / "dense", tmp_path / "sparse"
    sparse.mkdir()
    for i in range(3):
        seq = simulate_walk(SimConfig(duration_s=30.0, rate_hz=50.0, seed=40 + i))
        write_sequence(seq, str(dense), f"s{i}")
        walk = read_log(os.path.join(str(dense), f"s{i}"))
        write_indoor_location(walk, str(sparse / f"site1_F1_{i:024x}.txt"), waypoints_s=np.arange(2.0, 27.0, 5.0))
    (dense / "train.txt").write_text("s0\ns1\n")
    (dense / "val.txt").write_text("s2\n")
    names = sorted(os.listdir(sparse))
    (sparse / "train.txt").write_text("\n".join(names[:2]) + "\n")
    (sparse / "val.txt").write_text(names[2] + "\n")
    config = load_config(None, (f'data.root="{dense}"', f'data.train_list="{dense / "train.txt"}"',
                                f'data.val_list="{dense / "val.txt"}"', "data.rate_hz=50.0",
                                f'data.cache_dir="{tmp_path / "cache"}"', f'run.out_dir="{tmp_path / "run"}"',
                                "optim.epochs=1", "optim.steps_per_epoch=3", "optim.batch_size=8",
                                "model.window=50", "data.train_stride=25", "data.val_stride=25",
                                "data.max_tilt_residual_deg=180.0", "model.base_channels=8", "model.fc_units=16",
                                'model.frame="device_heading"', f'data.sparse_root="{sparse}"',
                                f'data.sparse_train_list="{sparse / "train.txt"}"',
                                f'data.sparse_val_list="{sparse / "val.txt"}"', "optim.sparse_weight=0.5",
                                "optim.sparse_traces=2", "optim.sparse_intervals=2", "optim.sparse_stride=25",
                                *extra),
                         "resnet")
    messages = []
    result = train(config, log=messages.append, progress=None)
    assert os.path.exists(result.best_checkpoint)
    assert any("2 training and 1 validation traces" in m for m in messages)
    assert any("sparse positions" in m for m in messages)
    assert any("sparse balance 0.5" in m for m in messages) == ("optim.speed_balance=0.5" in extra)
