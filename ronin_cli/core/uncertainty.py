"""Position uncertainty from a velocity model's learned covariance.

A window-mean network's velocity error is not white: neighbouring windows overlap and share most of
their samples, so their errors move together over about one window. Integrated, an error process of
variance s^2 correlated over ``tau`` seconds adds about ``s^2 tau dt`` to the position's variance per
``dt`` (the integral of its autocorrelation), so the position's variance grows linearly with time,
``sum s_k^2 tau dt_k``, not with the sum of ``s^2 dt^2`` a white error would give (which, at 100 Hz,
would understate it a hundredfold). Whether this holds is measured, not assumed: ``ronin evaluate``
reports the position NEES (mean of e^T P^-1 e, ideal 2 for 2-D) against the ground truth.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


def turned_variances(log_var: np.ndarray, cos: np.ndarray | None, sin: np.ndarray | None
                     ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(xx, yy, xy), each (B,), (m/s)^2: the covariance R diag(e^log_var) R^T of (B, 2) log-variances
    in a model's output frame turned by the (B,) angles of cosines ``cos`` and sines ``sin`` (None:
    not turned)."""
    variance = np.exp(np.clip(log_var, -30.0, 30.0))
    a, b = variance[:, 0], variance[:, 1]
    if cos is None or sin is None:
        return a, b, np.zeros_like(a)
    return cos * cos * a + sin * sin * b, sin * sin * a + cos * cos * b, cos * sin * (a - b)


def position_covariance(time_s: np.ndarray, velocity_cov: np.ndarray, correlation_s: float) -> np.ndarray:
    """(N, 2, 2) position covariance, m^2, from the start (zero there): the (N, 2, 2) velocity
    covariances, (m/s)^2, on the (N,) clock ``time_s``, errors correlated over ``correlation_s``."""
    dt = np.diff(time_s, prepend=time_s[0])
    steps = velocity_cov * (correlation_s * dt)[:, None, None]
    return np.cumsum(steps, axis=0)


def position_sigma_m(time_s: np.ndarray, velocity_cov: np.ndarray, correlation_s: float) -> np.ndarray:
    """(N, 2) standard deviations of x and y, m (``position_covariance``'s diagonal, square-rooted)."""
    cov = position_covariance(time_s, velocity_cov, correlation_s)
    return np.sqrt(np.stack([cov[:, 0, 0], cov[:, 1, 1]], axis=1))


@dataclass(frozen=True)
class UncertaintyMetrics:
    """How well a trajectory's learned uncertainty matches its errors against dense ground truth.

    ``v_inside_1_sigma`` / ``v_inside_2_sigma``: fraction of frames whose true window velocity (the
    ground truth's displacement over one window centred on the frame, turned into the trajectory's
    world) lies inside the predicted 1- / 2-sigma ellipse (ideal for 2-D: 0.393 / 0.865);
    ``position_nees``: mean over frames of e^T P^-1 e for the position error from the start (ideal
    2); ``position_inside_2_sigma``: fraction of frames whose position error lies inside 2 sigma."""

    v_inside_1_sigma: float
    v_inside_2_sigma: float
    position_nees: float
    position_inside_2_sigma: float


def uncertainty_metrics(time_s: np.ndarray, v_m_s: np.ndarray, sigma_v_m_s: np.ndarray, xy_m: np.ndarray,
                        sigma_xy_m: np.ndarray, gt_time_s: np.ndarray, gt_xy_m: np.ndarray, rotation_rad: float,
                        window_s: float) -> UncertaintyMetrics | None:
    """``UncertaintyMetrics`` of a trajectory ((N,) times s, (N, 2) velocities, sigmas, positions and
    position sigmas, its own world) against (M,) / (M, 2) ground truth, ``rotation_rad`` the
    alignment's turn from the trajectory's world to the ground truth's (diagonal sigmas: the
    ellipses' axes along x and y). None where no frame has a window of ground truth around it."""
    half = 0.5 * window_s
    ok = (time_s - half >= gt_time_s[0]) & (time_s + half <= gt_time_s[-1])
    if ok.sum() < 2:
        return None
    t = time_s[ok]
    ahead = np.stack([np.interp(t + half, gt_time_s, gt_xy_m[:, c]) for c in range(2)], axis=1)
    behind = np.stack([np.interp(t - half, gt_time_s, gt_xy_m[:, c]) for c in range(2)], axis=1)
    c, s = np.cos(rotation_rad), np.sin(rotation_rad)
    back = np.array([[c, s], [-s, c]])            # the ground truth's world -> the trajectory's
    v_true = ((ahead - behind) / window_s) @ back.T
    d2_v = np.sum(((v_m_s[ok] - v_true) / np.maximum(sigma_v_m_s[ok], 1e-9)) ** 2, axis=1)
    gt_at = np.stack([np.interp(time_s, gt_time_s, gt_xy_m[:, k]) for k in range(2)], axis=1)
    inside = (time_s >= gt_time_s[0]) & (time_s <= gt_time_s[-1])
    first = int(np.argmax(inside))
    error = (xy_m[inside] - xy_m[first]) - (gt_at[inside] - gt_at[first]) @ back.T
    sigma = np.maximum(sigma_xy_m[inside] - 0.0, 1e-9)
    scored = (time_s[inside] - time_s[first]) >= window_s   # the first window: P is still ~0
    if not scored.any():
        return None
    d2_p = np.sum((error[scored] / sigma[scored]) ** 2, axis=1)
    return UncertaintyMetrics(float(np.mean(d2_v <= 1.0)), float(np.mean(d2_v <= 4.0)), float(np.mean(d2_p)),
                              float(np.mean(d2_p <= 4.0)))
