"""Training throughput: a step with data loading vs the same step on a batch already in memory.

    python benchmarks/bench_training.py [--arch resnet] [--steps 30] [--config configs/resnet.toml]
        [--precision fp32|bf16|both]

"with data" = draw window starts, gather the windows from the strided view, build targets,
random HACF rotation, forward, backward, Adam step. "bare" = forward, backward, Adam step on one
fixed tensor. Both are timed in the same run, interleaved in blocks, after warm-up. Uses the
config's dataset (OxIOD by default, through the feature cache) or, with --synthetic, simulated
walks.
"""

from __future__ import annotations

import argparse
import tempfile
import time

import numpy as np
import torch
from torch import nn

from ronin_training.config import load_config
from ronin_training.data import WindowBank, load_sequences, read_names
from ronin_training.models import build_model
from ronin_training.train import predict_mean_velocity, random_hacf, target_span, training_precision


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--arch", default="resnet")
    parser.add_argument("--config", default=None)
    parser.add_argument("--steps", type=int, default=30)
    parser.add_argument("--synthetic", action="store_true")
    parser.add_argument("--threads", type=int, default=0)
    parser.add_argument("--precision", default="fp32", choices=["fp32", "bf16", "both"],
                        help="the step's autocast (optim.precision); both: fp32 and bf16 bare steps interleaved")
    args = parser.parse_args()
    if args.threads:
        torch.set_num_threads(args.threads)
    config = load_config(args.config or f"configs/{args.arch}_oxiod.toml", (), args.arch)
    if args.synthetic:
        from ronin_cli.simulate import SimConfig, simulate_walk, write_sequence

        tmp = tempfile.mkdtemp()
        for i in range(3):
            write_sequence(simulate_walk(SimConfig(duration_s=300, rate_hz=config.data.rate_hz, seed=i)), tmp, f"s{i}")
        from dataclasses import replace

        data = replace(config.data, root=tmp, cache_dir=tmp + "/cache", max_tilt_residual_deg=180.0,
                       min_coherence=0.0)
        sequences = load_sequences(["s0", "s1", "s2"], data, lambda *_: None)
    else:
        sequences = load_sequences(read_names(config.data.train_list), config.data, lambda *_: None)
    bank = WindowBank(sequences, config.model.window)
    model = build_model(config.model)
    span = target_span(config, model)
    optimizer = torch.optim.Adam(model.parameters(), lr=1e-4)
    rng = np.random.default_rng(0)
    generator = torch.Generator().manual_seed(0)
    stride_range = None if config.model.arch == "resnet" else (50, 150)
    starts = bank.starts(config.data.train_stride, rng, stride_range)
    batch = config.optim.batch_size
    fixed_x, fixed_y = (torch.from_numpy(a) for a in bank.batch(starts[:batch], span))

    precision = "fp32" if args.precision == "both" else args.precision

    def step(x, y, precision=precision):
        with training_precision(precision):
            loss = nn.functional.mse_loss(predict_mean_velocity(model, x, span), y)
        optimizer.zero_grad(set_to_none=True)
        loss.backward()
        optimizer.step()

    def with_data():
        chunk = starts[rng.integers(0, starts.shape[0], batch)]
        x, y = bank.batch(chunk, span)
        x, y = random_hacf(torch.from_numpy(x), torch.from_numpy(y), generator)
        step(x, y)

    def bare():
        step(fixed_x, fixed_y)

    def bare_bf16():
        step(fixed_x, fixed_y, "bf16")

    steps = [("with data", with_data), ("bare", bare)]
    if args.precision == "both":
        steps.append(("bare bf16", bare_bf16))
    for _ in range(3):
        for _, fn in steps:
            fn()
    timings: dict[str, list[float]] = {name: [] for name, _ in steps}
    block = 5
    for _ in range(max(1, args.steps // block)):
        for name, fn in steps:
            tick = time.perf_counter()
            for _ in range(block):
                fn()
            timings[name].append((time.perf_counter() - tick) / block)
    loading = []
    for _ in range(50):
        tick = time.perf_counter()
        chunk = starts[rng.integers(0, starts.shape[0], batch)]
        x, y = bank.batch(chunk, span)
        random_hacf(torch.from_numpy(x), torch.from_numpy(y), generator)
        loading.append(time.perf_counter() - tick)
    per_step = {k: float(np.median(v)) for k, v in timings.items()}
    print(f"{config.model.arch}, batch {batch}, window {config.model.window}, {torch.get_num_threads()} threads, "
          f"{bank.features.shape[0]:,} frames in the bank")
    for name, seconds in per_step.items():
        print(f"  {name:<10} {seconds * 1000:8.1f} ms/step  {batch / seconds:8.0f} windows/s")
    print(f"  loading alone {np.median(loading) * 1000:6.2f} ms/batch")
    print(f"  ratio with-data / bare throughput: {per_step['bare'] / per_step['with data']:.3f}")
    if "bare bf16" in per_step:
        print(f"  bf16 autocast / fp32 throughput (bare steps): {per_step['bare'] / per_step['bare bf16']:.3f}")


if __name__ == "__main__":
    main()
