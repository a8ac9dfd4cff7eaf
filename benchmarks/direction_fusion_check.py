"""Walking direction from the device heading + the network's averaged offset, per span.

    python benchmarks/direction_fusion_check.py --model models/ronin_resnet.onnx --spans 0,3,5,10,20 \
        --out runs/direction_fusion.json

For each span S (seconds; 0 = the network's own direction, ``core.direction.fuse_direction``):
mean ATE / RTE over the OxIOD validation walks replayed with the phone turned by each angle
(``turned_phone_check.turned``), and mean ATE over the simulator's placement walks
(``placement_check``'s, regenerated under ``--sim-root`` when missing). Every span is a full
``ronin evaluate`` library call (first5m alignment), so the network runs once per log and span.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
from dataclasses import replace

import numpy as np

sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))

from placement_check import placement_walks  # noqa: E402
from turned_phone_check import turned  # noqa: E402

from ronin_cli.evaluate import evaluate_log
from ronin_cli.io import read_log  # noqa: E402
from ronin_cli.io.sequence_list import read_list  # noqa: E402
from ronin_cli.predict import PredictConfig  # noqa: E402
from ronin_cli.simulate import PLACEMENTS  # noqa: E402


def sim_logs(root: str, per_placement: int, minutes: float) -> dict[str, dict]:
    """{placement: {name: ImuLog}} of ``placement_check``'s simulated walks."""
    return {placement: {name: read_log(os.path.join(root, name, "data.hdf5")) for name in names}
            for placement, names in placement_walks(root, per_placement, minutes).items()}


def score(logs: dict, config: PredictConfig, spans: list[float]) -> dict[float, list[tuple[float, float]]]:
    rows: dict[float, list[tuple[float, float]]] = {s: [] for s in spans}
    for name, log in logs.items():
        for s in spans:
            result, _ = evaluate_log(log, name, replace(config, direction_span_s=s), "first5m")
            rows[s].append((result.metrics.ate_m, result.metrics.rte_m))
    return rows


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--model", default="models/ronin_resnet.onnx")
    ap.add_argument("--spans", default="0,3,5,10,20", help="seconds, comma-separated")
    ap.add_argument("--angles", default="0,45,90,180", help="degrees, comma-separated")
    ap.add_argument("--root", default="$OXIOD_DIR")
    ap.add_argument("--list", default="$OXIOD_DIR/splits/val.txt")
    ap.add_argument("--sim-root", default="runs/sim_placements")
    ap.add_argument("--per-placement", type=int, default=4)
    ap.add_argument("--out", default="runs/direction_fusion.json")
    args = ap.parse_args()
    spans = [float(s) for s in args.spans.split(",")]
    angles = [float(a) for a in args.angles.split(",")]
    config = PredictConfig(method="model", model=args.model, heading="off", threads=1)
    table: dict = {"model": args.model, "oxiod": {}, "sim": {}}
    logs = {name: read_log(os.path.join(args.root, name)) for name in read_list(args.list)}
    for angle in angles:
        turned_logs = {name: turned(log, angle) for name, log in logs.items()}
        for s, rows in score(turned_logs, config, spans).items():
            ate, rte = np.mean(rows, axis=0)
            table["oxiod"].setdefault(f"{s:g}", {})[f"{angle:g}"] = {
                "ate_m": float(ate), "rte_m": float(rte), "per_sequence_ate_m": [float(r[0]) for r in rows]}
            print(f"oxiod turned {angle:4.0f} deg  span {s:4g} s  ATE {ate:5.2f}  RTE {rte:5.2f} m", flush=True)
    for placement, placement_logs in sim_logs(args.sim_root, args.per_placement, 3.0).items():
        for s, rows in score(placement_logs, config, spans).items():
            table["sim"].setdefault(f"{s:g}", {})[placement] = float(np.mean([r[0] for r in rows]))
            print(f"sim {placement:8s} span {s:4g} s  ATE {table['sim'][f'{s:g}'][placement]:6.2f} m", flush=True)
    print("\n| span s | " + " | ".join(f"OxIOD {a:g} deg" for a in angles) + " | mean ATE | "
          + " | ".join(PLACEMENTS) + " | sim mean |")
    print("| --- |" + " ---: |" * (len(angles) + len(PLACEMENTS) + 2))
    for s in spans:
        ox, sim = table["oxiod"][f"{s:g}"], table["sim"][f"{s:g}"]
        print(f"| {s:g} | " + " | ".join(f"{ox[f'{a:g}']['ate_m']:.2f} / {ox[f'{a:g}']['rte_m']:.2f}" for a in angles)
              + f" | {np.mean([ox[f'{a:g}']['ate_m'] for a in angles]):.2f} | "
              + " | ".join(f"{sim[p]:.2f}" for p in PLACEMENTS) + f" | {np.mean(list(sim.values())):.2f} |")
    os.makedirs(os.path.dirname(args.out) or ".", exist_ok=True)
    with open(args.out, "w", encoding="utf-8") as handle:
        json.dump(table, handle, indent=1)


if __name__ == "__main__":
    main()
