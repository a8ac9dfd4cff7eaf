"""A predicted trajectory kept on a floor plan (``ronin predict --floorplan``): the plan read and
rasterised (``io.floorplan``), the walk filtered on it from a known start (``core.map_filter``), the
trajectory rewritten in the plan's metres."""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from ronin_cli.core.map_filter import MapFilterConfig, Start, inside_walls_fraction, map_filter
from ronin_cli.errors import DataError
from ronin_cli.floorplan_protocol import dead_reckoned
from ronin_cli.io.floorplan import OUTSIDE, WALL, OccupancyGrid, rasterise, read_floorplan
from ronin_cli.predict import Trajectory


def constrain_trajectory(traj: Trajectory, plan_path: str, start_xy_m: tuple[float, float],
                         bearing_deg: float | None = None,
                         config: MapFilterConfig = MapFilterConfig()) -> tuple[Trajectory, OccupancyGrid]:
    """``traj`` filtered on the floor plan at ``plan_path`` from ``start_xy_m`` (plan metres),
    its first metres along ``bearing_deg`` (clockwise from the plan's north; None: unknown), in plan
    metres with the particle cloud's position sigmas; and the plan's grid (for plots)."""
    grid = rasterise(read_floorplan(plan_path))
    where = int(grid.lookup(np.asarray([start_xy_m], dtype=np.float64))[0])
    if where in (OUTSIDE, WALL):
        place = "outside the floor" if where == OUTSIDE else "on a wall"
        raise DataError(f"the start ({start_xy_m[0]:g}, {start_xy_m[1]:g}) m is {place} of the plan", path=plan_path,
                        hint="--start is in the plan's metres, east and north of its south-west corner "
                             "(docs/floorplans.md)")
    start = Start(xy_m=start_xy_m, bearing_deg=bearing_deg)
    network_sigma = traj.network_sigma_v_m_s
    filtered = map_filter(traj.time_s, traj.xy_m, traj.v_m_s, grid, start, network_sigma, config)
    notes = [f"kept on the floor plan {plan_path} by a particle filter ({config.particles} particles) from "
             f"({start_xy_m[0]:g}, {start_xy_m[1]:g}) m"
             + (f", bearing {bearing_deg:g} deg" if bearing_deg is not None else ", bearing unknown")
             + f": positions in the plan's metres; {100 * filtered.inside_walls_fraction:.1f} % of frames in "
             f"rooms or outside the floor"]
    if bearing_deg is not None:
        plain = dead_reckoned(traj.time_s, traj.xy_m, start, config.start_travel_m)
        notes[0] += f" ({100 * inside_walls_fraction(plain, grid):.1f} % without the plan)"
    if filtered.blocked_fraction > 0.2:
        notes.append(f"the plan and the walk disagree: on {100 * filtered.blocked_fraction:.0f} % of the steps "
                     "every particle met a wall (is the start right, and the plan the walk's floor?)")
    # the filter carries the heading: the velocity sigmas written are the network's own
    return replace(traj, xy_m=filtered.xy_m, v_m_s=filtered.v_m_s, sigma_v_m_s=network_sigma,
                   sigma_xy_m=filtered.sigma_xy_m, corr_v=None, corr_xy=None, corr_v_net=None,
                   notes=traj.notes + tuple(notes)), grid


def plan_background(grid: OccupancyGrid) -> tuple[np.ndarray, list[float]]:
    """The grid as an image (``imshow(image, origin="lower", extent=extent)``) and its extent, m."""
    x0, y0 = grid.origin_xy_m
    h, w = grid.cells.shape
    return grid.cells, [x0, x0 + w * grid.cell_m, y0, y0 + h * grid.cell_m]
