"""How much do sparse fixes help, and how fast does the error grow without them? The outage protocol.

    python benchmarks/fusion_outage.py --gt $OXIOD_DIR --list $OXIOD_DIR/splits/val.txt \
        [--every 10,30,60,120] [--sigma 1.0] [--methods model,pdr] [--out runs/fusion_outage.json]

For each walk with dense ground truth (re-paired where its measured lag is over 0.5 s, as
``ronin evaluate --sync-gt`` does), each method's trajectory (``ronin predict``'s library path)
is fused (``ronin_cli.core.fusion``: filter and smoother) with fixes taken from the ground truth
every N seconds (standard deviation ``--sigma`` m, drawn as noise onto them), and scored against the
ground truth it was not given: every frame more than 1 s from a fix. Printed per method and N: the
mean over walks of the RMS position error (m) of the fused trajectory, the filter alone, and the
unfused trajectory aligned on its first 5 m as ``ronin evaluate`` scores it, and at its best rigid
fit to the whole ground truth (``align full``, a flattering baseline that knows every position), so
"fused / unfused" under 0.5 is the 2x the fusion is for.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
from dataclasses import replace

import numpy as np

sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))

from ronin_cli.core.align import align_trajectory, fit_rigid_2d  # noqa: E402
from ronin_cli.core.fusion import Fixes, FusionConfig, fuse  # noqa: E402
from ronin_cli.evaluate import REPORTED_LAG_S, measure_gt_lag  # noqa: E402
from ronin_cli.io import read_log  # noqa: E402
from ronin_cli.io.sequence_list import read_list  # noqa: E402
from ronin_cli.predict import PredictConfig, predict  # noqa: E402

SCORE_AWAY_S = 1.0   # frames this close to a fix do not score the fusion


def walk_rows(path: str, method: str, every_s: list[float], sigma_m: float, seed: int,
              base: FusionConfig | None = None) -> list[dict]:
    log = read_log(path)
    gt = log.ground_truth
    if gt is None:
        return []
    traj = predict(log, PredictConfig(method=method, heading="off", threads=1))
    offset = measure_gt_lag(traj, log.t0_s, gt)   # OxIOD's ground truth is mis-timed on some walks
    lag = offset.lag_s if offset is not None and offset.reliable and abs(offset.lag_s) >= REPORTED_LAG_S else 0.0
    gt_t = log.t0_s + gt.time_s - lag
    inside = (traj.time_s >= gt_t[0]) & (traj.time_s <= gt_t[-1])
    t = traj.time_s[inside]
    truth = np.stack([np.interp(t, gt_t, gt.pos_m[:, c]) for c in range(2)], axis=1)
    xy, v = traj.xy_m[inside], traj.v_m_s[inside]
    sigma_v = traj.sigma_v_m_s[inside] if traj.sigma_v_m_s is not None else None
    rot, shift = fit_rigid_2d(xy, truth)
    unfused = np.sqrt(np.mean(np.sum((xy @ rot.T + shift - truth) ** 2, axis=1)))
    start_aligned, _ = align_trajectory(t, xy, truth, "first5m")     # what ronin evaluate scores
    unfused_start = np.sqrt(np.mean(np.sum((start_aligned - truth) ** 2, axis=1)))
    rng = np.random.default_rng(seed)
    rows = []
    base = base or FusionConfig()
    config = replace(base, correlation_s=traj.window_s or base.correlation_s)
    for every in every_s:
        fix_t = np.arange(t[0], t[-1] + 1e-9, every)
        fix_xy = np.stack([np.interp(fix_t, t, truth[:, c]) for c in range(2)], axis=1)
        fixes = Fixes(fix_t, fix_xy + rng.normal(0.0, sigma_m, fix_xy.shape), np.full(fix_t.shape[0], sigma_m))
        away = np.min(np.abs(t[:, None] - fix_t[None, :]), axis=1) > SCORE_AWAY_S
        scores = {}
        for smooth in (True, False):
            fused = fuse(t, xy, v, fixes, sigma_v, config, smooth=smooth)
            err = fused.xy_m[away] - truth[away]
            scores["smoothed" if smooth else "filtered"] = float(np.sqrt(np.mean(np.sum(err ** 2, axis=1))))
            if smooth:
                scores["nees"] = float(np.mean(np.sum((err / fused.sigma_xy_m[away]) ** 2, axis=1)))
        rows.append({"walk": os.path.basename(path.rstrip("/")), "method": method, "every_s": every, "gt_lag_s": lag,
                     "unfused_rms_m": float(unfused), "unfused_first5m_rms_m": float(unfused_start),
                     "smoothed_rms_m": scores["smoothed"], "filtered_rms_m": scores["filtered"],
                     "nees": scores["nees"]})
    return rows


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--gt", required=True, help="dataset folder")
    ap.add_argument("--list", required=True, help="walk names, one per line")
    ap.add_argument("--every", default="10,30,60,120", help="seconds between fixes, comma-separated")
    ap.add_argument("--sigma", type=float, default=1.0, help="fix noise, m per axis")
    ap.add_argument("--methods", default="model,pdr")
    ap.add_argument("--heading-walk", type=float, default=FusionConfig.heading_walk_rad2_per_s,
                    help="the filter's heading random walk, rad^2/s")
    ap.add_argument("--out", default="runs/fusion_outage.json")
    args = ap.parse_args()
    base = FusionConfig(heading_walk_rad2_per_s=args.heading_walk)
    every = [float(x) for x in args.every.split(",")]
    rows = []
    for k, name in enumerate(read_list(args.list)):
        for method in args.methods.split(","):
            rows += walk_rows(os.path.join(args.gt, name), method, every, args.sigma, seed=k, base=base)
    print("| method | fixes every | fused (smoothed) RMS m | filter alone | unfused, first 5 m aligned | unfused, full "
          "rigid fit | fused / unfused (first 5 m) | NEES |")
    print("| --- | ---: | ---: | ---: | ---: | ---: | ---: | ---: |")
    for method in args.methods.split(","):
        for e in every:
            mine = [r for r in rows if r["method"] == method and r["every_s"] == e]
            if not mine:
                continue
            s, f, u, u5 = (float(np.mean([r[k] for r in mine]))
                           for k in ("smoothed_rms_m", "filtered_rms_m", "unfused_rms_m", "unfused_first5m_rms_m"))
            nees = float(np.mean([r["nees"] for r in mine]))
            print(f"| {method} | {e:g} s | {s:.2f} | {f:.2f} | {u5:.2f} | {u:.2f} | {s / u5:.2f} | {nees:.1f} |")
    os.makedirs(os.path.dirname(args.out) or ".", exist_ok=True)
    with open(args.out, "w", encoding="utf-8") as handle:
        json.dump({"rows": rows, "sigma_m": args.sigma}, handle, indent=1)


if __name__ == "__main__":
    main()
