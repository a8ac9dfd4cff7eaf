"""Reading time and peak memory of a long phone-app export, per layout.

    python benchmarks/bench_readers.py [--minutes 30] [--layouts zip,json,sqlite,sensorlog,phyphox]

The example walk (examples/synthetic_walk, 100 Hz) repeated to ``--minutes`` and written in each
app's layout (Sensor Logger zip / JSON / SQLite exports, the SensorLog CSV, a phyphox zip); each is
read by ``ronin_cli.io.read_log`` (the reader and the checks, not the network) in a fresh process,
and its wall time and peak resident memory are printed with the file's size.
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile
import time
from dataclasses import replace

import numpy as np

REPO = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
sys.path.insert(0, REPO)

READ = """
import sys, time
t = time.perf_counter()
from ronin_cli.io import read_log
log = read_log(sys.argv[1])
# VmHWM: this process's peak resident memory (ru_maxrss would carry the parent's over exec)
hwm = next(int(line.split()[1]) for line in open("/proc/self/status") if line.startswith("VmHWM"))
print(f"{time.perf_counter() - t:.2f} {hwm / 1024:.0f} {log.time_s.shape[0]}")
"""


def long_walk(minutes: float):
    from ronin_cli.io import read_log

    walk = read_log(os.path.join(REPO, "examples", "synthetic_walk"))
    span = walk.time_s[-1] + (walk.time_s[1] - walk.time_s[0])
    reps = int(np.ceil(minutes * 60.0 / span))
    tile = lambda a: np.concatenate([a] * reps)  # noqa: E731
    time_s = np.concatenate([walk.time_s + i * span for i in range(reps)])
    return replace(walk, t0_s=1_700_000_000.0, time_s=time_s, gyro_rad_s=tile(walk.gyro_rad_s),
                   acc_m_s2=tile(walk.acc_m_s2), quat_wxyz=tile(walk.quat_wxyz), mag_uT=None, ground_truth=None)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--minutes", type=float, default=30.0)
    parser.add_argument("--layouts", default="zip,json,sqlite,sensorlog,phyphox")
    args = parser.parse_args()
    from ronin_cli.io.phyphox import write_phyphox
    from ronin_cli.io.sensor_logger import write_sensor_logger
    from ronin_cli.io.sensorlog import write_sensorlog

    walk = long_walk(args.minutes)
    print(f"{walk.time_s.shape[0]:,} samples ({walk.time_s[-1] / 60:.1f} min at 100 Hz); "
          "read_log in a fresh process")
    with tempfile.TemporaryDirectory() as tmp:
        writers = {"zip": lambda: write_sensor_logger(walk, os.path.join(tmp, "rec.zip"), "android"),
                   "json": lambda: write_sensor_logger(walk, os.path.join(tmp, "rec.json"), "android"),
                   "sqlite": lambda: write_sensor_logger(walk, os.path.join(tmp, "rec.sqlite"), "android"),
                   "sensorlog": lambda: write_sensorlog(walk, os.path.join(tmp, "sensorlog.csv")),
                   "phyphox": lambda: write_phyphox(walk, os.path.join(tmp, "phyphox.zip"))}
        for layout in args.layouts.split(","):
            path = writers[layout]()
            start = time.perf_counter()
            out = subprocess.run([sys.executable, "-c", READ, path], capture_output=True, text=True, cwd=REPO)
            if out.returncode:
                print(f"{layout:10s} failed: {out.stderr.strip().splitlines()[-1]}")
                continue
            seconds, rss_mb, rows = out.stdout.split()
            print(f"{layout:10s} {os.path.getsize(path) / 1e6:7.1f} MB  read {float(seconds):5.2f} s "
                  f"(process {time.perf_counter() - start:5.2f} s)  peak RSS {rss_mb:>5s} MB  {int(rows):,} rows")


if __name__ == "__main__":
    main()
