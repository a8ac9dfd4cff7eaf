"""Absolute position fixes for ``ronin predict --fuse``: the recording's own GPS, a waypoint CSV,
or any ground truth ``read_ground_truth`` reads (GetSensorData POSI lines, an Indoor Location
trace's waypoints, a TUM file...).

A waypoint CSV is ``time_s,x_m,y_m[,sigma_m]``: times on the log's own clock (the numbers in its
time column), positions in metres in any fixed frame (a floor plan's, a survey's), ``sigma_m`` the
standard deviation per axis (default ``DEFAULT_SIGMA_M``). GPS fixes take theirs from the reported
horizontal accuracy (``core.fusion.ACCURACY_TO_SIGMA``), or ``GPS_SIGMA_M`` without one.
"""

from __future__ import annotations

import numpy as np

from ronin_cli.core.fusion import Fixes
from ronin_cli.errors import RoninError

DEFAULT_SIGMA_M = 1.0   # a surveyed waypoint or a ground truth
GPS_SIGMA_M = 5.0       # a GPS fix that does not say how good it is


def read_all_fixes(sources, log_path: str) -> Fixes:
    """The fixes of every one of ``sources`` (``read_fixes`` each, all in one frame) in time order,
    as one ``Fixes``; on the Earth (``origin_latlon``) when every source is GPS."""
    parts = [read_fixes(source, log_path) for source in sources]
    order = np.argsort(np.concatenate([p.time_s for p in parts]), kind="stable")
    origin = parts[0].origin_latlon if all(p.origin_latlon is not None for p in parts) else None
    return Fixes(np.concatenate([p.time_s for p in parts])[order], np.concatenate([p.xy_m for p in parts])[order],
                 np.concatenate([p.sigma_m for p in parts])[order], ", ".join(p.source for p in parts), origin)


def read_fixes(source: str, log_path: str) -> Fixes:
    """The fixes ``source`` names: ``gps`` (the recording ``log_path``'s own location fixes) or a
    file (a waypoint CSV with ``sigma_m``, or any ground truth)."""
    from ronin_cli.io import read_ground_truth

    if source == "gps":
        try:
            t0, gt = read_ground_truth(log_path)
        except RoninError as exc:
            raise RoninError(f"--fuse gps: the recording has no usable location fixes ({exc.detail})",
                             path=log_path, hint="Record with the app's location on, or pass a waypoint CSV") from None
        if gt.origin_latlon is None:
            raise RoninError("--fuse gps: the recording's positions are not GPS fixes", path=log_path)
        sigma = gt.sigma_m if gt.sigma_m is not None else np.full(gt.time_s.shape[0], GPS_SIGMA_M)
        return Fixes(t0 + gt.time_s, gt.pos_m[:, :2], sigma, f"GPS of {log_path}", gt.origin_latlon)
    with_sigma = _waypoint_csv(source)
    if with_sigma is not None:
        return with_sigma
    t0, gt = read_ground_truth(source)
    sigma = gt.sigma_m if gt.sigma_m is not None else np.full(gt.time_s.shape[0], DEFAULT_SIGMA_M)
    return Fixes(t0 + gt.time_s, gt.pos_m[:, :2], sigma, source)


def _waypoint_csv(path: str) -> Fixes | None:
    """A ``time_s,x_m,y_m,sigma_m`` CSV, or None when the file is not one."""
    import pandas as pd

    try:
        with open(path, encoding="utf-8", errors="replace") as handle:
            header = [c.strip() for c in handle.readline().split(",")]
    except OSError:
        return None
    if header[:3] != ["time_s", "x_m", "y_m"] or "sigma_m" not in header:
        return None
    frame = pd.read_csv(path, skipinitialspace=True)
    try:
        values = frame[["time_s", "x_m", "y_m", "sigma_m"]].to_numpy(dtype=np.float64)
    except ValueError:
        raise RoninError("a waypoint is not numbers", path=path, hint="time_s,x_m,y_m,sigma_m: numbers") from None
    if values.shape[0] == 0 or not np.isfinite(values).all():
        raise RoninError("the waypoints are empty or hold an empty, NaN or infinite value", path=path)
    if (values[:, 3] <= 0).any():
        raise RoninError("a waypoint's sigma_m is not positive", path=path)
    order = np.argsort(values[:, 0], kind="stable")
    values = values[order]
    return Fixes(values[:, 0], values[:, 1:3], values[:, 3], path)
