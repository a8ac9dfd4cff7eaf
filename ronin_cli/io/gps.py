"""GPS fixes as ground truth: latitude/longitude to local east-north metres, and the apps' files.

``latlon_to_east_north_m`` projects onto the plane tangent to the WGS84 ellipsoid at the first
fix (radii of curvature at its latitude): under a centimetre of error over a few kilometres.
Readers: Sensor Logger ``Location.csv`` (``time`` UNIX ns, ``latitude``, ``longitude``,
``altitude``, ``horizontalAccuracy`` m) and phyphox ``Location.csv`` (``Time (s)``, ``Latitude
(°)``, ``Longitude (°)``, ``Horizontal Accuracy (m)``...). Fixes whose horizontal accuracy is worse
than ``max_accuracy_m`` are dropped.
"""

from __future__ import annotations

import io
import re

import numpy as np
import pandas as pd

from ronin_cli.core.fusion import ACCURACY_TO_SIGMA
from ronin_cli.errors import RoninError
from ronin_cli.imulog import GroundTruth

WGS84_A_M = 6378137.0
WGS84_E2 = 6.69437999014e-3
DEFAULT_MAX_ACCURACY_M = 20.0


def latlon_to_east_north_m(lat_deg: np.ndarray, lon_deg: np.ndarray, lat0_deg: float | None = None,
                           lon0_deg: float | None = None) -> np.ndarray:
    """(N, 2) east, north metres of (N,) fixes around (lat0, lon0) (default: the first fix)."""
    lat = np.radians(np.asarray(lat_deg, dtype=np.float64))
    lon = np.radians(np.asarray(lon_deg, dtype=np.float64))
    lat0 = lat[0] if lat0_deg is None else np.radians(lat0_deg)
    lon0 = lon[0] if lon0_deg is None else np.radians(lon0_deg)
    s = np.sin(lat0)
    meridian = WGS84_A_M * (1 - WGS84_E2) / (1 - WGS84_E2 * s * s) ** 1.5     # north-south radius
    normal = WGS84_A_M / np.sqrt(1 - WGS84_E2 * s * s)                          # east-west radius
    east = (np.angle(np.exp(1j * (lon - lon0)))) * normal * np.cos(lat0)
    north = (lat - lat0) * meridian
    return np.column_stack([east, north])


def _column(frame: pd.DataFrame, *patterns: str) -> str | None:
    for pattern in patterns:
        for c in frame.columns:
            if re.fullmatch(pattern, c.strip().lower()):
                return c
    return None


def read_location_csv(path: str, text: str | None = None,
                      max_accuracy_m: float = DEFAULT_MAX_ACCURACY_M) -> tuple[float, GroundTruth]:
    """(absolute t0 s, ground truth in local east-north metres, its notes saying the accuracy)
    from an app's Location.csv."""
    if text is None:
        with open(path, encoding="utf-8-sig", errors="replace") as handle:
            text = handle.read()
    header = text.splitlines()[0] if text else ""
    sep = "\t" if "\t" in header else (";" if ";" in header else ",")
    try:
        frame = pd.read_csv(io.StringIO(text), sep=sep, decimal="," if sep == ";" else ".", skipinitialspace=True)
    except (pd.errors.ParserError, pd.errors.EmptyDataError) as exc:
        raise RoninError(f"cannot parse as CSV ({str(exc).splitlines()[0]})", path=path,
                         hint="A GPS Location.csv: a header row and one fix per row") from None
    return location_ground_truth(path, frame, max_accuracy_m)


def location_ground_truth(path: str, frame: pd.DataFrame,
                          max_accuracy_m: float = DEFAULT_MAX_ACCURACY_M) -> tuple[float, GroundTruth]:
    """(absolute t0 s, ground truth) from a table of GPS fixes: a time column (``time`` in UNIX
    ns as Sensor Logger writes it, or seconds), latitude, longitude (deg) and, when present, the
    horizontal accuracy (m); ``path`` names it in errors."""
    frame = frame.copy()
    frame.columns = [str(c).strip() for c in frame.columns]
    lat = _column(frame, r"latitude.*", r"lat")
    lon = _column(frame, r"longitude.*", r"lon", r"lng")
    time_ns = _column(frame, r"time")
    time_s = _column(frame, r"time \(s\)", r"t")
    accuracy = _column(frame, r"horizontalaccuracy", r"horizontal accuracy.*", r"accuracy.*")
    if lat is None or lon is None or (time_ns is None and time_s is None):
        raise RoninError(f"expected time, latitude and longitude columns, found {', '.join(frame.columns)}",
                         path=path)
    values = frame.apply(pd.to_numeric, errors="coerce")
    if time_ns is not None and values[time_ns].median() > 1e15:
        t = values[time_ns].to_numpy(dtype=np.float64) * 1e-9     # Sensor Logger: UNIX ns
    else:
        t = values[time_s or time_ns].to_numpy(dtype=np.float64)
    acc = values[accuracy].to_numpy(dtype=np.float64) if accuracy is not None else None
    return fixes_to_ground_truth(path, t, values[lat].to_numpy(dtype=np.float64),
                                 values[lon].to_numpy(dtype=np.float64), acc, max_accuracy_m)


def fixes_to_ground_truth(path: str, t: np.ndarray, lat_deg: np.ndarray, lon_deg: np.ndarray,
                          accuracy_m: np.ndarray | None, max_accuracy_m: float) -> tuple[float, GroundTruth]:
    """(t0 s, ground truth in east-north metres around the first fix) from (N,) fix times (s),
    latitudes and longitudes (deg) and horizontal accuracies (m, or None): fixes with a missing
    value or an accuracy worse than ``max_accuracy_m`` are dropped, repeated times kept once."""
    keep = np.isfinite(t) & np.isfinite(lat_deg) & np.isfinite(lon_deg)
    notes = []
    if accuracy_m is not None:
        acc = accuracy_m
        good = keep & (acc >= 0) & (acc <= max_accuracy_m)
        dropped = int(keep.sum() - good.sum())
        if dropped:
            notes.append(f"GPS: dropped {dropped} fix(es) with horizontal accuracy worse than {max_accuracy_m:g} m")
        if good.sum():
            notes.append(f"GPS horizontal accuracy of the fixes used: median {np.median(acc[good]):.1f} m, "
                         f"worst {acc[good].max():.1f} m")
        keep = good
    if keep.sum() < 2:
        raise RoninError(f"has {int(keep.sum())} usable GPS fix(es)", path=path,
                         hint="Record outdoors for longer, or raise --gps-max-accuracy")
    order = np.argsort(t[keep], kind="stable")
    t, la, lo = t[keep][order], lat_deg[keep][order], lon_deg[keep][order]
    acc_kept = accuracy_m[keep][order] if accuracy_m is not None else None
    unique = np.concatenate([[True], np.diff(t) > 0])
    t, la, lo = t[unique], la[unique], lo[unique]
    sigma = None if acc_kept is None else acc_kept[unique] * ACCURACY_TO_SIGMA
    en = latlon_to_east_north_m(la, lo)
    pos = np.column_stack([en, np.zeros(en.shape[0])])
    notes.append(f"GPS: {t.shape[0]} fixes, east-north metres around {la[0]:.6f}, {lo[0]:.6f}")
    return float(t[0]), GroundTruth(time_s=t - t[0], pos_m=pos, notes=tuple(notes),
                                    origin_latlon=(float(la[0]), float(lo[0])), sigma_m=sigma)
