"""Does a model's path come out as long as the walk, from a stroll to a brisk walk? Simulated walkers
at fixed speeds, per placement.

    python benchmarks/speed_sweep.py --model resnet [--model runs/x.onnx] \
        [--speeds 0.5,0.7,0.9,1.1,1.3,1.5,1.7,1.8] [--placements reading,pocket,swing,bag] \
        [--walks 2] [--minutes 2] [--rate 100] [--root runs/speed_sweep] [--out runs/speed_sweep.json]

Each walk is ``ronin simulate``'s walker held at one speed (straight stretches and turns only: no
standing, sitting, side steps or running, so the speed is the one asked for), the phone kept in one
placement. The simulator's gait is physical: a faster walk is longer steps at a higher cadence
(1.3 steps/s at 0.5 m/s, 2.3 at 1.8), not a slow walk played faster. Every model and PDR runs
through ``ronin evaluate``'s library path; printed, per placement and speed, the median ratio of
the predicted to the true path length (positions a second apart): 1.00 is right, under 0.95 short.
Synthetic: it tells where a network's speed falls short of the walker's, not how a phone will do.
"""

from __future__ import annotations

import argparse
import json
import os
import sys

import numpy as np

sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))

from ronin_cli.evaluate import evaluate_dataset  # noqa: E402
from ronin_cli.predict import PredictConfig  # noqa: E402
from ronin_cli.shipped import model_labels  # noqa: E402
from ronin_cli.simulate import SimConfig, simulate_walk, write_sequence  # noqa: E402
from ronin_cli.simulate.config import MOTIONS  # noqa: E402

WALKING_ONLY = tuple(1.0 if m in ("straight", "turn") else 0.0 for m in MOTIONS)


def sweep_walks(root: str, speeds: list[float], placements: list[str], walks: int, minutes: float,
                rate_hz: float) -> dict[tuple[str, float], list[str]]:
    """{(placement, speed): [sequence names]} under ``root``, simulated (fixed seeds) the first time."""
    out: dict[tuple[str, float], list[str]] = {}
    for p_index, placement in enumerate(placements):
        for s_index, speed in enumerate(speeds):
            for k in range(walks):
                name = f"{placement}_{speed:.2f}_{k}"
                if not os.path.exists(os.path.join(root, name, "data.hdf5")):
                    seq = simulate_walk(SimConfig(duration_s=60 * minutes, rate_hz=rate_hz,
                                                  seed=5000 + 1000 * p_index + 10 * s_index + k,
                                                  speed_range_m_s=(speed, speed), motion_weights=WALKING_ONLY,
                                                  placements=(placement,), start_standing_s=1.0))
                    write_sequence(seq, root, name, csv=False)
                out.setdefault((placement, speed), []).append(name)
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--model", action="append", default=[], help="a shipped name or .onnx (repeatable)")
    ap.add_argument("--speeds", default="0.5,0.7,0.9,1.1,1.3,1.5,1.7,1.8", help="walking speeds, m/s")
    ap.add_argument("--placements", default="reading,pocket,swing,bag", help="phone placements")
    ap.add_argument("--walks", type=int, default=2, help="walks per speed and placement")
    ap.add_argument("--minutes", type=float, default=2.0, help="length of each walk")
    ap.add_argument("--rate", type=float, default=100.0, help="IMU rate of the walks (Hz)")
    ap.add_argument("--root", default="runs/speed_sweep", help="where the walks are written")
    ap.add_argument("--out", default="runs/speed_sweep.json")
    args = ap.parse_args()
    speeds = [float(s) for s in args.speeds.split(",")]
    placements = args.placements.split(",")
    walks = sweep_walks(args.root, speeds, placements, args.walks, args.minutes, args.rate)
    methods = {"pdr": PredictConfig(method="pdr", heading="off")}
    models = args.model or ["resnet"]
    for label, model in zip(model_labels(models), models):
        methods[label] = PredictConfig(method="model", model=model, heading="off")
    table: dict = {}
    for (placement, speed), names in walks.items():
        for label, config in methods.items():
            done = evaluate_dataset(args.root, names, config, "first5m")
            ratios = [r.length_ratio for r in done.results if r.length_ratio is not None]
            table.setdefault(label, {}).setdefault(placement, {})[f"{speed:.2f}"] = {
                "length_ratio_median": float(np.median(ratios)) if ratios else None,
                "ate_m_mean": float(np.mean([r.metrics.ate_m for r in done.results])) if done.results else None}
    os.makedirs(os.path.dirname(os.path.abspath(args.out)), exist_ok=True)
    with open(args.out, "w", encoding="utf-8") as handle:
        json.dump({"speeds": speeds, "placements": placements, "walks": args.walks, "minutes": args.minutes,
                   "rate_hz": args.rate, "table": table}, handle, indent=1)
    print("median predicted / true path length (1.00 = right)")
    print(f"{'method':<22} {'placement':<9} " + " ".join(f"{s:>5.2f}" for s in speeds))
    for label, per in table.items():
        for placement in placements:
            cells = [per[placement][f"{s:.2f}"]["length_ratio_median"] for s in speeds]
            shown = " ".join(f"{c:5.2f}" if c is not None else "    -" for c in cells)
            print(f"{label[:22]:<22} {placement:<9} {shown}")
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
