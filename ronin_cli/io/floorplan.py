"""Floor plans (``--floorplan plan.json``): GeoJSON read into a grid of where a walker can be.

A plan is a GeoJSON FeatureCollection. Its **outline** is the polygon feature whose bounding box
is the largest (the floor; the Indoor Location Competition marks it ``"type": "floor"``): outside
it nobody walks. Every other polygon is a **room** (a shop, a stairwell, a lift), its boundary a
wall with doors the plan does not mark, so a walk rarely enters one. LineString features are
**walls** of their own (a line that nobody crosses).

Coordinates are degrees (longitude, latitude; GeoJSON's own rule) or metres. The top-level member
``"units": "m"`` or ``"units": "deg"`` says which; without it a plan whose coordinates all lie
within one degree of longitude and latitude is read as degrees. Degrees become the **plan's metres**:
east and north of the outline's south-west corner, on a local equirectangular projection
(WGS84 radius, the outline's middle latitude). That is the Indoor Location Competition's map frame,
in which its waypoints are surveyed, so those waypoints, ``--start`` and any fixes share it.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass

import numpy as np

from ronin_cli.errors import DataError

EARTH_RADIUS_M = 6378137.0      # WGS84 equatorial radius: the projection the competition's maps use
FREE, ROOM, OUTSIDE, WALL = 0, 1, 2, 3   # what a grid cell holds


@dataclass(frozen=True)
class FloorPlan:
    """A floor in the plan's metres: the outline polygons (each a list of (K, 2) rings, the first
    the boundary, the rest holes), the rooms (the same) and the walls ((K, 2) polylines)."""

    outline: tuple[tuple[np.ndarray, ...], ...]
    rooms: tuple[tuple[np.ndarray, ...], ...]
    walls: tuple[np.ndarray, ...]
    source: str
    origin_lonlat: tuple[float, float] | None = None   # degrees at the plan's (0, 0), when read from degrees


@dataclass(frozen=True)
class OccupancyGrid:
    """(H, W) uint8 cells (``FREE``, ``ROOM``, ``OUTSIDE``, ``WALL``); cell ``[i, j]`` covers x in
    ``origin_x + [j, j+1) * cell_m`` and y in ``origin_y + [i, i+1) * cell_m`` (plan metres)."""

    cells: np.ndarray
    origin_xy_m: tuple[float, float]
    cell_m: float

    def lookup(self, xy_m: np.ndarray) -> np.ndarray:
        """(...,) what the cells at ``xy_m`` (..., 2) hold; beyond the grid is ``OUTSIDE``."""
        j = np.floor((xy_m[..., 0] - self.origin_xy_m[0]) / self.cell_m).astype(np.int64)
        i = np.floor((xy_m[..., 1] - self.origin_xy_m[1]) / self.cell_m).astype(np.int64)
        h, w = self.cells.shape
        inside = (i >= 0) & (i < h) & (j >= 0) & (j < w)
        out = np.full(i.shape, OUTSIDE, dtype=np.uint8)
        out[inside] = self.cells[i[inside], j[inside]]
        return out


def _polygons(geometry: dict) -> list[list[np.ndarray]]:
    kind = geometry.get("type")
    coords = geometry.get("coordinates") or []
    if kind == "Polygon":
        return [[np.asarray(r, dtype=np.float64)[:, :2] for r in coords]]
    if kind == "MultiPolygon":
        return [[np.asarray(r, dtype=np.float64)[:, :2] for r in poly] for poly in coords]
    return []


def _lines(geometry: dict) -> list[np.ndarray]:
    kind = geometry.get("type")
    coords = geometry.get("coordinates") or []
    if kind == "LineString":
        return [np.asarray(coords, dtype=np.float64)[:, :2]]
    if kind == "MultiLineString":
        return [np.asarray(line, dtype=np.float64)[:, :2] for line in coords]
    return []


def _geometries(doc: dict) -> list[dict]:
    if doc.get("type") == "FeatureCollection":
        return [f.get("geometry") or {} for f in doc.get("features") or []]
    if doc.get("type") == "Feature":
        return [doc.get("geometry") or {}]
    return [doc]


def read_floorplan(path: str) -> FloorPlan:
    """Read the GeoJSON floor plan at ``path`` (see the module docstring) into plan metres."""
    try:
        with open(path, encoding="utf-8") as handle:
            doc = json.load(handle)
    except OSError as err:
        raise DataError(f"cannot read the floor plan ({err.strerror})", path=path) from err
    except (json.JSONDecodeError, UnicodeDecodeError) as err:
        raise DataError(f"the floor plan is not JSON ({err})", path=path,
                        hint="Give a GeoJSON FeatureCollection: polygons (rooms, the floor), lines (walls)") from err
    if not isinstance(doc, dict):
        raise DataError("the floor plan is not a GeoJSON object", path=path)
    try:
        polygons = [(g, p) for g in _geometries(doc) for p in _polygons(g)]
        lines = [line for g in _geometries(doc) for line in _lines(g)]
    except (TypeError, ValueError, IndexError, AttributeError) as err:
        raise DataError(f"the floor plan has a malformed geometry ({err})", path=path) from err
    polygons = [(g, p) for g, p in polygons if p and p[0].ndim == 2 and p[0].shape[0] >= 3]
    if not polygons and not lines:
        raise DataError("the floor plan has no polygons or lines", path=path,
                        hint="A plan's features are Polygon / MultiPolygon rooms and floor, LineString walls")
    every = np.concatenate([r for _, p in polygons for r in p] + lines)
    if not np.all(np.isfinite(every)):
        raise DataError("the floor plan has coordinates that are not numbers", path=path)
    units = doc.get("units")
    if units not in (None, "m", "deg"):
        raise DataError(f"the floor plan's \"units\" is {units!r}; it must be \"m\" or \"deg\"", path=path)
    span = every.max(axis=0) - every.min(axis=0)
    degrees = (units == "deg") if units else bool(
        np.all(np.abs(every[:, 0]) <= 180) and np.all(np.abs(every[:, 1]) <= 90) and np.all(span < 1.0))
    # the outline: the largest polygon (by its bounding box)
    areas = [float(np.prod(p[0].max(axis=0) - p[0].min(axis=0))) for _, p in polygons]
    outline_index = int(np.argmax(areas)) if polygons else -1
    outline_geometry = polygons[outline_index][0] if polygons else None
    outline = [p for g, p in polygons if g is outline_geometry]
    rooms = [p for g, p in polygons if g is not outline_geometry]
    origin = None
    if degrees:
        base = np.concatenate([r for p in outline for r in p]) if outline else every
        lo, hi = base.min(axis=0), base.max(axis=0)
        scale = np.array([math.cos(math.radians(0.5 * (lo[1] + hi[1]))), 1.0]) * math.radians(1.0) * EARTH_RADIUS_M
        origin = (float(lo[0]), float(lo[1]))

        def to_m(a: np.ndarray) -> np.ndarray:
            return (a - lo) * scale
    else:
        def to_m(a: np.ndarray) -> np.ndarray:
            return a
    return FloorPlan(outline=tuple(tuple(to_m(r) for r in p) for p in outline),
                     rooms=tuple(tuple(to_m(r) for r in p) for p in rooms),
                     walls=tuple(to_m(line) for line in lines), source=path, origin_lonlat=origin)


def _inside(shape: tuple[int, int], rings: tuple[np.ndarray, ...], origin: np.ndarray,
            cell_m: float) -> tuple[slice, slice, np.ndarray]:
    """Where the cells whose centres lie inside ``rings`` are (even-odd rule: holes are rings
    too): the rows and columns of the rings' bounding box and a boolean block over them. A
    scanline fill: every edge toggles the cells of each row it crosses, from its crossing on."""
    h, w = shape
    pts = np.concatenate(rings)
    i0 = max(int(np.floor((pts[:, 1].min() - origin[1]) / cell_m)), 0)
    i1 = min(int(np.ceil((pts[:, 1].max() - origin[1]) / cell_m)) + 1, h)
    j0 = max(int(np.floor((pts[:, 0].min() - origin[0]) / cell_m)), 0)
    j1 = min(int(np.ceil((pts[:, 0].max() - origin[0]) / cell_m)) + 1, w)
    if i1 <= i0 or j1 <= j0:
        return slice(0, 0), slice(0, 0), np.zeros((0, 0), dtype=bool)
    toggles = np.zeros((i1 - i0, j1 - j0 + 1), dtype=np.int32)
    cy = origin[1] + (np.arange(i0, i1) + 0.5) * cell_m
    for ring in rings:
        a, b = ring, np.roll(ring, -1, axis=0)
        lo_y, hi_y = np.minimum(a[:, 1], b[:, 1]), np.maximum(a[:, 1], b[:, 1])
        # (edge, row) pairs whose row centre lies in [lo_y, hi_y): the half-open rule counts a vertex once
        e, r = np.nonzero((cy[None, :] >= lo_y[:, None]) & (cy[None, :] < hi_y[:, None]))
        if e.size == 0:
            continue
        x = a[e, 0] + (cy[r] - a[e, 1]) / (b[e, 1] - a[e, 1]) * (b[e, 0] - a[e, 0])
        col = np.ceil((x - origin[0]) / cell_m - 0.5).astype(np.int64) - j0   # first centre right of it
        np.add.at(toggles, (r, np.clip(col, 0, j1 - j0)), 1)
    return slice(i0, i1), slice(j0, j1), (np.cumsum(toggles[:, :-1], axis=1) & 1).astype(bool)


def _draw_lines(cells: np.ndarray, line: np.ndarray, origin: np.ndarray, cell_m: float) -> None:
    h, w = cells.shape
    for a, b in zip(line[:-1], line[1:]):
        n = max(int(np.ceil(np.hypot(*(b - a)) / (0.5 * cell_m))), 1)
        pts = a + np.linspace(0.0, 1.0, n + 1)[:, None] * (b - a)
        j = np.floor((pts[:, 0] - origin[0]) / cell_m).astype(np.int64)
        i = np.floor((pts[:, 1] - origin[1]) / cell_m).astype(np.int64)
        # two cells thick: a step checked a cell apart along its length cannot slip through diagonally
        for di, dj in ((0, 0), (1, 0), (0, 1), (1, 1)):
            ii, jj = i + di, j + dj
            ok = (ii >= 0) & (ii < h) & (jj >= 0) & (jj < w)
            cells[ii[ok], jj[ok]] = WALL


def rasterise(plan: FloorPlan, cell_m: float = 0.2, margin_m: float = 5.0) -> OccupancyGrid:
    """The plan as a grid of ``cell_m`` cells, ``margin_m`` beyond its extent on every side."""
    every = np.concatenate([r for p in plan.outline + plan.rooms for r in p] + list(plan.walls))
    lo = every.min(axis=0) - margin_m
    extent = every.max(axis=0) + margin_m - lo
    cells_xy = np.ceil(extent / cell_m)
    if not np.all(np.isfinite(cells_xy)) or float(cells_xy[0]) * float(cells_xy[1]) > 50_000_000:
        raise DataError(f"the floor plan spans {extent[0]:.4g} x {extent[1]:.4g} m: too large for a {cell_m:g} m "
                        "grid", path=plan.source, hint="Is it in metres? Set \"units\"")
    shape = (int(cells_xy[1]), int(cells_xy[0]))
    cells = np.zeros(shape, dtype=np.uint8)
    if plan.outline:
        floor = np.zeros(shape, dtype=bool)
        for rings in plan.outline:
            rows, cols, block = _inside(shape, rings, lo, cell_m)
            floor[rows, cols] |= block
        cells[~floor] = OUTSIDE
    for rings in plan.rooms:
        rows, cols, block = _inside(shape, rings, lo, cell_m)
        view = cells[rows, cols]
        view[block & (view == FREE)] = ROOM
    for line in plan.walls:
        _draw_lines(cells, line, lo, cell_m)
    return OccupancyGrid(cells=cells, origin_xy_m=(float(lo[0]), float(lo[1])), cell_m=cell_m)
