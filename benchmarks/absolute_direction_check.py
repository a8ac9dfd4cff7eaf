"""Direction error without alignment, on the simulator's walks: what the first-5 m fit hides.

    python benchmarks/absolute_direction_check.py --model resnet --model runs/x.onnx \
        [--root runs/sim_placements] [--list FILE]

ATE and RTE are measured after a rigid fit of each trajectory to the ground truth, so a model
whose walking direction is off by the same angle all along (even 180 deg: walking backwards)
scores as if it were right. The simulator records the yaw between its ground-truth world and the
world of the log's own orientation (``info.json`` ``yaw_offset_rad``), so there the true velocity
is known in the model's own frame. Per walk and model: the median angle (deg) from the true
velocity to the model's, over frames moving faster than 0.3 m/s, and the share of them within 90
deg. Default list: every walk in ``--root``.
"""

from __future__ import annotations

import argparse
import os
import sys

import numpy as np

sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))

from ronin_cli.io import read_log  # noqa: E402
from ronin_cli.predict import PredictConfig, predict  # noqa: E402

MOVING_M_S = 0.3


def direction_errors_deg(log, model: str) -> np.ndarray:
    """(M,) angle (deg, -180..180) from the true to the predicted velocity at the moving frames."""
    gt = log.ground_truth
    if gt is None or gt.phone_world_yaw_rad is None:
        raise SystemExit(f"{log.source}: no ground truth with the recorded world yaw (a simulator walk is needed)")
    traj = predict(log, PredictConfig(model=model, heading="off"))
    t_gt = gt.time_s
    v_gt = np.gradient(gt.pos_m[:, :2], t_gt, axis=0)
    true = (v_gt[:, 0] + 1j * v_gt[:, 1]) * np.exp(1j * gt.phone_world_yaw_rad)   # into the log's world
    t = traj.time_s - log.t0_s
    true = np.interp(t, t_gt, true.real) + 1j * np.interp(t, t_gt, true.imag)
    pred = traj.v_m_s[:, 0] + 1j * traj.v_m_s[:, 1]
    moving = np.abs(true) > MOVING_M_S
    return np.degrees(np.angle(pred[moving] * np.conj(true[moving])))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--model", action="append", required=True)
    parser.add_argument("--root", default="runs/sim_placements")
    parser.add_argument("--list", default=None)
    args = parser.parse_args()
    names = (open(args.list).read().split() if args.list else
             sorted(n for n in os.listdir(args.root) if os.path.isfile(os.path.join(args.root, n, "data.hdf5"))))
    print(f"{'walk':12s} " + "  ".join(f"{os.path.basename(m)[:22]:>22s}" for m in args.model)
          + "   (median deg from the true direction, share within 90 deg)")
    for name in names:
        log = read_log(os.path.join(args.root, name))
        cells = []
        for model in args.model:
            err = direction_errors_deg(log, model)
            cells.append(f"{np.median(err):+6.0f} {np.mean(np.abs(err) < 90):10.2f}")
        print(f"{name:12s} " + "  ".join(f"{c:>22s}" for c in cells), flush=True)


if __name__ == "__main__":
    main()
