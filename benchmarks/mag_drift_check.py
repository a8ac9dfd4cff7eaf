"""Does `--orientation auto` find the orientation's steady yaw drift, and only where there is one?

    python benchmarks/mag_drift_check.py --gt $OXIOD_DIR [--list LIST] \
        [--model models/ronin_resnet.onnx] [--out runs/mag_drift_check.json]

Per walk with a magnetometer and dense ground truth: the source `auto` picks (the device's own
orientation or the AHRS), the drift of the trajectory's direction against the ground truth with
that source as it is (the slope of the direction error of 5-s displacements, first-5 m alignment,
deg/s), what ``core.mag_drift`` measures against the magnetometer (the rate, each half's, the gain
in the field direction's resultant, the seconds of earth-like field, whether it is taken out and
why), and the model's ATE / RTE with the source as it is and with `auto`. Printed as a table; a
walk whose found rate is applied should have a path drift close to it, and a walk where it is not
applied is left as it was.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import sys

import numpy as np

sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))

from heading_drift_fit import direction_errors  # noqa: E402

from ronin_cli.core.mag_drift import measure_mag_drift  # noqa: E402
from ronin_cli.core.orientation import auto_source, judge_device_orientation  # noqa: E402
from ronin_cli.core.resample import resample_log  # noqa: E402
from ronin_cli.evaluate import evaluate_log_path  # noqa: E402
from ronin_cli.io import read_log  # noqa: E402
from ronin_cli.predict import PredictConfig  # noqa: E402


def check_walk(path: str, model: str) -> dict | None:
    """One walk's row (None: no magnetometer or no ground truth)."""
    log = resample_log(read_log(path), 100.0)
    if log.mag_uT is None or log.ground_truth is None:
        return None
    quat, _ = auto_source(log)
    source = "device" if judge_device_orientation(log)[0] else "ahrs"
    drift = measure_mag_drift(log.time_s, quat, log.mag_uT, log.gyro_rad_s)
    t, err, _ = direction_errors(path, model, orientation=source)
    path_drift = float(np.degrees(np.polyfit(t, np.unwrap(err), 1)[0])) if t.shape[0] > 10 else float("nan")
    scores = {}
    for name, orientation in (("as_is", source), ("auto", "auto")):
        result, _ = evaluate_log_path(path, PredictConfig(model=model, heading="off", orientation=orientation),
                                      "first5m")
        row = result.row()
        scores[name] = (row["ate_m"], row["rte_m"])
    return {"sequence": os.path.basename(path.rstrip("/")), "source": source, "path_drift_deg_s": path_drift,
            "found_deg_s": math.degrees(drift.rate_rad_s),
            "halves_deg_s": [math.degrees(h) for h in drift.halves_rad_s], "gain": drift.r - drift.r0,
            "field_s": drift.field_s, "applied": drift.applied, "reason": drift.reason,
            "ate_rte_as_is": scores["as_is"], "ate_rte_auto": scores["auto"]}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--gt", required=True, help="dataset folder (OxIOD)")
    ap.add_argument("--list", help="walks to check (default: every folder under --gt)")
    ap.add_argument("--model", default="models/ronin_resnet.onnx")
    ap.add_argument("--out", default="runs/mag_drift_check.json")
    args = ap.parse_args()
    if args.list:
        names = [line.strip() for line in open(args.list) if line.strip()]
    else:
        names = sorted(d for d in os.listdir(args.gt) if os.path.isdir(os.path.join(args.gt, d)) and d != "splits")
    rows = []
    print("| walk | source | path drift deg/s | found | halves | gain | field s | taken out | ATE / RTE as is "
          "| with auto |")
    print("| --- | --- | ---: | ---: | --- | ---: | ---: | --- | --- | --- |")
    for name in names:
        try:
            row = check_walk(os.path.join(args.gt, name), args.model)
        except Exception as exc:  # noqa: BLE001 - a benchmark: report the walk and go on
            print(f"skip {name}: {exc}")
            continue
        if row is None:
            continue
        rows.append(row)
        h = row["halves_deg_s"]
        print(f"| {name} | {row['source']} | {row['path_drift_deg_s']:+.2f} | {row['found_deg_s']:+.2f} | "
              f"{h[0]:+.2f} / {h[1]:+.2f} | {row['gain']:.2f} | {row['field_s']:.0f} | "
              f"{'yes' if row['applied'] else 'no'} | {row['ate_rte_as_is'][0]:.2f} / {row['ate_rte_as_is'][1]:.2f} | "
              f"{row['ate_rte_auto'][0]:.2f} / {row['ate_rte_auto'][1]:.2f} |", flush=True)
    if rows:
        before = np.mean([r["ate_rte_as_is"][0] for r in rows])
        after = np.mean([r["ate_rte_auto"][0] for r in rows])
        print(f"\n{len(rows)} walks; taken out on {sum(r['applied'] for r in rows)}; "
              f"mean ATE {before:.2f} -> {after:.2f} m")
    os.makedirs(os.path.dirname(args.out) or ".", exist_ok=True)
    with open(args.out, "w") as handle:
        json.dump(rows, handle, indent=1)


if __name__ == "__main__":
    main()
