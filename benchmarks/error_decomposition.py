"""Is a trajectory's error speed or direction? Per walk.

    python benchmarks/error_decomposition.py --model resnet --root runs/sim_placements \
        --sequences swing_0,swing_1,swing_2,swing_3 [--list FILE] [--align first5m] [--out runs/x.json]

Each walk is predicted as ``ronin predict`` does (``--model``: a shipped name, an .onnx, or
``pdr``) and cut into the steps between its output rows. Three trajectories are scored by
``ronin evaluate``'s arithmetic (ATE, m, after the ``--align`` alignment): the prediction; the
prediction's step lengths along the ground truth's step directions ("model speed, true
direction"); the ground truth's step lengths along the prediction's directions ("true speed,
model direction"). Also printed: the predicted over the true path length. If swapping in the true
direction removes most of the error, the error is direction; if the true speed does, speed. The
steps are the prediction's rows (10 Hz for the default), so a jittery ground truth (OxIOD's) adds
its own jitter to both hybrids: on OxIOD's validation walks neither hybrid beats the default (1.66
and 1.61 against 1.56 m); the simulator's ground truth is smooth.
"""

from __future__ import annotations

import argparse
import json
import os
import sys

import numpy as np

sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))

from ronin_cli.evaluate import evaluate_trajectory
from ronin_cli.io import read_ground_truth, read_log  # noqa: E402
from ronin_cli.io.sequence_list import read_list  # noqa: E402
from ronin_cli.predict import PredictConfig, predict  # noqa: E402

SIM_ROOT = "runs/sim_placements"   # placement_check's simulated walks, written there when missing


def decompose(time_s: np.ndarray, pred_xy_m: np.ndarray, gt_t0_s: float, gt, align: str, name: str) -> dict:
    """ATE (m) of the prediction and of its two hybrids with the ground truth, and the path ratio.

    ``time_s`` (N,) absolute times and ``pred_xy_m`` (N, 2) of the prediction; ``gt`` a
    ``GroundTruth`` whose times count from ``gt_t0_s``."""
    gt_time = gt.time_s + gt_t0_s
    keep = (time_s >= gt_time[0]) & (time_s <= gt_time[-1])
    t, p = time_s[keep], pred_xy_m[keep]
    g = np.stack([np.interp(t, gt_time, gt.pos_m[:, c]) for c in range(2)], axis=1)
    dp, dg = np.diff(p, axis=0), np.diff(g, axis=0)
    sp, sg = np.linalg.norm(dp, axis=1), np.linalg.norm(dg, axis=1)
    up, ug = dp / np.maximum(sp, 1e-9)[:, None], dg / np.maximum(sg, 1e-9)[:, None]

    def ate(steps: np.ndarray) -> float:
        xy = np.concatenate([p[:1], p[:1] + np.cumsum(steps, axis=0)])
        return float(evaluate_trajectory(name, t, xy, gt_t0_s, gt, align, "decomposition").metrics.ate_m)

    return {"ate_m": ate(dp), "model_speed_true_direction_ate_m": ate(sp[:, None] * ug),
            "true_speed_model_direction_ate_m": ate(sg[:, None] * up),
            "path_ratio": float(sp.sum() / max(sg.sum(), 1e-9))}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--model", default="resnet", help="shipped name, .onnx, or pdr")
    ap.add_argument("--root", default=SIM_ROOT, help=f"dataset folder (default: {SIM_ROOT}, the "
                    "simulator's placement walks <placement>_<k>, simulated on first use)")
    ap.add_argument("--list", default=None, help="file of sequence names (default: --sequences)")
    ap.add_argument("--sequences", default="swing_0,swing_1,swing_2,swing_3")
    ap.add_argument("--align", default="first5m")
    ap.add_argument("--threads", type=int, default=1)
    ap.add_argument("--out", default=None, help="also write the rows as JSON")
    args = ap.parse_args()
    if args.list:
        names = read_list(args.list)   # the runtime's reader: comments, BOM, clear errors
    else:
        names = [n for n in args.sequences.split(",") if n]
    if os.path.abspath(args.root) == os.path.abspath(SIM_ROOT):
        from placement_check import placement_walks

        placement_walks(SIM_ROOT, per_placement=4, minutes=3.0)  # the fixed-seed walks, if missing
    config = (PredictConfig(method="pdr", heading="off") if args.model == "pdr"
              else PredictConfig(model=args.model, heading="off", threads=args.threads))
    rows: dict[str, dict] = {}
    for name in names:
        path = os.path.join(args.root, name)
        result = predict(read_log(path), config)
        gt_t0, gt = read_ground_truth(path)
        rows[name] = decompose(result.time_s, result.xy_m, gt_t0, gt, args.align, name)
    keys = list(next(iter(rows.values())).keys())
    rows["mean"] = {k: float(np.mean([r[k] for r in rows.values()])) for k in keys}
    print("| walk | ATE | model speed, true direction | true speed, model direction | path ratio |")
    print("| --- | ---: | ---: | ---: | ---: |")
    for name, r in rows.items():
        print(f"| {name} | {r['ate_m']:.2f} | {r['model_speed_true_direction_ate_m']:.2f} | "
              f"{r['true_speed_model_direction_ate_m']:.2f} | {r['path_ratio']:.3f} |")
    if args.out:
        with open(args.out, "w", encoding="utf-8") as handle:
            json.dump({"model": args.model, "align": args.align, "walks": rows}, handle, indent=1)


if __name__ == "__main__":
    main()
