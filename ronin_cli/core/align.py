"""Rigid 2-D alignment (rotation + translation, no scale) of a trajectory to the ground truth.

Modes:
- ``first5``: fit on the first 5 s, as the paper does for its baselines.
- ``first5m``: fit on the shortest start segment covering >= 5 s AND >= 5 m of ground-truth
  travel (a rotation fitted on under a metre of travel is noise); the headline protocol.
- ``full``: fit on the whole trajectory (the TUM benchmark's ATE).
- ``none``: no fit; the trajectory's start is only moved onto the ground truth's start.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ronin_cli.choices import ALIGN_MODES  # noqa: F401 - re-exported


@dataclass(frozen=True)
class Alignment:
    mode: str
    rotation_deg: float
    translation_m: tuple[float, float]
    segment_s: float       # duration of the segment the fit used
    segment_m: float       # ground-truth travel along that segment

    def apply(self, xy_m: np.ndarray) -> np.ndarray:
        """(N, 2) positions moved as the aligned prediction was: turned, then shifted (m)."""
        a = np.radians(self.rotation_deg)
        rot = np.array([[np.cos(a), -np.sin(a)], [np.sin(a), np.cos(a)]])
        return np.asarray(xy_m, dtype=np.float64) @ rot.T + np.asarray(self.translation_m)

    def describe(self) -> str:
        if self.mode == "none":
            return "none (start moved to ground-truth start)"
        return (f"{self.mode}: rotation {self.rotation_deg:+.1f} deg fitted on "
                f"{self.segment_s:.1f} s / {self.segment_m:.1f} m")


def fit_rigid_2d(src_xy: np.ndarray, dst_xy: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Least-squares R (2, 2), t (2,) with ``dst ~= src @ R.T + t`` (Kabsch, proper rotation)."""
    src_mean, dst_mean = src_xy.mean(axis=0), dst_xy.mean(axis=0)
    cov = (dst_xy - dst_mean).T @ (src_xy - src_mean)
    u, _, vt = np.linalg.svd(cov)
    d = np.sign(np.linalg.det(u @ vt)) or 1.0
    rot = u @ np.diag([1.0, d]) @ vt
    return rot, dst_mean - src_mean @ rot.T


def segment_end(time_s: np.ndarray, gt_xy: np.ndarray, mode: str) -> int:
    """Index one past the last frame the fit of ``mode`` uses."""
    n = time_s.shape[0]
    elapsed = time_s - time_s[0]
    if mode == "full":
        return n
    after_5s = int(np.searchsorted(elapsed, 5.0, side="right"))
    if mode == "first5":
        return max(after_5s, 2)
    if mode == "first5m":
        travel = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(gt_xy, axis=0), axis=1))])
        after_5m = int(np.searchsorted(travel, 5.0, side="left")) + 1
        return min(n, max(after_5s, after_5m, 2))
    raise ValueError(f"unknown alignment mode {mode!r}")


def align_trajectory(time_s: np.ndarray, pred_xy: np.ndarray, gt_xy: np.ndarray,
                     mode: str) -> tuple[np.ndarray, Alignment]:
    """Align (N, 2) ``pred_xy`` to (N, 2) ``gt_xy`` sampled at the same (N,) times."""
    if mode == "none":
        shift = gt_xy[0] - pred_xy[0]
        return pred_xy + shift, Alignment("none", 0.0, (float(shift[0]), float(shift[1])), 0.0, 0.0)
    end = segment_end(time_s, gt_xy, mode)
    rot, trans = fit_rigid_2d(pred_xy[:end], gt_xy[:end])
    aligned = pred_xy @ rot.T + trans
    travel = float(np.linalg.norm(np.diff(gt_xy[:end], axis=0), axis=1).sum())
    angle = float(np.degrees(np.arctan2(rot[1, 0], rot[0, 0])))
    return aligned, Alignment(mode, angle, (float(trans[0]), float(trans[1])),
                              float(time_s[end - 1] - time_s[0]), travel)
