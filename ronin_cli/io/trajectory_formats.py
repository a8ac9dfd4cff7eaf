"""Trajectories and ground truth in the formats other tools write: TUM and EuRoC.

- TUM (``t x y z qx qy qz qw``, space separated, ``#`` comments; what ``ronin predict -o x.tum``
  and evo write): time in seconds, positions in metres.
- EuRoC ground truth (``state_groundtruth_estimate0/data.csv``): ``#timestamp [ns]``,
  ``p_RS_R_x [m]``, ``p_RS_R_y [m]``, ``p_RS_R_z [m]``, ``q_RS_w []``, ...
"""

from __future__ import annotations

import numpy as np
import pandas as pd

from ronin_cli.errors import RoninError
from ronin_cli.imulog import GroundTruth
from ronin_cli.io.validate import check_finite, check_time


def _first_data_line(path: str) -> str:
    with open(path, encoding="utf-8", errors="replace") as handle:
        for line in handle:
            stripped = line.strip()
            if stripped and not stripped.startswith("#"):
                return stripped
    return ""


def looks_like_tum(path: str) -> bool:
    fields = _first_data_line(path).replace(",", " ").split()
    if len(fields) != 8:
        return False
    try:
        [float(f) for f in fields]
    except ValueError:
        return False
    return "," not in _first_data_line(path)


def looks_like_euroc(path: str) -> bool:
    with open(path, encoding="utf-8", errors="replace") as handle:
        header = handle.readline().lower()
    return header.startswith("#") and "p_rs_r_x" in header.replace(" ", "")


def read_tum(path: str) -> tuple[float, GroundTruth]:
    """(absolute t0 s, positions) of a TUM trajectory file."""
    try:
        data = np.loadtxt(path, comments="#", ndmin=2)
    except ValueError as exc:
        raise RoninError(f"cannot read as a TUM trajectory ({str(exc).splitlines()[0].split('; use')[0]})", path=path,
                         hint="TUM: one 't x y z qx qy qz qw' line per pose, space separated") from None
    if data.shape[1] != 8 or data.shape[0] < 2:
        raise RoninError(f"has {data.shape[1]} columns and {data.shape[0]} rows; TUM has 8 columns",
                         path=path)
    check_finite("the trajectory", data, ["t", "x", "y", "z", "qx", "qy", "qz", "qw"], path)
    check_time(data[:, 0], path)
    quat = data[:, [7, 4, 5, 6]]
    return float(data[0, 0]), GroundTruth(time_s=data[:, 0] - data[0, 0], pos_m=data[:, 1:4].copy(),
                                          quat_wxyz=quat / np.linalg.norm(quat, axis=1, keepdims=True))


def read_euroc(path: str) -> tuple[float, GroundTruth]:
    """(absolute t0 s, positions) of an EuRoC ground-truth CSV (nanosecond stamps)."""
    frame = pd.read_csv(path, skipinitialspace=True)
    frame.columns = [str(c).strip().lstrip("#").strip().lower().replace(" ", "") for c in frame.columns]
    need = ["timestamp[ns]", "p_rs_r_x[m]", "p_rs_r_y[m]", "p_rs_r_z[m]"]
    missing = [c for c in need if c not in frame.columns]
    if missing:
        raise RoninError(f"missing EuRoC column(s) {', '.join(missing)}", path=path)
    stamps = frame["timestamp[ns]"].to_numpy(dtype=np.int64)
    pos = frame[need[1:]].to_numpy(dtype=np.float64)
    check_finite("the ground truth", pos, need[1:], path)
    t = (stamps - stamps[0]) * 1e-9
    check_time(t, path)
    return float(stamps[0] * 1e-9), GroundTruth(time_s=t, pos_m=pos)
