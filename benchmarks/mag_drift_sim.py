"""How often does the drift step fire in a disturbed building, and how well does it find a drift?

    python benchmarks/mag_drift_sim.py [--walks 40] [--minutes 3] [--drifts 0,0.2,0.5,1.0] \
        [--disturbances 0,10,20,40] [--out runs/mag_drift_sim.json]

Simulated walks (``ronin simulate``'s walker, the phone read in hand or swinging; their true
orientation and path), an orientation that drifts in yaw at a constant rate (deg/s), and a
magnetometer reading the earth's field (40 uT, 60 deg down) as a building disturbs it: its
horizontal direction turned by a smooth random function of the position (a sum of 12 plane waves
of 3-15 m wavelength, scaled to the given sd in degrees) and its strength changed by up to a
third as much in relative terms, plus 0.5 uT of noise. Each (drift, disturbance) pair runs
``core.mag_drift.measure_mag_drift`` on every walk; printed: the share of walks where the drift
is taken out and the median error of the rate taken out. With no drift, every firing is a false
one. Synthetic: the disturbance model is simple; OxIOD's office floors and mall traces are the
real check (``mag_drift_check.py``).
"""

from __future__ import annotations

import argparse
import json
import os
import sys

import numpy as np
from scipy.spatial.transform import Rotation

sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))

from ronin_cli.core.mag_drift import measure_mag_drift  # noqa: E402
from ronin_cli.simulate import SimConfig, simulate_walk  # noqa: E402

EARTH_UT = 40.0
INCLINATION_DEG = -60.0


def disturbance(xy_m: np.ndarray, rng: np.random.Generator, waves: int = 12) -> np.ndarray:
    """(N,) a smooth random field of unit sd over the (N, 2) positions (plane waves, 3-15 m)."""
    wavelength = rng.uniform(3.0, 15.0, waves)
    angle = rng.uniform(0.0, 2 * np.pi, waves)
    k = (2 * np.pi / wavelength)[:, None] * np.stack([np.cos(angle), np.sin(angle)], axis=1)   # (W, 2)
    phase = rng.uniform(0.0, 2 * np.pi, waves)
    field = np.sin(xy_m @ k.T + phase).sum(axis=1)
    return field / np.sqrt(waves / 2.0)


def magnetometer(walk, sd_deg: float, rng: np.random.Generator) -> np.ndarray:
    """(N, 3) device-frame field, uT, of a walk through a building disturbed by ``sd_deg``."""
    xy = walk.phone_pos_m[:, :2]
    turn = np.radians(sd_deg) * disturbance(xy, rng)
    strength = 1.0 + (sd_deg / 180.0) * disturbance(xy, rng)
    incl = np.radians(INCLINATION_DEG)
    world = EARTH_UT * strength[:, None] * np.stack(
        [np.cos(incl) * np.cos(turn), np.cos(incl) * np.sin(turn), np.full_like(turn, np.sin(incl))], axis=1)
    true = Rotation.from_quat(walk.device_quat_wxyz, scalar_first=True)
    return true.inv().apply(world) + rng.normal(0.0, 0.5, world.shape)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--walks", type=int, default=40)
    ap.add_argument("--minutes", type=float, default=3.0)
    ap.add_argument("--drifts", default="0,0.2,0.5,1.0", help="deg/s, comma-separated")
    ap.add_argument("--disturbances", default="0,10,20,40", help="sd of the field's turn, deg, comma-separated")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--out", default="runs/mag_drift_sim.json")
    args = ap.parse_args()
    drifts = [float(x) for x in args.drifts.split(",")]
    disturbances = [float(x) for x in args.disturbances.split(",")]
    walks = [simulate_walk(SimConfig(duration_s=60.0 * args.minutes, seed=args.seed + i, rate_hz=100.0,
                                     placements=("reading", "swing")))
             for i in range(args.walks)]
    results = []
    print("| disturbance sd | drift deg/s | taken out | median rate error, deg/s |")
    print("| ---: | ---: | ---: | ---: |")
    for sd in disturbances:
        for drift in drifts:
            fired, errors = 0, []
            for i, walk in enumerate(walks):
                rng = np.random.default_rng(1000 * i + int(sd))
                mag = magnetometer(walk, sd, rng)
                t = walk.time_s
                turned = (Rotation.from_euler("z", np.radians(drift) * (t - t[0])[:, None])
                          * Rotation.from_quat(walk.device_quat_wxyz, scalar_first=True))
                found = measure_mag_drift(t, turned.as_quat(scalar_first=True), mag, walk.gyro_rad_s)
                if found.applied:
                    fired += 1
                    errors.append(abs(np.degrees(found.rate_rad_s) - drift))
            share = fired / len(walks)
            median = float(np.median(errors)) if errors else float("nan")
            results.append({"disturbance_sd_deg": sd, "drift_deg_s": drift, "taken_out": share,
                            "median_rate_error_deg_s": median})
            print(f"| {sd:g} | {drift:g} | {share:.2f} | {median:.3f} |", flush=True)
    os.makedirs(os.path.dirname(args.out) or ".", exist_ok=True)
    with open(args.out, "w") as handle:
        json.dump({"walks": args.walks, "minutes": args.minutes, "rows": results}, handle, indent=1)


if __name__ == "__main__":
    main()
