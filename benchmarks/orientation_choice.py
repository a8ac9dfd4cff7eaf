"""The evidence behind ``--orientation auto``: per OxIOD sequence, the device orientation's yaw
inconsistency with its own gyro, and PDR's ATE with the device orientation and with the AHRS.

    python benchmarks/orientation_choice.py --root $OXIOD_DIR --out runs/orientation_choice.json

PDR is the probe because its direction is the device heading alone. Prints one row per sequence
and the means (the README quotes them: 4.27 m with the device orientation over the 56 logs that
have one, 3.44 m with the AHRS over all 58).
"""

from __future__ import annotations

import argparse
import json
import os
import sys

import numpy as np

sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))

from ronin_cli.core.orientation import MAX_YAW_INCONSISTENCY_DEG_S, yaw_inconsistency_deg_s  # noqa: E402
from ronin_cli.core.resample import resample_log  # noqa: E402
from ronin_cli.evaluate import evaluate_dataset  # noqa: E402
from ronin_cli.io import read_log  # noqa: E402
from ronin_cli.predict import PredictConfig  # noqa: E402


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--root", default="$OXIOD_DIR")
    ap.add_argument("--out", default="runs/orientation_choice.json")
    args = ap.parse_args()
    names = sorted(d for d in os.listdir(args.root) if os.path.isdir(os.path.join(args.root, d)) and d != "splits")
    ate = {}
    for mode in ("device", "ahrs", "ahrs-mag"):
        result = evaluate_dataset(args.root, names, PredictConfig(method="pdr", heading="off", orientation=mode),
                                  "first5m")
        ate[mode] = {r.sequence: r.metrics.ate_m for r in result.results}
    rows = []
    for name in names:
        log = resample_log(read_log(os.path.join(args.root, name)), 100.0)
        score = (yaw_inconsistency_deg_s(log.time_s, log.gyro_rad_s, log.quat_wxyz)
                 if log.quat_wxyz is not None else None)
        rows.append({"sequence": name, "yaw_inconsistency_deg_s": score, **{f"pdr_ate_{m}": ate[m].get(name)
                                                                           for m in ate}})
        print(f"{name:34s} {'-' if score is None else f'{score:6.2f}':>6} "
              f"{'ahrs' if score is None or score > MAX_YAW_INCONSISTENCY_DEG_S else 'device':6s} "
              + " ".join(f"{m} {ate[m].get(name, float('nan')):6.2f}" for m in ate), flush=True)
    means = {m: float(np.mean(list(ate[m].values()))) for m in ate}
    worse_with_mag = sum(ate["ahrs-mag"][n] > ate["ahrs"][n] for n in ate["ahrs-mag"] if n in ate["ahrs"])
    print("mean PDR ATE: " + ", ".join(f"{m} {v:.2f} m ({len(ate[m])} seq)" for m, v in means.items())
          + f"; ahrs-mag worse than ahrs on {worse_with_mag} of {len(ate['ahrs-mag'])}")
    os.makedirs(os.path.dirname(args.out) or ".", exist_ok=True)
    with open(args.out, "w", encoding="utf-8") as handle:
        json.dump({"sequences": rows, "mean_pdr_ate_m": means, "ahrs_mag_worse": worse_with_mag}, handle, indent=1)


if __name__ == "__main__":
    main()
