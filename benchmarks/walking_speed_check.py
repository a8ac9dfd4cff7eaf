"""Does a model say how fast a person really walked? Its speed against the ground truth's, on real walks.

    python benchmarks/walking_speed_check.py --model resnet [--model runs/x.onnx] \
        [--list $OXIOD_DIR/splits/val.txt | --sequences running_data1_seq6,running_data1_seq7] \
        [--window 4] [--fast 1.1] [--out runs/walking_speed.json]

Each walk is predicted as ``ronin predict`` does (the model's own stride and direction fusion) and
cut into back-to-back ``--window`` second pieces; a piece's speed is its displacement (the chord,
not the path: the ground truth's path length is inflated by its jitter) over its duration, for the
prediction and for the ground truth on the same clock. Printed per walk and model: the ground
truth's median speed over the moving pieces (> 0.3 m/s) and the ratio of summed predicted to summed
true displacement over them (1 = right, below 1 = the model says slower), and the same over the
pieces faster than ``--fast`` m/s. Unlike ``speed_response.py`` (replayed windows) this is real
gait; unlike ATE it does not mix speed with direction.
"""

from __future__ import annotations

import argparse
import json
import os
import sys

import numpy as np

sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))

from ronin_cli.io import read_ground_truth, read_log  # noqa: E402
from ronin_cli.io.sequence_list import read_list  # noqa: E402
from ronin_cli.predict import PredictConfig, predict  # noqa: E402


def piece_speeds_m_s(time_s: np.ndarray, xy_m: np.ndarray, edges_s: np.ndarray, window_s: float) -> np.ndarray:
    """(K,) chord speed of (N, 2) positions over each [edge, edge + window) piece."""
    start = np.stack([np.interp(edges_s, time_s, xy_m[:, k]) for k in range(2)], axis=1)
    end = np.stack([np.interp(edges_s + window_s, time_s, xy_m[:, k]) for k in range(2)], axis=1)
    return np.linalg.norm(end - start, axis=1) / window_s


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--model", action="append", default=None, help="shipped name or .onnx (repeatable)")
    ap.add_argument("--root", default="$OXIOD_DIR")
    ap.add_argument("--list", default=None, help="file of sequence names (default: --sequences)")
    ap.add_argument("--sequences", default="running_data1_seq6,running_data1_seq7")
    ap.add_argument("--window", type=float, default=4.0, help="piece length, s")
    ap.add_argument("--fast", type=float, default=1.1, help="m/s: the pieces counted as fast")
    ap.add_argument("--threads", type=int, default=1)
    ap.add_argument("--out", default="runs/walking_speed.json")
    args = ap.parse_args()
    models = args.model or ["resnet"]
    if args.list:
        names = read_list(args.list)   # the runtime's reader: comments, BOM, clear errors
    else:
        names = [n for n in args.sequences.split(",") if n]
    table: dict[str, dict[str, dict]] = {}
    for name in names:
        path = os.path.join(args.root, name)
        log = read_log(path)
        gt_t0, gt = read_ground_truth(path)
        for model in models:
            result = predict(log, PredictConfig(model=model, heading="off", threads=args.threads))
            gt_time_s = gt.time_s + gt_t0
            lo = max(result.time_s[0], gt_time_s[0])
            hi = min(result.time_s[-1], gt_time_s[-1]) - args.window
            edges = np.arange(lo, hi, args.window)
            predicted = piece_speeds_m_s(result.time_s, result.xy_m, edges, args.window)
            truth = piece_speeds_m_s(gt_time_s, gt.pos_m[:, :2], edges, args.window)
            moving, fast = truth > 0.3, truth > args.fast
            row = {"pieces": int(moving.sum()),
                   "median_true_m_s": float(np.median(truth[moving])) if moving.any() else None,
                   "ratio": float(predicted[moving].sum() / truth[moving].sum()) if moving.any() else None,
                   "fast_pieces": int(fast.sum()),
                   "fast_ratio": float(predicted[fast].sum() / truth[fast].sum()) if fast.any() else None}
            table.setdefault(name, {})[os.path.basename(model)] = row
            text = lambda v: "  -  " if v is None else f"{v:.3f}"  # noqa: E731
            print(f"{name:30s} {os.path.basename(model):24s} true median {text(row['median_true_m_s'])} m/s  "
                  f"ratio {text(row['ratio'])} ({row['pieces']} pieces)  above {args.fast:g} m/s "
                  f"{text(row['fast_ratio'])} ({row['fast_pieces']})", flush=True)
    os.makedirs(os.path.dirname(args.out) or ".", exist_ok=True)
    with open(args.out, "w", encoding="utf-8") as handle:
        json.dump({"window_s": args.window, "fast_m_s": args.fast, "walks": table}, handle, indent=1)


if __name__ == "__main__":
    main()
