"""A trajectory fused with absolute position fixes: an extended Kalman filter and an RTS smoother.

The network's trajectory drifts without bound: its direction is the phone orientation's yaw plus
a learned offset (an arbitrary start and a slow drift), its speed a little short or long for a
walker it has not seen. Fixes (GPS, surveyed waypoints, a known point) are absolute but sparse and
noisy. The filter's state is the walker's position in the fixes' frame, the slowly varying turn
``theta`` from the trajectory's world to that frame and a speed scale ``s``:

    p_{k+1} = p_k + s_k R(theta_k) d_k        d_k: the trajectory's displacement over step k
    theta_{k+1} = theta_k + w_theta,  s_{k+1} = s_k + w_s        (random walks)

driven every ``step_s`` by the trajectory's displacement (its covariance from the model's learned
velocity covariance, errors correlated over a window, as ``core.uncertainty`` integrates them), and
corrected at each fix ``z = p + n`` (``n`` of the fix's own standard deviation; a fix more than
``gate`` sigmas away is rejected as an outlier). The forward pass is a filter (what a live stream
can know); the backward Rauch-Tung-Striebel pass smooths a whole log with every fix. ``theta`` and
``s`` start from the rigid fit of the trajectory to its first fixes spanning ``init_travel_m``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ronin_cli.errors import RoninError

# A phone's horizontal accuracy (Android, iOS) is the radius holding the fix with 68 % probability;
# for a 2-D Gaussian of standard deviation s per axis that radius is s * sqrt(-2 ln 0.32) = 1.51 s.
ACCURACY_TO_SIGMA = 1.0 / math.sqrt(-2.0 * math.log(0.32))


@dataclass(frozen=True)
class Fixes:
    """(M,) absolute times s (the trajectory's clock), (M, 2) positions m in the fixes' own frame
    and (M,) standard deviation per axis, m."""

    time_s: np.ndarray
    xy_m: np.ndarray
    sigma_m: np.ndarray
    source: str = "fixes"
    origin_latlon: tuple[float, float] | None = None   # GPS: where the east-north metres start


@dataclass(frozen=True)
class FusionConfig:
    step_s: float = 0.1                        # filter step; fixes are applied at the nearest step
    # theta's random walk: 1.8 deg of spread in 10 s. The least RMS error on 14 OxIOD training walks
    # with fixes every 30 s (benchmarks/fusion_outage.py; 1.1e-4, the spread of a game rotation
    # vector's drift alone, 15 deg in 10 minutes, let the filter grow overconfident and reject fixes)
    heading_walk_rad2_per_s: float = 1e-3
    scale_walk_per_s: float = 4e-5             # s's random walk: 0.05 of spread in a minute
    heading_sigma0_rad: float = math.radians(10.0)   # of the initial fit
    scale_sigma0: float = 0.2
    velocity_sigma_m_s: float = 0.15           # a trajectory without learned sigmas
    correlation_s: float = 2.0                 # the model's window: its errors' correlation time
    init_travel_m: float = 10.0                # fixes this far apart set the initial turn
    gate: float = 5.0                          # sigmas beyond which a fix is an outlier


@dataclass(frozen=True)
class FusedTrajectory:
    """(N,) times, (N, 2) fused positions and velocities in the fixes' frame, (N, 2) position
    standard deviations, (N,) the turn theta (rad) and speed scale; how many fixes were used and
    rejected."""

    time_s: np.ndarray
    xy_m: np.ndarray
    v_m_s: np.ndarray
    sigma_xy_m: np.ndarray
    heading_offset_rad: np.ndarray
    speed_scale: np.ndarray
    used: int
    rejected: int


def fuse(time_s: np.ndarray, xy_m: np.ndarray, v_m_s: np.ndarray, fixes: Fixes,
         sigma_v_m_s: np.ndarray | None = None, config: FusionConfig = FusionConfig(),
         smooth: bool = True) -> FusedTrajectory:
    """The (N,) / (N, 2) trajectory (its own world) fused with ``fixes``: the filter alone
    (``smooth=False``), or filter and smoother."""
    inside = (fixes.time_s >= time_s[0]) & (fixes.time_s <= time_s[-1])
    if inside.sum() < 1:
        raise RoninError(f"no fix falls within the trajectory's time ({time_s[0]:.3f}-{time_s[-1]:.3f} s; the fixes "
                         f"span {fixes.time_s.min():.3f}-{fixes.time_s.max():.3f} s)", path=fixes.source,
                         hint="Give the fixes' times on the log's own clock")
    f_t, f_xy, f_sigma = fixes.time_s[inside], fixes.xy_m[inside], fixes.sigma_m[inside]
    grid = np.arange(time_s[0], time_s[-1] + 0.5 * config.step_s, config.step_s)
    grid[-1] = min(grid[-1], time_s[-1])
    at = np.stack([np.interp(grid, time_s, xy_m[:, c]) for c in range(2)], axis=1)
    d = np.diff(at, axis=0)                                      # (K-1, 2) displacement per step
    var_v = (np.full((time_s.shape[0], 2), config.velocity_sigma_m_s ** 2) if sigma_v_m_s is None
             else sigma_v_m_s ** 2)
    var_at = np.stack([np.interp(grid, time_s, var_v[:, c]) for c in range(2)], axis=1)
    dt = np.diff(grid)
    disp_var = 0.5 * (var_at[1:] + var_at[:-1]) * (config.correlation_s * dt)[:, None]
    theta0, p0 = _initial_turn(time_s, xy_m, f_t, f_xy, config)
    step_of = np.clip(np.round((f_t - grid[0]) / config.step_s).astype(int), 0, grid.shape[0] - 1)
    x = np.array([p0[0], p0[1], theta0, 1.0])
    # before the first fix the start is only as good as the fit: its sigma, and the turn's
    P = np.diag([f_sigma[0] ** 2 + 1.0, f_sigma[0] ** 2 + 1.0, config.heading_sigma0_rad ** 2,
                 config.scale_sigma0 ** 2])
    n = grid.shape[0]
    xs_f, Ps_f = np.empty((n, 4)), np.empty((n, 4, 4))
    xs_p, Ps_p, Fs = np.empty((n, 4)), np.empty((n, 4, 4)), np.empty((n, 4, 4))
    fixes_at: dict[int, list[int]] = {}
    for i, k in enumerate(step_of):
        fixes_at.setdefault(int(k), []).append(i)
    used = rejected = 0
    eye2 = np.eye(2)
    for k in range(n):
        if k > 0:
            c, s = math.cos(x[2]), math.sin(x[2])
            r = np.array([[c, -s], [s, c]])
            dk = d[k - 1]
            rd = r @ dk
            F = np.eye(4)
            F[0:2, 2] = x[3] * np.array([-s * dk[0] - c * dk[1], c * dk[0] - s * dk[1]])
            F[0:2, 3] = rd
            x = x.copy()
            x[0:2] += x[3] * rd
            Q = np.zeros((4, 4))
            Q[0:2, 0:2] = x[3] ** 2 * (r * disp_var[k - 1]) @ r.T
            Q[2, 2] = config.heading_walk_rad2_per_s * dt[k - 1]
            Q[3, 3] = config.scale_walk_per_s * dt[k - 1]
            P = F @ P @ F.T + Q
            Fs[k] = F
        else:
            Fs[k] = np.eye(4)
        xs_p[k], Ps_p[k] = x, P
        for i in fixes_at.get(k, []):
            innovation = f_xy[i] - x[0:2]
            S = P[0:2, 0:2] + f_sigma[i] ** 2 * eye2
            if float(innovation @ np.linalg.solve(S, innovation)) > config.gate ** 2:
                rejected += 1
                continue
            K = P[:, 0:2] @ np.linalg.inv(S)
            x = x + K @ innovation
            P = (np.eye(4) - K[:, 0:2] @ np.eye(2, 4)) @ P
            P = 0.5 * (P + P.T)
            used += 1
        xs_f[k], Ps_f[k] = x, P
    xs, Ps = xs_f, Ps_f
    if smooth:
        xs, Ps = xs_f.copy(), Ps_f.copy()
        for k in range(n - 2, -1, -1):
            C = Ps_f[k] @ Fs[k + 1].T @ np.linalg.inv(Ps_p[k + 1])
            xs[k] = xs_f[k] + C @ (xs[k + 1] - xs_p[k + 1])
            Ps[k] = Ps_f[k] + C @ (Ps[k + 1] - Ps_p[k + 1]) @ C.T
    return _on_frames(time_s, xy_m, v_m_s, grid, at, xs, Ps, used, rejected)


def _initial_turn(time_s, xy_m, f_t, f_xy, config: FusionConfig) -> tuple[float, np.ndarray]:
    """theta0 and the start position (fixes' frame) from the rigid fit of the trajectory to its
    first fixes spanning ``init_travel_m`` (all of them when none do)."""
    from ronin_cli.core.align import fit_rigid_2d

    at = np.stack([np.interp(f_t, time_s, xy_m[:, c]) for c in range(2)], axis=1)
    travel = np.linalg.norm(f_xy - f_xy[0], axis=1)
    far = np.nonzero(travel >= config.init_travel_m)[0]
    last = int(far[0]) if far.size else f_t.shape[0] - 1
    if last == 0:   # one fix: it places the start; the turn is unknown (0)
        return 0.0, f_xy[0] - (at[0] - xy_m[0])
    rot, shift = fit_rigid_2d(at[:last + 1], f_xy[:last + 1])
    theta = math.atan2(rot[1, 0], rot[0, 0])
    return theta, rot @ xy_m[0] + shift


def _on_frames(time_s, xy_m, v_m_s, grid, at, xs, Ps, used, rejected) -> FusedTrajectory:
    """The filter's states carried onto every frame: from the step at or before it, the
    trajectory's own displacement since, turned and scaled."""
    j = np.clip(np.searchsorted(grid, time_s, side="right") - 1, 0, grid.shape[0] - 1)
    theta, scale = xs[j, 2], xs[j, 3]
    c, s = np.cos(theta), np.sin(theta)
    rel = xy_m - at[j]
    xy = xs[j, 0:2] + scale[:, None] * np.stack([c * rel[:, 0] - s * rel[:, 1], s * rel[:, 0] + c * rel[:, 1]], 1)
    v = scale[:, None] * np.stack([c * v_m_s[:, 0] - s * v_m_s[:, 1], s * v_m_s[:, 0] + c * v_m_s[:, 1]], 1)
    sigma = np.sqrt(np.stack([Ps[j, 0, 0], Ps[j, 1, 1]], axis=1))
    return FusedTrajectory(time_s, xy, v, sigma, theta, scale, used, rejected)
