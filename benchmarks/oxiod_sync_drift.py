"""Per OxIOD sequence: the ground truth's clock offset and each orientation source's yaw drift.

    python benchmarks/oxiod_sync_drift.py --root $OXIOD_DIR --out runs/sync_drift.csv

Lag: ground truth's delay against the IMU (cross-correlated yaw rates, ronin_cli.core.sync).
Drift: yaw of the orientation source against the ground truth (after the hand-eye fit and the
lag), as the range (max - min) and the RMS of its change over 60 s, in degrees.
"""

from __future__ import annotations

import argparse
import csv
import os
import sys
import time

import numpy as np

sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))

from ronin_cli.core.input_frames import to_world  # noqa: E402
from ronin_cli.core.orientation import estimate_orientation  # noqa: E402
from ronin_cli.core.resample import resample_log  # noqa: E402
from ronin_cli.core.sync import estimate_clock_offset, yaw_rate_from_quats  # noqa: E402
from ronin_cli.io import read_log  # noqa: E402
from ronin_training.label_alignment import fit_yaw_offset, shift_frames  # noqa: E402


def drift_stats(theta: np.ndarray, rate: float) -> tuple[float, float]:
    deg = np.degrees(theta)
    w = int(60 * rate)
    change = deg[w:] - deg[:-w] if deg.shape[0] > w else deg[-1:] - deg[:1]
    return float(deg.max() - deg.min()), float(np.sqrt(np.mean(change ** 2)))


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--root", default="$OXIOD_DIR")
    ap.add_argument("--out", default="runs/sync_drift.csv")
    ap.add_argument("--only", nargs="*")
    args = ap.parse_args()
    names = sorted(d for d in os.listdir(args.root) if os.path.isdir(os.path.join(args.root, d))
                   and d != "splits")
    if args.only:
        names = [n for n in names if n in args.only]
    rows = []
    for name in names:
        tick = time.time()
        log = read_log(os.path.join(args.root, name))
        u = resample_log(log, 100.0)
        gt = u.ground_truth
        sources = {}
        if u.quat_wxyz is not None:
            sources["device"] = u.quat_wxyz
        sources["ahrs"] = estimate_orientation(u.time_s, u.gyro_rad_s, u.acc_m_s2)
        ref = sources.get("device", sources["ahrs"])
        imu_rate = to_world(u.gyro_rad_s, ref)[:, 2]
        off = estimate_clock_offset(imu_rate, yaw_rate_from_quats(gt.quat_wxyz, 100.0), 100.0)
        lag = int(round(off.lag_s * 100))
        gt_q = shift_frames(gt.quat_wxyz, lag)
        row = {"sequence": name, "lag_s": round(off.lag_s, 3), "corr": round(off.correlation, 3),
               "second": round(off.second_best, 3), "duration_s": round(u.duration_s, 1)}
        for key, quat in sources.items():
            try:
                fit = fit_yaw_offset(gt_q, quat, 100.0)
                rng, per_min = drift_stats(fit.yaw_offset_rad, 100.0)
                row[f"{key}_tilt"] = round(fit.tilt_residual_deg, 1)
                row[f"{key}_range"] = round(rng, 1)
                row[f"{key}_per_min"] = round(per_min, 1)
            except Exception as exc:  # noqa: BLE001 - a diagnostic, report and go on
                row[f"{key}_tilt"] = f"error {exc}"
        rows.append(row)
        print(row, f"{time.time() - tick:.1f}s", flush=True)
    keys = sorted({k for r in rows for k in r}, key=lambda k: list(rows[0]).index(k) if k in rows[0] else 99)
    os.makedirs(os.path.dirname(args.out) or ".", exist_ok=True)
    with open(args.out, "w", newline="") as handle:
        writer = csv.DictWriter(handle, fieldnames=keys)
        writer.writeheader()
        writer.writerows(rows)


if __name__ == "__main__":
    main()
