"""`ronin benchmark` on 1 and on N local processes, same run: the speed-up of --jobs.

    python benchmarks/bench_jobs.py [--gt $OXIOD_DIR --list $OXIOD_DIR/splits/val.txt]
        [--methods resnet,lstm,tcn,ionet,ridi] [--jobs 2] [--out runs/bench_jobs.json]

Every task runs one onnxruntime thread; the serial run is one process, the parallel one N
(spawned: their start-up is counted). Both write to fresh folders and must give identical rows.
Without --gt (or when it is missing) the walks are simulated (8 x 3 min, seed 0). Prints the CPU
model and instruction set: compare ratios within one run only.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import tempfile
import time

sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))

from ronin_cli.benchmark import method_spec, run_benchmark  # noqa: E402
from ronin_cli.executors import Executor  # noqa: E402


def cpu_description() -> str:
    model, flags = "?", set()
    try:
        with open("/proc/cpuinfo", encoding="utf-8") as handle:
            for line in handle:
                if line.startswith("model name") and model == "?":
                    model = line.split(":", 1)[1].strip()
                if line.startswith("flags"):
                    flags = set(line.split(":", 1)[1].split())
    except OSError:
        pass
    isa = [f for f in ("avx2", "avx512f", "avx512_vnni", "avx_vnni", "amx_int8") if f in flags]
    return f"{model}, {os.cpu_count()} cores, {'+'.join(isa) or 'no AVX2'}"


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--gt", default="$OXIOD_DIR")
    ap.add_argument("--list", default="$OXIOD_DIR/splits/val.txt")
    ap.add_argument("--methods", default="resnet,lstm,tcn,ionet,ridi")
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--out", default="runs/bench_jobs.json")
    args = ap.parse_args()
    work = tempfile.mkdtemp(prefix="bench_jobs_")
    if os.path.isdir(args.gt) and os.path.exists(args.list):
        from ronin_cli.io.sequence_list import read_list

        root, names, data = args.gt, read_list(args.list), f"{args.gt} ({os.path.basename(args.list)})"
    else:
        from ronin_cli.simulate import SimConfig, simulate_walk, write_sequence

        root, names = os.path.join(work, "walks"), [f"walk{i}" for i in range(8)]
        for i, name in enumerate(names):
            write_sequence(simulate_walk(SimConfig(duration_s=180.0, rate_hz=100.0, seed=i)), root, name, csv=False)
        data = "8 simulated 3-minute walks"
    specs = [method_spec(m) for m in args.methods.split(",")]
    groups = {"all": names}
    timings = {}
    rows = {}
    for label, executor in (("serial", Executor(jobs=1)), (f"jobs{args.jobs}", Executor(jobs=args.jobs))):
        began = time.perf_counter()
        result = run_benchmark(root, groups, specs, os.path.join(work, label), executor=executor)
        timings[label] = time.perf_counter() - began
        rows[label] = [(r["method"], r["sequence"], r.get("ate_m"), r.get("rte_m")) for r in result.rows]
        print(f"{label:8s} {timings[label]:7.1f} s  ({len(result.rows)} tasks, {len(result.failures())} failed)",
              flush=True)
    ratio = timings["serial"] / timings[f"jobs{args.jobs}"]
    identical = rows["serial"] == rows[f"jobs{args.jobs}"]
    report = {"cpu": cpu_description(), "data": data, "methods": args.methods, "tasks": len(rows["serial"]),
              "seconds": timings, "speedup": ratio, "identical_rows": identical}
    print(f"speed-up of --jobs {args.jobs}: {ratio:.2f}x; identical rows: {identical}; CPU: {report['cpu']}")
    os.makedirs(os.path.dirname(args.out) or ".", exist_ok=True)
    with open(args.out, "w", encoding="utf-8") as handle:
        json.dump(report, handle, indent=1)


if __name__ == "__main__":
    main()
