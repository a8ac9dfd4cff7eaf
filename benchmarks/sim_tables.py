"""Markdown Tables 2 and 3 (the paper's layout) from the JSON files of simulated_tables.sh.

    python benchmarks/sim_tables.py runs/sim_tables > models/notes/simulated_benchmark.md
"""

from __future__ import annotations

import csv
import json
import os
import sys

LISTS = (("test_seen", "Seen subjects"), ("test_unseen", "Unseen subjects"))
# (method as `ronin evaluate` names it, the JSON file part, column title)
POSITION = (("pdr", "baselines", "PDR"), ("ndi", "baselines", "NDI"), ("ronin-resnet", "resnet", "RoNIN ResNet"),
            ("ronin-lstm", "lstm", "RoNIN LSTM"), ("ronin-tcn", "tcn", "RoNIN TCN"))


def _means(path: str) -> dict[str, dict]:
    with open(path, encoding="utf-8") as handle:
        data = json.load(handle)
    return data.get("mean_by_method") or {data["sequences"][0]["method"]: data["mean"]}


def _count(path: str) -> int:
    with open(path, encoding="utf-8") as handle:
        return len({row["sequence"] for row in json.load(handle)["sequences"]})


def _training_rows(runs: str) -> list[str]:
    """One row per simulated training run: epochs, minutes, best validation loss, command."""
    rows = []
    for arch in ("resnet", "lstm", "tcn", "heading"):
        folder = os.path.join(runs, f"{arch}_sim")
        log_path = os.path.join(folder, "log.csv")
        if not os.path.exists(log_path):
            continue
        with open(log_path, encoding="utf-8") as handle:
            log = list(csv.DictReader(handle))
        command_path = os.path.join(folder, "train_command.txt")
        commands = "?"
        if os.path.exists(command_path):
            with open(command_path, encoding="utf-8") as handle:
                commands = handle.read().strip().replace("\n", "`, then `")
        minutes = sum(float(r["seconds"]) for r in log) / 60
        best = min(float(r["val_loss"]) for r in log)
        rows.append(f"| {arch} | {len(log)} | {minutes:.0f} | {best:.4f} | `{commands}` |")
    return rows


def main(folder: str) -> None:
    out = ["# Simulated benchmark: the paper's Tables 2 and 3 on SYNTHETIC data", "",
           "Every number below came from `bash benchmarks/simulated_tables.sh` (ONNX exports of the "
           "`runs/*_sim` checkpoints through `ronin evaluate`, alignment `first5m`), on "
           "`ronin simulate -o runs/simdata --subjects 30 --minutes 180 --seed 0`. Simulated "
           "pedestrians are not people: these tables check the pipeline end to end and compare "
           "methods on equal footing; they say nothing about accuracy on real phones.", "",
           "## Table 2: position (m, mean over sequences)", "",
           "| Test subjects | Metric | " + " | ".join(p[2] for p in POSITION) + " |",
           "|---|---|" + "---:|" * len(POSITION)]
    for listed, title in LISTS:
        n = _count(os.path.join(folder, f"table2_{listed}_baselines.json"))
        for metric, label in (("ate_m", "ATE"), ("rte_m", "RTE")):
            cells = [f"{_means(os.path.join(folder, f'table2_{listed}_{part}.json'))[method][metric]:.2f}"
                     for method, part, _ in POSITION]
            out.append(f"| {title} ({n} seq) | {label} | " + " | ".join(cells) + " |")
    out += ["", "## Table 3: body heading", "",
            "Baseline: the device heading aligned to the body heading on the first 5 s (the paper's). "
            "RoNIN heading: the network's heading rotated into the tracker's world by the yaw the "
            "recording states (info.json `yaw_offset_rad`).", "",
            "| Metric | Baseline, seen | Baseline, unseen | RoNIN heading, seen | RoNIN heading, unseen |",
            "|---|---:|---:|---:|---:|"]
    means = {listed: _means(os.path.join(folder, f"table3_{listed}.json"))["pdr"] for listed, _ in LISTS}
    for metric, label, fmt in (("heading_mse", "MSE (sin, cos)", "{:.3f}"), ("heading_mae_deg", "MAE (deg)", "{:.1f}")):
        cells = [fmt.format(means[listed]["baseline_" + metric]) for listed, _ in LISTS]
        cells += [fmt.format(means[listed][metric]) for listed, _ in LISTS]
        out.append(f"| {label} | " + " | ".join(cells) + " |")
    out += ["", "## Training (2 CPU cores, no GPU; the runs shared the cores)", "",
            "| Network | Epochs | Minutes | Best val loss | Command |", "|---|---:|---:|---:|---|",
            *_training_rows("runs"), "",
            "## What the simulator does not model", "",
            "- The simulated game rotation vector has yaw drift but no tilt error, so gravity is "
            "removed exactly: NDI (double integration) drifts far less here than on real phones "
            "(on OxIOD's validation split it reaches 1,509 m ATE).",
            "- PDR moves along the device heading; the simulator re-grips the phone every 20-90 s, "
            "so PDR's heading is wrong for long stretches, which is the point of Table 3's baseline."]
    print("\n".join(out))


if __name__ == "__main__":
    main(sys.argv[1] if len(sys.argv) > 1 else "runs/sim_tables")
