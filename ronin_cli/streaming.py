"""``StreamingPredictor``: the trajectory of a live IMU stream, in constant memory.

Samples arrive one at a time or in chunks (absolute time s, device-frame gyro rad/s and
acceleration m/s^2 with gravity, and the phone's orientation quaternion when it has one). The
stream is resampled onto the model's clock as it comes (linear for vectors, Slerp for the
orientation: the interpolation ``ronin predict`` applies to a whole log), rotated into the world
frame (the log's own orientation, or an incremental AHRS fed one frame at a time), and every
``stride`` frames the newest window runs through the model. Positions are emitted as soon as
they are final: a window-mean model's velocity at a frame depends on the two window centres
around it, so a frame is emitted once the window centred after it has run (a latency of half
a window); a per-frame model's frames once the window that ends with them has run.

fed a whole log, the stream gives the trajectory ``ronin predict`` gives on that log (same
resampling, features, windows, interpolation and trapezoidal integration), up to float
rounding. Memory: the last 2 windows of frames, whatever the stream's length.
"""

from __future__ import annotations

from collections import deque
from dataclasses import dataclass

import numpy as np

from ronin_cli.choices import Frame, OutputTiming, Task
from ronin_cli.core.frame import (
    HEADING_FRAMES,
    heading_terms,
    rotate_about_z,
    rotate_windows_about_z,
    world_frame_features,
    yaw_of_sums,
)
from ronin_cli.errors import RoninError
from ronin_cli.imulog import GRAVITY_M_S2


@dataclass(frozen=True)
class StreamOutput:
    """Final values of some frames, (K,) / (K, 2): absolute ``time_s``, world-frame velocity
    ``v_m_s`` and position ``xy_m`` (from the stream's start position); ``window_last`` (K,) marks
    the newest frame each model window made final (one per window: the stream's "every stride
    frames" output)."""

    time_s: np.ndarray
    v_m_s: np.ndarray
    xy_m: np.ndarray
    window_last: np.ndarray

    def __len__(self) -> int:
        return int(self.time_s.shape[0])


class _Ring:
    """The last ``capacity`` rows of a growing (N, C) array, in order, without reallocating."""

    def __init__(self, capacity: int, columns: int, dtype=np.float64):
        self.capacity = capacity
        self.data = np.empty((2 * capacity, columns), dtype=dtype)
        self.length = 0          # rows held (at most capacity after a compaction)
        self.total = 0           # rows ever appended

    def extend(self, rows: np.ndarray) -> None:
        for begin in range(0, rows.shape[0], self.capacity):
            part = rows[begin:begin + self.capacity]
            if self.length + part.shape[0] > self.data.shape[0]:
                keep = min(self.length, self.capacity)
                self.data[:keep] = self.data[self.length - keep:self.length]
                self.length = keep
            self.data[self.length:self.length + part.shape[0]] = part
            self.length += part.shape[0]
            self.total += part.shape[0]

    def rows(self, first: int, count: int) -> np.ndarray:
        """Rows ``first .. first + count`` by absolute index (they must still be held)."""
        offset = first - (self.total - self.length)
        if offset < 0 or offset + count > self.length:
            raise IndexError("rows no longer held")
        return self.data[offset:offset + count]


class _Ahrs:
    """The runtime's AHRS (``core.orientation.estimate_orientation``), one frame at a time."""

    def __init__(self, rate_hz: float):
        from ronin_cli.core.orientation import ahrs_filter

        self.ahrs = ahrs_filter(rate_hz)

    def update(self, gyro_rad_s: np.ndarray, acc_m_s2: np.ndarray) -> np.ndarray:
        out = np.empty((gyro_rad_s.shape[0], 4))
        gyro = np.ascontiguousarray(np.degrees(gyro_rad_s))
        acc = np.ascontiguousarray(acc_m_s2 / GRAVITY_M_S2)
        for i in range(gyro.shape[0]):  # sequential by nature: one library call per frame
            self.ahrs.update_no_magnetometer(gyro[i], acc[i])
            out[i] = self.ahrs.get_quaternion()
        return out / np.linalg.norm(out, axis=1, keepdims=True)


class StreamingPredictor:
    """Velocity and position of a stream of IMU samples (see the module docstring).

    ``model``: a shipped name or ONNX path (a velocity model); ``orientation``: ``device`` (the
    samples carry ``quat_wxyz``) or ``ahrs`` (estimated incrementally); ``stride``: frames between
    windows (the model's default); ``threads``: onnxruntime threads (1: a phone's core);
    ``block_frames``: frames taken in at once before the ready windows run as one batch (0: one
    stride at a time, the lowest latency; a file read in blocks uses its block size: memory is
    then that many frames, still independent of the stream's length).
    """

    def __init__(self, model: str | None = None, orientation: str = "device", stride: int | None = None,
                 threads: int | None = 1, start_xy_m: tuple[float, float] = (0.0, 0.0), block_frames: int = 0):
        from ronin_cli.inference.model import load_model
        from ronin_cli.shipped import DEFAULT_MODEL, resolve_model

        if orientation not in ("device", "ahrs"):
            raise RoninError(f"a stream's orientation is 'device' or 'ahrs', not {orientation!r}",
                             hint="'auto' needs the whole log; choose one")
        self.model = load_model(resolve_model(model or DEFAULT_MODEL), threads=threads)
        info = self.model.info
        if info.task != Task.VELOCITY:
            raise RoninError(f"streaming takes a velocity model, not task '{info.task}'", path=info.path)
        self.info = info
        self.rate_hz = info.sample_rate_hz
        self.window = info.window
        self.stride = int(stride or info.stride)
        if not 1 <= self.stride <= self.window:
            raise RoninError(f"stride must be between 1 and the model's window ({self.window})", path=info.path)
        self.orientation = orientation
        self._ahrs = _Ahrs(self.rate_hz) if orientation == "ahrs" else None
        self.block = max(self.stride, int(block_frames))
        capacity = 2 * self.window + self.block
        self._features = _Ring(capacity, 6, np.float32)
        self._phasors = _Ring(capacity, 3, np.complex128)
        self._times = _Ring(capacity, 1)
        self._last_raw: tuple | None = None      # (t, gyro, acc, quat) of the newest raw sample
        self._pending: list[tuple[np.ndarray, np.ndarray, np.ndarray]] = []   # frames not yet rotated
        self._buffer: list[tuple] = []           # raw samples not yet resampled
        self._buffer_last_t = -np.inf
        self._buffer_first_t: float | None = None
        self._pending_frames = 0
        self._t_first: float | None = None
        self._next_grid = 0                      # index of the next uniform frame to produce
        self._next_window = 0                    # start frame of the next window to run
        # integration state: frames emitted so far, the last emitted frame's time and velocity
        self._emitted = 0
        self._last_t: float | None = None
        self._last_v = np.zeros(2)
        self._xy = np.asarray(start_xy_m, dtype=np.float64)
        self._centres: list[tuple[float, np.ndarray]] = []   # window-mean: the last window centre
        # compute time of the latest windows, s (bounded: constant memory however long the stream)
        self.window_latency_s: deque[float] = deque(maxlen=4096)

    @property
    def frames(self) -> int:
        """Frames on the model's clock so far (resampled and rotated)."""
        return self._features.total

    # --- input --------------------------------------------------------------------------------
    def push(self, time_s, gyro_rad_s, acc_m_s2, quat_wxyz=None) -> StreamOutput:
        """Add samples ((K,) s and (K, 3) / (K, 4) arrays, or one sample's scalars / (3,) / (4,));
        returns the frames that became final."""
        t = np.atleast_1d(np.asarray(time_s, dtype=np.float64))
        gyro = np.atleast_2d(np.asarray(gyro_rad_s, dtype=np.float64))
        acc = np.atleast_2d(np.asarray(acc_m_s2, dtype=np.float64))
        quat = None if quat_wxyz is None else np.atleast_2d(np.asarray(quat_wxyz, dtype=np.float64))
        if self.orientation == "device" and quat is None:
            raise RoninError("orientation 'device' needs quat_wxyz with every sample",
                             hint="Use orientation 'ahrs' for a stream without one")
        if not (gyro.shape == acc.shape == (t.shape[0], 3)) or (quat is not None and quat.shape != (t.shape[0], 4)):
            raise RoninError("samples must be (K,) times with (K, 3) gyro and acceleration [and (K, 4) quaternions]")
        if not (np.isfinite(t).all() and np.isfinite(gyro).all() and np.isfinite(acc).all()):
            raise RoninError("a sample is NaN or infinite")
        last_t = self._buffer_last_t
        if t[0] <= last_t or (t.shape[0] > 1 and np.any(np.diff(t) <= 0)):
            raise RoninError("sample times must increase strictly")
        self._buffer_last_t = float(t[-1])
        if self._buffer_first_t is None:
            self._buffer_first_t = float(t[0])
        # Samples wait in a buffer until the next window can run: the resampling, rotation and
        # model call then happen once per window, not once per sample.
        self._buffer.append((t, gyro, acc, quat))
        first = self._t_first if self._t_first is not None else self._buffer_first_t
        due = first + (self._next_window + self.window - 1) / self.rate_hz
        if t[-1] < due:
            return _EMPTY
        return self._drain()

    def _drain(self) -> StreamOutput:
        """Resample the buffered samples, add their frames and run the windows they complete."""
        if not self._buffer:
            return _EMPTY
        t, gyro, acc = (np.concatenate([b[i] for b in self._buffer]) for i in range(3))
        quat = None if self._buffer[0][3] is None else np.concatenate([b[3] for b in self._buffer])
        self._buffer.clear()
        frames = self._resample(t, gyro, acc, quat)
        if frames is None:
            return _EMPTY
        outputs = []
        for begin in range(0, frames[0].shape[0], self.block):  # windows run as their frames arrive
            self._add_frames(*(a[begin:begin + self.block] for a in frames))
            outputs.append(self._run_ready_windows())
        return _concat(outputs)

    def _resample(self, t, gyro, acc, quat):
        """Uniform frames (times, gyro, acc, quats) between the previous raw sample and these."""
        if self._t_first is None:
            self._t_first = float(t[0])
        if self._last_raw is not None:
            lt, lg, la, lq = self._last_raw
            t_all = np.concatenate([[lt], t])
            g_all = np.concatenate([lg[None], gyro])
            a_all = np.concatenate([la[None], acc])
            q_all = None if quat is None else np.concatenate([lq[None], quat])
        else:
            t_all, g_all, a_all, q_all = t, gyro, acc, quat
        self._last_raw = (float(t[-1]), gyro[-1].copy(), acc[-1].copy(), None if quat is None else quat[-1].copy())
        last = int(np.floor((t_all[-1] - self._t_first) * self.rate_hz + 1e-9))
        if last < self._next_grid:
            return None
        grid = self._t_first + np.arange(self._next_grid, last + 1) / self.rate_hz
        self._next_grid = last + 1
        g = np.stack([np.interp(grid, t_all, g_all[:, c]) for c in range(3)], axis=1)
        a = np.stack([np.interp(grid, t_all, a_all[:, c]) for c in range(3)], axis=1)
        if self._ahrs is not None:
            q = self._ahrs.update(g, a)
        else:
            assert q_all is not None
            q = np.repeat(q_all, grid.shape[0], axis=0) if t_all.shape[0] == 1 else slerp_keyframes(grid, t_all, q_all)
        return grid, g, a, q

    def _add_frames(self, grid, gyro, acc, quat) -> None:
        # raw frames are kept until a window needs them: the rotation then runs once per block,
        # not once per sample (scipy's per-call cost dominates single samples)
        self._pending.append((gyro, acc, quat))
        self._pending_frames += grid.shape[0]
        self._times.extend(grid[:, None])
        if self._features.total + self._pending_frames >= self._next_window + self.window:
            self._featurize()

    def _featurize(self) -> None:
        if not self._pending:
            return
        gyro, acc, quat = (np.concatenate(parts) for parts in zip(*self._pending))
        self._pending.clear()
        self._pending_frames = 0
        if self.info.frame == Frame.DEVICE:
            features = np.concatenate([gyro, acc], axis=1).astype(np.float32)
        elif gyro.shape[0] <= SMALL_BLOCK:
            # the rotation of core.frame.world_frame_features, written out for a few frames
            features = np.concatenate([_rotate(quat, gyro), _rotate(quat, acc)], axis=1).astype(np.float32)
        else:
            features = world_frame_features(gyro, acc, quat)
        self._features.extend(features)
        self._phasors.extend(heading_terms(quat))

    # --- windows ----------------------------------------------------------------------------
    def _windows(self, starts: list[int]) -> tuple[np.ndarray, np.ndarray | None]:
        """(B, 6, W) model inputs of the windows at ``starts`` and their (B,) headings (or None)."""
        x = np.stack([self._features.rows(s, self.window).T for s in starts]).astype(np.float32)
        if self.info.frame not in HEADING_FRAMES:
            return x, None
        sums = np.stack([self._phasors.rows(s, self.window).sum(axis=0) for s in starts])
        yaw = yaw_of_sums(sums, np.full(len(starts), self.window), self.info.frame)
        return rotate_windows_about_z(x, -yaw), yaw

    def _run(self, starts: list[int]) -> np.ndarray:
        """Model outputs of the windows at ``starts``, one batched call, in the world frame."""
        import time as clock

        from ronin_cli.inference.runner import _run

        tick = clock.perf_counter()
        x, yaw = self._windows(starts)
        out = _run(self.model, np.ascontiguousarray(x)).astype(np.float64)
        if yaw is not None:
            out = rotate_about_z(out, yaw if out.ndim == 2 else yaw[:, None])
        per_window = (clock.perf_counter() - tick) / len(starts)
        self.window_latency_s.extend([per_window] * len(starts))
        if not np.isfinite(out).all():
            raise RoninError("the model produced NaN/inf", path=self.info.path)
        return out

    def _run_ready_windows(self) -> StreamOutput:
        starts = []
        while self._next_window + self.window <= self._features.total:
            starts.append(self._next_window)
            self._next_window += self.stride
        outputs = []
        for begin in range(0, len(starts), 256):
            batch = starts[begin:begin + 256]
            for start, out in zip(batch, self._run(batch)):
                outputs.append(self._place(start, out))
        return _concat(outputs)

    def _place(self, start: int, out: np.ndarray) -> StreamOutput:
        """The frames a new window's output makes final."""
        w = self.window
        if self.info.output_timing == OutputTiming.WINDOW_MEAN:
            t_first, t_last = self._times.rows(start, 1)[0, 0], self._times.rows(start + w - 1, 1)[0, 0]
            centre = 0.5 * (t_first + t_last)
            self._centres = self._centres[-1:] + [(centre, out)]
            end = self._frames_up_to(centre)
            return self._emit_interp(end)
        # per-frame: the first window gives all its frames, every later one its last stride
        if start == 0:
            return self._emit(np.arange(0, w), out)
        first = w + (start // self.stride - 1) * self.stride
        return self._emit(np.arange(first, first + self.stride), out[w - self.stride:])

    def _frames_up_to(self, t: float) -> int:
        """One past the last frame whose time is at most ``t``."""
        assert self._t_first is not None
        return min(int(np.floor((t - self._t_first) * self.rate_hz + 1e-9)) + 1, self._features.total)

    def _emit_interp(self, end: int) -> StreamOutput:
        if end <= self._emitted:
            return _concat([])
        index = np.arange(self._emitted, end)
        times = self._times.rows(self._emitted, end - self._emitted)[:, 0]
        centres = np.array([c for c, _ in self._centres])
        values = np.stack([o for _, o in self._centres])
        v = np.stack([np.interp(times, centres, values[:, c]) for c in range(2)], axis=1)
        return self._integrate(index, times, v)

    def _emit(self, index: np.ndarray, v: np.ndarray) -> StreamOutput:
        times = self._times.rows(int(index[0]), index.shape[0])[:, 0]
        return self._integrate(index, times, v)

    def _integrate(self, index: np.ndarray, times: np.ndarray, v: np.ndarray) -> StreamOutput:
        if self._last_t is None:
            t_prev, v_prev, xy0 = np.concatenate([[times[0]], times[:-1]]), np.vstack([v[:1], v[:-1]]), self._xy
        else:
            t_prev = np.concatenate([[self._last_t], times[:-1]])
            v_prev = np.vstack([self._last_v[None], v[:-1]])
            xy0 = self._xy
        steps = 0.5 * (v + v_prev) * (times - t_prev)[:, None]
        xy = xy0[None, :] + np.cumsum(steps, axis=0)
        self._xy = xy[-1].copy()
        self._last_t, self._last_v = float(times[-1]), v[-1].copy()
        self._emitted = int(index[-1]) + 1
        last = np.zeros(times.shape[0], dtype=bool)
        last[-1] = True
        return StreamOutput(times.copy(), v.copy(), xy, last)

    def finish(self) -> StreamOutput:
        """The stream has ended: emit the frames still waiting (held velocity after the last
        window centre; a per-frame model's tail from a window flush with the end)."""
        drained = self._drain()
        self._featurize()
        n = self._features.total
        if n < self.window or self._emitted >= n:
            return drained
            return _concat([])
        if self.info.output_timing == OutputTiming.WINDOW_MEAN:
            return _concat([drained, self._emit_interp(n)])
        out = self._run([n - self.window])[0]
        index = np.arange(self._emitted, n)
        return _concat([drained, self._emit(index, out[self.window - (n - self._emitted):])])


def slerp_keyframes(t_new: np.ndarray, t: np.ndarray, quat_wxyz: np.ndarray) -> np.ndarray:
    """(K, 4) spherical linear interpolation of (N, 4) keyframe quaternions at (K,) times inside
    [t[0], t[-1]]: the interpolation ``core.resample.slerp_quats_wxyz`` (scipy's Slerp) computes,
    in plain numpy (scipy's per-call cost dominates when samples come one at a time)."""
    i = np.clip(np.searchsorted(t, t_new, side="right") - 1, 0, t.shape[0] - 2)
    frac = ((t_new - t[i]) / (t[i + 1] - t[i]))[:, None]
    a, b = quat_wxyz[i], quat_wxyz[i + 1]
    # relative rotation a^-1 b, as scipy's Slerp: the geodesic from a to b
    aw, av, bw, bv = a[:, :1], a[:, 1:], b[:, :1], b[:, 1:]
    rw = aw * bw + np.sum(av * bv, axis=1, keepdims=True)
    rv = aw * bv - bw * av - _cross(av, bv)
    flip = rw < 0
    rw, rv = np.where(flip, -rw, rw), np.where(flip, -rv, rv)
    norm = np.linalg.norm(rv, axis=1, keepdims=True)
    half = np.arctan2(norm, rw)                       # half the rotation angle
    axis = np.divide(rv, norm, out=np.zeros_like(rv), where=norm > 0)
    sw, sv = np.cos(frac * half), np.sin(frac * half) * axis
    # a * (sw, sv)
    out = np.concatenate([aw * sw - np.sum(av * sv, axis=1, keepdims=True),
                          aw * sv + sw * av + _cross(av, sv)], axis=1)
    return out / np.linalg.norm(out, axis=1, keepdims=True)


SMALL_BLOCK = 64   # up to this many frames, the numpy rotation beats scipy's per-call cost


def _rotate(quat_wxyz: np.ndarray, v: np.ndarray) -> np.ndarray:
    """(K, 3) vectors rotated by (K, 4) unit quaternions (device -> world):
    v + 2 w (u x v) + 2 u x (u x v), u the vector part."""
    w, u = quat_wxyz[:, :1], quat_wxyz[:, 1:]
    t = 2.0 * _cross(u, v)
    return v + w * t + _cross(u, t)


def _cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """(K, 3) cross products, written out (np.cross's axis handling dominates a few rows)."""
    ax, ay, az = a[:, 0], a[:, 1], a[:, 2]
    bx, by, bz = b[:, 0], b[:, 1], b[:, 2]
    return np.stack([ay * bz - az * by, az * bx - ax * bz, ax * by - ay * bx], axis=1)


_EMPTY = StreamOutput(np.empty(0), np.empty((0, 2)), np.empty((0, 2)), np.empty(0, dtype=bool))


def _concat(parts: list[StreamOutput]) -> StreamOutput:
    parts = [p for p in parts if len(p)]
    if not parts:
        return _EMPTY
    return StreamOutput(np.concatenate([p.time_s for p in parts]), np.concatenate([p.v_m_s for p in parts]),
                        np.concatenate([p.xy_m for p in parts]), np.concatenate([p.window_last for p in parts]))
