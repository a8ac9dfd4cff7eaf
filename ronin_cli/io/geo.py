"""Trajectories on a map: GeoJSON and GPX, anchored by the recording's GPS or by ``--origin``.

A predicted trajectory lives in the world frame of the phone's orientation: metres from its start,
its yaw whatever the orientation source chose. To put it on the Earth it needs an anchor:

- the recording's own GPS fixes (Sensor Logger, phyphox, SensorLog): the trajectory is fitted to
  them by one rigid 2-D motion (rotation and translation, least squares over every fix), then
  carried into latitude and longitude around the first fix;
- or ``--origin LAT,LON[,HEADING_DEG]``: the start is at LAT, LON; with HEADING_DEG the walk's
  first 5 m of travel point along that compass bearing (degrees clockwise from north), without it
  the trajectory's x axis is taken as east (true for a magnetometer-referenced orientation only).

Positions are written every ``step_s`` (1 s) with 7 decimals (about a centimetre).
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass
from datetime import datetime, timezone
from xml.sax.saxutils import escape

import numpy as np

from ronin_cli.errors import RoninError
from ronin_cli.imulog import UNIX_AFTER_S
from ronin_cli.io.gps import WGS84_A_M, WGS84_E2

GEO_SUFFIXES = (".geojson", ".gpx")
FIRST_TRAVEL_M = 5.0


@dataclass(frozen=True)
class Anchor:
    """Where and how a trajectory sits on the Earth: local east-north metres around ``lat0, lon0``
    are ``xy @ rotation.T + translation``."""
    lat0_deg: float
    lon0_deg: float
    rotation: np.ndarray       # (2, 2)
    translation_m: np.ndarray  # (2,)
    how: str


def east_north_to_latlon(east_north_m: np.ndarray, lat0_deg: float, lon0_deg: float) -> np.ndarray:
    """(N, 2) latitude, longitude (deg) of (N, 2) east-north metres on the plane tangent at
    (lat0, lon0): the inverse of ``gps.latlon_to_east_north_m``."""
    lat0 = math.radians(lat0_deg)
    s = math.sin(lat0)
    meridian = WGS84_A_M * (1 - WGS84_E2) / (1 - WGS84_E2 * s * s) ** 1.5
    normal = WGS84_A_M / math.sqrt(1 - WGS84_E2 * s * s)
    lat = lat0_deg + np.degrees(east_north_m[:, 1] / meridian)
    lon = lon0_deg + np.degrees(east_north_m[:, 0] / (normal * math.cos(lat0)))
    lon = (lon + 180.0) % 360.0 - 180.0
    return np.column_stack([lat, lon])


def parse_origin(text: str) -> tuple[float, float, float | None]:
    """``LAT,LON[,HEADING_DEG]`` -> (lat, lon, heading or None); a one-line error otherwise."""
    try:
        parts = [float(v) for v in text.split(",")]
    except ValueError:
        parts = []
    if len(parts) not in (2, 3) or not all(math.isfinite(p) for p in parts):
        raise RoninError(f"--origin expects LAT,LON[,HEADING_DEG] in degrees, got {text!r}")
    lat, lon = parts[0], parts[1]
    if not (-90.0 <= lat <= 90.0 and -180.0 <= lon <= 180.0):
        raise RoninError(f"--origin {lat:g},{lon:g} is not on the Earth (latitude -90..90, longitude -180..180)")
    return lat, lon, (parts[2] if len(parts) == 3 else None)


def anchor_by_origin(xy_m: np.ndarray, lat: float, lon: float, heading_deg: float | None) -> Anchor:
    """Start at (lat, lon); the first ``FIRST_TRAVEL_M`` of travel along ``heading_deg`` (compass)."""
    start = xy_m[0]
    if heading_deg is None:
        return Anchor(lat, lon, np.eye(2), -start, "--origin: start at the given point, x axis taken as east")
    travel = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(xy_m, axis=0), axis=1))])
    far = int(np.searchsorted(travel, FIRST_TRAVEL_M))
    if far >= xy_m.shape[0]:
        raise RoninError(f"the trajectory travels under {FIRST_TRAVEL_M:g} m: --origin's heading has nothing to turn")
    dx, dy = xy_m[far] - start
    have = math.atan2(dy, dx)                        # the direction in the trajectory's frame
    want = math.radians(90.0 - heading_deg)          # compass bearing -> angle from east
    a = want - have
    rot = np.array([[math.cos(a), -math.sin(a)], [math.sin(a), math.cos(a)]])
    return Anchor(lat, lon, rot, -(rot @ start), f"--origin: start at the given point, first {FIRST_TRAVEL_M:g} m "
                                                 f"along {heading_deg:g} deg")


def anchor_by_gps(time_s: np.ndarray, xy_m: np.ndarray, gps_t0_s: float, gps, log_t0_s: float) -> Anchor:
    """Fit the trajectory (absolute ``time_s``) to the GPS fixes of ``gps`` (a GroundTruth with
    ``origin_latlon``, times from ``gps_t0_s``) by one rigid 2-D motion."""
    from ronin_cli.core.align import fit_rigid_2d

    if gps.origin_latlon is None:
        raise RoninError("the GPS ground truth does not say where its metres start")
    t = gps.time_s + gps_t0_s
    inside = (t >= time_s[0]) & (t <= time_s[-1])
    if inside.sum() < 2:
        raise RoninError("the recording's GPS fixes do not overlap the trajectory in time")
    at = np.stack([np.interp(t[inside], time_s, xy_m[:, c]) for c in range(2)], axis=1)
    rot, shift = fit_rigid_2d(at, gps.pos_m[inside, :2])
    lat0, lon0 = gps.origin_latlon
    return Anchor(lat0, lon0, rot, shift, f"fitted to the recording's {int(inside.sum())} GPS fixes (rigid 2-D)")


def geo_track(time_s: np.ndarray, xy_m: np.ndarray, anchor: Anchor, step_s: float = 1.0
              ) -> tuple[np.ndarray, np.ndarray]:
    """(times (M,), lat/lon (M, 2)) every ``step_s`` along the trajectory, and its last point."""
    grid = np.arange(time_s[0], time_s[-1], step_s)
    grid = np.append(grid, time_s[-1]) if grid.size == 0 or grid[-1] < time_s[-1] else grid
    xy = np.stack([np.interp(grid, time_s, xy_m[:, c]) for c in range(2)], axis=1)
    east_north = xy @ anchor.rotation.T + anchor.translation_m
    return grid, east_north_to_latlon(east_north, anchor.lat0_deg, anchor.lon0_deg)


def _iso(t: float) -> str:
    return datetime.fromtimestamp(t, tz=timezone.utc).isoformat(timespec="milliseconds").replace("+00:00", "Z")


def write_geojson(path: str, time_s: np.ndarray, latlon: np.ndarray, properties: dict,
                  sigma_en_m: np.ndarray | None = None, corr_en: np.ndarray | None = None) -> None:
    """A FeatureCollection with the walk as one LineString ([lon, lat] pairs, RFC 7946); with
    (M, 2) ``sigma_en_m``, also every ``SIGMA_EVERY`` positions the ``ELLIPSE_SIGMAS``-sigma ellipse
    of the position as a Polygon (tilted by the (M,) east-north correlations ``corr_en`` where
    given, else along east and north), its properties the time, the standard deviations east and
    north (m) and their correlation."""
    from ronin_cli.core.uncertainty import ellipse_axes
    from ronin_cli.io.writers import atomic_output

    props = dict(properties)
    if time_s[0] > UNIX_AFTER_S:
        props["start_time"], props["end_time"] = _iso(float(time_s[0])), _iso(float(time_s[-1]))
    features = [{"type": "Feature", "properties": props,
                 "geometry": {"type": "LineString",
                              "coordinates": [[round(float(lo), 7), round(float(la), 7)] for la, lo in latlon]}}]
    if sigma_en_m is not None:
        keep = np.arange(0, latlon.shape[0], SIGMA_EVERY)
        major, minor, tilt = ellipse_axes(sigma_en_m[keep], None if corr_en is None else corr_en[keep])
        rings = ellipse_rings(latlon[keep], ELLIPSE_SIGMAS * np.stack([major, minor], axis=1), tilt_rad=tilt)
        for k, ring in zip(keep, rings):
            point = {"time_s": round(float(time_s[k]), 3), "sigma_east_m": round(float(sigma_en_m[k, 0]), 3),
                     "sigma_north_m": round(float(sigma_en_m[k, 1]), 3), "ellipse_sigmas": ELLIPSE_SIGMAS}
            if corr_en is not None:
                point["corr_east_north"] = round(float(corr_en[k]), 4)
            features.append({"type": "Feature", "properties": point,
                             "geometry": {"type": "Polygon",
                                          "coordinates": [[[round(float(lo), 8), round(float(la), 8)]
                                                           for la, lo in ring]]}})
    with atomic_output(path) as handle:
        json.dump({"type": "FeatureCollection", "features": features}, handle)
        handle.write("\n")


def ellipse_rings(centre_latlon: np.ndarray, axes_en_m: np.ndarray, vertices: int = 24,
                  tilt_rad: np.ndarray | None = None) -> np.ndarray:
    """(K, vertices + 1, 2) closed lat/lon rings (counter-clockwise, as RFC 7946 asks) of the
    ellipses with semi-axes (K, 2) ``axes_en_m`` (m) about (K, 2) centres (deg), the first axis
    turned from east towards north by (K,) ``tilt_rad`` (None: along east)."""
    angle = np.linspace(0.0, 2.0 * np.pi, vertices + 1)
    angle[-1] = 0.0                          # the ring closes on its first vertex exactly
    out = np.empty((centre_latlon.shape[0], vertices + 1, 2))
    tilt = np.zeros(centre_latlon.shape[0]) if tilt_rad is None else tilt_rad
    for k, ((lat, lon), (a, b)) in enumerate(zip(centre_latlon, axes_en_m)):
        c, s = np.cos(tilt[k]), np.sin(tilt[k])
        u, v = a * np.cos(angle), b * np.sin(angle)
        offsets = np.column_stack([c * u - s * v, s * u + c * v])
        out[k] = east_north_to_latlon(offsets, float(lat), float(lon))
    return out


ELLIPSE_SIGMAS = 2   # the GeoJSON's uncertainty ellipses: 2 sigma (86 % of a 2-D Gaussian)
SIGMA_EVERY = 10   # positions (1 s apart) between the uncertainty points of a GeoJSON


def write_gpx(path: str, time_s: np.ndarray, latlon: np.ndarray, name: str) -> None:
    """A GPX 1.1 track, one point per position (with its UTC time where the log has a UNIX clock)."""
    from ronin_cli.io.writers import atomic_output

    stamped = time_s[0] > UNIX_AFTER_S
    points = "\n".join(f'      <trkpt lat="{la:.7f}" lon="{lo:.7f}">'
                       + (f"<time>{_iso(float(t))}</time>" if stamped else "") + "</trkpt>"
                       for t, (la, lo) in zip(time_s, latlon))
    with atomic_output(path) as handle:
        handle.write('<?xml version="1.0" encoding="UTF-8"?>\n'
                     '<gpx version="1.1" creator="ronin-inertial" xmlns="http://www.topografix.com/GPX/1/1">\n'
                     f"  <trk><name>{escape(name)}</name>\n    <trkseg>\n{points}\n    </trkseg>\n  </trk>\n</gpx>\n")


GPS_FORMATS = ("sensor-logger", "phyphox", "sensorlog", "getsensordata")   # recordings that may carry positions


def check_anchor(log_path: str, log_format: str, origin: str | None) -> None:
    """Before any work: a map output needs ``--origin`` or a recording that may carry GPS."""
    if origin:
        parse_origin(origin)
    elif log_format not in GPS_FORMATS:
        raise _no_anchor(log_path)


def _no_anchor(log_path: str) -> RoninError:
    return RoninError("a map output (GeoJSON, GPX) needs a position on the Earth, and this log has no GPS",
                      path=log_path, hint="Pass --origin LAT,LON[,HEADING_DEG] (the start; HEADING_DEG the compass "
                                          "bearing of the first 5 m), or record with the app's location on")


def anchor_for(log_path: str, log_format: str, time_s: np.ndarray, xy_m: np.ndarray, log_t0_s: float,
               origin: str | None) -> Anchor:
    """The anchor of a trajectory predicted from ``log_path``: ``origin`` (``--origin``) when
    given, else the recording's own GPS; a one-line error saying what is needed otherwise."""
    if origin:
        return anchor_by_origin(xy_m, *parse_origin(origin))
    if log_format in GPS_FORMATS:
        from ronin_cli.io import read_ground_truth

        try:
            gps_t0, gps = read_ground_truth(log_path)
        except RoninError as exc:
            raise RoninError(f"its positions cannot anchor the map output ({exc.detail})", path=log_path,
                             hint="Pass --origin LAT,LON[,HEADING_DEG]") from None
        return anchor_by_gps(time_s, xy_m, gps_t0, gps, log_t0_s)
    raise _no_anchor(log_path)
