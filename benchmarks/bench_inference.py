"""Per-window inference of every shipped model and precision, against PyTorch eager, same run.

    python benchmarks/bench_inference.py [--models resnet,resnet_int8,...] [--out runs/bench_inference.json]
    python benchmarks/bench_inference.py --streaming-only [--fuse-every 30] [--no-sigmas]

For each model: file size; throughput (windows/s, batch 512, onnxruntime on all cores); batch-1
latency (median and p99 over --latency-runs calls, one thread); the same architecture in
PyTorch eager (random weights: the cost of a network does not depend on its values) at the same
settings, for the ratio; and a streaming figure: ``StreamingPredictor`` fed one sample at a time
(one thread), the time from a window-completing sample's arrival to its position's return. Also this
CPU's sgemm rate (torch.mm, 2048^3 float32, all cores) and the fraction of it the fp32 ResNet's
convolutions reach (its multiply-adds x 2 x windows/s). Prints the CPU and its instruction set
(AVX2 / AVX-512 / VNNI): int8 gains need the int8 dot-product instructions.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import sys
import time

import numpy as np

sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))

from benchmarks.bench_jobs import cpu_description  # noqa: E402
from ronin_cli.inference.model import load_model  # noqa: E402
from ronin_cli.shipped import SHIPPED_NAMES, shipped_model_path  # noqa: E402


def _inputs(info, batch: int) -> np.ndarray:
    x = np.random.default_rng(0).normal(0, 1, (batch, 6, info.window)).astype(np.float32)
    x[:, 5] += 9.8
    return x


def _throughput(run, x: np.ndarray, seconds: float = 3.0) -> float:
    run(x)  # warm-up
    count, began = 0, time.perf_counter()
    while time.perf_counter() - began < seconds:
        run(x)
        count += x.shape[0]
    return count / (time.perf_counter() - began)


def _latency(run, x: np.ndarray, runs: int) -> tuple[float, float]:
    for _ in range(10):
        run(x)
    times = []
    for _ in range(runs):
        tick = time.perf_counter()
        run(x)
        times.append(time.perf_counter() - tick)
    return statistics.median(times) * 1e3, float(np.percentile(times, 99)) * 1e3


def _ort(path: str, threads: int):
    model = load_model(path, threads=threads)
    name = model.info.input_name
    return lambda x: model.session.run(None, {name: x}), model.info


def _torch_model(info):
    """The architecture of an exported model in PyTorch (random weights), or None (RIDI)."""
    try:
        import torch  # noqa: F401

        from ronin_training.config import load_config
        from ronin_training.models import build_model
    except ImportError:
        return None
    if info.architecture not in ("resnet", "resnet_light", "lstm", "tcn", "ionet", "heading"):
        return None
    config = load_config(None, (f"model.window={info.window}", f'model.frame="{info.frame}"'), info.architecture)
    model = build_model(config.model)
    model.eval()
    return model


def _macs(model, window: int) -> int:
    """Multiply-adds of one window through the convolutions and linear layers (forward hooks)."""
    import torch
    from torch import nn

    total = [0]

    def hook(module, inputs, output):
        if isinstance(module, (nn.Conv1d, nn.Conv2d)):
            kernel = int(np.prod(module.kernel_size))
            total[0] += output.numel() * (module.in_channels // module.groups) * kernel
        elif isinstance(module, nn.Linear):
            total[0] += output.numel() * module.in_features

    counted = (nn.Conv1d, nn.Conv2d, nn.Linear)
    handles = [m.register_forward_hook(hook) for m in model.modules() if isinstance(m, counted)]
    with torch.no_grad():
        model(torch.zeros(1, 6, window))
    for h in handles:
        h.remove()
    return total[0]


def _sgemm_gflops(threads: int) -> float:
    import torch

    torch.set_num_threads(threads)
    a, b = torch.randn(2048, 2048), torch.randn(2048, 2048)
    torch.mm(a, b)
    best = 0.0
    for _ in range(5):
        tick = time.perf_counter()
        torch.mm(a, b)
        best = max(best, 2 * 2048 ** 3 / (time.perf_counter() - tick) / 1e9)
    return best


def _streaming_ms(name: str, seconds: float = 120.0, repeats: int = 5,
                  fuse_every_s: float | None = None, sigmas: bool = True) -> tuple[float, float, float] | None:
    """StreamingPredictor fed one sample at a time (one thread), ``repeats`` fresh streams of
    ``seconds``: the median and p99 time, ms, from the arrival of a sample that completes a
    window to the return of what it makes final (resampling, rotation, the window's model call,
    interpolation, direction fusion and integration), and the compute per velocity: the time of
    every push (those that only buffer a sample included) over the windows run (each window is
    one velocity; the direction fusion only delays it), the least of the repeats (these machines
    are shared: the least is the one least disturbed). With ``fuse_every_s``, every push's rows also
    go through the forward filter (``core.fusion.StreamingFusion``, as ``ronin stream --fuse`` runs
    it) with fixes from the walk's truth that often."""
    from ronin_cli.core.fusion import Fixes, FusionConfig, StreamingFusion
    from ronin_cli.errors import RoninError
    from ronin_cli.simulate import SimConfig, simulate_walk
    from ronin_cli.streaming import StreamingPredictor

    try:
        StreamingPredictor(name, orientation="device", threads=1)
    except RoninError:
        return None
    emitting, per_velocity = [], []
    for repeat in range(repeats):
        predictor = StreamingPredictor(name, orientation="device", threads=1, sigmas=sigmas)
        seq = simulate_walk(SimConfig(duration_s=seconds, rate_hz=predictor.rate_hz, seed=2 + repeat))
        fusion = None
        if fuse_every_s:
            at = np.arange(0, seq.time_s.shape[0], int(round(fuse_every_s * predictor.rate_hz)))
            fusion = StreamingFusion(Fixes(seq.time_s[at], seq.body_pos_m[at, :2], np.full(at.shape[0], 1.0)),
                                     FusionConfig(correlation_s=predictor.window / predictor.rate_hz))
        total, windows = 0.0, 0
        for i in range(seq.time_s.shape[0]):   # one sample at a time, as a phone delivers them
            before = predictor.windows_run
            tick = time.perf_counter()
            out = predictor.push(seq.time_s[i], seq.gyro_rad_s[i], seq.acc_m_s2[i], seq.game_rv_wxyz[i])
            if fusion is not None and len(out):
                fusion.push(out.time_s, out.xy_m, out.v_m_s, out.window_last, out.sigma_v_m_s)
            elapsed = time.perf_counter() - tick
            total += elapsed
            if predictor.windows_run != before:
                emitting.append(elapsed)
                windows += predictor.windows_run - before
        if windows:
            per_velocity.append(total / windows)
    if not emitting:
        return None
    return (statistics.median(emitting) * 1e3, float(np.percentile(emitting, 99)) * 1e3, min(per_velocity) * 1e3)


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--models", default=",".join(n for n in SHIPPED_NAMES if shipped_model_path(n)))
    ap.add_argument("--threads", type=int, default=os.cpu_count() or 1, help="threads for throughput")
    ap.add_argument("--latency-runs", type=int, default=300)
    ap.add_argument("--out", default="runs/bench_inference.json")
    ap.add_argument("--streaming-only", action="store_true",
                    help="only the streaming figures (single-thread; fair beside a job on another core)")
    ap.add_argument("--no-sigmas", action="store_true", help="streaming: without the sigmas (ronin stream --no-sigmas)")
    ap.add_argument("--fuse-every", type=float, default=None, metavar="S",
                    help="streaming: also run the forward filter with fixes every S seconds (ronin stream --fuse)")
    args = ap.parse_args()
    if args.streaming_only:
        print(f"CPU: {cpu_description()}")
        print("| model | stream latency ms (median / p99) | stream ms per velocity |\n| --- | ---: | ---: |")
        found = {}
        for name in args.models.split(","):
            stream = _streaming_ms(name, fuse_every_s=args.fuse_every, sigmas=not args.no_sigmas)
            if stream:
                found[name] = dict(zip(("stream_ms_median", "stream_ms_p99", "stream_ms_per_velocity"), stream))
                print(f"| {name} | {stream[0]:.2f} / {stream[1]:.2f} | {stream[2]:.2f} |", flush=True)
        os.makedirs(os.path.dirname(args.out) or ".", exist_ok=True)
        with open(args.out, "w", encoding="utf-8") as handle:
            json.dump({"cpu": cpu_description(), "streaming": found}, handle, indent=1)
        return
    cpu = cpu_description()
    print(f"CPU: {cpu}")
    sgemm = None
    try:
        sgemm = _sgemm_gflops(args.threads)
        print(f"sgemm (torch.mm 2048^3, {args.threads} threads): {sgemm:.1f} GFLOP/s")
    except ImportError:
        pass
    rows = []
    for name in args.models.split(","):
        path = shipped_model_path(name)
        if path is None:
            continue
        run, info = _ort(path, args.threads)
        run1, _ = _ort(path, 1)
        batch = 512 if info.output_timing == "window_mean" else 64
        row = {"model": name, "size_mb": os.path.getsize(path) / 1e6, "window": info.window, "batch": batch,
               "quantization": info.metadata.get("ronin.quantization", "fp32")}
        row["ort_windows_per_s"] = _throughput(run, _inputs(info, batch))
        row["ort_b1_median_ms"], row["ort_b1_p99_ms"] = _latency(run1, _inputs(info, 1), args.latency_runs)
        torch_model = _torch_model(info) if "ronin.quantization" not in info.metadata else None
        if torch_model is not None:
            import torch

            def eager(x, model=torch_model):
                with torch.no_grad():
                    return model(torch.from_numpy(x))

            torch.set_num_threads(args.threads)
            row["torch_windows_per_s"] = _throughput(eager, _inputs(info, batch))
            torch.set_num_threads(1)
            row["torch_b1_median_ms"], row["torch_b1_p99_ms"] = _latency(eager, _inputs(info, 1), args.latency_runs)
            row["ort_over_torch_throughput"] = row["ort_windows_per_s"] / row["torch_windows_per_s"]
            macs = _macs(torch_model, info.window)
            row["macs_per_window"] = macs
            if sgemm:
                row["fraction_of_sgemm"] = 2 * macs * row["ort_windows_per_s"] / (sgemm * 1e9)
        stream = _streaming_ms(name)
        row["stream_ms_median"], row["stream_ms_p99"], row["stream_ms_per_velocity"] = stream or (None, None, None)
        rows.append(row)
        print(json.dumps({k: (round(v, 4) if isinstance(v, float) else v) for k, v in row.items()}), flush=True)
    print("\n| model | size MB | windows/s (batch) | b1 median / p99 ms | torch windows/s | ort/torch | "
          "of sgemm | stream latency ms (median / p99) | stream ms per velocity |")
    print("| --- | ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: |")
    for r in rows:
        def f(key, digits=2, r=r):
            value = r.get(key)
            return "-" if value is None else f"{value:.{digits}f}"
        print(f"| {r['model']} | {r['size_mb']:.2f} | {r['ort_windows_per_s']:.0f} ({r['batch']}) | "
              f"{r['ort_b1_median_ms']:.2f} / {r['ort_b1_p99_ms']:.2f} | {f('torch_windows_per_s', 0)} | "
              f"{f('ort_over_torch_throughput')} | {f('fraction_of_sgemm')} | "
              f"{f('stream_ms_median')} / {f('stream_ms_p99')} | {f('stream_ms_per_velocity')} |")
    os.makedirs(os.path.dirname(args.out) or ".", exist_ok=True)
    with open(args.out, "w", encoding="utf-8") as handle:
        json.dump({"cpu": cpu, "sgemm_gflops": sgemm, "threads": args.threads, "models": rows}, handle, indent=1)


if __name__ == "__main__":
    main()
