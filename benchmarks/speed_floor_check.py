"""How often the step-counting speed floor acts: the fraction of frames it raises, per walk.

    python benchmarks/speed_floor_check.py --model runs/rule_s14/floor075.onnx [--list $OXIOD_DIR/splits/val.txt]

Runs ``ronin predict``'s library path on each walk of the list with the model's own settings and
reads the fraction from the prediction's note (on OxIOD's validation walks a ratio of 0.75 raises
11 % of the frames).
"""

from __future__ import annotations

import argparse
import os
import re
import sys

sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))

from ronin_cli.io import read_log  # noqa: E402
from ronin_cli.io.sequence_list import read_list  # noqa: E402
from ronin_cli.predict import PredictConfig, predict  # noqa: E402

RAISED = re.compile(r"raised the speed on ([0-9.]+) % of the frames")


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--model", required=True)
    ap.add_argument("--root", default="$OXIOD_DIR")
    ap.add_argument("--list", default="$OXIOD_DIR/splits/val.txt")
    ap.add_argument("--limit", type=float, default=15.0, help="percent of frames, clause (f)")
    args = ap.parse_args()
    config = PredictConfig(method="model", model=args.model, heading="off", threads=1)
    fractions: list[float] = []
    frames: list[int] = []
    for name in read_list(args.list):
        traj = predict(read_log(os.path.join(args.root, name)), config)
        found = [float(m.group(1)) for n in traj.notes for m in [RAISED.search(n)] if m]
        if not found:
            sys.exit(f"{args.model} applies no speed floor (no note on {name})")
        fractions.append(found[0])
        frames.append(traj.time_s.shape[0])
        print(f"{name:32s} raised on {found[0]:5.1f} % of the frames", flush=True)
    mean = sum(fractions) / len(fractions)
    pooled = sum(f * n for f, n in zip(fractions, frames)) / sum(frames)
    print(f"mean over the walks {mean:.1f} % of the frames (pooled over all frames {pooled:.1f} %); clause (f) "
          f"(at most {args.limit:g} %): {'holds' if max(mean, pooled) <= args.limit else 'fails'}")


if __name__ == "__main__":
    main()
