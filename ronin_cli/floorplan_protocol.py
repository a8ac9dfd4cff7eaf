"""Scoring a floor plan's help: the same walk from the same start, with and without the plan.

For a walk whose ground truth is surveyed waypoints on the plan (the Indoor Location traces), the
walk starts at its first waypoint, in the direction its waypoints take over their first
``Start``-travel metres (``MapFilterConfig.start_travel_m``, along the straight lines between
waypoints). Both trajectories know only that:

- **unconstrained**: the network's trajectory from the first waypoint's time, turned so its own
  first metres point that way and moved to start there (dead reckoning from a known start);
- **floor plan**: the same trajectory through ``core.map_filter`` from the same start (bearing
  sigma ``Start.bearing_sigma_deg``).

Each is scored at the waypoints after the first (the error at each, m, its mean and RMS per walk),
with the fraction of its frames in rooms, outside the floor or on a wall line.
"""

from __future__ import annotations

import math

import numpy as np

from ronin_cli.core.map_filter import MapFilterConfig, Start, initial_direction, inside_walls_fraction, map_filter
from ronin_cli.io.floorplan import OccupancyGrid


def start_from_waypoints(time_s: np.ndarray, xy_m: np.ndarray, travel_m: float,
                         sigma_m: float = 0.5, bearing_sigma_deg: float = 15.0) -> Start:
    """The start a walk's waypoints (``time_s`` (M,), ``xy_m`` (M, 2)) give: the first waypoint, and
    the bearing of the straight lines between them over their first ``travel_m`` metres."""
    dense_t = np.linspace(time_s[0], time_s[-1], max(int((time_s[-1] - time_s[0]) * 20), 2))
    path = np.stack([np.interp(dense_t, time_s, xy_m[:, c]) for c in range(2)], axis=1)
    angle = initial_direction(path, travel_m)
    return Start(xy_m=(float(xy_m[0, 0]), float(xy_m[0, 1])), sigma_m=sigma_m,
                 bearing_deg=90.0 - math.degrees(angle), bearing_sigma_deg=bearing_sigma_deg)


def dead_reckoned(time_s: np.ndarray, xy_m: np.ndarray, start: Start, travel_m: float) -> np.ndarray:
    """(N, 2) the trajectory turned so its first ``travel_m`` point along ``start``'s bearing and
    moved to begin at its position."""
    assert start.bearing_deg is not None
    turn = math.radians(90.0 - start.bearing_deg) - initial_direction(xy_m, travel_m)
    c, s = math.cos(turn), math.sin(turn)
    d = xy_m - xy_m[0]
    return np.asarray(start.xy_m) + np.stack([c * d[:, 0] - s * d[:, 1], s * d[:, 0] + c * d[:, 1]], axis=1)


def floorplan_row(time_s: np.ndarray, xy_m: np.ndarray, v_m_s: np.ndarray, sigma_v_m_s: np.ndarray | None,
                  wp_time_s: np.ndarray, wp_xy_m: np.ndarray, grid: OccupancyGrid,
                  config: MapFilterConfig = MapFilterConfig()) -> dict | None:
    """The protocol's numbers for one walk: trajectory ``time_s`` (N,) (the waypoints' clock),
    ``xy_m`` / ``v_m_s`` (N, 2), ``sigma_v_m_s`` or None; waypoints ``wp_time_s`` (M,),
    ``wp_xy_m`` (M, 2). None where fewer than two waypoints fall inside the trajectory."""
    inside = (wp_time_s >= time_s[0]) & (wp_time_s <= time_s[-1])
    wp_t, wp_xy = wp_time_s[inside], wp_xy_m[inside]
    if wp_t.shape[0] < 2:
        return None
    keep = time_s >= wp_t[0]
    t, xy, v = time_s[keep], xy_m[keep], v_m_s[keep]
    sv = sigma_v_m_s[keep] if sigma_v_m_s is not None else None
    start = start_from_waypoints(wp_t, wp_xy, config.start_travel_m)
    plain = dead_reckoned(t, xy, start, config.start_travel_m)
    filtered = map_filter(t, xy, v, grid, start, sv, config)
    scored = slice(1, None)
    row: dict = {"waypoints": int(wp_t.shape[0] - 1), "duration_s": float(wp_t[-1] - wp_t[0])}
    span = (t >= wp_t[0]) & (t <= wp_t[-1])
    for name, path in (("unconstrained", plain), ("floorplan", filtered.xy_m)):
        at = np.stack([np.interp(wp_t, t, path[:, c]) for c in range(2)], axis=1)
        err = np.hypot(*(at - wp_xy)[scored].T)
        row[f"{name}_mean_m"] = float(err.mean())
        row[f"{name}_rms_m"] = float(np.sqrt(np.mean(err ** 2)))
        row[f"{name}_inside_walls"] = inside_walls_fraction(path[span], grid)
    row["blocked_fraction"] = filtered.blocked_fraction
    row["speed_scale"] = float(np.median(filtered.speed_scale))
    return row


def summarise(rows: list[dict]) -> dict:
    """Mean over walks of every number, and the floor plan's error as a fraction of the unconstrained."""
    keys = [k for k in rows[0] if isinstance(rows[0][k], (int, float))] if rows else []
    out = {k: float(np.mean([r[k] for r in rows])) for k in keys}
    out["walks"] = len(rows)
    if rows:
        out["floorplan_over_unconstrained"] = out["floorplan_mean_m"] / max(out["unconstrained_mean_m"], 1e-9)
    return out


__all__ = ["dead_reckoned", "floorplan_row", "start_from_waypoints", "summarise"]
