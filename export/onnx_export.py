"""Checkpoint -> self-describing ONNX model, verified against PyTorch before it is written.

The ResNet is exported in its 2-D form (height-1 convolutions, DESIGN.md: onnxruntime's fast x86
kernels serve only 2-D convolutions); batch norm stays as BatchNormalization nodes, which
onnxruntime folds into the convolutions when it loads the model. Per-frame sequence models (the
TCN) get a dynamic time axis as well as the dynamic batch axis; the LSTM is exported through its
integration layer (one mean velocity per window, like the ResNet) and keeps a fixed window.
"""

from __future__ import annotations

import os
import tempfile
import warnings
from dataclasses import dataclass

import numpy as np

from ronin_cli import __version__
from ronin_cli.choices import Task
from ronin_cli.errors import ExportError, RoninError
from ronin_cli.inference.metadata import ModelMetadata
from ronin_cli.io.sequence_list import read_list

OPSET = 17
TOLERANCE = 1e-4


@dataclass(frozen=True)
class ExportReport:
    path: str
    architecture: str
    parameters: int
    max_abs_diff: float
    checks: tuple[str, ...]


def _publish(tmp: str, output: str) -> None:
    """Move the finished file into place with the mode a plain write would give it (the
    temporary file is created 0600)."""
    umask = os.umask(0)
    os.umask(umask)
    os.chmod(tmp, 0o666 & ~umask)
    os.replace(tmp, output)


def _torch_model(state: dict):
    import torch

    from ronin_training.config import config_from_dict
    from ronin_training.models import build_model
    from ronin_training.registry import architecture

    config = config_from_dict(state["config"])
    model = build_model(config.model)
    model.load_state_dict(state["model"])
    model.eval()
    form = architecture(config.model.arch).export_form
    if form is not None:
        exported = form(model.state_dict(), config.model)
        exported.eval()
        return config, model, exported
    del torch
    return config, model, model


def metadata_for(config, parameters: int, training_data: str, stride: int) -> dict[str, str]:
    """The ``ronin.*`` props of an exported checkpoint (``ModelMetadata``, the runtime's contract)."""
    from ronin_training.registry import architecture

    arch = architecture(config.model.arch)
    units = {Task.HEADING: "sin, cos of the body heading",
             Task.POLAR: "m, rad: the window's displacement length and walking-direction change"}
    return ModelMetadata(
        task=arch.task, architecture=config.model.arch,
        sample_rate_hz=float(config.data.rate_hz), window=config.model.window, stride=stride,
        frame=config.model.frame, output_timing=arch.exported_timing,
        version=__version__, training_data=training_data,
        output_units=units.get(arch.task, "m/s"), parameters=parameters,
        orientation=config.data.orientation).to_props()


def _verify(session, torch_model, window: int, sequence: bool, real: np.ndarray | None) -> tuple[float, list[str]]:
    import torch

    rng = np.random.default_rng(0)
    cases = []
    lengths = (window, window + 200) if sequence else (window,)
    for length in lengths:
        for batch in (1, 7):
            x = rng.normal(0, 1, (batch, 6, length)).astype(np.float32)
            x[:, 5] += 9.8
            cases.append((f"random batch {batch} length {length}", x))
    if real is not None and real.shape[0] >= window:
        starts = np.linspace(0, real.shape[0] - window, 5).astype(int)
        cases.append(("real windows batch 5", np.stack([real[s:s + window].T for s in starts]).astype(np.float32)))
    worst, notes = 0.0, []
    name = session.get_inputs()[0].name
    with torch.no_grad():
        for label, x in cases:
            expected = torch_model(torch.from_numpy(x))
            if expected.ndim == 3 and not sequence:  # exported through its integration layer
                expected = expected.mean(dim=1)
            expected = expected.numpy()
            got = session.run(None, {name: x})[0]
            diff = float(np.max(np.abs(expected - got)))
            worst = max(worst, diff)
            notes.append(f"{label}: max |onnx - torch| = {diff:.2e}")
    return worst, notes


def _source(root: str, list_path: str) -> str:
    """One training source as "folder (list, N sequences)": its folder's name, never the local path."""
    name = os.path.basename(os.path.normpath(root)) or root
    listed = os.path.basename(list_path)
    try:
        count = len(read_list(list_path))
    except RoninError:           # the list is gone from this machine: name it without a count
        return f"{name} ({listed})"
    return f"{name} ({listed}, {count} sequence{'' if count == 1 else 's'})"


def describe_training_data(config) -> str:
    """``ronin.training_data``'s default: every source the checkpoint's config trained on (the dense
    list, the mixed-in sequences, the sparse-position traces where their loss is on)."""
    data = config.data
    parts = [_source(data.root, data.train_list)]
    if data.mix_root and data.mix_train_list:
        parts.append(_source(data.mix_root, data.mix_train_list) + " mixed in")
    if data.sparse_root and data.sparse_train_list and config.optim.sparse_weight > 0:
        parts.append(_source(data.sparse_root, data.sparse_train_list) + " at their waypoints")
    return " + ".join(parts)


def export_checkpoint(checkpoint: str, output: str, training_data: str | None = None,
                      stride: int | None = None, real_features: np.ndarray | None = None,
                      mirror_average: bool = False) -> ExportReport:
    """Export ``checkpoint`` to ``output`` (ONNX opset 17); refuses to write a model whose
    onnxruntime output differs from PyTorch's by more than 1e-4. ``mirror_average``: a velocity
    network is exported as the mean of itself and its mirror image (``MirrorAverage``)."""
    import onnx
    import onnxruntime as ort
    import torch

    from ronin_training.models import parameter_count
    from ronin_training.registry import architecture

    state = torch.load(checkpoint, map_location="cpu", weights_only=True)
    config, torch_model, export_model = _torch_model(state)
    arch = architecture(config.model.arch)
    if mirror_average:
        from ronin_training.models import MirrorAverage

        if arch.task != Task.VELOCITY:
            raise ExportError(f"--mirror-average is for velocity models, not {arch.task!r} ones", path=checkpoint)
        torch_model, export_model = MirrorAverage(torch_model).eval(), MirrorAverage(export_model).eval()
    sequence = arch.exported_timing == "per_frame"   # per-frame outputs: a dynamic time axis
    window = config.model.window
    dummy = torch.zeros(2, 6, window)
    dummy[:, 5] = 9.8
    output_name = arch.task
    axes = {"imu": {0: "batch", 2: "time"} if sequence else {0: "batch"},
            output_name: {0: "batch", 1: "time"} if sequence else {0: "batch"}}
    folder = os.path.dirname(os.path.abspath(output))
    fd, tmp = tempfile.mkstemp(suffix=".onnx", dir=folder)
    os.close(fd)
    try:
        with warnings.catch_warnings():
            # The TorchScript exporter is chosen on purpose (opset 17, a static graph the parity
            # check verifies); its deprecation notice and the LSTM tracer's notes are noise here.
            warnings.filterwarnings("ignore", category=DeprecationWarning)
            warnings.filterwarnings("ignore", category=torch.jit.TracerWarning)
            warnings.filterwarnings("ignore", category=UserWarning, module=r"torch\.onnx")
            torch.onnx.export(export_model, (dummy,), tmp, input_names=["imu"], output_names=[output_name],
                              dynamic_axes=axes, opset_version=OPSET, do_constant_folding=True, dynamo=False)
        proto = onnx.load(tmp)
        default_stride = stride or (window // 4 if sequence else max(1, window // 40))
        data = training_data or describe_training_data(config)
        for key, value in metadata_for(config, parameter_count(torch_model), data, default_stride).items():
            entry = proto.metadata_props.add()
            entry.key, entry.value = key, value
        proto.producer_name = "ronin-inertial"
        onnx.checker.check_model(proto, full_check=True)
        onnx.save(proto, tmp)
        session = ort.InferenceSession(tmp, providers=["CPUExecutionProvider"])
        worst, notes = _verify(session, torch_model, window, sequence, real_features)
        if not worst <= TOLERANCE:
            raise ExportError(f"onnxruntime disagrees with PyTorch by {worst:.2e} > {TOLERANCE:g}; "
                              f"not writing {output} ({'; '.join(notes)})", path=checkpoint)
        _publish(tmp, output)
    finally:
        if os.path.exists(tmp):
            os.unlink(tmp)
    return ExportReport(path=output, architecture=config.model.arch,
                        parameters=parameter_count(torch_model), max_abs_diff=worst, checks=tuple(notes))
