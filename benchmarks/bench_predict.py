"""How long `ronin predict` takes on a 10-minute 200 Hz log, per stage.

    python benchmarks/bench_predict.py [--model models/ronin_resnet.onnx] [--minutes 10] [--repeat 3]

Stages: read (CSV parse + validation), preprocess (resample to the model rate + orientation),
features (world-frame rotation), infer (windowing + batched onnxruntime), integrate, heading
(the body-heading network, when one is shipped or given with --heading PATH; --heading off skips
it), write (CSV).
The log is SYNTHETIC (ronin_cli.simulate), written once to a temp folder. Reports the median of
--repeat runs of each stage.
"""

from __future__ import annotations

import argparse
import os
import statistics
import tempfile
import time

from ronin_cli.io import read_log
from ronin_cli.io.writers import write_trajectory_csv
from ronin_cli.predict import PredictConfig, predict
from ronin_cli.shipped import resolve_model
from ronin_cli.simulate import SimConfig, simulate_walk, write_sequence


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--model", default="resnet", help="shipped name or .onnx path (a window model)")
    parser.add_argument("--minutes", type=float, default=10.0)
    parser.add_argument("--rate", type=float, default=200.0)
    parser.add_argument("--repeat", type=int, default=3)
    parser.add_argument("--threads", type=int, default=None)
    parser.add_argument("--stride", type=int, default=None)
    parser.add_argument("--heading", default="auto", help="auto (the shipped heading model), off, or a path")
    args = parser.parse_args()

    model = resolve_model(args.model)
    with tempfile.TemporaryDirectory() as tmp:
        seq = simulate_walk(SimConfig(duration_s=args.minutes * 60, rate_hz=args.rate, seed=1))
        csv_path = write_sequence(seq, tmp, "bench")[0]
        size_mb = os.path.getsize(csv_path) / 1e6
        stages: dict[str, list[float]] = {}
        for _ in range(args.repeat):
            tick = time.perf_counter()
            log = read_log(csv_path)
            stages.setdefault("read", []).append(time.perf_counter() - tick)
            traj = predict(log, PredictConfig(method="model", model=model, threads=args.threads,
                                              stride=args.stride, heading=args.heading))
            for name, seconds in traj.timings_s.items():
                stages.setdefault(name, []).append(seconds)
            tick = time.perf_counter()
            write_trajectory_csv(os.path.join(tmp, "traj.csv"), traj.time_s, traj.xy_m, traj.v_m_s,
                                 traj.heading_rad)
            stages.setdefault("write", []).append(time.perf_counter() - tick)
    print(f"log: {args.minutes:g} min at {args.rate:g} Hz = {log.n_frames:,} frames ({size_mb:.1f} MB CSV); "
          f"model {model} at {traj.rate_hz:g} Hz; {os.cpu_count()} CPUs; median of {args.repeat}")
    total = 0.0
    for name in ("read", "preprocess", "features", "infer", "integrate", "heading", "write"):
        if name in stages:
            median = statistics.median(stages[name])
            total += median
            print(f"  {name:<11} {median * 1000:9.1f} ms")
    print(f"  {'total':<11} {total * 1000:9.1f} ms")


if __name__ == "__main__":
    main()
