"""The candidates table of benchmarks/issue8_candidates.sh (markdown on stdout)."""

from __future__ import annotations

import json
import os
import sys

ROWS = [("hacf_device", "HACF ResNet (the default before issue 8), device orientation (the old `auto`)"),
        ("hacf_auto", "HACF ResNet, orientation `auto` (device's own unless it departs from its gyro, else AHRS)"),
        ("s1_dh_device", "device-heading ResNet stage 1 (epoch 9), device orientation"),
        ("s1_dh_auto", "device-heading ResNet stage 1 (epoch 9), orientation `auto`"),
        ("s2_dh_device", "device-heading ResNet stage 2 (speed augmentation), device orientation"),
        ("s2_dh_auto", "device-heading ResNet stage 2, orientation `auto` (the default of sessions 4-6)"),
        ("drop2_auto", "stage 3 after its first 2 epochs (session 6), orientation `auto`"),
        ("mix_auto", "stage 3 alternative: + simulated placements, heading dropout 0.25, 1 epoch, `auto`"),
        ("dh_device", "device-heading ResNet stage 3 (heading dropout 0.5, epoch 4), device orientation"),
        ("dh_auto", "device-heading ResNet stage 3, orientation `auto` (the default of session 7)"),
        ("fused_device", "stage 3 + direction fusion (10 s), device orientation"),
        ("fused_auto", "**stage 3 + direction fusion (device heading + the network's offset over 10 s), `auto`: "
                       "the default**"),
        ("pdr_device", "PDR, device orientation"),
        ("pdr_auto", "PDR, orientation `auto`"),
        ("s1_dh_auto_sync", "device-heading ResNet stage 1, `auto`, `--sync-gt` (ground truth re-paired)"),
        ("s2_dh_auto_sync", "device-heading ResNet stage 2, `auto`, `--sync-gt` (ground truth re-paired)"),
        ("dh_auto_sync", "device-heading ResNet stage 3, `auto`, `--sync-gt` (ground truth re-paired)"),
        ("fused_auto_sync", "stage 3 + direction fusion, `auto`, `--sync-gt`"),
        ("pdr_auto_sync", "PDR, `auto`, `--sync-gt`")]


def main() -> None:
    folder = sys.argv[1]
    runs = {}
    for key, _ in ROWS:
        path = os.path.join(folder, f"cand_{key}.json")
        if os.path.exists(path):
            with open(path, encoding="utf-8") as handle:
                runs[key] = {r["sequence"]: r for r in json.load(handle)["sequences"]}
    sequences = list(runs["dh_auto"])
    print("## Candidates on the OxIOD validation split (through `ronin evaluate`, ONNX)\n")
    print("Mean ATE / RTE (m, first5m alignment) of every candidate tried, and on how many of the "
          f"{len(sequences)} sequences it beats PDR with the same orientation policy. Reproduce with "
          "`bash benchmarks/issue8_candidates.sh`.\n")
    print("| candidate | mean ATE | mean RTE | ATE below PDR | RTE below PDR |")
    print("| --- | ---: | ---: | ---: | ---: |")
    for key, label in ROWS:
        if key not in runs:
            continue
        rows = runs[key]
        pdr = runs.get("pdr_auto_sync" if key.endswith("sync") else
                       ("pdr_device" if key.endswith("device") else "pdr_auto"), {})  # same orientation
        ate = sum(r["ate_m"] for r in rows.values()) / len(rows)
        rte = sum(r["rte_m"] for r in rows.values()) / len(rows)
        beats = (f"{sum(rows[s]['ate_m'] < pdr[s]['ate_m'] for s in sequences if s in pdr)}/{len(sequences)}",
                 f"{sum(rows[s]['rte_m'] < pdr[s]['rte_m'] for s in sequences if s in pdr)}/{len(sequences)}")
        if key.startswith("pdr"):
            beats = ("-", "-")
        print(f"| {label} | {ate:.2f} | {rte:.2f} | {beats[0]} | {beats[1]} |")
    print("\nPer sequence, ATE / RTE (m):\n")
    keys = [k for k, _ in ROWS if k in runs]
    print("| sequence | " + " | ".join(keys) + " |")
    print("| --- |" + " ---: |" * len(keys))
    for s in sequences:
        print(f"| {s} | " + " | ".join(f"{runs[k][s]['ate_m']:.2f} / {runs[k][s]['rte_m']:.2f}" for k in keys) + " |")


if __name__ == "__main__":
    main()
