"""Velocity networks per phone placement, on simulated walks (the only data with every placement).

    python benchmarks/placement_check.py --model models/ronin_resnet.onnx --model runs/old_resnet.onnx \
        --per-placement 4 --minutes 3 --out runs/placements.json

Each placement of ``ronin simulate`` (reading, swing, pocket, bag, body) gets its own walks: the
phone stays in that placement, re-gripped every 20-90 s (a fresh yaw relative to the body each
time). Every model and PDR run through ``ronin evaluate``'s library path (first5m alignment);
printed: mean ATE (m) per placement and method. The walks are synthetic: the table says whether
a method breaks in a placement, not how it does on real phones.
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
from ronin_cli.simulate import PLACEMENTS, SimConfig, simulate_walk, write_sequence  # noqa: E402


def placement_walks(root: str, per_placement: int, minutes: float, rate_hz: float = 100.0) -> dict[str, list[str]]:
    """{placement: [sequence names]} of the simulated walks under ``root``, each simulated (fixed
    seeds) and written there the first time it is asked for."""
    names: dict[str, list[str]] = {}
    for p_index, placement in enumerate(PLACEMENTS):
        for k in range(per_placement):
            name = f"{placement}_{k}"
            if not os.path.exists(os.path.join(root, name, "data.hdf5")):
                seq = simulate_walk(SimConfig(duration_s=60 * minutes, rate_hz=rate_hz,
                                              seed=1000 + 100 * p_index + k, placements=(placement,)))
                write_sequence(seq, root, name, csv=False)
            names.setdefault(placement, []).append(name)
    return names


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--model", action="append", default=[], help="ONNX model (repeat)")
    ap.add_argument("--per-placement", type=int, default=4)
    ap.add_argument("--minutes", type=float, default=3.0)
    ap.add_argument("--rate", type=float, default=100.0)
    ap.add_argument("--root", default="runs/sim_placements")
    ap.add_argument("--out", default="runs/placements.json")
    ap.add_argument("--threads", type=int, default=1)
    args = ap.parse_args()
    names = placement_walks(args.root, args.per_placement, args.minutes, args.rate)
    methods = [("pdr", PredictConfig(method="pdr", heading="off"))]
    methods += [(label, PredictConfig(method="model", model=m, heading="off", threads=args.threads, stride=10))
                for label, m in zip(model_labels(args.model), args.model)]
    table: dict[str, dict[str, float]] = {}
    for placement, seqs in names.items():
        for label, config in methods:
            result = evaluate_dataset(args.root, seqs, config, "first5m")
            table.setdefault(placement, {})[label] = float(np.mean([r.metrics.ate_m for r in result.results]))
            print(f"{placement:8s} {label:28s} ATE {table[placement][label]:6.2f} m "
                  f"({len(result.results)} walks, {len(result.failures)} failed)", flush=True)
    labels = [m[0] for m in methods]
    print("\n| placement | " + " | ".join(labels) + " |")
    print("| --- |" + " ---: |" * len(labels))
    for placement, row in table.items():
        print(f"| {placement} | " + " | ".join(f"{row[lab]:.2f}" for lab in labels) + " |")
    with open(args.out, "w", encoding="utf-8") as handle:
        json.dump({"ate_m": table, "per_placement": args.per_placement, "minutes": args.minutes}, handle, indent=1)


if __name__ == "__main__":
    main()
