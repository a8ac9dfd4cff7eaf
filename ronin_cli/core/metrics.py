"""The paper's metrics, as its official evaluation defines them.

- ATE: RMS of the position error over the whole trajectory. ``ate_m`` is the RMS over all x and
  y components (the paper-comparable figure, = distance RMSE / sqrt 2); ``ate_dist_m`` is the
  RMS of the per-point error distance.
- RTE: the same two RMS figures over the error of displacements across every (overlapping)
  window of 60 s; for a sequence shorter than that, the end-point displacement error scaled by
  60 s / duration.
- Heading: MSE of the (sin, cos) representation and mean absolute angle error in degrees.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

RTE_WINDOW_S = 60.0


@dataclass(frozen=True)
class PositionMetrics:
    ate_m: float
    ate_dist_m: float
    rte_m: float
    rte_dist_m: float
    duration_s: float
    length_m: float


def ate(pred_xy: np.ndarray, gt_xy: np.ndarray) -> tuple[float, float]:
    """(component RMS, distance RMS) of (N, 2) position errors, metres."""
    err = pred_xy - gt_xy
    return float(np.sqrt(np.mean(err ** 2))), float(np.sqrt(np.mean(np.sum(err ** 2, axis=1))))


def rte(time_s: np.ndarray, pred_xy: np.ndarray, gt_xy: np.ndarray,
        window_s: float = RTE_WINDOW_S) -> tuple[float, float]:
    """(component RMS, distance RMS) of displacement errors over every ``window_s`` window."""
    duration = float(time_s[-1] - time_s[0])
    if duration < window_s:
        err = (pred_xy[-1] - pred_xy[0]) - (gt_xy[-1] - gt_xy[0])
        scale = window_s / duration if duration > 0 else 0.0
        return (float(np.sqrt(np.mean(err ** 2))) * scale,
                float(np.linalg.norm(err)) * scale)
    # For each start frame, the first frame at least window_s later.
    ends = np.searchsorted(time_s, time_s + window_s - 1e-9, side="left")
    valid = ends < time_s.shape[0]
    starts = np.nonzero(valid)[0]
    ends = ends[valid]
    err = (pred_xy[ends] - pred_xy[starts]) - (gt_xy[ends] - gt_xy[starts])
    return ate(err, np.zeros_like(err))


def path_length(xy_m: np.ndarray) -> float:
    return float(np.linalg.norm(np.diff(xy_m, axis=0), axis=1).sum())


def position_metrics(time_s: np.ndarray, pred_xy: np.ndarray, gt_xy: np.ndarray) -> PositionMetrics:
    """All position metrics of an already aligned (N, 2) prediction against (N, 2) ground truth."""
    a, a_dist = ate(pred_xy, gt_xy)
    r, r_dist = rte(time_s, pred_xy, gt_xy)
    return PositionMetrics(ate_m=a, ate_dist_m=a_dist, rte_m=r, rte_dist_m=r_dist,
                           duration_s=float(time_s[-1] - time_s[0]), length_m=path_length(gt_xy))


def heading_errors(pred_rad: np.ndarray, gt_rad: np.ndarray) -> tuple[float, float]:
    """(MSE of (sin, cos), mean absolute angle error in degrees)."""
    mse = float(np.mean((np.sin(pred_rad) - np.sin(gt_rad)) ** 2 +
                        (np.cos(pred_rad) - np.cos(gt_rad)) ** 2) / 2.0)
    diff = np.angle(np.exp(1j * (pred_rad - gt_rad)))
    return mse, float(np.degrees(np.mean(np.abs(diff))))
