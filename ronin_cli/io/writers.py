"""Writers: trajectory CSV, TUM trajectory, JSON. Every file is written atomically."""

from __future__ import annotations

import contextlib
import io
import json
import os
import sys
import tempfile
from typing import Iterator

import numpy as np
from scipy.spatial.transform import Rotation

from ronin_cli.errors import RoninError
from ronin_cli.io.ronin_csv import TRAJECTORY_COLUMNS


@contextlib.contextmanager
def atomic_output(path: str, mode: str = "w") -> Iterator[io.TextIOBase]:
    """Open ``path`` for writing through a temp file renamed into place on success.

    ``-`` writes to stdout. On any exception the temp file is removed, so no half file is left.
    """
    if path == "-":
        yield sys.stdout
        sys.stdout.flush()
        return
    folder = os.path.dirname(os.path.abspath(path))
    if not os.path.isdir(folder):
        raise RoninError("output folder does not exist", path=folder, hint="Create it first")
    fd, tmp = tempfile.mkstemp(prefix=".ronin-", suffix=".tmp", dir=folder)
    try:
        with os.fdopen(fd, mode, encoding=None if "b" in mode else "utf-8", newline="") as handle:
            yield handle
        os.replace(tmp, path)
    except BaseException:
        with contextlib.suppress(OSError):
            os.unlink(tmp)
        raise


def _format_table(columns: list[str], values: np.ndarray, fmt: str) -> str:
    buffer = io.StringIO()
    np.savetxt(buffer, values, fmt=fmt, delimiter=",", header=",".join(columns), comments="")
    return buffer.getvalue()


def write_trajectory_csv(path: str, time_s: np.ndarray, xy_m: np.ndarray, v_m_s: np.ndarray,
                         heading_rad: np.ndarray | None = None) -> None:
    """``time_s,x_m,y_m,vx_m_s,vy_m_s[,heading_rad]``, one row per frame."""
    columns = list(TRAJECTORY_COLUMNS)
    parts = [time_s[:, None], xy_m, v_m_s]
    if heading_rad is not None:
        columns.append("heading_rad")
        parts.append(heading_rad[:, None])
    values = np.concatenate(parts, axis=1)
    text = _format_table(columns, values, "%.6f")
    with atomic_output(path) as handle:
        handle.write(text)


def write_tum(path: str, time_s: np.ndarray, xy_m: np.ndarray,
              heading_rad: np.ndarray | None = None) -> None:
    """TUM trajectory ``t x y z qx qy qz qw`` (z = 0; orientation = heading about z, or identity)."""
    n = time_s.shape[0]
    yaw = heading_rad if heading_rad is not None else np.zeros(n)
    quat_xyzw = Rotation.from_euler("z", np.asarray(yaw)[:, None]).as_quat()
    values = np.concatenate([time_s[:, None], xy_m, np.zeros((n, 1)), quat_xyzw], axis=1)
    buffer = io.StringIO()
    np.savetxt(buffer, values, fmt="%.6f", delimiter=" ")
    with atomic_output(path) as handle:
        handle.write(buffer.getvalue())


def write_json(path: str, payload: dict) -> None:
    with atomic_output(path) as handle:
        json.dump(payload, handle, indent=2, allow_nan=True)
        handle.write("\n")
