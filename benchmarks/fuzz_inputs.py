"""Damage every example input at random and check that the CLI answers in one line, never a traceback.

    python benchmarks/fuzz_inputs.py [--per-file 6] [--seed 0] [--out runs/fuzz]

Each example (``examples/``: the ronin CSV, RoNIN HDF5, the apps' exports, the GPS and ground-truth
files, a TUM trajectory, a shipped model; Sensor Logger's JSON and SQLite exports written from the
Android example) is cut short, has random bytes overwritten, or loses a
chunk from its middle; a zip export is also unpacked and one of its files damaged. Each damaged
copy goes through the command that reads it (``predict``, ``predict --chunked``, ``stream``,
``evaluate``, ``info``). Counted as a failure: a traceback, a Python warning, or a non-zero exit whose
last line is not the one-line ``Error: ...``. A damaged file that still reads is fine (a cut-short
log is a shorter log). Prints one line per case and the count; exits 1 if any case failed.
"""

from __future__ import annotations

import argparse
import json
import os
import random
import shutil
import subprocess
import sys
import zipfile

REPO = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
EXAMPLES = os.path.join(REPO, "examples")
RONIN = [sys.executable, "-m", "ronin_cli.entry"]


def damage(data: bytes, mode: int, rng: random.Random) -> bytes:
    cut = rng.randint(1, max(1, len(data) - 1))
    if mode == 0:
        return data[:cut]
    if mode == 1:
        out = bytearray(data)
        for _ in range(20):
            out[rng.randrange(len(out))] = rng.randrange(256)
        return bytes(out)
    return data[:cut] + data[cut + 2000:]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--per-file", type=int, default=6)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--out", default="runs/fuzz")
    args = ap.parse_args()
    rng = random.Random(args.seed)
    out = os.path.join(REPO, args.out)
    shutil.rmtree(out, ignore_errors=True)
    os.makedirs(out)
    walk = os.path.join(EXAMPLES, "synthetic_walk.csv")
    gt = os.path.join(EXAMPLES, "synthetic_walk_gt.csv")
    traj = os.path.join(out, "traj.csv")
    subprocess.run([*RONIN, "predict", walk, "-o", traj, "--method", "pdr", "--no-heading", "-q"], check=True)
    pdr = ["--method", "pdr", "--no-heading", "-q"]
    # Sensor Logger's single-file exports, written from the Android example (with its GPS fixes)
    exports = {}
    for suffix in ("json", "sqlite"):
        exports[f"@{suffix}"] = os.path.join(out, f"sensor_logger_android.{suffix}")
        subprocess.run([sys.executable, "-c", (
            "import sys, pandas as pd; from ronin_cli.io import read_log; "
            "from ronin_cli.io.sensor_logger import write_sensor_logger; "
            "write_sensor_logger(read_log(sys.argv[1]), sys.argv[2], 'android', "
            "location=pd.read_csv(sys.argv[3]))"), os.path.join(EXAMPLES, "sensor_logger_android.zip"),
            exports[f"@{suffix}"], os.path.join(EXAMPLES, "sensor_logger_Location.csv")], check=True, cwd=REPO)
    # the walk in another app's layout (ms clock, deg/s, g with the inertial-force sign, ';' and decimal
    # commas), read by a --columns map
    exports["@columns"] = os.path.join(out, "app_layout.csv")
    subprocess.run([sys.executable, "-c", (
        "import sys, numpy as np, pandas as pd; f = pd.read_csv(sys.argv[1]); pd.DataFrame({"
        "'t': np.round(f.time_s * 1000 + 1.7e12).astype(np.int64), "
        "**{f'w{a}': np.degrees(f[f'gyro_{a}']) for a in 'xyz'}, **{f'a{a}': -f[f'acc_{a}'] / 9.80665 for a in 'xyz'}"
        "}).to_csv(sys.argv[2], sep=';', decimal=',', index=False)"), walk, exports["@columns"]], check=True)
    columns = ["--columns", "time=t:ms; gyro=wx,wy,wz:deg/s; acc=-ax,-ay,-az:g"]
    # a floor plan in degrees: an outline, rooms and a wall line
    exports["@floorplan"] = os.path.join(out, "floorplan.geojson")
    square = lambda x0, y0, x1, y1: [[x0, y0], [x1, y0], [x1, y1], [x0, y1], [x0, y0]]  # noqa: E731
    with open(exports["@floorplan"], "w", encoding="utf-8") as handle:
        json.dump({"type": "FeatureCollection", "features": [
            {"type": "Feature", "properties": {"type": "floor"},
             "geometry": {"type": "MultiPolygon", "coordinates": [[square(-1.2601, 51.7519, -1.2589, 51.7529)]]}},
            *({"type": "Feature", "properties": {"name": f"room {k}"},
               "geometry": {"type": "Polygon", "coordinates": [square(-1.2600 + 0.0002 * k, 51.7520,
                                                                       -1.2599 + 0.0002 * k, 51.7521)]}}
              for k in range(5)),
            {"type": "Feature", "properties": {}, "geometry": {"type": "LineString",
                                                              "coordinates": [[-1.2595, 51.7522], [-1.2595, 51.7527]]}},
        ]}, handle)
    # (example, how to run a damaged copy P of it)
    cases = [
        ("synthetic_walk.csv", lambda p: [["predict", p, "-o", "o.csv", *pdr],
                                          ["predict", p, "-o", "o.csv", "--chunked", "--orientation", "device"],
                                          ["stream", p, "--orientation", "device"]]),
        ("synthetic_walk/data.hdf5", lambda p: [["predict", os.path.dirname(p), "-o", "o.csv", *pdr],
                                                ["evaluate", "--gt", os.path.dirname(p), *pdr]]),
        ("sensorlog_ios.csv", lambda p: [["predict", p, "-o", "o.csv", *pdr], ["evaluate", traj, "--gt", p]]),
        ("getsensordata_logfile.txt", lambda p: [["predict", p, "-o", "o.csv", *pdr],
                                                 ["evaluate", p, "--gt", p, *pdr]]),
        ("sensor_logger_ios.zip", lambda p: [["predict", p, "-o", "o.csv", *pdr]]),
        ("sensor_logger_android.zip", lambda p: [["predict", p, "-o", "o.csv", *pdr]]),
        ("phyphox.zip", lambda p: [["predict", p, "-o", "o.csv", *pdr]]),
        ("@columns", lambda p: [["predict", p, "-o", "o.csv", *pdr, *columns]]),
        ("@json", lambda p: [["predict", p, "-o", "o.csv", *pdr], ["evaluate", traj, "--gt", p]]),
        ("@sqlite", lambda p: [["predict", p, "-o", "o.csv", *pdr], ["evaluate", traj, "--gt", p]]),
        ("sensor_logger_Location.csv", lambda p: [["evaluate", traj, "--gt", p]]),
        ("synthetic_walk_gt.csv", lambda p: [["evaluate", traj, "--gt", p]]),
        ("@traj", lambda p: [["evaluate", p, "--gt", gt]]),
        ("@model", lambda p: [["info", p], ["predict", walk, "-o", "o.csv", "--model", p, "--no-heading", "-q"]]),
        ("@floorplan", lambda p: [["predict", walk, "-o", "o.csv", *pdr, "--floorplan", p, "--start", "40,40"]]),
    ]
    failed = total = 0
    for name, commands in cases:
        source = {"@traj": traj, "@model": os.path.join(REPO, "models", "ronin_resnet_light.onnx"),
                  **exports}.get(name, os.path.join(EXAMPLES, name))
        data = open(source, "rb").read()
        for k in range(args.per_file):
            folder = os.path.join(out, f"{os.path.basename(name).replace('.', '_')}_{k}")
            if name.endswith(".zip") and k % 2:       # unpacked, one member damaged
                zipfile.ZipFile(source).extractall(folder)
                members = sorted(os.path.join(r, f) for r, _, fs in os.walk(folder) for f in fs)
                target, path = rng.choice(members), folder
                raw = open(target, "rb").read()
            else:
                os.makedirs(folder)
                if name.endswith("data.hdf5"):
                    shutil.copy(os.path.join(os.path.dirname(source), "info.json"), folder)
                target = path = os.path.join(folder, os.path.basename(source))
                raw = data
            with open(target, "wb") as handle:
                handle.write(damage(raw, k % 3, rng))
            for command in commands(path):
                total += 1
                done = subprocess.run([*RONIN, *command], capture_output=True, text=True, cwd=folder)
                text = (done.stdout + done.stderr).strip() if done.returncode else done.stderr.strip()
                # notes may come before the error; the error itself is one last line, and nothing else warns
                lines = done.stderr.strip().splitlines()
                bad = "Traceback" in text or "Warning" in done.stderr or (
                    done.returncode != 0 and not (lines and lines[-1].startswith("Error: ")))
                failed += bad
                last = text.splitlines()[-1][:110] if text else ""
                print(f"{'FAIL' if bad else 'ok  '} {os.path.relpath(target, out)} | {command[0]} -> "
                      f"{done.returncode} {last}", flush=True)
    print(f"{failed} of {total} cases failed")
    sys.exit(1 if failed else 0)


if __name__ == "__main__":
    main()
