"""Real walks with the phone turned in the hand: does a network find the walking direction when the
phone does not point along it?

    python benchmarks/turned_phone_check.py --model models/ronin_resnet.onnx --model runs/resnet_hacf_v1.onnx \
        --angles 0,90,180 --out runs/turned_phone.json

OxIOD's validation walks are nearly all hand-held, phone pointing where the person walks, so they
cannot tell a network that reads the walking direction off the phone's heading (the device-heading
frame) from one that finds it in the motion. This check turns each recorded phone by a constant
angle about its own screen normal (device z; ``--axis x``: about its x axis, the top edge tilted up
towards an upright phone) and replays the *same* walk: every IMU vector is
re-expressed in the turned device frame (``v' = C^T v``) and the attitude composed with the turn
(``q' = q C``), which is exactly what the sensors of a phone held that way would have logged
(gyro, accelerometer and magnetometer are device-frame vectors; the world-frame motion is
unchanged). A network in the paper's frame (HACF) sees identical inputs at every angle; one in the
device-heading frame sees its heading off by about the angle (exactly, for a phone lying flat), as
in a pocket or a bag. Scored as ``ronin evaluate`` scores (first5m alignment, orientation auto,
the default ``--direction-span``; ``--direction-span 0`` for the network's own direction).
"""

from __future__ import annotations

import argparse
import json
import os
import sys
from dataclasses import replace

import numpy as np
from scipy.spatial.transform import Rotation

sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))

from ronin_cli.evaluate import evaluate_log
from ronin_cli.imulog import ImuLog  # noqa: E402
from ronin_cli.io import read_log  # noqa: E402
from ronin_cli.io.sequence_list import read_list  # noqa: E402
from ronin_cli.predict import PredictConfig  # noqa: E402
from ronin_cli.shipped import model_labels  # noqa: E402


def turned(log: ImuLog, angle_deg: float, axis: str = "z") -> ImuLog:
    """``log`` as a phone turned by ``angle_deg`` about its own ``axis`` would have recorded it
    (z: turned in the hand; x: its top edge tilted up, towards upright)."""
    turn = Rotation.from_euler(axis, angle_deg, degrees=True)   # C: turned device -> original device
    back = turn.inv()
    quat = None
    if log.quat_wxyz is not None:
        quat = (Rotation.from_quat(log.quat_wxyz, scalar_first=True) * turn).as_quat(scalar_first=True)
    mag = None if log.mag_uT is None else back.apply(log.mag_uT)
    return replace(log, gyro_rad_s=back.apply(log.gyro_rad_s), acc_m_s2=back.apply(log.acc_m_s2),
                   quat_wxyz=quat, mag_uT=mag)


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--model", action="append", default=[], help="ONNX model (repeat)")
    ap.add_argument("--pdr", action="store_true", help="also the step-counting baseline")
    ap.add_argument("--root", default="$OXIOD_DIR")
    ap.add_argument("--list", default="$OXIOD_DIR/splits/val.txt")
    ap.add_argument("--angles", default="0,90,180", help="degrees, comma-separated")
    ap.add_argument("--axis", default="z", choices=("x", "y", "z"),
                    help="the device axis turned about: z = in the hand (default), x = tilted towards upright")
    ap.add_argument("--threads", type=int, default=1)
    ap.add_argument("--out", default="runs/turned_phone.json")
    ap.add_argument("--direction-span", type=float, default=None,
                    help="seconds (core.direction); 0 = the network's own direction; "
                         "default: each model's own (its metadata)")
    args = ap.parse_args()
    angles = [float(a) for a in args.angles.split(",")]
    methods = [(label, PredictConfig(method="model", model=m, heading="off", threads=args.threads,
                                     direction_span_s=args.direction_span))
               for label, m in zip(model_labels(args.model), args.model)]
    if args.pdr:
        methods.insert(0, ("pdr", PredictConfig(method="pdr", heading="off")))
    root, list_path = os.path.expandvars(args.root), os.path.expandvars(args.list)
    logs = {name: read_log(os.path.join(root, name)) for name in read_list(list_path)}
    table: dict[str, dict[str, dict]] = {}
    for label, config in methods:
        for angle in angles:
            rows = []
            for name, log in logs.items():
                result, _ = evaluate_log(turned(log, angle, args.axis), name, config, "first5m")
                rows.append((result.metrics.ate_m, result.metrics.rte_m))
            ate, rte = np.mean(rows, axis=0)
            table.setdefault(label, {})[f"{angle:g}"] = {"ate_m": float(ate), "rte_m": float(rte),
                                                         "per_sequence_ate_m": [float(r[0]) for r in rows]}
            print(f"{label:30s} turned {angle:5.0f} deg about {args.axis}  ATE {ate:5.2f}  RTE {rte:5.2f} m",
                  flush=True)
    print("\n| model | " + " | ".join(f"{a:g} deg" for a in angles) + " |")
    print("| --- |" + " ---: |" * len(angles))
    for label, row in table.items():
        print(f"| {label} | " + " | ".join(f"{row[f'{a:g}']['ate_m']:.2f} / {row[f'{a:g}']['rte_m']:.2f}"
                                           for a in angles) + " |")
    os.makedirs(os.path.dirname(args.out) or ".", exist_ok=True)
    with open(args.out, "w", encoding="utf-8") as handle:
        json.dump({"sequences": list(logs), "angles_deg": angles, "mean_ate_rte_m": table}, handle, indent=1)


if __name__ == "__main__":
    main()
