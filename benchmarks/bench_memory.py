"""Peak memory and time of `ronin predict` on a 5-minute and a 60-minute 200 Hz log, whole-log
and --chunked, each in its own process (peak RSS from the kernel: the child's VmHWM).

    python benchmarks/bench_memory.py [--minutes 5,60] [--model resnet] [--out runs/bench_memory.json]
    python benchmarks/bench_memory.py --stream-only     # one StreamingPredictor's RSS at 5 and 60 min

The logs are SYNTHETIC (ronin_cli.simulate), ronin CSV with the game rotation vector, written
once to a temporary folder; orientation device, no heading network.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time

import numpy as np

sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))

from benchmarks.bench_jobs import cpu_description  # noqa: E402


def _run(args: list[str]) -> tuple[float, float]:
    """(seconds, peak RSS MB) of one `ronin` command in a fresh process."""
    # VmHWM: the peak of this process's own address space (ru_maxrss would carry the parent's peak
    # over fork + exec on Linux)
    code = ("import sys; from ronin_cli.cli import cli\n"
            "try:\n    cli.main(args=sys.argv[1:], standalone_mode=False)\n"
            "finally:\n    print('MAXRSS', [l.split()[1] for l in open('/proc/self/status')"
            " if l.startswith('VmHWM')][0], file=sys.stderr)")
    began = time.perf_counter()
    done = subprocess.run([sys.executable, "-c", code, *args], capture_output=True, text=True)
    seconds = time.perf_counter() - began
    if done.returncode != 0:
        raise SystemExit(done.stderr[-2000:])
    rss_kb = int([ln for ln in done.stderr.splitlines() if ln.startswith("MAXRSS")][-1].split()[1])
    return seconds, rss_kb / 1024


def _rss_mb() -> float:
    with open("/proc/self/status", encoding="utf-8") as handle:
        return int([ln for ln in handle if ln.startswith("VmRSS")][0].split()[1]) / 1024


def stream_rss(model: str, minutes: float, checkpoints: tuple[float, ...] = (5.0, 60.0)) -> dict:
    """RSS (MB) of this process while one ``StreamingPredictor`` takes a ``minutes``-long 200 Hz
    stream one second (200 samples) at a time: the same 5-minute synthetic walk over and over with
    its clock running on, so that the source itself takes no memory that grows."""
    from ronin_cli.simulate import SimConfig, simulate_walk
    from ronin_cli.streaming import StreamingPredictor

    seq = simulate_walk(SimConfig(duration_s=300.0, rate_hz=200.0, seed=11))
    predictor = StreamingPredictor(model, orientation="device", threads=1)
    period = float(seq.time_s[-1] - seq.time_s[0]) + 1 / 200.0
    n = seq.time_s.shape[0]
    rss, pushed, began = {}, 0.0, time.perf_counter()
    todo = sorted(checkpoints)
    for lap in range(int(np.ceil(minutes * 60 / period))):
        for i in range(0, n, 200):
            s = slice(i, i + 200)
            predictor.push(seq.time_s[s] + lap * period, seq.gyro_rad_s[s], seq.acc_m_s2[s], seq.game_rv_wxyz[s])
            pushed = lap * period + float(seq.time_s[s][-1])
            while todo and pushed >= todo[0] * 60:
                rss[f"{todo.pop(0):g} min"] = _rss_mb()
    return {"model": model, "rss_mb": rss, "seconds": time.perf_counter() - began}


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--minutes", default="5,60")
    ap.add_argument("--model", default="resnet")
    ap.add_argument("--out", default="runs/bench_memory.json")
    ap.add_argument("--stream-only", action="store_true", help="only the in-process stream's RSS at 5 and 60 min")
    args = ap.parse_args()
    stream = stream_rss(args.model, 60.0)
    print(f"one stream, {args.model}: RSS " + ", ".join(f"{k} {v:.1f} MB" for k, v in stream["rss_mb"].items())
          + f" ({stream['seconds']:.0f} s for 60 min of 200 Hz samples)", flush=True)
    if args.stream_only:
        os.makedirs(os.path.dirname(args.out) or ".", exist_ok=True)
        with open(args.out, "w", encoding="utf-8") as handle:
            json.dump({"cpu": cpu_description(), "stream": stream}, handle, indent=1)
        return
    from ronin_cli.io.ronin_csv import write_imu_csv
    from ronin_cli.simulate import SimConfig, simulate_walk

    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        for minutes in (float(m) for m in args.minutes.split(",")):
            seq = simulate_walk(SimConfig(duration_s=60 * minutes, rate_hz=200.0, seed=11))
            log = os.path.join(tmp, f"log_{minutes:g}.csv")
            write_imu_csv(log, seq.time_s, seq.gyro_rad_s, seq.acc_m_s2, seq.game_rv_wxyz)
            del seq
            for mode, extra in (("whole", ["--no-heading"]), ("chunked", ["--chunked"])):
                out = os.path.join(tmp, f"traj_{mode}.csv")
                seconds, rss = _run(["predict", log, "-o", out, "--model", args.model, "--orientation", "device",
                                     "-q", *extra])
                rows.append({"minutes": minutes, "mode": mode, "seconds": seconds, "peak_rss_mb": rss,
                             "log_mb": os.path.getsize(log) / 1e6})
                print(f"{minutes:5g} min  {mode:8s} {seconds:7.1f} s  peak RSS {rss:7.0f} MB  "
                      f"(log {rows[-1]['log_mb']:.0f} MB)", flush=True)
    print(f"CPU: {cpu_description()}")
    os.makedirs(os.path.dirname(args.out) or ".", exist_ok=True)
    with open(args.out, "w", encoding="utf-8") as handle:
        json.dump({"cpu": cpu_description(), "model": args.model, "runs": rows, "stream": stream}, handle, indent=1)


if __name__ == "__main__":
    main()
