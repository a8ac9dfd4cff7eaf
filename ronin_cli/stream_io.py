"""``ronin stream``: ronin CSV lines from stdin or a growing file into ``StreamingPredictor``,
trajectory rows out on stdout as they become final (flushed), in constant memory."""

from __future__ import annotations

import sys
import time
from typing import IO

import numpy as np

from ronin_cli.errors import RoninError
from ronin_cli.io.ronin_csv import CORR_COLUMNS, SIGMA_COLUMNS, TRAJECTORY_COLUMNS, streamed_columns
from ronin_cli.io.table import header_name

BATCH_LINES = 64        # lines parsed per push when they are already there (a file, a pipe burst)
POLL_S = 0.05


def _lines(handle: IO[str], follow: bool, idle_timeout_s: float | None):
    """Complete lines of ``handle``; with ``follow``, waits for more at the end of the file."""
    pending = ""
    idle_since = time.monotonic()
    while True:
        chunk = handle.readline()
        if chunk:
            idle_since = time.monotonic()
            pending += chunk
            if pending.endswith("\n"):
                yield pending
                pending = ""
            continue
        if not follow:
            if pending:
                yield pending
            return
        if idle_timeout_s is not None and time.monotonic() - idle_since > idle_timeout_s:
            return
        time.sleep(POLL_S)


def run_stream(source: str, model: str | None, orientation: str | None, stride: int | None, follow: bool,
               idle_timeout_s: float | None, every_frame: bool, start_xy_m: tuple[float, float],
               out: IO[str] | None = None, direction_span_s: float | None = None,
               release_windows: int | None = None, fixes=None, sigmas: bool = True) -> int:
    """Stream ``source`` (a path, or '-' for stdin); returns the number of rows written. With
    ``fixes`` (``core.fusion.Fixes``) the rows are corrected by the forward filter
    (``core.fusion.StreamingFusion``), in the fixes' frame, with its position sigmas."""
    from ronin_cli.streaming import StreamingPredictor

    out = out or sys.stdout
    # undecodable bytes become U+FFFD, so that the line they are on is named as not a row of numbers
    handle = sys.stdin if source == "-" else open(source, encoding="utf-8", errors="replace")
    if source == "-" and hasattr(handle, "reconfigure"):
        handle.reconfigure(errors="replace")
    try:
        lines = _lines(handle, follow, idle_timeout_s)
        header = next((ln for ln in lines if ln.strip()), None)   # blank lines above the header: skipped
        if header is None:
            raise RoninError("the stream is empty", path=source)
        columns = [header_name(c) for c in header.strip().split(",")]
        used, mode = streamed_columns(columns, orientation, source)
        has_quat = "qw" in used
        index = [columns.index(c) for c in used]
        predictor = StreamingPredictor(model, orientation=mode, stride=stride, start_xy_m=start_xy_m,
                                       direction_span_s=direction_span_s, release_windows=release_windows,
                                       sigmas=sigmas)
        if predictor.info.speed_floor > 0:
            sys.stderr.write(f"note: the model records a speed floor ({predictor.info.speed_floor:g}); a stream "
                             "does not apply it (it needs the steps around each frame)\n")
        fusion = None
        if fixes is not None:
            from ronin_cli.core.fusion import FusionConfig, StreamingFusion

            fusion = StreamingFusion(fixes, FusionConfig(correlation_s=predictor.window / predictor.rate_hz))
        sigmas = predictor.sigmas or fusion is not None
        # a filter's rows carry its sigmas, not the ellipses' tilt
        tilt = CORR_COLUMNS if predictor.sigmas and fusion is None else []
        out.write(",".join(TRAJECTORY_COLUMNS + (SIGMA_COLUMNS + tilt if sigmas else [])) + "\n")
        out.flush()
        rows = 0
        batch: list[list[float]] = []
        number = 1

        announced = [False]

        def announce() -> None:
            if not announced[0] and predictor.orientation_chosen:
                sys.stderr.write(predictor.orientation_note + "\n")
                announced[0] = True

        def flush_batch() -> int:
            if not batch:
                return 0
            values = np.asarray(batch)
            batch.clear()
            q = values[:, 7:11] if has_quat else None
            try:
                result = predictor.push(values[:, 0], values[:, 1:4], values[:, 4:7], q)
            except RoninError as exc:   # say where: the batch ends at the current line
                first = number - values.shape[0] + 1
                where = f"line {number}" if first == number else f"lines {first}-{number}"
                raise RoninError(f"{exc.detail} ({where})", path=source, hint=exc.hint) from None
            written = _write(_fused(fusion, result), out, every_frame)
            announce()
            return written

        def not_a_row(number: int, line: str) -> RoninError:
            return RoninError(f"line {number} is not a row of numbers ({line.strip()[:60]!r})", path=source)

        short = None    # (number, line) of a line with fewer cells than the header: fine only as the last
        for line in lines:
            number += 1
            if not line.strip():
                continue
            if short is not None:
                raise not_a_row(*short)
            fields = line.strip().split(",")
            try:
                batch.append([float(fields[i].strip().strip("\"")) for i in index])
            except (ValueError, IndexError):
                if len(fields) >= len(columns):
                    raise not_a_row(number, line) from None
                short = (number, line)
                continue
            # a line arriving alone (a live stream) is pushed at once; a burst, in batches
            if len(batch) >= BATCH_LINES or (follow or source == "-"):
                rows += flush_batch()
        rows += flush_batch()
        if short is not None:    # a logger stopped mid-write: dropped, as the whole-log reader does
            sys.stderr.write(f"dropped line {short[0]}: cut short ({len(short[1].strip().split(','))} of "
                             f"{len(columns)} cells), as when a logger stops mid-write\n")
        rows += _write(_fused(fusion, predictor.finish()), out, every_frame)
        if fusion is not None:
            rows += _write(_fused(fusion, None), out, every_frame)
            sys.stderr.write(f"fused with {fusion.used} fixes ({fusion.fixes.source}; {fusion.rejected} rejected as "
                             "outliers) by a forward filter: positions in the fixes' frame\n")
        announce()
        return rows
    finally:
        if handle is not sys.stdin:
            handle.close()


def _fused(fusion, result):
    """``result`` (a ``StreamOutput``) through the forward filter (``None``: the stream's end);
    without one, ``result`` itself."""
    from ronin_cli.streaming import StreamOutput

    if fusion is None:
        return result
    if result is None:
        rows = fusion.finish()
    elif not len(result):
        return result
    else:
        rows = fusion.push(result.time_s, result.xy_m, result.v_m_s, result.window_last, result.network_sigma_v_m_s)
    t, xy, v, flags, sigma_v, sigma_xy = rows
    return StreamOutput(t, v, xy, flags, sigma_v, sigma_xy)


def _write(result, out: IO[str], every_frame: bool) -> int:
    if not len(result):
        return 0
    keep = slice(None) if every_frame else result.window_last
    parts = [result.time_s[keep][:, None], result.xy_m[keep], result.v_m_s[keep]]
    if result.sigma_v_m_s is not None and result.sigma_xy_m is not None:
        parts += [result.sigma_v_m_s[keep], result.sigma_xy_m[keep]]
        if result.corr_m is not None:
            parts.append(result.corr_m[keep])
    values = np.concatenate(parts, axis=1)
    out.write("".join(",".join(f"{x:.6f}" for x in row) + "\n" for row in values.tolist()))
    out.flush()
    return int(values.shape[0])
