"""How much does a floor plan help? The same walks from the same start, with and without the plan.

    python benchmarks/floorplan_check.py --root runs/ilc --floors site1_B1,site2_F3 \
        [--model resnet] [--traces-per-floor 40] [--particles 1000] [--room-likelihood 0.05] [--velocity-sigma 0.05] \
        [--out runs/floorplan_check.json]

``--root`` is a folder ``ronin prepare indoor-location`` wrote (traces, ``floors/<floor>.txt`` and
``maps/<floor>.json``). For every trace of the floors, ``ronin_cli.floorplan_protocol``: the
network's trajectory started at the first waypoint in the direction of the waypoints' first
metres, dead reckoned and through the particle filter on the floor's plan, scored at the other
waypoints (mean error, m) with the fraction of frames in rooms or outside the floor. Predictions
are cached in ``--cache`` (they do not depend on the filter's settings).
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time
import zlib
from dataclasses import replace

import numpy as np

sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))

from ronin_cli.core.map_filter import MapFilterConfig  # noqa: E402
from ronin_cli.floorplan_protocol import floorplan_row, summarise  # noqa: E402
from ronin_cli.io import read_log  # noqa: E402
from ronin_cli.io.floorplan import rasterise, read_floorplan  # noqa: E402
from ronin_cli.predict import PredictConfig, predict  # noqa: E402


def _model_tag(model: str) -> str:
    """A file-name-safe cache tag: a shipped name as it is; a model file by its name and a hash of
    its path, size and time (a retrained model at the same path is not served stale)."""
    if not os.path.isfile(model):
        return model
    stat = os.stat(model)
    key = f"{os.path.abspath(model)}:{stat.st_size}:{stat.st_mtime_ns}".encode()
    return f"{os.path.splitext(os.path.basename(model))[0]}-{zlib.crc32(key):08x}"


def _trajectory(path: str, cache: str, model: str) -> dict:
    name = os.path.basename(path)
    cached = os.path.join(cache, f"{_model_tag(model)}_{name}.npz")
    if os.path.exists(cached):
        return dict(np.load(cached))
    log = read_log(path)
    config = PredictConfig(method="pdr", heading="off") if model == "pdr" else PredictConfig(model=model, heading="off")
    traj = predict(log, config)
    gt = log.ground_truth
    assert gt is not None
    out = {"time_s": traj.time_s - log.t0_s, "xy_m": traj.xy_m, "v_m_s": traj.v_m_s,
           "wp_time_s": gt.time_s, "wp_xy_m": gt.pos_m[:, :2]}
    if traj.sigma_v_m_s is not None:
        out["sigma_v_m_s"] = traj.sigma_v_m_s
    os.makedirs(cache, exist_ok=True)
    np.savez(cached, **out)
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--root", required=True, help="a prepared Indoor Location folder")
    ap.add_argument("--floors", required=True, help="comma-separated floors (site1_B1,...)")
    ap.add_argument("--model", default="resnet", help="a shipped model or .onnx, or pdr (step counting)")
    ap.add_argument("--traces-per-floor", type=int, default=0, help="0: every trace")
    ap.add_argument("--particles", type=int, default=MapFilterConfig.particles)
    ap.add_argument("--room-likelihood", type=float, default=MapFilterConfig.room_likelihood)
    ap.add_argument("--heading-walk", type=float, default=MapFilterConfig.heading_walk_rad2_per_s)
    ap.add_argument("--scale-sigma0", type=float, default=MapFilterConfig.scale_sigma0)
    ap.add_argument("--velocity-sigma", type=float, default=MapFilterConfig.velocity_sigma_m_s)
    ap.add_argument("--cache", default="runs/cache/floorplan")
    ap.add_argument("--out", default="runs/floorplan_check.json")
    args = ap.parse_args()
    config = replace(MapFilterConfig(), particles=args.particles, room_likelihood=args.room_likelihood,
                     heading_walk_rad2_per_s=args.heading_walk, scale_sigma0=args.scale_sigma0,
                     velocity_sigma_m_s=args.velocity_sigma)
    rows, per_floor = [], {}
    began = time.time()
    for floor in args.floors.split(","):
        grid = rasterise(read_floorplan(os.path.join(args.root, "maps", f"{floor}.json")))
        with open(os.path.join(args.root, "floors", f"{floor}.txt"), encoding="utf-8") as handle:
            names = handle.read().split()
        if args.traces_per_floor:
            names = names[:: max(len(names) // args.traces_per_floor, 1)][: args.traces_per_floor]
        floor_rows = []
        for name in names:
            data = _trajectory(os.path.join(args.root, name), args.cache, args.model)
            row = floorplan_row(data["time_s"], data["xy_m"], data["v_m_s"], data.get("sigma_v_m_s"),
                                data["wp_time_s"], data["wp_xy_m"], grid, config)
            if row is not None:
                floor_rows.append(dict(row, walk=name, floor=floor))
        per_floor[floor] = summarise(floor_rows)
        rows += floor_rows
        s = per_floor[floor]
        print(f"{floor}: {s['walks']} walks, unconstrained {s['unconstrained_mean_m']:.2f} m, floor plan "
              f"{s['floorplan_mean_m']:.2f} m ({s['floorplan_over_unconstrained']:.2f}); inside walls "
              f"{s['unconstrained_inside_walls']:.2f} -> {s['floorplan_inside_walls']:.2f}  "
              f"[{time.time() - began:.0f} s]", flush=True)
    total = summarise(rows)
    print(f"all: {total['walks']} walks, unconstrained {total['unconstrained_mean_m']:.2f} m, floor plan "
          f"{total['floorplan_mean_m']:.2f} m ({total['floorplan_over_unconstrained']:.2f}); inside walls "
          f"{total['unconstrained_inside_walls']:.2f} -> {total['floorplan_inside_walls']:.2f}")
    os.makedirs(os.path.dirname(args.out) or ".", exist_ok=True)
    with open(args.out, "w", encoding="utf-8") as handle:
        json.dump({"config": vars(args), "floors": per_floor, "all": total, "rows": rows}, handle, indent=1)


if __name__ == "__main__":
    main()
