"""The body-heading network on a stream, and its heading joined onto a streamed trajectory.

``ronin predict --chunked`` writes ``heading_rad`` as the whole-log ``ronin predict`` does: the
heading network runs on the trajectory's own frames (the velocity model's clock and the
orientation it used, so an AHRS is never run twice), resampled to the heading model's rate, and
its per-frame heading is interpolated through its unwrapped angle onto the trajectory's times
(``core.resample.interp_angle``). Here that happens block by block in bounded memory:
``StreamingHeading`` takes the velocity predictor's frames (its ``frame_sink``) and returns the
heading frames that became final; ``HeadingJoin`` holds trajectory rows until the heading has
passed their time (at most a heading window, 20 s for the shipped network) and then gives each
its heading.
"""

from __future__ import annotations

import numpy as np

from ronin_cli.choices import Task
from ronin_cli.errors import RoninError
from ronin_cli.streaming import StreamingPredictor, StreamOutput, concat_outputs

# windows of the heading LSTM per model call: as the whole-log heading pass (predict.HEADING_BATCH)
HEADING_BATCH = 8


class StreamingHeading:
    """Per-frame body heading (rad, the world of the orientation it is given) of a stream of
    frames; ``push`` and ``finish`` return ((K,) times s, (K,) heading rad) of the frames final."""

    def __init__(self, model: str, threads: int | None = 1, block_frames: int = 0):
        self.predictor = StreamingPredictor(model, orientation="device", threads=threads, block_frames=block_frames,
                                            batch_windows=HEADING_BATCH, _outputs=Task.HEADING)
        self.info = self.predictor.info

    def push(self, time_s: np.ndarray, vectors: np.ndarray, quat_wxyz: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(K,) times, (K, 6) device-frame gyro + acceleration and (K, 4) orientation of the next frames."""
        return _heading(self.predictor.push(time_s, vectors[:, :3], vectors[:, 3:], quat_wxyz))

    def finish(self) -> tuple[np.ndarray, np.ndarray]:
        p = self.predictor
        out = p.finish()
        n = p.frames
        if 0 < n < p.window:   # shorter than a window: one window of the log's length, as predict does
            if not p.info.dynamic_length:
                raise RoninError(f"the log is shorter than the heading model's window ({p.window} frames)",
                                 path=p.info.path)
            times, features = p.held_frames()
            x = np.ascontiguousarray(features.T[None], dtype=np.float32)
            sin_cos = p.model.session.run([p.info.output_name], {p.info.input_name: x})[0][0].astype(np.float64)
            if not np.isfinite(sin_cos).all():
                raise RoninError("the heading model produced NaN/inf", path=p.info.path)
            return times, np.arctan2(sin_cos[:, 0], sin_cos[:, 1])
        return _heading(out)


def _heading(out: StreamOutput) -> tuple[np.ndarray, np.ndarray]:
    return out.time_s, np.arctan2(out.v_m_s[:, 0], out.v_m_s[:, 1])


class HeadingJoin:
    """Trajectory rows in, the same rows with their heading out, once the heading is known past
    them: each row's heading interpolated linearly through the unwrapped heading (held before the
    first heading frame and after the last, at ``finish``)."""

    def __init__(self) -> None:
        self._t = np.zeros(0)          # heading frames still needed: times s, unwrapped heading rad
        self._u = np.zeros(0)
        self._rows: list[StreamOutput] = []

    def add_heading(self, time_s: np.ndarray, heading_rad: np.ndarray) -> None:
        if time_s.shape[0] == 0:
            return
        if self._u.shape[0]:   # continue the unwrapping from the last frame kept
            unwrapped = np.unwrap(np.concatenate([self._u[-1:], heading_rad]))[1:]
        else:
            unwrapped = np.unwrap(heading_rad)
        self._t = np.concatenate([self._t, time_s])
        self._u = np.concatenate([self._u, unwrapped])

    def add_rows(self, rows: StreamOutput) -> None:
        if len(rows):
            self._rows.append(rows)

    def ready(self, final: bool = False) -> tuple[StreamOutput, np.ndarray] | None:
        """(rows, (K,) heading rad) of the rows whose heading is now known (all of them when
        ``final``), or None."""
        if not self._rows or self._t.shape[0] == 0:
            return None
        rows = self._rows[0] if len(self._rows) == 1 else concat_outputs(self._rows)
        count = rows.time_s.shape[0] if final else int(np.searchsorted(rows.time_s, self._t[-1], side="right"))
        if count == 0:
            self._rows = [rows]
            return None
        done = rows.rows(0, count)
        heading = np.angle(np.exp(1j * np.interp(done.time_s, self._t, self._u)))
        rest = rows.rows(count, len(rows))
        self._rows = [rest] if len(rest) else []
        # keep the heading frames from the one at or before the next row's time on (rows still to
        # come are later than the last one done)
        after = rest.time_s[0] if len(rest) else done.time_s[-1]
        keep = max(int(np.searchsorted(self._t, after, side="right")) - 1, 0)
        self._t, self._u = self._t[keep:], self._u[keep:]
        return done, heading
