"""Position uncertainty from a velocity model's learned covariance.

A window-mean network's velocity error is not white: neighbouring windows overlap and share most of
their samples, so their errors move together over about one window. Integrated, an error process of
variance s^2 correlated over ``tau`` seconds adds about ``s^2 tau dt`` to the position's variance per
``dt`` (the integral of its autocorrelation), so the position's variance grows linearly with time,
``sum s_k^2 tau dt_k``, not with the sum of ``s^2 dt^2`` a white error would give (which, at 100 Hz,
would understate it a hundredfold). Whether this holds is measured, not assumed: ``ronin evaluate``
reports the position NEES (mean of e^T P^-1 e, ideal 2 for 2-D) against the ground truth.

The walking direction has an error of its own that no velocity covariance in the model's frame
holds: the phone orientation drifts, and the first metres' direction is itself uncertain. It turns
the whole path: ``heading_covariances`` adds its share to the velocity and position covariances.
"""

from __future__ import annotations

import math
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


# The walking direction's own error, which a velocity covariance in the model's frame does not see:
# the phone orientation's drift and the error of the first metres' direction (what `ronin evaluate`
# aligns on). Its variance is sigma0^2 + q t + (rate_sd t)^2: a random walk, and a drift rate that
# stays the same through a walk (a gyro's vertical bias the phone did not remove). Fitted by Gaussian
# maximum likelihood to the direction errors of 5-s displacements on the 50 OxIOD training walks
# beside the share of each that the network's own covariance already holds (median 4 deg), the
# shipped ResNet, `--orientation auto` (its steady drifts against the magnetometer taken out),
# first-5 m alignment (`benchmarks/heading_drift_fit.py`): sigma0 0, q 2.37e-4 rad^2/s, rate sd
# 0.085 deg/s; sd 4, 9, 14, 21 deg at 20, 60, 120, 200 s.
HEADING_SIGMA0_RAD = 0.0
HEADING_WALK_RAD2_PER_S = 2.37e-4
HEADING_RATE_SD_RAD_S = math.radians(0.085)


def heading_covariances(time_s: np.ndarray, xy_m: np.ndarray, v_m_s: np.ndarray,
                        sigma0_rad: float = HEADING_SIGMA0_RAD, walk_rad2_per_s: float = HEADING_WALK_RAD2_PER_S,
                        rate_sd_rad_s: float = HEADING_RATE_SD_RAD_S) -> tuple[np.ndarray, np.ndarray]:
    """(N, 2, 2) covariances, (m/s)^2 and m^2, that a heading error adds to the (N,) / (N, 2)
    trajectory's velocities and positions: an error of ``sigma0_rad`` at the start, a random walk
    of ``walk_rad2_per_s`` and a constant drift of ``rate_sd_rad_s`` (its standard deviation over
    walks; ``HeadingDrift`` carries the same sums through a stream).

    A turn ``d`` of the path moves its velocity by ``d J v`` and its position by ``d J (p - p0)``
    (``J``: a quarter turn): across the velocity only, so the velocity's covariance is a line,
    ``var_d J v (J v)^T``, and an ellipse drawn from its diagonal alone misstates it. For the random
    walk ``W`` the position error is ``int_0^t W(s) J v(s) ds = int_0^t dW(r) (S(t) - S(r))`` with
    ``S = J (p - p0)``, of covariance ``q (t S S^T - S A1^T - A1 S^T + A2)``, ``A1 = int S``,
    ``A2 = int S S^T``. A drift ``b t`` moves it by ``b int_0^t s dS(s) = b (t S - A1)``, of
    covariance ``rate_sd^2 (t S - A1)(t S - A1)^T``."""
    drift = HeadingDrift(sigma0_rad, walk_rad2_per_s, rate_sd_rad_s)
    return drift.add_covariances(time_s, xy_m, v_m_s)


class HeadingDrift:
    """``heading_covariances`` frame block by frame block: the start, ``A1`` and ``A2`` carried."""

    def __init__(self, sigma0_rad: float = HEADING_SIGMA0_RAD, walk_rad2_per_s: float = HEADING_WALK_RAD2_PER_S,
                 rate_sd_rad_s: float = HEADING_RATE_SD_RAD_S):
        self.sigma0_rad, self.walk, self.rate_var = sigma0_rad, walk_rad2_per_s, rate_sd_rad_s ** 2
        self._t0: float | None = None
        self._p0 = np.zeros(2)
        self._t_last = 0.0
        self._a1 = np.zeros(2)
        self._a2 = np.zeros(3)                   # integrals of S_x^2, S_y^2, S_x S_y

    def add_covariances(self, time_s: np.ndarray, xy_m: np.ndarray, v_m_s: np.ndarray
                        ) -> tuple[np.ndarray, np.ndarray]:
        """The next (K,) frames' added velocity and position covariances, (K, 2, 2) each."""
        n = time_s.shape[0]
        if n == 0:
            return np.zeros((0, 2, 2)), np.zeros((0, 2, 2))
        if self._t0 is None:
            self._t0, self._p0, self._t_last = float(time_s[0]), xy_m[0].copy(), float(time_s[0])
        t = time_s - self._t0
        d = xy_m - self._p0
        s = np.empty((n, 2))                      # S = J (p - p0)
        s[:, 0], s[:, 1] = -d[:, 1], d[:, 0]
        dt = np.empty(n)
        dt[0] = time_s[0] - self._t_last
        np.subtract(time_s[1:], time_s[:-1], out=dt[1:])
        a1 = np.cumsum(np.concatenate([self._a1[None], s * dt[:, None]]), axis=0)[1:]
        s2 = np.empty((n, 3))                     # S_x^2, S_y^2, S_x S_y
        s2[:, :2] = s * s
        s2[:, 2] = s[:, 0] * s[:, 1]
        a2 = np.cumsum(np.concatenate([self._a2[None], s2 * dt[:, None]]), axis=0)[1:]
        self._a1, self._a2, self._t_last = a1[-1], a2[-1], float(time_s[-1])
        q, s0, r = self.walk, self.sigma0_rad ** 2, self.rate_var
        tc = t[:, None]
        sx, sy = s[:, 0:1], s[:, 1:2]
        lever = tc * s - a1                       # t S - A1, what a steady drift turns
        diag = s0 * s2[:, :2] + q * (tc * s2[:, :2] - 2.0 * s * a1 + a2[:, :2]) + r * lever ** 2
        cross = (s0 * s2[:, 2:3] + q * (tc * s2[:, 2:3] - sx * a1[:, 1:2] - sy * a1[:, 0:1] + a2[:, 2:3])
                 + r * lever[:, 0:1] * lever[:, 1:2])[:, 0]
        position = np.empty((n, 2, 2))
        position[:, 0, 0], position[:, 1, 1] = np.maximum(diag[:, 0], 0.0), np.maximum(diag[:, 1], 0.0)
        limit = np.sqrt(position[:, 0, 0] * position[:, 1, 1])   # rounding must not make it indefinite
        position[:, 0, 1] = position[:, 1, 0] = np.clip(cross, -limit, limit)
        var_d = s0 + q * t + r * t * t
        velocity = np.empty((n, 2, 2))
        velocity[:, 0, 0] = var_d * v_m_s[:, 1] ** 2
        velocity[:, 1, 1] = var_d * v_m_s[:, 0] ** 2
        velocity[:, 0, 1] = velocity[:, 1, 0] = -var_d * v_m_s[:, 0] * v_m_s[:, 1]
        return velocity, position


def covariances(sigma: np.ndarray, corr: np.ndarray | None) -> np.ndarray:
    """(N, 2, 2) covariances of (N, 2) standard deviations and (N,) correlations (None: 0), the
    inverse of ``sigmas_and_correlation``."""
    cov = np.empty((sigma.shape[0], 2, 2))
    cov[:, 0, 0], cov[:, 1, 1] = sigma[:, 0] ** 2, sigma[:, 1] ** 2
    cov[:, 0, 1] = cov[:, 1, 0] = 0.0 if corr is None else corr * sigma[:, 0] * sigma[:, 1]
    return cov


def sigmas_and_correlation(cov: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(N, 2) standard deviations and (N,) correlation coefficients of (N, 2, 2) covariances."""
    sigma = np.sqrt(np.maximum(np.stack([cov[:, 0, 0], cov[:, 1, 1]], axis=1), 0.0))
    scale = sigma[:, 0] * sigma[:, 1]
    corr = np.divide(cov[:, 0, 1], scale, out=np.zeros(cov.shape[0]), where=scale > 0)
    return sigma, np.clip(corr, -1.0, 1.0)


def position_covariance(time_s: np.ndarray, velocity_cov: np.ndarray, correlation_s: float) -> np.ndarray:
    """(N, 2, 2) position covariance, m^2, from the start (zero there): the (N, 2, 2) velocity
    covariances, (m/s)^2, on the (N,) clock ``time_s``, errors correlated over ``correlation_s``."""
    dt = np.diff(time_s, prepend=time_s[0])
    steps = velocity_cov * (correlation_s * dt)[:, None, None]
    return np.cumsum(steps, axis=0)


@dataclass(frozen=True)
class UncertaintyMetrics:
    """How well a trajectory's learned uncertainty matches its errors against dense ground truth.

    ``v_inside_1_sigma`` / ``v_inside_2_sigma``: fraction of frames whose true window velocity (the
    ground truth's displacement over one window centred on the frame, turned into the trajectory's
    world) lies inside the predicted 1- / 2-sigma ellipse (ideal for 2-D: 0.393 / 0.865);
    ``position_nees``: mean over frames of e^T P^-1 e for the position error from the start (ideal
    2); ``position_inside_2_sigma``: fraction of frames whose position error lies inside 2 sigma;
    ``v_nll``: mean over frames of the velocity error's Gaussian negative log-likelihood,
    ``sum_i log sigma_i + z_i^2 / 2`` (log 2 pi left out; lower is better, a proper score that
    rewards sigmas as wide as the errors and no wider)."""

    v_inside_1_sigma: float
    v_inside_2_sigma: float
    position_nees: float
    position_inside_2_sigma: float
    v_nll: float


def ellipse_axes(sigma: np.ndarray, corr: np.ndarray | None) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(K,) semi-major and semi-minor axes (the sigmas' units) and (K,) angles, rad from x towards
    y, of the 1-sigma ellipses of (K, 2) sigmas with (K,) correlations (None: the axes)."""
    if corr is None:
        return sigma[:, 0], sigma[:, 1], np.zeros(sigma.shape[0])
    a, b = sigma[:, 0] ** 2, sigma[:, 1] ** 2
    c = corr * sigma[:, 0] * sigma[:, 1]
    mid, half = 0.5 * (a + b), np.sqrt(0.25 * (a - b) ** 2 + c * c)
    return np.sqrt(mid + half), np.sqrt(np.maximum(mid - half, 0.0)), 0.5 * np.arctan2(2.0 * c, a - b)


# A covariance that is nearly a line (the heading's share of a velocity's) is held this far from
# singular when distances are measured: it keeps a tiny error off its line finite.
MAX_CORRELATION = 0.9999


def _mahalanobis2(error: np.ndarray, sigma: np.ndarray, corr: np.ndarray | None) -> tuple[np.ndarray, np.ndarray]:
    """(K,) squared Mahalanobis distances of (K, 2) errors under sigmas (K, 2) and correlations
    (K,) (None: independent axes), and (K,) half the log-determinant of each covariance."""
    z = error / sigma
    half_log_det = np.sum(np.log(sigma), axis=1)
    if corr is None:
        return np.sum(z * z, axis=1), half_log_det
    rho = np.clip(corr, -MAX_CORRELATION, MAX_CORRELATION)
    one_minus = 1.0 - rho * rho
    d2 = (z[:, 0] ** 2 - 2.0 * rho * z[:, 0] * z[:, 1] + z[:, 1] ** 2) / one_minus
    return d2, half_log_det + 0.5 * np.log(one_minus)


def uncertainty_metrics(time_s: np.ndarray, v_m_s: np.ndarray, sigma_v_m_s: np.ndarray, xy_m: np.ndarray,
                        sigma_xy_m: np.ndarray, gt_time_s: np.ndarray, gt_xy_m: np.ndarray, rotation_rad: float,
                        window_s: float, corr_v: np.ndarray | None = None,
                        corr_xy: np.ndarray | None = None) -> UncertaintyMetrics | None:
    """``UncertaintyMetrics`` of a trajectory ((N,) times s, (N, 2) velocities, sigmas, positions and
    position sigmas, its own world; (N,) correlations of the x and y errors, None: independent)
    against (M,) / (M, 2) ground truth, ``rotation_rad`` the alignment's turn from the trajectory's
    world to the ground truth's. None where no frame has a window of ground truth around it."""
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
    sigma_v = np.maximum(sigma_v_m_s[ok], 1e-9)
    d2_v, half_log_det = _mahalanobis2(v_m_s[ok] - v_true, sigma_v, None if corr_v is None else corr_v[ok])
    nll_v = float(np.mean(half_log_det + 0.5 * d2_v))
    gt_at = np.stack([np.interp(time_s, gt_time_s, gt_xy_m[:, k]) for k in range(2)], axis=1)
    inside = (time_s >= gt_time_s[0]) & (time_s <= gt_time_s[-1])
    first = int(np.argmax(inside))
    error = (xy_m[inside] - xy_m[first]) - (gt_at[inside] - gt_at[first]) @ back.T
    sigma = np.maximum(sigma_xy_m[inside], 1e-9)
    scored = (time_s[inside] - time_s[first]) >= window_s   # the first window: P is still ~0
    if not scored.any():
        return None
    d2_p, _ = _mahalanobis2(error[scored], sigma[scored], None if corr_xy is None else corr_xy[inside][scored])
    return UncertaintyMetrics(float(np.mean(d2_v <= 1.0)), float(np.mean(d2_v <= 4.0)), float(np.mean(d2_p)),
                              float(np.mean(d2_p <= 4.0)), nll_v)
