"""The body-heading network against the walking direction on real hand-held walks.

    python benchmarks/heading_vs_walking.py [--list $OXIOD_DIR/splits/val.txt] [--heading-model M.onnx]

No real recording here has a body-heading ground truth, but a person carrying a phone in front of
them faces where they walk: on OxIOD's hand-held walks the body heading should follow the walking
direction (the shipped velocity network's, 2 s mean, frames faster than 0.5 m/s). Prints, per walk,
the median angle from that direction to the heading network's output, and the share within 90 deg.
"""

from __future__ import annotations

import argparse
import os
import sys

import numpy as np

sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))

from ronin_cli.io import read_log  # noqa: E402
from ronin_cli.predict import PredictConfig, predict  # noqa: E402


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--root", default="$OXIOD_DIR")
    parser.add_argument("--list", default="$OXIOD_DIR/splits/val.txt")
    parser.add_argument("--heading-model", default="auto", help="the heading network (default: the shipped one)")
    args = parser.parse_args()
    for name in open(args.list).read().split():
        traj = predict(read_log(os.path.join(args.root, name)), PredictConfig(heading=args.heading_model))
        if traj.heading_rad is None:
            raise SystemExit("no heading model shipped")
        v = traj.v_m_s[:, 0] + 1j * traj.v_m_s[:, 1]
        walk = np.convolve(v, np.ones(200) / 200, mode="same")
        moving = np.abs(walk) > 0.5
        err = np.degrees(np.angle(np.exp(1j * traj.heading_rad[moving]) * np.conj(walk[moving])))
        share = np.mean(np.abs(err) < 90)
        print(f"{name:32s} median {np.median(err):+5.0f} deg, within 90 deg {share:.2f}", flush=True)


if __name__ == "__main__":
    main()
