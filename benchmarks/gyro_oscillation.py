"""The gyro's oscillation per OxIOD sequence: could it tell a pocket or a swinging hand from a hand?

    python benchmarks/gyro_oscillation.py [--list ../shared/oxiod/splits/train.txt]

For every 2 s window (stride 0.5 s): the norm of the three gyro axes' standard deviations about
the window's mean (rad/s; the window's mean rotation, a turn, does not count). Prints the 10th,
50th and 90th percentiles per sequence, sorted by the median.
"""

from __future__ import annotations

import argparse
import os
import sys

import numpy as np
from numpy.lib.stride_tricks import sliding_window_view

REPO = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
sys.path.insert(0, REPO)


def oscillation_rad_s(gyro_rad_s: np.ndarray, window: int = 200, stride: int = 50) -> np.ndarray:
    """(W,) per-window norm of the per-axis standard deviations of (N, 3) gyro samples."""
    windows = sliding_window_view(gyro_rad_s, window, axis=0)[::stride]       # (W, 3, window)
    return np.linalg.norm(windows.std(axis=2), axis=1)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--root", default="../shared/oxiod")
    parser.add_argument("--list", default="../shared/oxiod/splits/train.txt")
    args = parser.parse_args()
    from ronin_cli.io import read_log

    rows = []
    for name in open(args.list).read().split():
        stat = oscillation_rad_s(read_log(os.path.join(args.root, name)).gyro_rad_s)
        rows.append((name, *np.percentile(stat, [10, 50, 90])))
    print(f"{'sequence':40s} {'p10':>5s} {'p50':>5s} {'p90':>5s}  (rad/s)")
    for name, p10, p50, p90 in sorted(rows, key=lambda r: r[2]):
        print(f"{name:40s} {p10:5.2f} {p50:5.2f} {p90:5.2f}")


if __name__ == "__main__":
    main()
