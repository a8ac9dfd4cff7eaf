"""The whole export chain in one call: checkpoint -> fp32 ONNX (parity-checked) -> int8 -> the
recorded direction span -> ``.ort`` for onnxruntime-mobile. ``ronin export`` is this function."""

from __future__ import annotations

import os
import shutil
import tempfile
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class Int8Options:
    """Static int8 quantisation, calibrated on training windows (never test data)."""
    calibrate_root: str                 # dataset folder of the calibration sequences
    calibrate_list: str                 # list file naming them
    windows: int = 2000                 # windows drawn evenly over the sequences
    method: str = "percentile"          # minmax | percentile | entropy


@dataclass(frozen=True)
class ExportOptions:
    training_data: str | None = None    # ronin.training_data (default: from the checkpoint's config)
    stride: int | None = None           # default inference stride stored in the model (frames)
    verify_log: str | None = None       # also compare ONNX and the reference on windows of this log
    int8: Int8Options | None = None     # write the int8 model instead of the fp32 one
    mobile: bool = False                # also write OUTPUT.ort and OUTPUT.required_operators.config
    direction_span_s: float | None = None   # ronin.direction_span_s to record (s)
    mirror_average: bool = False        # export the mean of the network and its mirror image


def export_model(checkpoint: str, output: str, options: ExportOptions,
                 log: Callable[[str], None] = lambda _msg: None) -> list[str]:
    """Export ``checkpoint`` (a ``ronin train`` .pt, or a RIDI .npz) to ``output`` as
    ``options`` say. Progress and parity checks go to ``log``; returns the result lines (what
    was written)."""
    results: list[str] = []
    target = output
    staging = None
    if options.int8:   # the fp32 model first, in a temporary folder beside the output
        staging = tempfile.mkdtemp(dir=os.path.dirname(os.path.abspath(output)) or ".")
        target = os.path.join(staging, "fp32.onnx")
    try:
        report = _export_fp32(checkpoint, target, options)
        for line in report.checks:
            log(f"  {line}")
        summary = (f"{target if not options.int8 else 'fp32'}: {report.architecture}, {report.parameters:,} "
                   f"parameters, max |onnx - reference| {report.max_abs_diff:.2e}")
        (log if options.int8 else results.append)(summary)
        if options.int8:
            results.append(_quantize(target, output, options.int8))
    finally:
        if staging:
            shutil.rmtree(staging, ignore_errors=True)
    if options.direction_span_s is not None:
        from ronin_export.direction_span import set_direction_span

        set_direction_span(output, options.direction_span_s)
        log(f"{output}: ronin.direction_span_s = {options.direction_span_s:g}")
    if options.mobile:
        from ronin_export.quantize import convert_to_ort

        results.append(f"{convert_to_ort(output)}: onnxruntime-mobile (ORT format)")
    return results


def _export_fp32(checkpoint: str, target: str, options: ExportOptions):
    if checkpoint.endswith(".npz"):   # a RIDI model (scikit-learn): onnx only, no torch
        from ronin_export.ridi_onnx import export_ridi

        windows = _device_heading_windows(options.verify_log) if options.verify_log else None
        return export_ridi(checkpoint, target, options.training_data, options.stride, windows)
    from ronin_export.onnx_export import export_checkpoint

    real = None
    if options.verify_log:
        from ronin_cli.core.features import model_inputs
        from ronin_cli.io import read_log

        real = model_inputs(read_log(options.verify_log), 100.0).features
    return export_checkpoint(checkpoint, target, options.training_data, options.stride, real,
                             options.mirror_average)


def _quantize(fp32_path: str, output: str, int8: Int8Options) -> str:
    from ronin_cli.io.sequence_list import read_list
    from ronin_export.quantize import calibration_windows, quantize_int8

    names = read_list(int8.calibrate_list)
    data = calibration_windows(fp32_path, int8.calibrate_root, names, int8.windows)
    quant = quantize_int8(fp32_path, output, data, int8.method,
                          source=f"{os.path.basename(int8.calibrate_list)} ({len(names)} sequences)")
    return f"{output}: {quant.size_bytes / 1e6:.2f} MB; {quant.description}"


def _device_heading_windows(log_path: str, window: int = 200, count: int = 16) -> np.ndarray | None:
    """``count`` windows of a real log in the device-heading frame, at 100 Hz (export checks)."""
    from ronin_cli.core.features import model_inputs
    from ronin_cli.core.input_frames import model_windows
    from ronin_cli.io import read_log

    inputs = model_inputs(read_log(log_path), 100.0)
    n = inputs.features.shape[0]
    if n < window:
        return None
    starts = np.linspace(0, n - window, count).astype(np.int64)
    return model_windows(inputs.features, starts, window, "device_heading", inputs.quat_wxyz)
