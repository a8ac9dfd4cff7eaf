"""When does the walker's forward acceleration peak, against the vertical one? Real walks vs the simulator.

    python benchmarks/gait_phase.py --root $OXIOD_DIR --list $OXIOD_DIR/splits/val.txt [--direction model]
    python benchmarks/gait_phase.py --root runs/sim_placements --direction truth

In a walk the body is slowest at the top of its bounce (an inverted pendulum), so the forward
acceleration leads the vertical one by about a quarter step; a walk played backwards has it lag.
A network reads the walking direction partly from this, so a simulator that gets the sign wrong
teaches (or tests) walking backwards. For each walk: the world-frame specific force (the log's
orientation, ``--orientation auto``) split into vertical and forward, forward being the shipped
velocity network's direction of travel (``--direction model``, the default: learned from OxIOD's
ground truth), the device heading (``device``: right only where the phone points where the person
walks; on OxIOD's upright-phone office walks it points 140-150 deg away from the network's
direction) or the simulator's true direction of travel (``truth``: needs its recorded world yaw);
prints the lag (s, positive = forward leads) of their strongest positive correlation within half a
step.
"""

from __future__ import annotations

import argparse
import os
import sys

import numpy as np

sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))

from ronin_cli.core.input_frames import device_heading_rad, to_world  # noqa: E402
from ronin_cli.io import read_log  # noqa: E402
from ronin_cli.predict import PredictConfig, model_inputs, predict  # noqa: E402

RATE_HZ = 100.0


def lead_s(root: str, name: str, direction: str) -> float:
    """Seconds by which the forward acceleration leads the vertical in one walk."""
    log = read_log(os.path.join(root, name))
    inputs = model_inputs(log, RATE_HZ, "auto")
    t, quat = inputs.uniform.time_s, inputs.quat_wxyz
    acc = to_world(inputs.uniform.acc_m_s2, quat)
    if direction == "truth":
        gt = log.ground_truth
        if gt is None or gt.phone_world_yaw_rad is None:
            raise SystemExit(f"{name}: --direction truth needs a simulator walk (its recorded world yaw)")
        v = np.gradient(gt.pos_m[:, :2], gt.time_s, axis=0)
        c = (v[:, 0] + 1j * v[:, 1]) * np.exp(1j * gt.phone_world_yaw_rad)
        c = np.interp(t, gt.time_s, c.real) + 1j * np.interp(t, gt.time_s, c.imag)
    elif direction == "model":
        traj = predict(log, PredictConfig(heading="off"))
        c = (traj.v_m_s[:, 0] + 1j * traj.v_m_s[:, 1])[:t.shape[0]]
    else:
        c = np.exp(1j * device_heading_rad(quat))
    k = int(2 * RATE_HZ)
    smooth = np.convolve(c, np.ones(k) / k, mode="same")
    unit = smooth / np.maximum(np.abs(smooth), 1e-9)
    detrend = lambda x: x - np.convolve(x, np.ones(100) / 100, mode="same")  # noqa: E731
    forward = detrend(acc[:, 0] * unit.real + acc[:, 1] * unit.imag)
    vertical = detrend(acc[:, 2])
    moving = np.convolve(np.linalg.norm(inputs.uniform.gyro_rad_s, axis=1), np.ones(k) / k, mode="same") > 0.1
    if direction == "truth":
        moving &= np.abs(smooth) > 0.5
    lags = np.arange(-25, 26)
    corr = [np.corrcoef(vertical[moving][50:-50], np.roll(forward, lag)[moving][50:-50])[0, 1] for lag in lags]
    return float(lags[int(np.argmax(corr))] / RATE_HZ)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--root", default="$OXIOD_DIR")
    parser.add_argument("--list", default=None, help="default: every walk in --root")
    parser.add_argument("--direction", choices=("model", "device", "truth"), default="model")
    args = parser.parse_args()
    names = (open(args.list).read().split() if args.list else
             sorted(n for n in os.listdir(args.root) if os.path.isdir(os.path.join(args.root, n))))
    for name in names:
        print(f"{name:32s} forward leads vertical by {lead_s(args.root, name, args.direction):+.2f} s", flush=True)


if __name__ == "__main__":
    main()
