"""Loading a RoNIN ONNX model and the metadata it describes itself with.

Every key is prefixed ``ronin.`` in the ONNX ``metadata_props``:

=================  ==========================================================================
task               ``velocity`` (2-D velocity), ``heading`` (sin, cos of the body heading) or
                   ``polar`` (IONet: per window, its displacement length m and change of walking
                   direction rad; ``ronin_cli.core.polar``)
architecture       ``resnet`` / ``lstm`` / ``tcn`` / anything descriptive
sample_rate_hz     the rate the log is resampled to
window             frames per input window
stride             default frames between window starts at inference
channels           ``gyro_x,gyro_y,gyro_z,acc_x,acc_y,acc_z`` (the only order supported)
channel_units      ``rad/s`` for gyro, ``m/s^2`` for acceleration (gravity included)
frame              ``hacf``: gravity-aligned world, z up, yaw of the device orientation;
                   ``device_heading``: the same world turned about z per window so that x
                   points along the window's device heading (``core.input_frames.window_yaw_rad``);
                   the runtime rotates inputs in and outputs back; ``device``: the raw
                   device-frame IMU, no orientation (polar models only)
output_timing      ``window_mean``: output (B, 2) is the window's mean velocity, m/s;
                   ``per_frame``: output (B, window, 2) is one vector per frame
version            the model's version
training_data      what it was trained on
covariance         optional: ``log_var``, a second output ``velocity_log_var`` (B, 2) with each
                   velocity component's log-variance, (m/s)^2, in the output frame
=================  ==========================================================================

Input ``imu`` float32 (batch, 6, window); output ``velocity`` (or ``heading``) float32.
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from typing import Any

from ronin_cli.errors import ModelError, RoninError
from ronin_cli.inference.metadata import PREFIX, ModelMetadata

COVARIANCE_OUTPUT = "velocity_log_var"   # ronin_export.covariance_head writes it


@dataclass(frozen=True)
class ModelInfo:
    path: str
    task: str
    architecture: str
    sample_rate_hz: float
    window: int
    stride: int
    channels: tuple[str, ...]
    frame: str
    output_timing: str
    version: str
    training_data: str
    input_name: str
    output_name: str
    metadata: dict[str, str]
    dynamic_length: bool = False   # the input's time axis is symbolic: any length runs
    fixed_batch: int | None = None  # the graph's batch size when it is not symbolic
    direction_span_s: float = 0.0  # the walking-direction fusion the model recommends (0: its own)
    speed_floor: float = 0.0       # the step-counting speed floor it records (0: off)
    covariance_name: str | None = None   # the (B, 2) log-variance output, when the model has one


@dataclass
class LoadedModel:
    info: ModelInfo
    session: Any  # onnxruntime.InferenceSession (imported lazily)


def _not_ronin(path: str, why: str) -> RoninError:
    return ModelError(f"not a ronin model: {why}", path=path,
                      hint="Export one with `ronin export CHECKPOINT -o model.onnx`, or pass "
                      "--method pdr|ndi")


def load_model(path: str, threads: int | None = None) -> LoadedModel:
    """Open an ONNX model with onnxruntime (CPU) and read its ``ronin.*`` metadata."""
    import onnxruntime as ort

    if not os.path.exists(path):
        raise RoninError("model file not found", path=path)
    if os.path.getsize(path) == 0:
        raise _not_ronin(path, "file is empty")
    options = ort.SessionOptions()
    if threads:
        options.intra_op_num_threads = int(threads)
        options.inter_op_num_threads = 1
    options.log_severity_level = 3
    try:
        session = ort.InferenceSession(path, sess_options=options, providers=["CPUExecutionProvider"])
    except Exception as exc:  # onnxruntime raises its own exception types for unreadable files
        raise _not_ronin(path, f"onnxruntime cannot load it ({str(exc).splitlines()[0][:120]})") from None
    info = _parse_info(path, dict(session.get_modelmeta().custom_metadata_map), session)
    return LoadedModel(info=info, session=session)


def _parse_info(path: str, props: dict[str, str], session) -> ModelInfo:
    try:
        meta = ModelMetadata.from_props(props)
    except ValueError as exc:
        raise _not_ronin(path, str(exc)) from None
    window = meta.window
    inputs, outputs = session.get_inputs(), session.get_outputs()
    if len(inputs) != 1 or len(outputs) < 1:
        raise _not_ronin(path, f"expected one input, has {len(inputs)}")
    shape = inputs[0].shape
    if len(shape) != 3 or shape[1] != 6:
        raise _not_ronin(path, f"input '{inputs[0].name}' has shape {shape}, expected (batch, 6, window)")
    if inputs[0].type != "tensor(float)":
        raise _not_ronin(path, f"input '{inputs[0].name}' is {inputs[0].type}, expected float32 (tensor(float))")
    if isinstance(shape[2], int) and shape[2] != window:
        raise _not_ronin(path, f"metadata window {window} differs from the graph's input length {shape[2]}")
    fixed_batch = shape[0] if isinstance(shape[0], int) and shape[0] > 0 else None
    covariance_name = None
    if meta.covariance:
        named = [o.name for o in outputs if o.name == COVARIANCE_OUTPUT]
        if not named:
            raise _not_ronin(path, f"metadata says covariance '{meta.covariance}' but the graph has no "
                                   f"'{COVARIANCE_OUTPUT}' output")
        covariance_name = named[0]
    return ModelInfo(
        path=path, task=meta.task, architecture=meta.architecture, sample_rate_hz=meta.sample_rate_hz,
        window=window, stride=meta.stride, channels=meta.channels, frame=meta.frame,
        output_timing=meta.output_timing, version=meta.version, training_data=meta.training_data,
        input_name=inputs[0].name, output_name=outputs[0].name,
        metadata={k: v for k, v in props.items() if k.startswith(PREFIX)},
        dynamic_length=not isinstance(shape[2], int), fixed_batch=fixed_batch,
        direction_span_s=meta.direction_span_s or 0.0, speed_floor=meta.speed_floor or 0.0,
        covariance_name=covariance_name,
    )
