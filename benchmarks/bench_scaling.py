"""How `ronin simulate` and `ronin predict` (heading network on) grow with the length of a walk.

    python benchmarks/bench_scaling.py [--minutes 10,40,160] [--rate 200] [--out runs/bench_scaling.json]

For each length: `ronin simulate -o DIR --minutes M` (one SYNTHETIC walk, ronin CSV + HDF5, made and
written in 10-minute segments), then `ronin predict DIR/walk.csv -o traj.csv` with the shipped
defaults (the ResNet and the body-heading network) on the whole log, and with `--chunked` (the same
two networks, block by block), each in a fresh process: wall time and peak RSS (the child's VmHWM).
Prints the table, the time per minute of walk (flat when the cost is linear) and the memory added per
minute (about zero when it is bounded).
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import tempfile

sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))

from benchmarks.bench_jobs import cpu_description  # noqa: E402
from benchmarks.bench_memory import _run  # noqa: E402


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--minutes", default="10,40,160", help="walk lengths, comma-separated")
    ap.add_argument("--rate", type=float, default=200.0, help="IMU rate of the simulated walks (Hz)")
    ap.add_argument("--out", default="runs/bench_scaling.json")
    args = ap.parse_args()
    rows = []
    print(f"CPU: {cpu_description()}")
    print("| minutes | command | seconds | s per minute | peak RSS MB |\n| ---: | --- | ---: | ---: | ---: |")
    with tempfile.TemporaryDirectory() as tmp:
        for minutes in (float(m) for m in args.minutes.split(",")):
            folder = os.path.join(tmp, f"walk_{minutes:g}")
            log = os.path.join(folder, "walk.csv")
            runs = [("simulate", ["simulate", "-o", folder, "--minutes", f"{minutes:g}", "--rate", f"{args.rate:g}",
                                  "-q"]),
                    ("predict (heading on)", ["predict", log, "-o", os.path.join(tmp, "traj.csv"), "-q"]),
                    ("predict --chunked (heading on)", ["predict", log, "-o", os.path.join(tmp, "traj_chunked.csv"),
                                           "--chunked", "-q"])]
            for label, command in runs:
                seconds, rss = _run(command)
                rows.append({"minutes": minutes, "command": label, "seconds": seconds, "peak_rss_mb": rss})
                print(f"| {minutes:g} | {label} | {seconds:.1f} | {seconds / minutes:.2f} | {rss:.0f} |", flush=True)
    for label in dict.fromkeys(r["command"] for r in rows):
        mine = [r for r in rows if r["command"] == label]
        if len(mine) > 1:
            first, last = mine[0], mine[-1]
            slope = (last["peak_rss_mb"] - first["peak_rss_mb"]) / (last["minutes"] - first["minutes"])
            print(f"{label}: {first['seconds'] / first['minutes']:.2f} -> {last['seconds'] / last['minutes']:.2f} "
                  f"s per minute of walk; memory +{slope:.1f} MB per minute")
    os.makedirs(os.path.dirname(args.out) or ".", exist_ok=True)
    with open(args.out, "w", encoding="utf-8") as handle:
        json.dump({"cpu": cpu_description(), "rate_hz": args.rate, "runs": rows}, handle, indent=1)


if __name__ == "__main__":
    main()
