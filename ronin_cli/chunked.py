"""``ronin predict --chunked``: a ronin CSV log of any length in constant memory.

The file is read in blocks of rows (pandas' chunked reader), every block pushed through
``StreamingPredictor`` and the trajectory rows it makes final written at once, so neither the log
nor the trajectory is ever held whole: memory stays flat and time grows linearly with the log.
The trajectory is the one ``ronin predict --orientation device`` (or ``ahrs``) writes, the
walking-direction fusion included (``core.direction.StreamingDirection``); ``auto`` judges the
device orientation on the log's first minute (``core.orientation.STREAM_EVIDENCE_S``) rather
than the whole log. The plausibility scan of the
normal path needs the whole log and is not made, beyond finite values and increasing times.
"""

from __future__ import annotations

import io

import numpy as np

from ronin_cli.errors import RoninError
from ronin_cli.io.ronin_csv import CORR_COLUMNS, SIGMA_COLUMNS, TRAJECTORY_COLUMNS, streamed_columns
from ronin_cli.io.table import header_name
from ronin_cli.streaming_heading import HeadingJoin, StreamingHeading

CHUNK_ROWS = 50_000


def predict_csv_chunked(path: str, output: str, model: str | None, orientation: str, stride: int | None = None,
                        threads: int | None = None, start_xy_m: tuple[float, float] = (0.0, 0.0),
                        chunk_rows: int = CHUNK_ROWS, direction_span_s: float | None = None,
                        heading_model: str | None = None) -> dict:
    """Predict the ronin CSV ``path`` into the trajectory CSV ``output`` block by block, with the
    body heading of ``heading_model`` (a path; ``streaming_heading``) as ``heading_rad`` when given;
    returns {"rows_in", "rows_out", "orientation", "orientation_note", "model", "notes"}."""
    import pandas as pd

    from ronin_cli.io.table import cut_short_cells, cut_short_note, require_file
    from ronin_cli.io.writers import atomic_output
    from ronin_cli.streaming import StreamingPredictor

    require_file(path)
    # A logger stopped mid-write leaves a last line with fewer cells than the header: dropped, as
    # the whole-log reader drops it (each block's last row waits for the next block to know).
    cut_short = cut_short_cells(path)
    notes: list[str] = []
    try:
        reader = pd.read_csv(path, chunksize=chunk_rows, skipinitialspace=True, index_col=False)
    except (pd.errors.ParserError, pd.errors.EmptyDataError, UnicodeDecodeError) as exc:
        raise RoninError(f"cannot parse as CSV ({str(exc).splitlines()[0]})", path=path) from None
    rows_in = rows_out = 0
    predictor = None
    heading = None
    join = HeadingJoin() if heading_model else None
    held = None     # the last row read, pushed with the next block (or dropped: cut short)
    with atomic_output(output) as handle:

        def frames(time_s: np.ndarray, vectors: np.ndarray, quat: np.ndarray) -> None:
            assert heading is not None and join is not None
            join.add_heading(*heading.push(time_s, vectors, quat))

        def rows(result) -> int:
            if join is None:
                return _write(handle, result)
            join.add_rows(result)
            return _write_ready(handle, join, final=False)

        def push(values: np.ndarray) -> int:
            nonlocal rows_in
            assert predictor is not None
            rows_in += values.shape[0]
            quat = values[:, 7:11] if has_quat else None
            bad = ~np.isfinite(values)
            if bad.any():
                row, col = (int(v[0]) for v in np.nonzero(bad))
                raise RoninError(f"an empty, NaN or infinite value in column '{used[col]}' at data row "
                                 f"{rows_in - values.shape[0] + row + 1}", path=path,
                                 hint="Remove or repair that row (a logger dropout usually)")
            try:
                return rows(predictor.push(values[:, 0], values[:, 1:4], values[:, 4:7], quat))
            except RoninError as exc:
                raise RoninError(f"{exc.detail} (rows {rows_in - values.shape[0] + 2}-{rows_in + 1})",
                                 path=path, hint=exc.hint) from None

        try:
            for block in reader:
                block.columns = [header_name(c) for c in block.columns]
                if predictor is None:
                    used, mode = streamed_columns(list(block.columns), orientation, path)
                    has_quat = "qw" in used
                    if heading_model:
                        heading = StreamingHeading(heading_model, threads=threads, block_frames=chunk_rows)
                    predictor = StreamingPredictor(model, orientation=mode, stride=stride, threads=threads,
                                                   start_xy_m=start_xy_m, block_frames=chunk_rows,
                                                   direction_span_s=direction_span_s,
                                                   frame_sink=frames if heading_model else None)
                    sigmas = predictor.sigmas
                    handle.write(",".join(TRAJECTORY_COLUMNS + (["heading_rad"] if join else [])
                                          + (SIGMA_COLUMNS + CORR_COLUMNS if sigmas else [])) + "\n")
                    if predictor.info.speed_floor > 0:
                        notes.append(f"the model records a speed floor ({predictor.info.speed_floor:g}); "
                                     "--chunked does not apply it")
                try:
                    values = block[used].to_numpy(dtype=np.float64)
                except ValueError:
                    raise _non_numeric(block[used], rows_in + (0 if held is None else 1), path) from None
                if held is not None:
                    values = np.concatenate([held, values])
                held = values[-1:]
                if values.shape[0] > 1:
                    rows_out += push(values[:-1])
        except (pd.errors.ParserError, UnicodeDecodeError) as exc:
            raise RoninError(f"cannot parse as CSV ({str(exc).splitlines()[0]})", path=path,
                             hint="Expected comma-separated numbers (UTF-8 text)") from None
        if predictor is None or held is None:
            raise RoninError("file has no data rows", path=path)
        if cut_short is not None and rows_in > 0 and not np.isfinite(held).all():
            notes.append(cut_short_note(cut_short))
        else:
            rows_out += push(held)
        tail = predictor.finish()
        if predictor.frames < predictor.window:
            raise RoninError(f"the log is shorter than one model window ({predictor.window} frames)", path=path)
        rows_out += rows(tail)
        if heading is not None and join is not None:
            join.add_heading(*heading.finish())
            rows_out += _write_ready(handle, join, final=True)
    return {"rows_in": rows_in, "rows_out": rows_out, "orientation": predictor.orientation,
            "orientation_note": predictor.orientation_note, "model": predictor.info.path, "notes": notes}


def _non_numeric(block, rows_before: int, path: str) -> RoninError:
    """The error naming a block's first cell that is not a number (``rows_before`` data rows precede it)."""
    import pandas as pd

    text = block.astype(str).apply(lambda column: column.str.strip())
    bad = (text.apply(lambda column: pd.to_numeric(column, errors="coerce")).isna() & block.notna()).to_numpy()
    if not bad.any():
        return RoninError(f"a non-numeric value after data row {rows_before}", path=path)
    row = int(np.nonzero(bad.any(axis=1))[0][0])                   # the first bad row, then its first bad cell
    col = int(np.nonzero(bad[row])[0][0])
    return RoninError(f"non-numeric value {text.iat[row, col]!r} in column '{block.columns[col]}' at data row "
                      f"{rows_before + row + 1}", path=path, hint="Every cell must be a number")


def _write_ready(handle, join: HeadingJoin, final: bool) -> int:
    ready = join.ready(final)
    return 0 if ready is None else _write(handle, *ready)


def _write(handle, result, heading_rad: np.ndarray | None = None) -> int:
    if not len(result):
        return 0
    parts = [result.time_s[:, None], result.xy_m, result.v_m_s]
    if heading_rad is not None:
        parts.append(heading_rad[:, None])
    if result.sigma_v_m_s is not None and result.sigma_xy_m is not None:
        parts += [result.sigma_v_m_s, result.sigma_xy_m]
        if result.corr_m is not None:
            parts.append(result.corr_m)
    values = np.concatenate(parts, axis=1)
    buffer = io.StringIO()
    np.savetxt(buffer, values, fmt="%.6f", delimiter=",")
    handle.write(buffer.getvalue())
    return int(values.shape[0])
