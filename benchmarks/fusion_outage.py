"""How much do sparse fixes help, and how fast does the error grow without them? The outage protocol.

    python benchmarks/fusion_outage.py --gt $OXIOD_DIR --list $OXIOD_DIR/splits/val.txt \
        [--every 10,30,60,120] [--sigma 0.3] [--methods model,pdr] [--heading-walk 1e-3] \
        [--out runs/fusion_outage.json]

``ronin_cli.outage`` on every walk of the list (``ronin benchmark --outage`` runs the same beside
Table 2): per method and fix interval, the mean over walks of the fused trajectory's RMS position
error (m) on the frames more than 1 s from a fix, the filter alone, the unfused trajectory aligned
on its first 5 m and at its best rigid fit, and the NEES. "fused / unfused" under 0.5 is the 2x the
fusion is for.

With ``--alternate`` (for ground truths that are a few fixes: the Indoor Location traces' waypoints,
GetSensorData POSI, GPS) every other fix is fused and the others score it, beside the unfused
trajectory fitted rigidly to the same fixes (``ronin_cli.outage.alternate_fix_rows``): the mean
error at the scored fixes, m, per method.
"""

from __future__ import annotations

import argparse
import json
import os
import sys

sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))

from ronin_cli.core.fusion import FusionConfig  # noqa: E402
from ronin_cli.errors import RoninError  # noqa: E402
from ronin_cli.io.sequence_list import read_list  # noqa: E402
from ronin_cli.outage import outage_markdown, outage_rows, outage_summary  # noqa: E402
from ronin_cli.predict import PredictConfig  # noqa: E402


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--gt", required=True, help="dataset folder")
    ap.add_argument("--list", required=True, help="walk names, one per line")
    ap.add_argument("--every", default="10,30,60,120", help="seconds between fixes, comma-separated")
    ap.add_argument("--sigma", type=float, default=0.3, help="fix noise, m per axis")
    ap.add_argument("--methods", default="model,pdr")
    ap.add_argument("--model", default=None,
                    help="the network of method 'model' (a shipped name or .onnx; default: the default model)")
    ap.add_argument("--heading-walk", type=float, default=FusionConfig.heading_walk_rad2_per_s,
                    help="the filter's heading random walk, rad^2/s")
    ap.add_argument("--alternate", action="store_true",
                    help="sparse ground truth: fuse every other fix, score at the rest")
    ap.add_argument("--out", default="runs/fusion_outage.json")
    args = ap.parse_args()
    every = [float(x) for x in args.every.split(",")]
    fusion = FusionConfig(heading_walk_rad2_per_s=args.heading_walk)
    if args.alternate:
        alternate(args, fusion)
        return
    rows = []
    for k, name in enumerate(read_list(args.list)):
        for method in args.methods.split(","):
            rows += outage_rows(os.path.join(args.gt, name), _config(method, args.model), method,
                                every, args.sigma, seed=k, fusion=fusion)
    summary = outage_summary(rows)
    print(outage_markdown(summary), end="")
    os.makedirs(os.path.dirname(args.out) or ".", exist_ok=True)
    with open(args.out, "w", encoding="utf-8") as handle:
        json.dump({"rows": rows, "summary": summary, "sigma_m": args.sigma}, handle, indent=1)


def _config(method: str, model: str | None) -> PredictConfig:
    if method == "model" and model:
        return PredictConfig(method=method, model=model, threads=1)
    return PredictConfig(method=method, threads=1)


def alternate(args, fusion: FusionConfig) -> None:
    import numpy as np

    from ronin_cli.outage import alternate_fix_rows

    rows = []
    for name in read_list(args.list):
        path = os.path.join(args.gt, name if os.path.exists(os.path.join(args.gt, name)) else name + ".txt")
        for method in args.methods.split(","):
            try:
                rows += alternate_fix_rows(path, _config(method, args.model), method, fusion=fusion)
            except RoninError as exc:
                print(f"skip {name} ({method}): {exc.detail}")
    print("| method | walks | fused, mean error at the other fixes m | unfused, fitted to the same fixes |")
    print("| --- | ---: | ---: | ---: |")
    for method in args.methods.split(","):
        mine = [r for r in rows if r["method"] == method]
        if mine:
            print(f"| {method} | {len(mine)} | {np.mean([r['fused_mean_m'] for r in mine]):.2f} | "
                  f"{np.mean([r['unfused_fitted_mean_m'] for r in mine]):.2f} |")
    os.makedirs(os.path.dirname(args.out) or ".", exist_ok=True)
    with open(args.out, "w", encoding="utf-8") as handle:
        json.dump({"rows": rows}, handle, indent=1)


if __name__ == "__main__":
    main()
