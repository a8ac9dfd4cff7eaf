"""Shared fixtures: every test makes its own small data (no dependency on ../shared)."""

from __future__ import annotations

import os

import numpy as np
import pytest

from ronin_cli.simulate import SimConfig, simulate_walk, write_sequence


@pytest.fixture(scope="session")
def sim_sequence():
    return simulate_walk(SimConfig(duration_s=40.0, rate_hz=100.0, seed=3))


@pytest.fixture(scope="session")
def sim_files(tmp_path_factory, sim_sequence):
    """{"csv", "gt", "hdf5_dir"} paths of a 40 s simulated walk."""
    out = tmp_path_factory.mktemp("sim")
    csv, gt, h5, _ = write_sequence(sim_sequence, str(out), "walk")
    return {"csv": csv, "gt": gt, "hdf5_dir": os.path.dirname(h5), "dir": str(out)}


def write_ronin_csv(path, time_s, gyro, acc, quat=None):
    from ronin_cli.io.ronin_csv import write_imu_csv

    return write_imu_csv(str(path), time_s, gyro, acc, quat)


def still_log(n=1000, rate=100.0):
    """(time, gyro, acc, quat) of a phone lying still, flat."""
    t = np.arange(n) / rate
    gyro = np.zeros((n, 3)) + 0.001
    acc = np.tile([0.0, 0.0, 9.81], (n, 1))
    quat = np.tile([1.0, 0.0, 0.0, 0.0], (n, 1))
    return t, gyro, acc, quat


def make_onnx_model(path, *, kind="mean_acc", window=50, rate=100.0, stride=5, meta_overrides=None,
                    drop_keys=(), dynamic_time=False):
    """A tiny ONNX model built with onnx.helper.

    kind="mean_acc": output (B, 2) = mean of world acceleration x, y over the window.
    kind="per_frame_acc": output (B, T, 2) = world acceleration x, y at every frame.
    kind="constant_x": output (B, 2) = (1, 0) whatever the input (shows the output's frame).
    dynamic_time: the input's time axis is symbolic (as the exported LSTM/TCN have it).
    """
    import onnx
    from onnx import TensorProto, helper

    starts = helper.make_tensor("starts", TensorProto.INT64, [1], [3])
    ends = helper.make_tensor("ends", TensorProto.INT64, [1], [5])
    axes = helper.make_tensor("axes", TensorProto.INT64, [1], [1])
    nodes = [helper.make_node("Slice", ["imu", "starts", "ends", "axes"], ["acc_xy"])]
    if kind in ("mean_acc", "constant_x"):
        mean = "velocity" if kind == "mean_acc" else "mean"
        nodes.append(helper.make_node("ReduceMean", ["acc_xy"], [mean], axes=[2], keepdims=0))
        inits = [starts, ends, axes]
        if kind == "constant_x":
            inits += [helper.make_tensor("zero", TensorProto.FLOAT, [1], [0.0]),
                      helper.make_tensor("unit_x", TensorProto.FLOAT, [2], [1.0, 0.0])]
            nodes += [helper.make_node("Mul", ["mean", "zero"], ["zeros"]),
                      helper.make_node("Add", ["zeros", "unit_x"], ["velocity"])]
        out = helper.make_tensor_value_info("velocity", TensorProto.FLOAT, ["batch", 2])
        timing = "window_mean"
    else:
        nodes.append(helper.make_node("Transpose", ["acc_xy"], ["velocity"], perm=[0, 2, 1]))
        inits = [starts, ends, axes]
        out = helper.make_tensor_value_info("velocity", TensorProto.FLOAT, ["batch", "time", 2])
        timing = "per_frame"
    inp = helper.make_tensor_value_info("imu", TensorProto.FLOAT, ["batch", 6, "time" if dynamic_time else window])
    graph = helper.make_graph(nodes, "test", [inp], [out], initializer=inits)
    model = helper.make_model(graph, opset_imports=[helper.make_opsetid("", 17)])
    from ronin_cli.inference.metadata import PREFIX, ModelMetadata

    props = ModelMetadata(task="velocity", architecture=f"test-{kind}", sample_rate_hz=rate, window=window,
                          stride=stride, frame="hacf", output_timing=timing, version="0",
                          training_data="none (test)").to_props()
    meta = {k[len(PREFIX):]: v for k, v in props.items()}
    meta.update(meta_overrides or {})
    for key, value in meta.items():
        if key in drop_keys:
            continue
        entry = model.metadata_props.add()
        entry.key, entry.value = f"ronin.{key}", value
    onnx.save(model, str(path))
    return str(path)
