"""int8 and mobile forms of an exported model: static QDQ quantisation calibrated on real training
windows, and onnxruntime's ``.ort`` format for onnxruntime-mobile.

Quantisation (onnxruntime's own tools): QDQ format, unsigned 8-bit activations with signed 8-bit
per-channel weights (u8s8: onnxruntime fuses it into QLinearConv / int8 GEMM kernels, the fast
path on CPUs with int8 dot products; signed activations measured slower than fp32 there), the
first and the last compute layers left in fp32 (they carry the raw-unit inputs and the m/s
outputs: quantising them cost most of the velocity error in the probe the issue quotes).
Calibration windows come from training sequences through the runtime's own feature code
(``ronin_cli.core.features.model_inputs``, the model's frame rotation), never from test data.
"""

from __future__ import annotations

import os
import tempfile
from dataclasses import dataclass

import numpy as np

from ronin_cli.errors import ExportError

COMPUTE_OPS = ("Conv", "Gemm", "MatMul", "LSTM")
CALIBRATION_METHODS = ("minmax", "percentile", "entropy")


@dataclass(frozen=True)
class QuantReport:
    path: str
    size_bytes: int
    calibration_windows: int
    excluded_nodes: tuple[str, ...]
    description: str


def calibration_windows(model_path: str, root: str, names: list[str], max_windows: int = 2000,
                        seed: int = 0) -> np.ndarray:
    """(K, 6, W) float32 input windows of the model at ``model_path`` from the sequences ``root/name``:
    read, resampled and rotated exactly as ``ronin predict`` does (the model's own rate, frame and
    training orientation), an equal share of random windows from each sequence."""
    from ronin_cli.core.features import features_in_frame, model_inputs
    from ronin_cli.core.input_frames import model_windows
    from ronin_cli.inference.model import load_model
    from ronin_cli.io import read_log

    info = load_model(model_path).info
    orientation = info.metadata.get("ronin.orientation", "auto") or "auto"
    rng = np.random.default_rng(seed)
    per_sequence = max(1, max_windows // max(len(names), 1))
    out = []
    for name in names:
        inputs = model_inputs(read_log(os.path.join(root, name)), info.sample_rate_hz, orientation)
        features = features_in_frame(inputs, info.frame)
        n = features.shape[0]
        if n < info.window:
            continue
        starts = np.sort(rng.choice(n - info.window + 1, size=min(per_sequence, n - info.window + 1), replace=False))
        out.append(model_windows(features, starts, info.window, info.frame, inputs.quat_wxyz))
    if not out:
        raise ExportError("no calibration windows: every calibration sequence is shorter than the model's window")
    return np.concatenate(out)[:max_windows]


def edge_nodes(model_path: str) -> tuple[str, ...]:
    """Names of the first and the last compute node (Conv / Gemm / MatMul) in graph order."""
    import onnx

    nodes = [n for n in onnx.load(model_path).graph.node if n.op_type in COMPUTE_OPS]
    if not nodes:
        return ()
    return tuple(dict.fromkeys([nodes[0].name, nodes[-1].name]))


def quantize_int8(fp32_path: str, output: str, windows: np.ndarray, method: str = "percentile",
                  keep_edges_fp32: bool = True, source: str = "", reduce_range: bool = True) -> QuantReport:
    """Write the static-QDQ int8 model of ``fp32_path`` (u8 activations, s8 per-channel weights)
    calibrated on ``windows`` (K, 6, W); the fp32 model's ``ronin.*`` metadata is kept and
    ``ronin.quantization`` added.

    ``reduce_range`` keeps every weight within 7 bits (-64..63), so that no pair of u8 x s8
    products exceeds 2 * 255 * 64 = 32,640 < 32,767: x86 CPUs without VNNI sum such pairs in
    saturating 16-bit lanes (``vpmaddubsw``), CPUs with VNNI in exact 32-bit ones, and only with
    7-bit weights do the two give the same integers."""
    import onnx
    from onnxruntime.quantization import (
        CalibrationDataReader,
        CalibrationMethod,
        QuantFormat,
        QuantType,
        quantize_static,
    )
    from onnxruntime.quantization.shape_inference import quant_pre_process

    if method not in CALIBRATION_METHODS:
        raise ExportError(f"unknown calibration method {method!r} ({', '.join(CALIBRATION_METHODS)})")
    fp32 = onnx.load(fp32_path)
    input_name = fp32.graph.input[0].name

    class Windows(CalibrationDataReader):
        # equal batches only: the histogram calibrators stack every batch's activations
        def __init__(self, data: np.ndarray, batch: int = 50):
            whole = (data.shape[0] // batch) * batch or data.shape[0]
            self.batches = iter([data[i:i + batch] for i in range(0, whole, batch)])

        def get_next(self):
            batch = next(self.batches, None)
            return None if batch is None else {input_name: batch.astype(np.float32)}

    calibrate = {"minmax": CalibrationMethod.MinMax, "percentile": CalibrationMethod.Percentile,
                 "entropy": CalibrationMethod.Entropy}[method]
    exclude = list(edge_nodes(fp32_path)) if keep_edges_fp32 else []
    folder = os.path.dirname(os.path.abspath(output))
    with tempfile.TemporaryDirectory(dir=folder) as tmp:
        prepared = os.path.join(tmp, "prepared.onnx")
        quant_pre_process(fp32_path, prepared, skip_symbolic_shape=True)
        quantized = os.path.join(tmp, "int8.onnx")
        extra = {"ActivationSymmetric": False, "WeightSymmetric": True}
        if method == "percentile":
            extra["CalibPercentile"] = 99.99
        quantize_static(prepared, quantized, Windows(windows), quant_format=QuantFormat.QDQ, per_channel=True,
                        reduce_range=reduce_range,
                        activation_type=QuantType.QUInt8, weight_type=QuantType.QInt8,
                        nodes_to_exclude=exclude, calibrate_method=calibrate, extra_options=extra)
        model = onnx.load(quantized)
        weights = "7-bit per-channel weights (reduce_range)" if reduce_range else "int8 per-channel weights"
        description = (f"int8 static QDQ: uint8 activations, {weights}; calibration "
                       f"{method} on {windows.shape[0]} windows{' of ' + source if source else ''}; "
                       f"fp32 layers: {', '.join(exclude) or 'none'}")
        del model.metadata_props[:]
        for prop in fp32.metadata_props:
            entry = model.metadata_props.add()
            entry.key, entry.value = prop.key, prop.value
        entry = model.metadata_props.add()
        entry.key, entry.value = "ronin.quantization", description
        model.producer_name = fp32.producer_name or "ronin-inertial"
        drop_unused_opsets(model)
        final = os.path.join(tmp, "final.onnx")
        onnx.save(model, final)
        from ronin_export.onnx_export import _publish

        _publish(final, output)
    return QuantReport(output, os.path.getsize(output), int(windows.shape[0]), tuple(exclude), description)


def drop_unused_opsets(model) -> None:
    """Keep only the opset imports of the domains ``model``'s nodes use. onnxruntime's
    pre-processing stamps a dozen (ai.onnx.ml 5 among them) that no node needs, and older
    onnxruntime releases refuse a model stamped with an opset newer than they know."""
    used = {node.domain for node in model.graph.node}
    kept = [opset for opset in model.opset_import if opset.domain in used or opset.domain in ("", "ai.onnx")]
    del model.opset_import[:]
    model.opset_import.extend(kept)


def convert_to_ort(onnx_path: str) -> str:
    """Write ``<model>.ort`` (onnxruntime-mobile's format) beside ``onnx_path`` with onnxruntime's
    own converter, and ``<model>.required_operators.config`` (the operator set a reduced mobile
    build needs). Returns the .ort path."""
    import shutil
    import subprocess
    import sys

    folder = os.path.dirname(os.path.abspath(onnx_path))
    stem = os.path.splitext(os.path.basename(onnx_path))[0]
    with tempfile.TemporaryDirectory(dir=folder) as tmp:
        staged = os.path.join(tmp, stem + ".onnx")
        shutil.copyfile(onnx_path, staged)
        done = subprocess.run([sys.executable, "-m", "onnxruntime.tools.convert_onnx_models_to_ort", staged,
                               "--optimization_style", "Fixed"], capture_output=True, text=True)
        produced = os.path.join(tmp, stem + ".ort")
        if done.returncode != 0 or not os.path.exists(produced):
            raise ExportError(f"the ORT converter failed: {(done.stderr or done.stdout).strip().splitlines()[-1:]}",
                              path=onnx_path)
        target = os.path.join(folder, stem + ".ort")
        from ronin_export.onnx_export import _publish

        _publish(produced, target)
        config = os.path.join(tmp, stem + ".required_operators.config")
        if os.path.exists(config):
            with open(config, encoding="utf-8") as handle:
                text = handle.read()
            with open(config, "w", encoding="utf-8") as handle:   # named by file, not by the staging path
                handle.write(text.replace(produced, stem + ".ort"))
            _publish(config, os.path.join(folder, stem + ".required_operators.config"))
    return target


@dataclass(frozen=True)
class TensorDiff:
    """One quantised tensor of an int8 model: this CPU's integer kernels against the reference."""
    name: str
    differing_fraction: float
    max_steps: int          # the largest difference, in quantisation steps


def kernel_differences(model_path: str, windows: np.ndarray) -> list[TensorDiff]:
    """Every quantised (uint8) tensor of the QDQ model ``model_path`` on ``windows`` (K, 6, W),
    computed twice by onnxruntime: with its integer kernels (graph optimisation on: QDQ pairs
    fused into QLinearConv and friends) and as the reference (optimisation off: every op in fp32
    between explicit Quantize / Dequantize, the same on every CPU). Kernels that sum exactly
    differ from the reference only by rounding: the first tensor that differs does so by one
    step. A larger first difference is a kernel that does not compute the exact sum (x86 without
    VNNI saturating 16-bit pair sums of 8-bit weights)."""
    import onnx
    import onnxruntime as ort

    model = onnx.load(model_path)
    tensors = [n.output[0] for n in model.graph.node if n.op_type == "QuantizeLinear"]
    present = {o.name for o in model.graph.output}
    for name in tensors:
        if name not in present:
            model.graph.output.append(onnx.helper.make_tensor_value_info(name, onnx.TensorProto.UINT8, None))
    runs = []
    for level in (ort.GraphOptimizationLevel.ORT_ENABLE_ALL, ort.GraphOptimizationLevel.ORT_DISABLE_ALL):
        options = ort.SessionOptions()
        options.graph_optimization_level = level
        options.intra_op_num_threads = 1
        session = ort.InferenceSession(model.SerializeToString(), options, providers=["CPUExecutionProvider"])
        runs.append(session.run(tensors, {session.get_inputs()[0].name: windows.astype(np.float32)}))
    out = []
    for name, fused, reference in zip(tensors, *runs):
        steps = np.abs(fused.astype(np.int32) - reference.astype(np.int32))
        out.append(TensorDiff(name, float(np.mean(steps > 0)), int(steps.max())))
    return out
