"""Writers: trajectory CSV, TUM trajectory, JSON. Every file is written atomically."""

from __future__ import annotations

import contextlib
import io
import json
import os
import sys
import tempfile
from collections.abc import Iterator
from typing import IO, Any

import numpy as np
from scipy.spatial.transform import Rotation

from ronin_cli.errors import RoninError
from ronin_cli.io.ronin_csv import CORR_COLUMNS, SIGMA_COLUMNS, TRAJECTORY_COLUMNS


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


def check_output_path(path: str, inputs: tuple[str, ...] = ()) -> None:
    """Raise before any work when ``path`` cannot be written or would destroy an input.

    Refused: an output that resolves (through links) to an input file or to a data file inside an
    input folder, a folder, a file in a missing or unwritable folder. ``-`` and non-regular
    files (``/dev/null``, a pipe) are fine: they are written directly.
    """
    if path == "-":
        return
    real = os.path.realpath(path)
    if os.path.isdir(real):
        raise RoninError("the output is a folder", path=path, hint="Name a file to write")
    for given in inputs:
        if not given or given == "-":
            continue
        source = os.path.realpath(given)
        if real == source:
            raise RoninError("the output would overwrite an input", path=path,
                             hint="Write the output to another file")
        if os.path.isdir(source) and os.path.dirname(real) == source and os.path.exists(real) and \
                os.path.basename(real).lower().endswith((".csv", ".hdf5", ".json", ".txt", ".zip")):
            raise RoninError("the output would overwrite a file of the input folder", path=path,
                             hint="Write the output outside the recording's folder")
    if os.path.exists(real) and not os.path.isfile(real):
        return  # a device or pipe: written in place
    folder = os.path.dirname(real)
    if not os.path.isdir(folder):
        raise RoninError("output folder does not exist", path=os.path.dirname(os.path.abspath(path)),
                         hint="Create it first")
    if not os.access(folder, os.W_OK):
        raise RoninError("output folder is not writable", path=folder)


@contextlib.contextmanager
def atomic_output(path: str, mode: str = "w") -> Iterator[IO[Any]]:
    """Open ``path`` for writing through a temp file renamed into place on success.

    ``-`` writes to stdout; a device or pipe (``/dev/null``) is written directly, never replaced
    by a regular file. A symlink is written through (its target is replaced, the link stays). The
    file gets the mode an ordinary open would give it (the umask's, or the replaced file's own).
    On any exception (Ctrl-C included) the temp file is removed, so no half file is left.
    """
    if path == "-":
        yield sys.stdout
        sys.stdout.flush()
        return
    real = os.path.realpath(path)
    if os.path.exists(real) and not os.path.isfile(real):
        with open(real, mode, encoding=None if "b" in mode else "utf-8", newline=None if "b" in mode else "") as handle:
            yield handle
        return
    folder = os.path.dirname(real)
    if not os.path.isdir(folder):
        raise RoninError("output folder does not exist", path=os.path.dirname(os.path.abspath(path)),
                         hint="Create it first")
    file_mode = (os.stat(real).st_mode & 0o7777) if os.path.exists(real) else (0o666 & ~_umask())
    try:
        fd, tmp = tempfile.mkstemp(prefix=".ronin-", suffix=".tmp", dir=folder)
    except OSError as exc:
        raise RoninError(f"cannot write in the output folder ({exc.strerror})", path=folder) from None
    text = "b" not in mode
    try:
        with os.fdopen(fd, mode, encoding="utf-8" if text else None, newline="" if text else None) as handle:
            yield handle
        os.chmod(tmp, file_mode)
        os.replace(tmp, real)
    except OSError as exc:   # a full disk, a read-only target: the user's problem, said in one line
        with contextlib.suppress(OSError):
            os.unlink(tmp)
        raise RoninError(f"cannot write the output ({exc.strerror})", path=path) from None
    except BaseException:
        with contextlib.suppress(OSError):
            os.unlink(tmp)
        raise


def _format_table(columns: list[str], values: np.ndarray, fmt: str) -> str:
    buffer = io.StringIO()
    np.savetxt(buffer, values, fmt=fmt, delimiter=",", header=",".join(columns), comments="")
    return buffer.getvalue()


def write_trajectory_csv(path: str, time_s: np.ndarray, xy_m: np.ndarray, v_m_s: np.ndarray,
                         heading_rad: np.ndarray | None = None, sigma_v_m_s: np.ndarray | None = None,
                         sigma_xy_m: np.ndarray | None = None, corr_v: np.ndarray | None = None,
                         corr_xy: np.ndarray | None = None) -> None:
    """``time_s,x_m,y_m,vx_m_s,vy_m_s[,heading_rad][,sigma_vx_m_s,sigma_vy_m_s,sigma_x_m,sigma_y_m]
    [,corr_vx_vy,corr_x_y]``, one row per frame (the sigmas where the model has a covariance output;
    the (N,) correlations of the velocity's and the position's x and y errors where known)."""
    columns = list(TRAJECTORY_COLUMNS)
    parts = [time_s[:, None], xy_m, v_m_s]
    if heading_rad is not None:
        columns.append("heading_rad")
        parts.append(heading_rad[:, None])
    if sigma_v_m_s is not None and sigma_xy_m is not None:
        columns += list(SIGMA_COLUMNS)
        parts += [sigma_v_m_s, sigma_xy_m]
        if corr_v is not None and corr_xy is not None:
            columns += list(CORR_COLUMNS)
            parts += [corr_v[:, None], corr_xy[:, None]]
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


def _no_nan(value):
    """JSON has no NaN or infinity: they become null."""
    if isinstance(value, float):
        return value if np.isfinite(value) else None
    if isinstance(value, dict):
        return {k: _no_nan(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_no_nan(v) for v in value]
    if isinstance(value, np.generic):
        return _no_nan(value.item())
    return value


def write_json(path: str, payload: dict) -> None:
    """Strict JSON (NaN and infinities written as null)."""
    with atomic_output(path) as handle:
        json.dump(_no_nan(payload), handle, indent=2, allow_nan=False)
        handle.write("\n")
