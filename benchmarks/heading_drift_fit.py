"""How fast does a trajectory's walking direction drift from the truth? Measured on walks with dense
ground truth, and fitted as the prior that `ronin predict` adds to its sigmas.

    python benchmarks/heading_drift_fit.py --gt $OXIOD_DIR --list $OXIOD_DIR/splits/train.txt \
        [--model models/ronin_resnet.onnx] [--out runs/heading_drift.json]

For each walk: predict, align on the first 5 m as `ronin evaluate` does (its ground-truth lag
removed, `--sync-gt`), and take the direction error of every 5-s displacement longer than 2 m (one
a second) against the time since the start. Printed: the error's RMS, robust sd (1.4826 x median
absolute), 90th percentile and share beyond 45 deg per 40-s span; then the Gaussian maximum-
likelihood fit (every walk weighted alike) of two priors on the error's variance, each on top of the
share the network's own velocity covariance already gives that span's direction (its sideways
variance over the span, errors correlated over one window, over the squared length), which the
written sigmas hold already and the prior must not count twice:

- random walk: ``sigma0^2 + q t``;
- random walk and a constant drift rate per walk: ``sigma0^2 + q t + (rate_sd t)^2`` (the one
  `ronin_cli.core.uncertainty` uses; also fitted without the network's share, for comparison).

The errors are heavy-tailed (most walks drift a few degrees a minute, a few by a degree a second: a
gyro's vertical bias the phone did not remove), so the robust sd understates the spread the tails
give, and a fit to it leaves the drifting walks far outside the sigmas. The walks must not be the
ones the prior is then judged on.
"""

from __future__ import annotations

import argparse
import json
import os
import sys

import numpy as np
from scipy.optimize import minimize

sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))

from ronin_cli.core.uncertainty import covariances, position_covariance  # noqa: E402
from ronin_cli.evaluate import evaluate_log_path  # noqa: E402
from ronin_cli.io import read_log  # noqa: E402
from ronin_cli.predict import PredictConfig  # noqa: E402

SPAN_S = 5.0          # displacement span whose direction is compared
MIN_DISPLACEMENT_M = 2.0


def direction_errors(path: str, model: str, orientation: str = "auto"
                     ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(K,) seconds since the start, (K,) direction errors, rad, of one walk's 5-s displacements
    (``orientation``: the `--orientation` mode) and (K,) the variance, rad^2, of each direction that
    the network's own velocity covariance already holds (zero for a model without one)."""
    config = PredictConfig(model=model, heading="off", orientation=orientation)
    result, traj = evaluate_log_path(path, config, "first5m", sync_gt=True)
    log = read_log(path)
    gt = log.ground_truth
    assert gt is not None
    gt_t = log.t0_s + gt.time_s - (result.gt_lag_s if result.gt_lag_removed and result.gt_lag_s else 0.0)
    rot = np.radians(result.alignment.rotation_deg)
    back = np.array([[np.cos(rot), np.sin(rot)], [-np.sin(rot), np.cos(rot)]])   # truth's world -> trajectory's
    t = traj.time_s
    ticks = np.arange(max(t[0], gt_t[0]), min(t[-1], gt_t[-1]) - SPAN_S, 1.0)

    def at(times: np.ndarray, clock: np.ndarray, xy: np.ndarray) -> np.ndarray:
        return np.stack([np.interp(times, clock, xy[:, k]) for k in range(2)], axis=1)

    pred = at(ticks + SPAN_S, t, traj.xy_m) - at(ticks, t, traj.xy_m)
    true = (at(ticks + SPAN_S, gt_t, gt.pos_m[:, :2]) - at(ticks, gt_t, gt.pos_m[:, :2])) @ back.T
    keep = np.linalg.norm(true, axis=1) > MIN_DISPLACEMENT_M
    error = np.angle((pred[:, 0] + 1j * pred[:, 1]) / (true[:, 0] + 1j * true[:, 1]))
    own = np.zeros(ticks.shape[0])
    if traj.sigma_v_net_m_s is not None and traj.window_s:
        # the span's displacement error across its direction from the network's covariance, its
        # errors correlated over one window, as the written position sigmas integrate it
        grown = position_covariance(t, covariances(traj.sigma_v_net_m_s, traj.corr_v_net), traj.window_s)
        sums = grown.reshape(-1, 4)[:, [0, 3, 1]]          # xx, yy, xy from the start
        span = at(ticks + SPAN_S, t, sums[:, :2]) - at(ticks, t, sums[:, :2])
        span_xy = np.interp(ticks + SPAN_S, t, sums[:, 2]) - np.interp(ticks, t, sums[:, 2])
        length2 = np.maximum(np.sum(pred * pred, axis=1), 1e-9)
        ux, uy = -pred[:, 1], pred[:, 0]          # across the predicted direction (unnormalised)
        own = (ux * ux * span[:, 0] + uy * uy * span[:, 1] + 2.0 * ux * uy * span_xy) / (length2 * length2)
    return ticks[keep] + 0.5 * SPAN_S - t[0], error[keep], own[keep]


def fit_prior(t: np.ndarray, err: np.ndarray, weight: np.ndarray, with_rate: bool,
              own: np.ndarray | None = None) -> dict[str, float]:
    """Maximum-likelihood ``sigma0_deg``, ``walk_rad2_per_s``, ``rate_sd_deg_s`` of a zero-mean
    Gaussian with variance ``own + sigma0^2 + q t (+ (rate_sd t)^2)`` (``own``: the variance the
    network's covariance already holds, rad^2; none if None)."""
    base = np.zeros_like(t) if own is None else own

    def nll(p: np.ndarray) -> float:
        s0, q = np.exp(p[0]), np.exp(p[1])
        r = np.exp(p[2]) if with_rate else 0.0
        v = base + s0 + q * t + r * t * t
        return float(np.sum(weight * (0.5 * np.log(v) + 0.5 * err * err / v)))

    start = np.log([1e-3, 5e-4, 1e-6])
    best = minimize(nll, start, method="Nelder-Mead", options={"maxiter": 8000, "xatol": 1e-7, "fatol": 1e-10})
    s0, q, r = np.exp(best.x)
    return {"sigma0_deg": float(np.degrees(np.sqrt(s0))), "walk_rad2_per_s": float(q),
            "rate_sd_deg_s": float(np.degrees(np.sqrt(r))) if with_rate else 0.0, "nll": float(best.fun)}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--gt", required=True, help="dataset folder (OxIOD)")
    ap.add_argument("--list", required=True, help="the walks to measure on (not the ones judged)")
    ap.add_argument("--model", default="models/ronin_resnet.onnx")
    ap.add_argument("--out", default="runs/heading_drift.json")
    args = ap.parse_args()
    names = [line.strip() for line in open(args.list) if line.strip()]
    times, errors, weights, owns = [], [], [], []
    for name in names:
        try:
            t, e, own = direction_errors(os.path.join(args.gt, name), args.model)
        except Exception as exc:  # noqa: BLE001 - a benchmark: report the walk and go on
            print(f"skip {name}: {exc}")
            continue
        if t.shape[0] == 0:
            continue
        times.append(t)
        errors.append(e)
        owns.append(own)
        weights.append(np.full(t.shape[0], 1.0 / t.shape[0]))
        print(f"{name:34s} {t.shape[0]:4d} spans  rms {np.degrees(np.sqrt(np.mean(e ** 2))):6.1f} deg", flush=True)
    t, e, w, own = (np.concatenate(times), np.concatenate(errors), np.concatenate(weights),
                    np.concatenate(owns))
    print(f"\n{len(times)} walks, {t.shape[0]} spans")
    print("span s     n   rms deg  robust sd  p90 deg  beyond 45 deg")
    for lo in range(0, int(t.max()) + 40, 40):
        m = (t >= lo) & (t < lo + 40)
        if m.sum() < 10:
            continue
        a = np.degrees(np.abs(e[m]))
        print(f"{lo:3d}-{lo + 40:<4d} {m.sum():5d} {np.sqrt(np.mean(a ** 2)):8.1f} {1.4826 * np.median(a):10.1f} "
              f"{np.percentile(a, 90):8.1f} {np.mean(a > 45):14.2f}")
    print(f"the network's own covariance: a direction sd of {np.degrees(np.sqrt(np.median(own))):.1f} deg "
          f"(median over spans)")
    fits = {"random_walk": fit_prior(t, e, w, False, own), "random_walk_and_rate": fit_prior(t, e, w, True, own),
            "random_walk_and_rate_alone": fit_prior(t, e, w, True)}
    for name, fit in fits.items():
        sd = [np.degrees(np.sqrt(np.radians(fit["sigma0_deg"]) ** 2 + fit["walk_rad2_per_s"] * s
                                 + (np.radians(fit["rate_sd_deg_s"]) * s) ** 2)) for s in (20, 60, 120, 200, 300)]
        print(f"{name:22s} sigma0 {fit['sigma0_deg']:.2f} deg  q {fit['walk_rad2_per_s']:.3g} rad^2/s  "
              f"rate sd {fit['rate_sd_deg_s']:.3f} deg/s  nll {fit['nll']:.2f}  sd at 20/60/120/200/300 s: "
              + " / ".join(f"{x:.1f}" for x in sd))
    os.makedirs(os.path.dirname(args.out) or ".", exist_ok=True)
    with open(args.out, "w") as handle:
        json.dump({"walks": len(times), "spans": int(t.shape[0]), "fits": fits}, handle, indent=1)


if __name__ == "__main__":
    main()
