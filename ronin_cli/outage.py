"""The outage protocol: how much sparse fixes help, and how the error grows between them.

For a walk with dense ground truth (re-paired where its measured lag is over 0.5 s, as
``ronin evaluate --sync-gt`` does), a method's trajectory is fused (``core.fusion``: filter and
smoother) with fixes taken from the ground truth every N seconds (``sigma_m`` of noise drawn onto
them), and scored against the ground truth it was not given: every frame more than
``SCORE_AWAY_S`` from a fix. Beside it: the filter alone, and the unfused trajectory aligned on its
first 5 m (as ``ronin evaluate`` scores it) and at its best rigid fit to the whole ground truth (a
flattering baseline that knows every position). Fixes used in the fusion never score it.
"""

from __future__ import annotations

import os
from dataclasses import replace

import numpy as np

from ronin_cli.core.align import align_trajectory, fit_rigid_2d
from ronin_cli.core.fusion import Fixes, FusionConfig, fuse

SCORE_AWAY_S = 1.0   # frames this close to a fix do not score the fusion


def outage_rows(path: str, config, label: str, every_s: list[float], sigma_m: float = 0.3, seed: int = 0,
                fusion: FusionConfig | None = None) -> list[dict]:
    """One row per fix interval of ``every_s`` for the walk at ``path`` and the method of the
    ``PredictConfig`` ``config`` (``label`` names it): RMS position errors (m) and the NEES."""
    from ronin_cli.evaluate import REPORTED_LAG_S, measure_gt_lag
    from ronin_cli.io import read_log
    from ronin_cli.predict import predict

    log = read_log(path)
    gt = log.ground_truth
    if gt is None:
        return []
    traj = predict(log, replace(config, heading="off"))
    offset = measure_gt_lag(traj, log.t0_s, gt)   # OxIOD's ground truth is mis-timed on some walks
    lag = offset.lag_s if offset is not None and offset.reliable and abs(offset.lag_s) >= REPORTED_LAG_S else 0.0
    gt_t = log.t0_s + gt.time_s - lag
    inside = (traj.time_s >= gt_t[0]) & (traj.time_s <= gt_t[-1])
    t = traj.time_s[inside]
    truth = np.stack([np.interp(t, gt_t, gt.pos_m[:, c]) for c in range(2)], axis=1)
    xy, v = traj.xy_m[inside], traj.v_m_s[inside]
    network_sigma = traj.network_sigma_v_m_s
    sigma_v = network_sigma[inside] if network_sigma is not None else None
    rot, shift = fit_rigid_2d(xy, truth)
    unfused_full = float(np.sqrt(np.mean(np.sum((xy @ rot.T + shift - truth) ** 2, axis=1))))
    start_aligned, _ = align_trajectory(t, xy, truth, "first5m")
    unfused = float(np.sqrt(np.mean(np.sum((start_aligned - truth) ** 2, axis=1))))
    base = fusion or FusionConfig()
    fusion_config = replace(base, correlation_s=traj.window_s or base.correlation_s)
    rng = np.random.default_rng(seed)
    rows = []
    for every in every_s:
        fix_t = np.arange(t[0], t[-1] + 1e-9, every)
        fix_xy = np.stack([np.interp(fix_t, t, truth[:, c]) for c in range(2)], axis=1)
        fixes = Fixes(fix_t, fix_xy + rng.normal(0.0, sigma_m, fix_xy.shape), np.full(fix_t.shape[0], sigma_m))
        away = np.min(np.abs(t[:, None] - fix_t[None, :]), axis=1) > SCORE_AWAY_S
        row = {"walk": os.path.basename(path.rstrip("/")), "method": label, "every_s": float(every),
               "gt_lag_s": float(lag), "unfused_rms_m": unfused, "unfused_full_fit_rms_m": unfused_full}
        for smooth in (True, False):
            fused = fuse(t, xy, v, fixes, sigma_v, fusion_config, smooth=smooth)
            err = fused.xy_m[away] - truth[away]
            row["fused_rms_m" if smooth else "filtered_rms_m"] = float(np.sqrt(np.mean(np.sum(err ** 2, axis=1))))
            if smooth:
                row["nees"] = float(np.mean(np.sum((err / fused.sigma_xy_m[away]) ** 2, axis=1)))
        rows.append(row)
    return rows


OUTAGE_KEYS = ("fused_rms_m", "filtered_rms_m", "unfused_rms_m", "unfused_full_fit_rms_m", "nees")


def outage_summary(rows: list[dict]) -> list[dict]:
    """Per method and fix interval: the mean over walks of every figure of ``outage_rows``."""
    out = []
    for method in dict.fromkeys(r["method"] for r in rows):
        for every in sorted({r["every_s"] for r in rows if r["method"] == method}):
            mine = [r for r in rows if r["method"] == method and r["every_s"] == every]
            out.append({"method": method, "every_s": every, "walks": len(mine),
                        **{k: float(np.mean([r[k] for r in mine])) for k in OUTAGE_KEYS}})
    return out


def outage_markdown(summary: list[dict]) -> str:
    lines = ["| method | fixes every | fused RMS m | filter alone | unfused, first 5 m aligned | unfused, full "
             "rigid fit | fused / unfused | NEES |", "| --- | ---: | ---: | ---: | ---: | ---: | ---: | ---: |"]
    for s in summary:
        lines.append(f"| {s['method']} | {s['every_s']:g} s | {s['fused_rms_m']:.2f} | {s['filtered_rms_m']:.2f} | "
                     f"{s['unfused_rms_m']:.2f} | {s['unfused_full_fit_rms_m']:.2f} | "
                     f"{s['fused_rms_m'] / s['unfused_rms_m']:.2f} | {s['nees']:.1f} |")
    return "\n".join(lines) + "\n"


def alternate_fix_rows(path: str, config, label: str, sigma_m: float = 1.0,
                       fusion: FusionConfig | None = None) -> list[dict]:
    """The protocol for a walk whose ground truth is a few fixes (surveyed waypoints, GPS): every
    other fix (the 1st, 3rd, ...) is fused, the rest score the result (error at their times, m).
    Beside it, the unfused trajectory fitted rigidly to the same fused fixes and scored at the same
    others: both use the same information. One row, or none when the walk has under 4 fixes in it."""
    from ronin_cli.io import read_log
    from ronin_cli.predict import predict

    log = read_log(path)
    gt = log.ground_truth
    if gt is None:
        return []
    traj = predict(log, replace(config, heading="off"))
    gt_t = log.t0_s + gt.time_s
    inside = (gt_t >= traj.time_s[0]) & (gt_t <= traj.time_s[-1])
    t, xy_gt = gt_t[inside], gt.pos_m[inside, :2]
    if t.shape[0] < 4:
        return []
    used, scored = np.arange(0, t.shape[0], 2), np.arange(1, t.shape[0], 2)
    base = fusion or FusionConfig()
    fusion_config = replace(base, correlation_s=traj.window_s or base.correlation_s)
    fixes = Fixes(t[used], xy_gt[used], np.full(used.shape[0], sigma_m))
    fused = fuse(traj.time_s, traj.xy_m, traj.v_m_s, fixes, traj.network_sigma_v_m_s, fusion_config)

    def at(times, xy):
        return np.stack([np.interp(times, traj.time_s, xy[:, c]) for c in range(2)], axis=1)

    fused_err = np.linalg.norm(at(t[scored], fused.xy_m) - xy_gt[scored], axis=1)
    rot, shift = fit_rigid_2d(at(t[used], traj.xy_m), xy_gt[used])
    plain_err = np.linalg.norm(at(t[scored], traj.xy_m) @ rot.T + shift - xy_gt[scored], axis=1)
    return [{"walk": os.path.basename(path), "method": label, "fixes": int(used.shape[0]),
             "scored": int(scored.shape[0]), "fused_mean_m": float(fused_err.mean()),
             "unfused_fitted_mean_m": float(plain_err.mean())}]
