"""A fitted RIDI model (``ronin_training.ridi``, ``ridi.npz``) -> a self-describing ONNX model.

The graph computes what ``RidiParameters.predict`` computes (features, standardisation,
placement argmax, the chosen placement's regressor) in float32, and is checked against it
before it is written. It is written node by node with ``onnx.helper``: skl2onnx converts one
estimator at a time, while RIDI is a gated composite (the classifier picks which regressor
answers) around a feature extractor, and its fitted pieces are linear maps and cosines.
Needs onnx (and onnxruntime for the check); no scikit-learn, no torch.
"""

from __future__ import annotations

import os
import tempfile

import numpy as np

from ronin_cli import __version__
from ronin_cli.errors import ExportError
from ronin_cli.inference.metadata import ModelMetadata
from ronin_export.onnx_export import _publish, describe_training_data

OPSET = 17
TOLERANCE = 1e-3   # m/s: float32 features (squared accelerations) against the float64 reference


def build_graph(params):
    """The ONNX ModelProto of ``params`` (a ``RidiParameters``), without metadata."""
    import onnx
    from onnx import TensorProto, helper, numpy_helper

    from ronin_cli.imulog import GRAVITY_M_S2
    from ronin_training.ridi import upper_triangle_index

    w = params.window
    p = len(params.placements)

    def const(name, array, dtype=np.float32):
        return numpy_helper.from_array(np.asarray(array, dtype=dtype), name)

    inits = [
        const("gravity", np.array([0, 0, 0, 0, 0, GRAVITY_M_S2]).reshape(1, 6, 1)),
        const("slice_start", [0], np.int64), const("slice_end", [w], np.int64),
        const("slice_axis", [2], np.int64), const("slice_step", [params.subsample], np.int64),
        const("flat", [0, -1], np.int64), const("inv_width", 1.0 / w),
        const("triu", upper_triangle_index(6), np.int64),
        const("feature_mean", params.feature_mean), const("feature_std", params.feature_std),
        const("class_weight", params.class_weight), const("class_bias", params.class_bias),
        const("rff_weight", params.rff_weight), const("rff_bias", params.rff_bias),
        const("rff_scale", np.sqrt(2.0 / params.rff_bias.shape[0])),
        const("reg_weight", params.reg_weight), const("reg_bias", params.reg_bias),
        const("per_placement", [0, p, 2], np.int64), const("axis2", [2], np.int64),
        const("pick_shape", [1, 1, 2], np.int64), const("pair", [0, 2], np.int64),
        const("placement_shape", [-1], np.int64),
    ]
    node = helper.make_node
    nodes = [
        node("Sub", ["imu", "gravity"], ["x"]),
        node("Slice", ["x", "slice_start", "slice_end", "slice_axis", "slice_step"], ["sampled"]),
        node("Reshape", ["sampled", "flat"], ["sampled_flat"]),
        node("ReduceMean", ["x"], ["mean"], axes=[2], keepdims=1),
        node("Sub", ["x", "mean"], ["centred"]),
        node("Transpose", ["centred"], ["centred_t"], perm=[0, 2, 1]),
        node("MatMul", ["centred", "centred_t"], ["scatter"]),
        node("Mul", ["scatter", "inv_width"], ["cov"]),
        node("Reshape", ["cov", "flat"], ["cov_flat"]),
        node("Gather", ["cov_flat", "triu"], ["cov_upper"], axis=1),
        node("Reshape", ["mean", "flat"], ["mean_flat"]),
        node("Concat", ["sampled_flat", "mean_flat", "cov_upper"], ["features"], axis=1),
        node("Sub", ["features", "feature_mean"], ["centred_features"]),
        node("Div", ["centred_features", "feature_std"], ["z"]),
        node("MatMul", ["z", "class_weight"], ["class_raw"]),
        node("Add", ["class_raw", "class_bias"], ["class_scores"]),
        node("ArgMax", ["class_scores"], ["placement_col"], axis=1, keepdims=1),
        node("MatMul", ["z", "rff_weight"], ["rff_raw"]),
        node("Add", ["rff_raw", "rff_bias"], ["rff_arg"]),
        node("Cos", ["rff_arg"], ["rff_cos"]),
        node("Mul", ["rff_cos", "rff_scale"], ["phi"]),
        node("MatMul", ["phi", "reg_weight"], ["reg_raw"]),
        node("Add", ["reg_raw", "reg_bias"], ["all_velocities"]),
        node("Reshape", ["all_velocities", "per_placement"], ["velocities"]),
        node("Unsqueeze", ["placement_col", "axis2"], ["placement_3d"]),
        node("Expand", ["placement_3d", "pick_shape"], ["pick"]),
        node("GatherElements", ["velocities", "pick"], ["chosen"], axis=1),
        node("Reshape", ["chosen", "pair"], ["velocity"]),
        node("Reshape", ["placement_col", "placement_shape"], ["placement"]),
    ]
    graph = helper.make_graph(
        nodes, "ridi",
        [helper.make_tensor_value_info("imu", TensorProto.FLOAT, ["batch", 6, w])],
        [helper.make_tensor_value_info("velocity", TensorProto.FLOAT, ["batch", 2]),
         helper.make_tensor_value_info("placement", TensorProto.INT64, ["batch"])],
        inits)
    model = helper.make_model(graph, opset_imports=[helper.make_opsetid("", OPSET)],
                              producer_name="ronin-inertial")
    model.ir_version = 8
    onnx.checker.check_model(model, full_check=True)
    return model


def parameter_count(params) -> int:
    return int(sum(np.asarray(getattr(params, k)).size for k in (
        "feature_mean", "feature_std", "rff_weight", "rff_bias", "class_weight", "class_bias",
        "reg_weight", "reg_bias")))


def export_ridi(checkpoint: str, output: str, training_data: str | None = None, stride: int | None = None,
                real_windows: np.ndarray | None = None):
    """Write ``checkpoint`` (ridi.npz) as ONNX to ``output``; refuses a graph whose velocity differs
    from the numpy reference by more than 1e-3 m/s. Returns an ``ExportReport``."""
    import onnx
    import onnxruntime as ort

    from ronin_export.onnx_export import ExportReport
    from ronin_training.ridi import RidiParameters

    try:
        params = RidiParameters.load(checkpoint)
    except (ValueError, KeyError, OSError) as exc:
        raise ExportError(f"cannot read the RIDI model ({exc})", path=checkpoint) from None
    config = params.train_config
    proto = build_graph(params)
    placements = ",".join(params.placements)
    meta = ModelMetadata(
        task="velocity", architecture="ridi", sample_rate_hz=float(config.data.rate_hz),
        window=params.window, stride=stride or 10, frame="device_heading", output_timing="window_mean",
        version=__version__,
        training_data=training_data or describe_training_data(config),
        output_units="m/s", parameters=parameter_count(params), orientation=config.data.orientation,
        extra=(("placements", placements),))
    for key, value in meta.to_props().items():
        entry = proto.metadata_props.add()
        entry.key, entry.value = key, value
    rng = np.random.default_rng(0)
    cases = []
    for batch in (1, 9):
        x = rng.normal(0, 1, (batch, 6, params.window)).astype(np.float32)
        x[:, 5] += 9.8
        cases.append((f"random batch {batch}", x))
    if real_windows is not None and real_windows.shape[0]:
        cases.append((f"real windows batch {real_windows.shape[0]}", real_windows.astype(np.float32)))
    folder = os.path.dirname(os.path.abspath(output))
    fd, tmp = tempfile.mkstemp(suffix=".onnx", dir=folder)
    os.close(fd)
    try:
        onnx.save(proto, tmp)
        session = ort.InferenceSession(tmp, providers=["CPUExecutionProvider"])
        worst, notes = 0.0, []
        for label, x in cases:
            expected, placement = params.predict(x)
            got, got_placement = session.run(None, {"imu": x})
            same = got_placement == placement
            diff = float(np.max(np.abs(expected[same] - got[same]))) if same.any() else 0.0
            worst = max(worst, diff)
            notes.append(f"{label}: placement agrees on {int(same.sum())}/{same.size}, "
                         f"max |onnx - numpy| = {diff:.2e} m/s")
            if same.mean() < 0.9:
                raise ExportError(f"onnxruntime picks another placement than numpy on "
                                  f"{int((~same).sum())} of {same.size} windows; not writing {output}",
                                  path=checkpoint)
        if not worst <= TOLERANCE:
            raise ExportError(f"onnxruntime disagrees with the numpy reference by {worst:.2e} > "
                              f"{TOLERANCE:g} m/s; not writing {output}", path=checkpoint)
        _publish(tmp, output)
    finally:
        if os.path.exists(tmp):
            os.unlink(tmp)
    return ExportReport(path=output, architecture="ridi", parameters=parameter_count(params),
                        max_abs_diff=worst, checks=tuple(notes))
