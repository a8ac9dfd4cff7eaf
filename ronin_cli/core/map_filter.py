"""A trajectory kept out of the walls: a particle filter on a floor plan's occupancy grid.

Dead reckoning drifts through walls; a floor plan says where a walker can be. Each particle is a
hypothesis of the walker's position in the plan's metres, the turn ``theta`` from the
trajectory's world to the plan and a speed scale ``s`` (the network's speed is a little short or
long for a walker or phone it has not seen):

    p_{k+1} = p_k + s_k R(theta_k) d_k + n_k      d_k: the trajectory's displacement over step k
    theta_{k+1} = theta_k + w_theta,  log s_{k+1} = log s_k + w_s           (random walks)

``n_k`` is white position noise of a small velocity sigma over the step (errors correlated over
a window, as ``core.uncertainty`` integrates them; the learned sigmas on request). A particle
whose step ends in a room, outside the floor, or on a wall line (each checked at points no more
than a grid cell apart along the step) has its weight multiplied by that cell's likelihood
(``room_likelihood``...); rooms are not forbidden outright, because their doors are not on the
plan and a walk sometimes enters one. Particles are resampled (systematic) when the effective
number falls under half. The result is the weighted mean of the surviving particles' ancestral
paths (each particle carries its history: a smoother over the whole log, which keeps the path on
the plan where a running mean would cut corners), and its spread as the position sigma.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ronin_cli.errors import RoninError
from ronin_cli.io.floorplan import OUTSIDE, ROOM, WALL, OccupancyGrid


@dataclass(frozen=True)
class Start:
    """Where the walk starts on the plan: ``xy_m`` (plan metres, sigma ``sigma_m`` per axis) and the
    direction of its first metres, ``bearing_deg`` clockwise from the plan's north (+y), sigma
    ``bearing_sigma_deg``; ``bearing_deg`` None: any direction."""

    xy_m: tuple[float, float]
    sigma_m: float = 0.5
    bearing_deg: float | None = None
    bearing_sigma_deg: float = 15.0


@dataclass(frozen=True)
class MapFilterConfig:
    particles: int = 1000
    step_s: float = 0.5                      # filter step
    # The heading walk, start scale, velocity sigma and room likelihood: the least waypoint error on
    # 39 Indoor Location traces of two floors (site1_F1, site2_F1; benchmarks/floorplan_check.py) in a
    # grid of 36, scored on the other floors; the scale's walk was set with them, not searched.
    heading_walk_rad2_per_s: float = 4e-3    # theta's random walk
    scale_sigma0: float = 0.02               # log s at the start: a free scale shrinks the path (short
    scale_walk_per_s: float = 1e-5           # steps meet fewer walls), so it stays near the network's
    # The position noise is white at this velocity sigma. The learned sigmas are not used by default:
    # on walks unlike the training ones they grow large (0.4-0.7 m/s on Indoor Location traces), and
    # a cloud that wide is pulled into the open spaces of the plan whatever the walker did.
    velocity_sigma_m_s: float = 0.05
    use_learned_sigma: bool = False
    correlation_s: float = 2.0               # the model's window: its errors' correlation time
    room_likelihood: float = 0.05            # a step that ends in a room
    outside_likelihood: float = 1e-3         # ... outside the floor's outline
    wall_likelihood: float = 1e-3            # ... across a wall line
    start_travel_m: float = 3.0              # the trajectory's first metres, whose direction is the bearing
    seed: int = 0


@dataclass(frozen=True)
class MapFiltered:
    """(N,) times; (N, 2) positions and velocities in plan metres; (N, 2) position sigmas; (N,)
    the turn theta (rad) and speed scale of the mean path; the fraction of steps where every
    particle was blocked (the plan and the walk disagreed) and the fraction of the path's frames
    in rooms, outside the floor or on a wall."""

    time_s: np.ndarray
    xy_m: np.ndarray
    v_m_s: np.ndarray
    sigma_xy_m: np.ndarray
    heading_offset_rad: np.ndarray
    speed_scale: np.ndarray
    blocked_fraction: float
    inside_walls_fraction: float


def initial_direction(xy_m: np.ndarray, travel_m: float) -> float:
    """The direction (rad, counter-clockwise from +x) of the path ``xy_m``'s (N, 2) first ``travel_m`` of
    displacement from its start (its whole extent when it never gets that far)."""
    dist = np.hypot(*(xy_m - xy_m[0]).T)
    far = np.nonzero(dist >= travel_m)[0]
    k = int(far[0]) if far.size else int(np.argmax(dist))
    d = xy_m[k] - xy_m[0]
    return float(math.atan2(d[1], d[0])) if np.hypot(*d) > 0 else 0.0


def _blocking(grid: OccupancyGrid, a: np.ndarray, b: np.ndarray, config: MapFilterConfig) -> np.ndarray:
    """(P,) the likelihood of each step ``a`` -> ``b`` (P, 2) on the plan: the worst cell on it."""
    table = np.ones(4)   # by cell: FREE, ROOM, OUTSIDE, WALL
    table[ROOM], table[OUTSIDE], table[WALL] = config.room_likelihood, config.outside_likelihood, config.wall_likelihood
    length = np.hypot(*(b - a).T)
    n = max(int(np.ceil(float(length.max(initial=0.0)) / grid.cell_m)), 1)
    like = np.ones(a.shape[0])
    for f in np.arange(1, n + 1) / n:
        np.minimum(like, table[grid.lookup(a + f * (b - a))], out=like)
    return like


def map_filter(time_s: np.ndarray, xy_m: np.ndarray, v_m_s: np.ndarray, grid: OccupancyGrid, start: Start,
               sigma_v_m_s: np.ndarray | None = None, config: MapFilterConfig = MapFilterConfig()) -> MapFiltered:
    """Keep the trajectory (``time_s`` (N,) s, ``xy_m`` / ``v_m_s`` (N, 2) in its own world,
    ``sigma_v_m_s`` (N, 2) its learned velocity sigmas or None) on the plan ``grid`` from ``start``;
    returns it in plan metres (see the module docstring)."""
    n = time_s.shape[0]
    if n < 2:
        raise RoninError("a trajectory of fewer than two frames cannot be placed on a floor plan")
    rng = np.random.default_rng(config.seed)
    count = config.particles
    steps = np.arange(time_s[0], time_s[-1] + config.step_s, config.step_s)
    steps[-1] = min(steps[-1], time_s[-1])
    steps = np.unique(np.clip(steps, time_s[0], time_s[-1]))
    at = np.stack([np.interp(steps, time_s, xy_m[:, c]) for c in range(2)], axis=1)
    sigma_v = (sigma_v_m_s if sigma_v_m_s is not None and config.use_learned_sigma
               else np.full((n, 2), config.velocity_sigma_m_s))
    var_v = np.stack([np.interp(steps, time_s, sigma_v[:, c] ** 2) for c in range(2)], axis=1)

    walk_dir = initial_direction(xy_m, config.start_travel_m)
    if start.bearing_deg is None:
        theta = rng.uniform(-math.pi, math.pi, count)
    else:
        plan_dir = math.radians(90.0 - start.bearing_deg)   # a bearing, clockwise from +y, as an angle from +x
        theta = plan_dir - walk_dir + rng.normal(0.0, math.radians(start.bearing_sigma_deg), count)
    log_s = rng.normal(0.0, config.scale_sigma0, count)
    pos = np.asarray(start.xy_m, dtype=np.float64) + rng.normal(0.0, start.sigma_m, (count, 2))
    log_w = np.log(np.maximum(_blocking(grid, pos, pos, config), 1e-300))

    m = steps.shape[0]
    hist_pos = np.empty((m, count, 2), dtype=np.float32)
    hist_theta = np.empty((m, count), dtype=np.float32)
    hist_scale = np.empty((m, count), dtype=np.float32)
    parents = np.empty((m, count), dtype=np.int32)
    identity = np.arange(count, dtype=np.int32)
    hist_pos[0], hist_theta[0], hist_scale[0], parents[0] = pos, theta, np.exp(log_s), identity
    blocked = 0
    for k in range(1, m):
        dt = float(steps[k] - steps[k - 1])
        d = at[k] - at[k - 1]
        theta = theta + rng.normal(0.0, math.sqrt(config.heading_walk_rad2_per_s * dt), count)
        log_s = log_s + rng.normal(0.0, math.sqrt(config.scale_walk_per_s * dt), count)
        c, s = np.cos(theta), np.sin(theta)
        scale = np.exp(log_s)
        step = scale[:, None] * np.stack([c * d[0] - s * d[1], s * d[0] + c * d[1]], axis=1)
        noise_sd = np.sqrt(config.correlation_s * dt * var_v[k])   # per axis, the trajectory's world
        step += scale[:, None] * rng.normal(0.0, 1.0, (count, 2)) * noise_sd
        new = pos + step
        like = _blocking(grid, pos, new, config)
        if like.max() < 1.0:
            blocked += 1
        log_w = log_w + np.log(np.maximum(like, 1e-300))
        pos = new
        w = np.exp(log_w - log_w.max())
        w /= w.sum()
        if 1.0 / np.sum(w ** 2) < 0.5 * count:
            pick = np.searchsorted(np.cumsum(w), (rng.random() + np.arange(count)) / count)
            pick = np.minimum(pick, count - 1).astype(np.int32)
            pos, theta, log_s = pos[pick], theta[pick], log_s[pick]
            log_w = np.zeros(count)
            parents[k] = pick
        else:
            log_w = log_w - log_w.max()
            parents[k] = identity
        hist_pos[k], hist_theta[k], hist_scale[k] = pos, theta, np.exp(log_s)

    # the surviving particles' ancestral paths, weighted by their final weights
    w = np.exp(log_w - log_w.max())
    w /= w.sum()
    lineage = identity.copy()
    mean_pos = np.empty((m, 2))
    sigma_pos = np.empty((m, 2))
    mean_theta = np.empty(m)
    mean_scale = np.empty(m)
    for k in range(m - 1, -1, -1):
        p = hist_pos[k][lineage].astype(np.float64)
        mean_pos[k] = w @ p
        sigma_pos[k] = np.sqrt(np.maximum(w @ (p - mean_pos[k]) ** 2, 0.0))
        th = hist_theta[k][lineage].astype(np.float64)
        mean_theta[k] = math.atan2(float(w @ np.sin(th)), float(w @ np.cos(th)))
        mean_scale[k] = float(w @ hist_scale[k][lineage])
        lineage = parents[k][lineage]
    return _on_frames(time_s, xy_m, v_m_s, steps, at, mean_pos, sigma_pos, mean_theta, mean_scale, grid,
                      blocked / max(m - 1, 1))


def _on_frames(time_s, xy_m, v_m_s, steps, at, mean_pos, sigma_pos, mean_theta, mean_scale, grid,
               blocked_fraction) -> MapFiltered:
    """The step estimates on the trajectory's frames: each frame's position is its step's plus the
    trajectory's own displacement since, turned and scaled as that step's (the path keeps the
    trajectory's detail between steps)."""
    k = np.clip(np.searchsorted(steps, time_s, side="right") - 1, 0, steps.shape[0] - 1)
    theta = np.unwrap(mean_theta)
    c, s = np.cos(theta[k]), np.sin(theta[k])
    d = xy_m - at[k]
    xy = mean_pos[k] + mean_scale[k, None] * np.stack([c * d[:, 0] - s * d[:, 1], s * d[:, 0] + c * d[:, 1]], axis=1)
    v = mean_scale[k, None] * np.stack([c * v_m_s[:, 0] - s * v_m_s[:, 1], s * v_m_s[:, 0] + c * v_m_s[:, 1]], axis=1)
    sigma = np.stack([np.interp(time_s, steps, sigma_pos[:, c]) for c in range(2)], axis=1)
    return MapFiltered(time_s=time_s, xy_m=xy, v_m_s=v, sigma_xy_m=sigma, heading_offset_rad=theta[k],
                       speed_scale=mean_scale[k], blocked_fraction=blocked_fraction,
                       inside_walls_fraction=inside_walls_fraction(xy, grid))


def inside_walls_fraction(xy_m: np.ndarray, grid: OccupancyGrid) -> float:
    """The fraction of positions ``xy_m`` (N, 2) in rooms, outside the floor or on a wall line."""
    return float(np.mean(grid.lookup(xy_m) != 0)) if xy_m.shape[0] else 0.0
