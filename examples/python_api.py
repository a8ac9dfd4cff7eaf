"""The toolkit from Python: read a log, predict, score against ground truth, and stream.

    python examples/python_api.py [LOG] [GROUND_TRUTH]

Defaults to the synthetic example walk beside this file.
"""

from __future__ import annotations

import os
import sys

import numpy as np

from ronin_cli.evaluate import evaluate_pred_path, evaluate_trajectory
from ronin_cli.io import read_ground_truth, read_log
from ronin_cli.predict import PredictConfig, predict
from ronin_cli.streaming import StreamingPredictor

HERE = os.path.dirname(os.path.abspath(__file__))


def main() -> None:
    log_path = sys.argv[1] if len(sys.argv) > 1 else os.path.join(HERE, "synthetic_walk.csv")
    gt_path = sys.argv[2] if len(sys.argv) > 2 else os.path.join(HERE, "synthetic_walk_gt.csv")

    log = read_log(log_path)                                   # any supported format -> ImuLog
    traj = predict(log, PredictConfig(method="model", heading="off"))   # the shipped default model
    print(f"{traj.method}: {traj.xy_m.shape[0]} frames, ends at {traj.xy_m[-1].round(2)} m")

    t0_s, gt = read_ground_truth(gt_path)                      # the ground truth and its clock origin
    result = evaluate_trajectory("walk", traj.time_s, traj.xy_m, t0_s, gt, "first5m", traj.method)
    print(f"ATE {result.metrics.ate_m:.2f} m, RTE {result.metrics.rte_m:.2f} m")

    pdr = evaluate_pred_path(log_path, gt_path, PredictConfig(method="pdr"), "first5m")
    print(f"PDR: ATE {pdr.metrics.ate_m:.2f} m")

    stream = StreamingPredictor(orientation="device")          # samples in, final positions out
    last = None
    for i in range(0, len(log.time_s), 100):                   # one second of samples at a time
        chunk = slice(i, i + 100)
        out = stream.push(log.time_s[chunk], log.gyro_rad_s[chunk], log.acc_m_s2[chunk], log.quat_wxyz[chunk])
        if len(out):
            last = out
    tail = stream.finish()
    end = (tail if len(tail) else last).xy_m[-1]
    print(f"stream ends at {np.round(end, 2)} m")


if __name__ == "__main__":
    main()
