"""Golden vectors: what a port of the runtime (Kotlin, Swift, C++) must reproduce, step by step.

A vectors file (JSON, ``models/golden/<model>.json``) holds, for one short synthetic walk:

1. ``raw``: the log as a phone gives it: ``time_s`` (s), ``gyro_rad_s`` and ``acc_m_s2`` (device
   frame, gravity included, +g up at rest) and ``quat_wxyz`` (device -> world, the log's own
   orientation) at the log's own rate, which differs from the model's on purpose;
2. ``uniform``: the same on the model's clock (``time_s`` from the first sample every
   1 / rate s; vectors linearly interpolated, the orientation by Slerp) and the network inputs
   ``features`` (N, 6): gyro then acceleration rotated into the world frame, in the channel order
   ``gyro_x, gyro_y, gyro_z, acc_x, acc_y, acc_z``, float32 (``device`` frame models: unrotated);
3. ``windows``: ``starts`` (frames) and the (K, 6, W) inputs as fed to the model (a
   ``device_heading`` model's windows turned about z by minus the window's heading, the argument
   of the sum of ``(w + i z)^2`` over its quaternions; a ``device_heading_flip`` model's the same
   unless the window's mean ``x^2 + y^2`` is over 0.75, a phone face down, where the argument of
   the sum of ``(x + i y)^2`` is its heading); ``outputs``: what the model returns;
4. ``trajectory``: per-frame ``velocity_m_s`` (N, 2) and ``xy_m`` (N, 2) of ``ronin predict``
   with ``--orientation device --direction-span 0`` (the network's own direction; the offset
   averaging of ``core.direction`` is a post-process on these velocities): window-mean outputs
   placed at window centres and linearly interpolated (held at the ends), per-frame outputs
   stitched (first window whole, then each window's last ``stride`` frames), polar outputs as
   rates integrated into a heading; positions by trapezoidal integration from (0, 0). (A
   body-heading model: ``velocity_m_s`` holds its
   stitched per-frame (sin, cos), ``xy_m`` zeros.)

``ronin verify MODEL`` recomputes every stage with this runtime and compares, stage by stage.
"""

from __future__ import annotations

import json
import os
from dataclasses import dataclass

import numpy as np

from ronin_cli.errors import RoninError

FORMAT = "ronin-golden-1"
TOLERANCE = {"features": 1e-4, "windows": 1e-4, "outputs": 1e-4, "velocity_m_s": 1e-4, "xy_m": 1e-3}
# An int8 model's outputs may differ between CPUs by where a product lands on a rounding boundary
# of a quantised tensor: its tolerance is derived from its own quantisation step (see
# ``quantized_tolerance``) and written into its vectors.


def int8_kernel_path() -> str:
    """Which integer kernels onnxruntime uses on this CPU for u8 x s8 products, in words."""
    flags: set[str] = set()
    try:
        with open("/proc/cpuinfo", encoding="utf-8", errors="replace") as handle:
            for line in handle:
                if line.startswith(("flags", "Features")):
                    flags.update(line.split(":", 1)[1].split())
                    break
    except OSError:
        pass
    if not flags:
        import importlib

        try:
            features = importlib.import_module("numpy._core._multiarray_umath").__cpu_features__
        except ImportError:   # numpy < 2
            features = importlib.import_module("numpy.core._multiarray_umath").__cpu_features__
        names = {"AVX512VNNI": "avx512_vnni", "AVX2": "avx2", "ASIMDDP": "asimddp"}
        flags = {flag for key, flag in names.items() if features.get(key)}
    if "avx512_vnni" in flags:
        return "x86 AVX-512 VNNI (vpdpbusd: exact 32-bit sums)"
    if "avx_vnni" in flags:
        return "x86 AVX-VNNI (vpdpbusd: exact 32-bit sums)"
    if "avx2" in flags:
        return "x86 AVX2 without VNNI (vpmaddubsw: u8 x s8 pairs in saturating 16-bit sums, exact for 7-bit weights)"
    if "asimddp" in flags:
        return "ARM dot product (exact 32-bit sums)"
    return "generic (no int8 dot-product instructions found)"


def quantized_tolerance(model_path: str, duration_s: float) -> dict[str, float]:
    """Stage tolerances of an int8 model, from its quantisation step.

    Integer kernels sum exactly on every supported CPU (7-bit weights keep x86 without VNNI from
    saturating), so two CPUs can only differ where an fp32 step (the first layer, a requantisation
    scale) puts a value on the other side of a rounding boundary: one step of that tensor. The
    bound is one step ``s`` of every input of the fp32 output layer: ``s * max_row sum |W|`` (m/s)
    on ``outputs``; ``sqrt 2`` times that on ``velocity_m_s`` (the output turned back into the
    world frame); that times ``duration_s`` on ``xy_m`` (positions integrate velocity). Needs onnx.
    """
    import onnx
    from onnx import numpy_helper

    graph = onnx.load(model_path).graph
    values = {t.name: numpy_helper.to_array(t) for t in graph.initializer}
    made_by = {out: node for node in graph.node for out in node.output}
    last = [n for n in graph.node if n.op_type in ("Gemm", "MatMul")][-1]
    source = made_by.get(last.input[0])
    if source is None or source.op_type != "DequantizeLinear":
        raise RoninError("the int8 model's output layer is not fed by a quantised tensor", path=model_path)
    step = float(np.max(values[source.input[1]]))
    weight = values[last.input[1]]
    transposed = any(a.name == "transB" and a.i for a in last.attribute)
    rows = np.abs(weight if transposed else weight.T).sum(axis=1)
    outputs = step * float(rows.max())
    tol = dict(TOLERANCE)
    tol.update(outputs=outputs, velocity_m_s=outputs * np.sqrt(2.0), xy_m=outputs * np.sqrt(2.0) * duration_s)
    return {k: float(f"{v:.3g}") for k, v in tol.items()}


def golden_path(model_path: str) -> str:
    """``models/golden/<model stem>.json`` beside a model in ``models/``."""
    folder, name = os.path.split(os.path.abspath(model_path))
    return os.path.join(folder, "golden", os.path.splitext(name)[0] + ".json")


def _walk(seconds: float = 8.0, raw_rate_hz: float = 120.0, seed: int = 5):
    from ronin_cli.imulog import ImuLog
    from ronin_cli.simulate import SimConfig, simulate_walk

    seq = simulate_walk(SimConfig(duration_s=seconds, rate_hz=raw_rate_hz, seed=seed, start_standing_s=0.5,
                                  placements=("reading",)))
    return ImuLog(source="golden-walk", format="ronin-csv", t0_s=0.0, time_s=seq.time_s,
                  gyro_rad_s=seq.gyro_rad_s, acc_m_s2=seq.acc_m_s2, quat_wxyz=seq.game_rv_wxyz)


def _stages(model_path: str, log, max_windows: int) -> dict:
    from ronin_cli.core.features import features_in_frame, model_inputs
    from ronin_cli.core.input_frames import model_windows
    from ronin_cli.inference.model import load_model
    from ronin_cli.inference.runner import _run, window_starts
    from ronin_cli.predict import PredictConfig, predict

    model = load_model(model_path, threads=1)
    info = model.info
    inputs = model_inputs(log, info.sample_rate_hz, "device")
    uniform = inputs.uniform
    features = features_in_frame(inputs, info.frame)
    starts = window_starts(features.shape[0], info.window, info.stride)[:max_windows]
    windows = model_windows(features, starts, info.window, info.frame, inputs.quat_wxyz)
    outputs = _run(model, windows)[0]
    task_config = PredictConfig(method="model", model=model_path, orientation="device", heading="off", threads=1,
                                 direction_span_s=0.0)
    if info.task == "heading":
        from ronin_cli.inference.runner import predict_per_frame

        velocity = predict_per_frame(model, uniform.time_s, features)   # per-frame (sin, cos)
        xy = np.zeros_like(velocity)
    else:
        traj = predict(log, task_config)
        velocity, xy = traj.v_m_s, traj.xy_m
    return {"model": info, "uniform_time_s": uniform.time_s, "quat_wxyz": inputs.quat_wxyz, "features": features,
            "starts": starts, "windows": windows, "outputs": outputs, "velocity_m_s": velocity, "xy_m": xy}


def _rounded(values, decimals: int = 7) -> list:
    """Nested lists of ``values`` rounded to ``decimals`` places (the vectors stay readable and
    small; 1e-7 is far below every tolerance)."""
    return np.round(np.asarray(values, dtype=np.float64), decimals).tolist()


def write_golden(model_path: str, out_path: str | None = None, max_windows: int = 6) -> str:
    """Write the vectors of ``model_path`` (default: ``golden_path``); returns the path."""
    from ronin_cli.inference.model import load_model
    from ronin_cli.io.writers import atomic_output

    info = load_model(model_path).info
    log = _walk(seconds=max(8.0, 1.5 * info.window / info.sample_rate_hz + 2.0))
    r = _rounded
    # the raw samples as written are the ones every later stage is computed from
    log = type(log)(source=log.source, format=log.format, t0_s=0.0, time_s=np.asarray(r(log.time_s, 9)),
                    gyro_rad_s=np.asarray(r(log.gyro_rad_s)), acc_m_s2=np.asarray(r(log.acc_m_s2)),
                    quat_wxyz=np.asarray(r(log.quat_wxyz, 9)))
    stages = _stages(model_path, log, max_windows)
    info = stages["model"]
    tolerance = dict(TOLERANCE)
    if "ronin.quantization" in info.metadata:
        tolerance = quantized_tolerance(model_path, float(log.time_s[-1] - log.time_s[0]))
    payload = {
        "format": FORMAT, "model": os.path.basename(model_path), "contract": __doc__,
        "metadata": info.metadata, "tolerance": tolerance, "written_on": int8_kernel_path(),
        "raw": {"time_s": log.time_s.tolist(), "gyro_rad_s": log.gyro_rad_s.tolist(),
                "acc_m_s2": log.acc_m_s2.tolist(), "quat_wxyz": log.quat_wxyz.tolist()},
        "uniform": {"time_s": r(stages["uniform_time_s"], 9), "quat_wxyz": r(stages["quat_wxyz"], 9),
                    "features": r(stages["features"])},
        "windows": {"starts": stages["starts"].tolist(), "inputs": r(stages["windows"])},
        "outputs": r(stages["outputs"]),
        "trajectory": {"velocity_m_s": r(stages["velocity_m_s"]), "xy_m": r(stages["xy_m"])},
    }
    path = out_path or golden_path(model_path)
    os.makedirs(os.path.dirname(path), exist_ok=True)
    with atomic_output(path) as handle:
        json.dump(payload, handle, separators=(",", ":"))
    return path


@dataclass(frozen=True)
class StageCheck:
    stage: str
    max_abs_diff: float
    tolerance: float

    @property
    def ok(self) -> bool:
        return self.max_abs_diff <= self.tolerance


def verify(model_path: str, vectors_path: str | None = None) -> list[StageCheck]:
    """Recompute each stage of ``model_path`` from its vectors' raw samples and compare."""
    from ronin_cli.imulog import ImuLog
    from ronin_cli.inference.model import load_model

    load_model(model_path)   # a file that is no ronin model is said so first
    path = vectors_path or golden_path(model_path)
    if not os.path.exists(path):
        raise RoninError("no golden vectors for this model", path=path,
                         hint="Write them with `ronin verify MODEL --write`")
    try:
        with open(path, encoding="utf-8") as handle:
            vectors = json.load(handle)
    except (OSError, ValueError) as exc:
        raise RoninError(f"cannot read the vectors ({exc})", path=path) from None
    if vectors.get("format") != FORMAT:
        raise RoninError(f"not a golden-vectors file (format {vectors.get('format')!r})", path=path)
    raw = vectors["raw"]
    log = ImuLog(source=path, format="ronin-csv", t0_s=0.0, time_s=np.asarray(raw["time_s"]),
                 gyro_rad_s=np.asarray(raw["gyro_rad_s"]), acc_m_s2=np.asarray(raw["acc_m_s2"]),
                 quat_wxyz=np.asarray(raw["quat_wxyz"]))
    stages = _stages(model_path, log, len(vectors["windows"]["starts"]))
    checks = []
    expected = {"features": vectors["uniform"]["features"], "windows": vectors["windows"]["inputs"],
                "outputs": vectors["outputs"], "velocity_m_s": vectors["trajectory"]["velocity_m_s"],
                "xy_m": vectors["trajectory"]["xy_m"]}
    for stage, want in expected.items():
        got = np.asarray(stages[stage], dtype=np.float64)
        want_a = np.asarray(want, dtype=np.float64)
        tol = float(vectors.get("tolerance", TOLERANCE).get(stage, TOLERANCE[stage]))
        diff = float(np.max(np.abs(got - want_a))) if got.shape == want_a.shape else float("inf")
        checks.append(StageCheck(stage, diff, tol))
    return checks
