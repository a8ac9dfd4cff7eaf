"""Would averaging two velocity networks beat either? An experiment, not a shipped method.

    python benchmarks/ensemble_check.py --model resnet --model runs/lstm_dh.onnx \
        [--list ../shared/oxiod/splits/val.txt] [--out runs/ensemble_val.json]

Each sequence is predicted by every model through the runtime (``ronin_cli.predict``, the same
orientation choice for all), the per-frame world-frame velocities are averaged with equal
weights (the models share the log's uniform clock), integrated, and scored like ``ronin
evaluate`` (first-5 m alignment). Printed: ATE / RTE per sequence and the means, for each model
and for the average.
"""

from __future__ import annotations

import argparse
import json
import os
import sys

import numpy as np

sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))

from ronin_cli.core.integrate import integrate_velocity  # noqa: E402
from ronin_cli.evaluate import evaluate_trajectory, read_list, sequence_name  # noqa: E402
from ronin_cli.io import read_log  # noqa: E402
from ronin_cli.predict import PredictConfig, predict  # noqa: E402


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--model", action="append", required=True, help="shipped name or ONNX path (repeat)")
    ap.add_argument("--root", default="../shared/oxiod")
    ap.add_argument("--list", default="../shared/oxiod/splits/val.txt")
    ap.add_argument("--orientation", default="auto")
    ap.add_argument("--out", default="runs/ensemble_val.json")
    args = ap.parse_args()
    labels = [os.path.basename(m) for m in args.model] + ["average"]
    rows = []
    for name in read_list(args.list):
        log = read_log(os.path.join(args.root, name))
        assert log.ground_truth is not None
        trajs = [predict(log, PredictConfig(model=m, orientation=args.orientation, heading="off"))
                 for m in args.model]
        time_s = trajs[0].time_s
        if any(t.time_s.shape != time_s.shape or np.abs(t.time_s - time_s).max() > 1e-9 for t in trajs):
            raise SystemExit(f"{name}: the models' clocks differ (different rates?)")
        mean_v = np.mean([t.v_m_s for t in trajs], axis=0)
        candidates = [t.xy_m for t in trajs] + [integrate_velocity(time_s, mean_v)]
        row = {"sequence": sequence_name(name)}
        for label, xy in zip(labels, candidates):
            result = evaluate_trajectory(name, time_s, xy, log.t0_s, log.ground_truth, "first5m", label)
            row[label] = {"ate_m": result.metrics.ate_m, "rte_m": result.metrics.rte_m}
        rows.append(row)
        print(f"{row['sequence']:28s} " + "  ".join(f"{k} {row[k]['ate_m']:5.2f}/{row[k]['rte_m']:5.2f}"
                                                   for k in labels), flush=True)
    means = {k: {m: float(np.mean([r[k][m] for r in rows])) for m in ("ate_m", "rte_m")} for k in labels}
    print("mean" + " " * 25 + "  ".join(f"{k} {v['ate_m']:5.2f}/{v['rte_m']:5.2f}" for k, v in means.items()))
    os.makedirs(os.path.dirname(args.out) or ".", exist_ok=True)
    with open(args.out, "w", encoding="utf-8") as handle:
        json.dump({"models": args.model, "orientation": args.orientation, "rows": rows, "means": means}, handle,
                  indent=1)


if __name__ == "__main__":
    main()
