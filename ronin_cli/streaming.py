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

With a walking-direction span (``core.direction``; the model's own unless given) each frame's
velocity is then held back until the second half of its span has come (the shipped ResNet: 5 s
more latency), since its direction is the device heading plus the network's offset averaged
around it (``StreamingDirection``); the frames of ``release_windows`` windows (5 there, at most
0.4 s more) are then placed, fused and integrated together, which costs less per velocity.

Fed a whole log, the stream gives the trajectory ``ronin predict`` gives on that log (same
resampling, features, windows, interpolation, direction fusion and trapezoidal integration), up
to float rounding, and the same bits however the stream is cut into pushes. Memory: the last 2
windows of frames, the raw samples of one window and a span of offsets, whatever the stream's
length.

The per-window work is written for a phone's core: samples wait in a buffer and the whole
pipeline (Slerp, rotation, heading, model call, interpolation, integration) runs once per window
on all of them in a few dozen numpy operations; one window's model call uses buffers bound to
the session. Every quaternion quantity the pipeline needs is quadratic in the quaternion, so one
matrix product gives them all (``_quadratic_terms``).
"""

from __future__ import annotations

import math
import time
from collections import deque
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from ronin_cli.choices import Frame, OutputTiming, Task
from ronin_cli.core.direction import StreamingDirection, span_frames
from ronin_cli.core.input_frames import (
    FACE_DOWN_ABOVE,
    HEADING_FRAMES,
    rotate_windows_about_z,
    turn_windows_about_z,
    yaw_of_sums,
)
from ronin_cli.core.orientation import STREAM_EVIDENCE_S, ahrs_note
from ronin_cli.core.uncertainty import HeadingDrift, sigmas_and_correlation, turned_variances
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
    # a model with a covariance output: (K, 2) standard deviations of vx, vy (m/s) and x, y (m),
    # the walking direction's drift included (core.uncertainty.heading_covariances), and the
    # network's own velocity sigmas without it (what a filter with a heading state takes)
    sigma_v_m_s: np.ndarray | None = None
    sigma_xy_m: np.ndarray | None = None
    sigma_v_net_m_s: np.ndarray | None = None
    # (K, 2): the correlation coefficients of the vx / vy and of the x / y errors (with the sigmas,
    # each row's ellipses); None where the sigmas are a filter's
    corr_m: np.ndarray | None = None

    @property
    def network_sigma_v_m_s(self) -> np.ndarray | None:
        """(K, 2) the network's own velocity sigmas, m/s (the written ones where it has no others), or None."""
        return self.sigma_v_net_m_s if self.sigma_v_net_m_s is not None else self.sigma_v_m_s

    def __len__(self) -> int:
        return int(self.time_s.shape[0])

    def rows(self, begin: int, end: int) -> StreamOutput:
        """The frames ``begin`` .. ``end - 1``."""
        def cut(a: np.ndarray | None) -> np.ndarray | None:
            return None if a is None else a[begin:end]

        return StreamOutput(self.time_s[begin:end], self.v_m_s[begin:end], self.xy_m[begin:end],
                            self.window_last[begin:end], cut(self.sigma_v_m_s), cut(self.sigma_xy_m),
                            cut(self.sigma_v_net_m_s), cut(self.corr_m))


class _Ring:
    """The last ``capacity`` rows of a growing (N, C) array, in order, without reallocating."""

    def __init__(self, capacity: int, columns: int, dtype=np.float64):
        self.capacity = capacity
        self.data = np.empty((2 * capacity, columns), dtype=dtype)
        self.length = 0          # rows held (at most capacity after a compaction)
        self.total = 0           # rows ever appended

    def extend(self, rows: np.ndarray) -> None:
        """Append (K, C) rows, K at most ``capacity``."""
        k = rows.shape[0]
        if self.length + k > self.data.shape[0]:
            keep = min(self.length, self.capacity)
            self.data[:keep] = self.data[self.length - keep:self.length]
            self.length = keep
        self.data[self.length:self.length + k] = rows
        self.length += k
        self.total += k

    def rows(self, first: int, count: int) -> np.ndarray:
        """Rows ``first .. first + count`` by absolute index (they must still be held)."""
        offset = first - (self.total - self.length)
        if offset < 0 or offset + count > self.length:
            raise IndexError("rows no longer held")
        return self.data[offset:offset + count]


# columns of a raw sample row: time s, device gyro rad/s, device acceleration m/s^2, quat wxyz
_RAW_COLUMNS = 11


class _RawBuffer:
    """Raw sample rows (time, gyro, acc, quat) not yet resampled, after the newest resampled one
    (the left bracket of the next interpolation). Grows only to the most samples pushed between
    two windows (or in one call)."""

    def __init__(self) -> None:
        self.data = np.zeros((64, _RAW_COLUMNS))
        self.n = 0
        self.normalised = 0     # rows whose quaternion is already made unit

    def slot(self, k: int) -> np.ndarray:
        """The next ``k`` rows, to be filled, then kept by :meth:`commit`."""
        if self.n + k > self.data.shape[0]:
            grown = np.zeros((max(2 * self.data.shape[0], self.n + k), _RAW_COLUMNS))
            grown[:self.n] = self.data[:self.n]
            self.data = grown
        return self.data[self.n:self.n + k]

    def keep_last(self) -> None:
        self.data[0] = self.data[self.n - 1]
        self.n = self.normalised = 1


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
    samples carry ``quat_wxyz``), ``ahrs`` (estimated incrementally) or ``auto`` (the rule of
    ``ronin predict --orientation auto``, judged on the stream's first
    ``core.orientation.STREAM_EVIDENCE_S`` seconds, which wait for it; ``orientation`` and
    ``orientation_note`` then say what was chosen and why); ``stride``: frames between
    windows (the model's default); ``threads``: onnxruntime threads (1: a phone's core);
    ``block_frames``: the most frames resampled and rotated at once before the windows they
    complete run as one batch (a file read in blocks uses its block size: memory is then that
    many frames, still independent of the stream's length); ``direction_span_s``: the
    walking-direction span (the model's own unless given; 0: off); ``release_windows``: windows
    whose velocities are placed on the frames, fused and integrated together (each window's model
    call still runs as soon as its samples are in). Default: ``RELEASE_WINDOWS_FUSED`` with the
    direction fusion on, whose own hold (half its span, 5 s for the shipped models) dwarfs the
    extra few tenths of a second and which costs less per velocity done a few windows at once;
    1 without it. The frames and their bits are the same whatever it is. ``frame_sink``: called
    with each new run of frames on the model's clock, ((K,) times s, (K, 6) device-frame gyro and
    acceleration, (K, 4) the orientation used), before they are rotated (the body heading of
    ``streaming_heading`` takes them so); ``batch_windows``: the most windows one model call runs;
    ``sigmas``: carry a covariance model's sigmas (False: leave them out, a little less work per
    velocity).
    """

    @property
    def sigmas(self) -> bool:
        """Whether the output carries the sigmas (a model with a covariance output, not turned off)."""
        return self._cov

    def __init__(self, model: str | None = None, orientation: str = "device", stride: int | None = None,
                 threads: int | None = 1, start_xy_m: tuple[float, float] = (0.0, 0.0), block_frames: int = 0,
                 direction_span_s: float | None = None, release_windows: int | None = None,
                 frame_sink: Callable[[np.ndarray, np.ndarray, np.ndarray], None] | None = None,
                 batch_windows: int = 256, sigmas: bool = True, _outputs: str = Task.VELOCITY):
        from ronin_cli.inference.model import load_model
        from ronin_cli.shipped import DEFAULT_MODEL, resolve_model

        if orientation not in ("device", "ahrs", "auto"):
            raise RoninError(f"a stream's orientation is 'device', 'ahrs' or 'auto', not {orientation!r}")
        self.model = load_model(resolve_model(model or DEFAULT_MODEL), threads=threads)
        info = self.model.info
        if info.task != _outputs:
            raise RoninError(f"streaming takes a {_outputs} model, not task '{info.task}'", path=info.path)
        # a heading model's per-frame (sin, cos) are passed on as they are: no fusion, no integration
        self._raw_outputs = _outputs != Task.VELOCITY
        if self._raw_outputs:
            direction_span_s = 0.0
        self._batch_windows = max(1, int(batch_windows))
        self.frame_sink = frame_sink
        self.info = info
        self.rate_hz = info.sample_rate_hz
        self.window = info.window
        self.stride = int(stride or info.stride)
        if not 1 <= self.stride <= self.window:
            raise RoninError(f"stride must be between 1 and the model's window ({self.window})", path=info.path)
        self.orientation = orientation
        self.orientation_note = {"device": "orientation: the device's own, as asked",
                                 "ahrs": ahrs_note(", as asked"),
                                 "auto": "orientation: not chosen yet"}[orientation]
        self._deciding = orientation == "auto"
        self._ahrs = _Ahrs(self.rate_hz) if orientation == "ahrs" else None
        self._heading = info.frame in HEADING_FRAMES
        self._window_mean = info.output_timing == OutputTiming.WINDOW_MEAN
        # a covariance output: each window's (xx + i yy, xy) world covariance rides with its velocity
        self._cov = info.covariance_name is not None and self._window_mean and not self._raw_outputs and sigmas
        self._correlation_s = info.window / info.sample_rate_hz   # core.uncertainty's correlation time
        self._pvar = np.zeros(3)                                  # position covariance so far (xx, yy, xy), m^2
        self._drift = HeadingDrift()                              # the walking direction's own
        names = [info.output_name] + ([info.covariance_name] if self._cov and info.covariance_name else [])
        self._run_args = (names, info.input_name)
        self._one = self._bind_one_window()
        self.block = max(self.stride, int(block_frames))
        capacity = 2 * self.window + self.block
        self._features = _Ring(capacity, 6, np.float32)
        # heading frames: per-frame phasors (core.input_frames.heading_terms; only (w + iz)^2 unless flipped)
        self._phasor_columns = 3 if info.frame == Frame.DEVICE_HEADING_FLIP else 1
        self._phasors = _Ring(capacity, self._phasor_columns, np.complex128)
        span = info.direction_span_s if direction_span_s is None else direction_span_s
        self.direction_span_s = float(span)
        self._fusion = (StreamingDirection(span_frames(span, self.rate_hz), self.window,
                                           info.frame if self._heading else Frame.DEVICE_HEADING)
                        if span > 0 else None)
        # a window-mean model in a heading frame with the direction fusion on: the fusion's heading
        # of a window's centre frame is the heading of that window (the same span of phasors), so
        # the window takes it from there instead of summing its own ring of phasors
        self._heading_from_fusion = self._heading and self._window_mean and self._fusion is not None
        if release_windows is not None and int(release_windows) < 1:
            raise RoninError(f"release_windows must be at least 1, not {release_windows}")
        self.release_windows = (int(release_windows) if release_windows is not None
                                else RELEASE_WINDOWS_FUSED if self._fusion is not None else 1)
        # windows run, not yet placed on frames: (starts, outputs, covariances or None)
        self._held: list[tuple[np.ndarray, np.ndarray, np.ndarray | None]] = []
        self._held_windows = 0
        self._raw = _RawBuffer()
        self._rows: list[tuple] = []             # single samples not yet in the raw buffer
        self._last_t = -np.inf                   # the newest raw sample's time
        self._t_first: float | None = None       # frame k is at t_first + k / rate_hz
        self._due_t = np.inf                     # the raw time that completes the next window
        self._next_grid = 0                      # index of the next uniform frame to produce
        self._next_window = 0                    # start frame of the next window to run
        # integration state: frames whose velocity is made (before the direction fusion's delay),
        # frames emitted so far, the last emitted frame's velocity
        self._produced = 0
        self._emitted = 0
        self._v_last: complex | None = None            # as vx + i vy
        self._xy = complex(start_xy_m[0], start_xy_m[1])
        # window-mean: the last centre, vx + i vy (and its complex covariance, with one)
        self._centre: tuple[float, complex, np.ndarray | None] | None = None
        # compute time of the latest windows, s (bounded: constant memory however long the stream)
        self.window_latency_s: deque[float] = deque(maxlen=4096)

    def _bind_one_window(self) -> tuple[np.ndarray, np.ndarray, object] | None:
        """(input, output, binding): fixed buffers for one window, bound to the session, so that
        a live stream's model call copies nothing (None where the output's shape is not known)."""
        import onnxruntime as ort

        shape = (1, 2) if self._window_mean else (1, self.window, 2)
        try:
            x = np.zeros((1, 6, self.window), dtype=np.float32)
            y = np.zeros(shape, dtype=np.float32)
            binding = self.model.session.io_binding()
            binding.bind_ortvalue_input(self.info.input_name, ort.OrtValue.ortvalue_from_numpy(x))
            binding.bind_output(self.info.output_name, "cpu", 0, np.float32, list(shape), y.ctypes.data)
            if self._cov:
                self._log_var_one = np.zeros((1, 2), dtype=np.float32)
                binding.bind_output(self.info.covariance_name, "cpu", 0, np.float32, [1, 2],
                                    self._log_var_one.ctypes.data)
            self.model.session.run_with_iobinding(binding)    # the shapes hold
        except Exception:  # onnxruntime raises its own types; the unbound path works for every model
            return None
        return x, y, binding

    @property
    def orientation_chosen(self) -> bool:
        """False while ``auto`` still waits for its evidence."""
        return not self._deciding

    @property
    def frames(self) -> int:
        """Frames on the model's clock so far (resampled and rotated)."""
        return self._features.total

    @property
    def windows_run(self) -> int:
        """Model windows run so far: one velocity each (the direction fusion only delays it)."""
        return self._next_window // self.stride

    def held_frames(self) -> tuple[np.ndarray, np.ndarray]:
        """((K,) times s, (K, 6) float32 model-frame features) of the frames still held: every frame
        of a stream shorter than two windows (a short log run as one window of its own length)."""
        k = min(self._features.total, self._features.length)
        first = self._features.total - k
        return self._frame_time(np.arange(first, first + k)), self._features.rows(first, k)

    def _frame_time(self, index):
        assert self._t_first is not None
        return self._t_first + np.asarray(index) / self.rate_hz

    # --- input --------------------------------------------------------------------------------
    def push(self, time_s, gyro_rad_s, acc_m_s2, quat_wxyz=None) -> StreamOutput:
        """Add samples ((K,) s and (K, 3) / (K, 4) arrays, or one sample's scalars / (3,) / (4,));
        returns the frames that became final."""
        if quat_wxyz is None and self._ahrs is None:
            if self._deciding and self._t_first is None:   # auto, and the stream has no orientation
                self._decide()
            else:
                since = " (the stream began with them)" if self._t_first is not None else ""
                raise RoninError(f"orientation '{self.orientation}' needs quat_wxyz with every sample{since}",
                                 hint="Use orientation 'ahrs' for a stream without one")
        if isinstance(time_s, _SCALARS):
            row = self._one_sample(time_s, gyro_rad_s, acc_m_s2, quat_wxyz)
            if row is not None:   # one sample given as scalars and flat sequences: the cheap path
                self._rows.append(row)
                return self._accepted(row[0], row[0])
        t = np.asarray(time_s, dtype=np.float64)
        k = 1 if t.ndim == 0 else t.shape[0]
        if t.ndim > 1 or not (_shape_ok(gyro_rad_s, k, 3) and _shape_ok(acc_m_s2, k, 3)
                              and (quat_wxyz is None or _shape_ok(quat_wxyz, k, 4))):
            raise RoninError("samples must be (K,) times with (K, 3) gyro and acceleration [and (K, 4) quaternions]")
        if k == 0:
            return _EMPTY
        self._flush_rows()
        rows = self._raw.slot(k)
        rows[:, 0] = t
        rows[:, 1:4] = gyro_rad_s
        rows[:, 4:7] = acc_m_s2
        if quat_wxyz is not None:
            rows[:, 7:11] = quat_wxyz
        total = rows.sum()
        if total - total != 0:   # NaN or infinite somewhere, in one reduction
            raise RoninError("a sample is NaN or infinite")
        if rows[0, 0] <= self._last_t or (k > 1 and np.any(rows[1:, 0] <= rows[:-1, 0])):
            raise RoninError("sample times must increase strictly")
        if quat_wxyz is not None and ((rows[:, 7:11] * rows[:, 7:11]) @ _ONES4).min() < 1e-12:
            raise RoninError("a quaternion is zero")
        self._raw.n += k
        return self._accepted(float(rows[0, 0]), float(rows[-1, 0]))

    def _one_sample(self, time_s, gyro_rad_s, acc_m_s2, quat_wxyz) -> tuple | None:
        """The raw row of one sample given as a scalar time and flat (3,) / (4,) sequences,
        checked; None for any other shape (the general path takes it)."""
        try:   # a phone's callback hands (3,) arrays or lists: Python floats are the cheapest here
            gyro = gyro_rad_s.tolist() if type(gyro_rad_s) is np.ndarray else gyro_rad_s
            acc = acc_m_s2.tolist() if type(acc_m_s2) is np.ndarray else acc_m_s2
            quat = _ZERO4 if quat_wxyz is None else (quat_wxyz.tolist() if type(quat_wxyz) is np.ndarray else quat_wxyz)
            if len(gyro) != 3 or len(acc) != 3 or len(quat) != 4:
                if any(np.ndim(v) != 1 for v in (gyro, acc, quat)):
                    return None
                raise RoninError("one sample is a time with (3,) gyro and acceleration [and a (4,) quaternion]")
            row = (float(time_s), *gyro, *acc, *quat)
            total = sum(row)
        except TypeError:
            if any(np.ndim(v) != 1 for v in (gyro_rad_s, acc_m_s2, _ZERO4 if quat_wxyz is None else quat_wxyz)):
                return None
            raise RoninError("a sample is not numbers") from None
        if not math.isfinite(total):
            raise RoninError("a sample is NaN or infinite")
        if row[0] <= self._last_t:
            raise RoninError("sample times must increase strictly")
        if quat_wxyz is not None and row[7] * row[7] + row[8] * row[8] + row[9] * row[9] + row[10] * row[10] < 1e-12:
            raise RoninError("a quaternion is zero")
        return row

    def _flush_rows(self) -> None:
        """Single samples taken by the cheap path into the raw buffer."""
        if self._rows:
            self._raw.slot(len(self._rows))[:] = self._rows
            self._raw.n += len(self._rows)
            self._rows.clear()

    def _accepted(self, first_t: float, last_t: float) -> StreamOutput:
        """Samples up to ``last_t`` are in: run the model if they complete its next window.
        Samples wait in a buffer until then, so that the resampling, rotation and model call
        happen once per window, not once per sample."""
        self._last_t = last_t
        if self._t_first is None:
            self._t_first = first_t
            self._due_t = first_t + (self.window - 1) / self.rate_hz
        if self._deciding:
            if last_t - self._t_first < STREAM_EVIDENCE_S:
                return _EMPTY
            self._decide()
        if last_t < self._due_t:
            return _EMPTY
        return self._drain()

    def _decide(self) -> None:
        """``auto``: choose the orientation source from the samples buffered so far."""
        from ronin_cli.core.orientation import choose_streamed_orientation

        self._flush_rows()
        raw = self._raw.data[:self._raw.n]
        quat = raw[:, 7:11] if self._t_first is not None else None
        self.orientation, self.orientation_note = choose_streamed_orientation(
            raw[:, 0], raw[:, 1:4], raw[:, 4:7], quat, self.rate_hz)
        if self.orientation == "ahrs":
            self._ahrs = _Ahrs(self.rate_hz)
        self._deciding = False

    def _drain(self) -> StreamOutput:
        """Resample the buffered samples, add their frames and run the windows they complete."""
        self._flush_rows()
        if self._raw.n == 0 or self._t_first is None:
            return _EMPTY
        raw = self._raw.data[:self._raw.n]
        if self._ahrs is None:   # unit quaternions, each sample's once (the kept bracket already is)
            fresh = raw[self._raw.normalised:, 7:11]
            fresh /= np.sqrt((fresh * fresh) @ _ONES4)
        last = math.floor((raw[-1, 0] - self._t_first) * self.rate_hz + 1e-9)
        if last < self._next_grid:
            self._raw.keep_last()
            return _EMPTY
        grid = self._t_first + np.arange(self._next_grid, last + 1) / self.rate_hz
        self._next_grid = last + 1
        vectors, quat = self._resample(raw, grid)
        self._raw.keep_last()
        if self.frame_sink is not None:
            self.frame_sink(grid, vectors, quat)
        outputs = []
        for begin in range(0, grid.shape[0], self.block):   # windows run as their frames arrive
            end = begin + self.block
            self._add_frames(vectors[begin:end], quat[begin:end])
            outputs.append(self._run_ready_windows())
        self._due_t = self._t_first + (self._next_window + self.window - 1) / self.rate_hz
        return outputs[0] if len(outputs) == 1 else concat_outputs(outputs)

    def _resample(self, raw: np.ndarray, grid: np.ndarray):
        """(K, 6) gyro + acceleration and (K, 4) quats at the (K,) grid times, from the raw
        rows around them: linear for vectors and Slerp for the orientation, as np.interp and
        scipy's Slerp do for ``ronin predict``."""
        t = raw[:, 0]
        if t.shape[0] == 1:
            lo = hi = np.repeat(raw, grid.shape[0], axis=0)
            vectors, frac = lo[:, 1:7], np.zeros((grid.shape[0], 1))
        else:
            # the left sample: at or before each grid time (grid times never precede raw[0])
            i = np.minimum(np.searchsorted(t, grid, side="right") - 1, t.shape[0] - 2)
            pairs = raw[i[:, None] + _LEFT_RIGHT]          # (K, 2, 11): the samples either side
            lo, hi = pairs[:, 0], pairs[:, 1]
            rise = hi - lo
            into = grid[:, None] - lo[:, :1]
            # np.interp's own arithmetic: the slope times the distance from the left sample
            vectors = rise[:, 1:7] / rise[:, :1] * into + lo[:, 1:7]
            frac = into / rise[:, :1]
        if self._ahrs is not None:
            return vectors, self._ahrs.update(vectors[:, :3], vectors[:, 3:])
        return vectors, _slerp(lo[:, 7:11], hi[:, 7:11], frac)

    def _add_frames(self, vectors: np.ndarray, quat: np.ndarray) -> None:
        """Append (K, 6) device-frame gyro + acc frames and their (K, 4) orientation."""
        if self.info.frame == Frame.DEVICE:
            self._features.extend(vectors)
            return
        terms = _quadratic_terms(quat)
        rotation = terms[:, :9].reshape(-1, 3, 3)
        # R @ [gyro acc] as (K, 3, 2) columns, back to (K, 6) rows: world_frame_features' rotation
        world = np.matmul(rotation, vectors.reshape(-1, 2, 3).transpose(0, 2, 1)).transpose(0, 2, 1)
        self._features.extend(world.reshape(-1, 6))   # cast to float32 as it is stored
        if self._heading or self._fusion is not None:
            if self._phasor_columns == 1:
                phasors = terms[:, 9:11].copy().view(np.complex128)
            else:   # (w + i z)^2, (x + i y)^2 and x^2 + y^2 + 0i, written into one complex array
                phasors = np.empty((terms.shape[0], 3), dtype=np.complex128)
                parts = phasors.view(np.float64)
                parts[:, :4] = terms[:, 9:13]
                parts[:, 4] = terms[:, 13]
                parts[:, 5] = 0.0
            if self._heading and not self._heading_from_fusion:
                self._phasors.extend(phasors)
            if self._fusion is not None:
                self._fusion.add_phasors(phasors)

    # --- windows ----------------------------------------------------------------------------
    def _windows(self, starts: np.ndarray) -> tuple[np.ndarray, np.ndarray | None]:
        """(B, 6, W) model inputs of the windows at (B,) consecutive ``starts`` and their (B,)
        unit heading phasors e^(i yaw) (or None)."""
        w = self.window
        if starts.shape[0] == 1:   # a live stream: one window, without the batch bookkeeping
            first = int(starts[0])
            x = self._features.rows(first, w).T[None]
            if not self._heading:
                return np.ascontiguousarray(x), None
            if self._heading_from_fusion:
                assert self._fusion is not None
                turn = self._fusion.headings_of(first + w // 2)
                return self._turn_one(x, np.float32(turn[0].real), np.float32(-turn[0].imag)), turn
            sums = self._phasors.rows(first, w).sum(axis=0)
            # yaw_of_sums for one window: the face-down test in Python, one np.angle
            column = 1 if (self._phasor_columns == 3 and sums[2].real > FACE_DOWN_ABOVE * w) else 0
            yaw = np.angle(sums[column:column + 1])
            c, s = np.float32(np.cos(-yaw[0])), np.float32(np.sin(-yaw[0]))
            return self._turn_one(x, c, s), np.cos(yaw) + 1j * np.sin(yaw)
        # window by window, the expressions above: the same bits however the stream was chunked
        x = np.stack([self._features.rows(int(s), w).T for s in starts])
        if not self._heading:
            return x, None
        if self._heading_from_fusion:
            assert self._fusion is not None
            turn = self._fusion.headings_of(starts + w // 2)
            return turn_windows_about_z(x, turn.real.astype(np.float32), (-turn.imag).astype(np.float32)), turn
        sums = np.stack([self._phasors.rows(int(s), w).sum(axis=0) for s in starts])
        yaw = yaw_of_sums(sums, np.full(starts.shape[0], w), self.info.frame)
        return rotate_windows_about_z(x, -yaw), np.cos(yaw) + 1j * np.sin(yaw)

    def _turn_one(self, x: np.ndarray, c: np.float32, s: np.float32) -> np.ndarray:
        """(1, 6, W) window ``x`` turned about z by the angle of cosine ``c`` and sine ``s``:
        core.input_frames.rotate_windows_about_z's arithmetic without its batch axes, into the
        buffer bound to the session."""
        turned = self._one[0] if self._one is not None else np.empty(x.shape, dtype=np.float32)
        xs, ys = x[0, 0::3], x[0, 1::3]          # (2, W): the x and y rows of gyro and acc
        turned[0, 0::3] = c * xs - s * ys
        turned[0, 1::3] = s * xs + c * ys
        turned[0, 2::3] = x[0, 2::3]
        return turned

    def _run(self, starts: np.ndarray) -> tuple[np.ndarray, np.ndarray | None]:
        """Model outputs of the windows at ``starts``, one batched call, in the world frame, and
        with a covariance output their (B, 2) complex world covariances (xx + i yy, xy)."""
        tick = time.perf_counter()
        x, turn = self._windows(starts)
        names, input_name = self._run_args
        log_var = None
        try:
            if self._one is not None and starts.shape[0] == 1:   # one window: bound buffers, no copies
                x_one, out, binding = self._one
                if x is not x_one:
                    x_one[...] = x
                self.model.session.run_with_iobinding(binding)
                if self._cov:
                    log_var = self._log_var_one
            else:
                results = self.model.session.run(names, {input_name: x})
                out = results[0]
                if self._cov:
                    log_var = results[1]
        except Exception as exc:  # onnxruntime raises its own types for a graph that fails to run
            raise RoninError(f"the model failed to run ({str(exc).splitlines()[0][:160]})", path=self.info.path,
                             hint="Re-export it with `ronin export`") from None
        out = out.astype(np.float64)
        if turn is not None:   # back from each window's heading frame to the world: (vx + i vy) e^(i yaw)
            out = (out.view(np.complex128) * (turn[:, None] if out.ndim == 2 else turn[:, None, None])).view(np.float64)
        total = out.sum()
        cov = None
        if log_var is not None:
            cov = _world_covariance(log_var.astype(np.float64), turn)
            total += cov.view(np.float64).sum()
        if total - total != 0:
            raise RoninError("the model produced NaN/inf", path=self.info.path)
        per_window = (time.perf_counter() - tick) / starts.shape[0]
        self.window_latency_s.extend([per_window] * starts.shape[0])
        return out, cov

    def _run_ready_windows(self) -> StreamOutput:
        ready = (self._features.total - self.window - self._next_window) // self.stride + 1
        if ready <= 0:
            return _EMPTY
        outputs = []
        batch = self._batch_windows
        for begin in range(0, ready, batch):
            starts = self._next_window + self.stride * np.arange(begin, min(ready, begin + batch))
            self._held.append((starts, *self._run(starts)))
            self._held_windows += starts.shape[0]
            if self._held_windows >= self.release_windows:
                outputs.append(self._place_held())
        self._next_window += ready * self.stride
        if not outputs:
            return _EMPTY
        return outputs[0] if len(outputs) == 1 else concat_outputs(outputs)

    def _place_held(self) -> StreamOutput:
        """Place the held windows' velocities on their frames and pass those on."""
        if not self._held:
            return _EMPTY
        if len(self._held) == 1:
            starts, out, cov = self._held[0]
        else:
            starts = np.concatenate([h[0] for h in self._held])
            out = np.concatenate([h[1] for h in self._held])
            cov = None if self._held[0][2] is None else np.concatenate([h[2] for h in self._held])
        self._held.clear()
        self._held_windows = 0
        return self._place_window_mean(starts, out, cov) if self._window_mean else self._place_per_frame(starts, out)

    def _place_window_mean(self, starts: np.ndarray, out: np.ndarray, cov: np.ndarray | None = None) -> StreamOutput:
        """The frames that (B,) new windows' (B, 2) mean velocities (and (B, 2) complex world
        covariances) make final: those up to the newest window centre, interpolated between
        centres (held before the first)."""
        w, t_first, rate, total = self.window, self._t_first, self.rate_hz, self._features.total
        assert t_first is not None
        velocity = out.view(np.complex128)[:, 0]      # vx + i vy: both axes in one interpolation
        previous = self._centre
        if starts.shape[0] == 1:    # a live stream: one window, in Python scalars
            start = int(starts[0])
            centre = 0.5 * ((t_first + start / rate) + (t_first + (start + (w - 1)) / rate))
            self._centre = (centre, complex(velocity[0]), None if cov is None else cov[0].copy())
            end = min(math.floor((centre - t_first) * rate + 1e-9) + 1, total)
            if end <= self._produced:
                return _EMPTY
            times = t_first + np.arange(self._produced, end) / rate
            v: np.ndarray = (np.full(times.shape[0], self._centre[1]) if previous is None
                             else np.asarray(np.interp(times, (previous[0], centre), (previous[1], self._centre[1]))))
            frame_cov = None
            if cov is not None:
                if previous is None or previous[2] is None:
                    frame_cov = np.repeat(cov[:1], times.shape[0], axis=0)
                else:
                    held_t, held = previous[0], previous[2]
                    frame_cov = np.empty((times.shape[0], 2), dtype=np.complex128)
                    frame_cov[:, 0] = np.interp(times, (held_t, centre), (held[0], cov[0, 0]))
                    frame_cov[:, 1] = np.interp(times, (held_t, centre), (held[1], cov[0, 1]))
            last = np.zeros(times.shape[0], dtype=bool)
            last[-1] = True
            return self._deliver(times, v, last, frame_cov)
        centres = 0.5 * ((t_first + starts / rate) + (t_first + (starts + (w - 1)) / rate))
        ends = np.minimum(np.floor((centres - t_first) * rate + 1e-9).astype(np.int64) + 1, total)
        if previous is not None:
            centres = np.concatenate([[previous[0]], centres])
            velocity = np.concatenate([[previous[1]], velocity])
            if cov is not None and previous[2] is not None:
                cov = np.concatenate([previous[2][None], cov])
        self._centre = (float(centres[-1]), complex(velocity[-1]), None if cov is None else cov[-1].copy())
        end = int(ends[-1])
        if end <= self._produced:
            return _EMPTY
        times = t_first + np.arange(self._produced, end) / rate
        v = np.interp(times, centres, velocity)
        frame_cov = None
        if cov is not None:   # filled column by column (np.stack costs more than the interpolation)
            frame_cov = np.empty((times.shape[0], 2), dtype=np.complex128)
            frame_cov[:, 0] = np.interp(times, centres, cov[:, 0])
            frame_cov[:, 1] = np.interp(times, centres, cov[:, 1])
        last = np.zeros(times.shape[0], dtype=bool)
        last[ends[ends > self._produced] - self._produced - 1] = True   # the newest frame each window made final
        return self._deliver(times, v, last, frame_cov)

    def _place_per_frame(self, starts: np.ndarray, out: np.ndarray) -> StreamOutput:
        """Per-frame models: the first window gives all its frames, every later one its last
        stride."""
        w, stride = self.window, self.stride
        parts, lasts = [], []
        if starts[0] == 0:
            parts.append(out[0])
            lasts.append(w)
            out = out[1:]
        if out.shape[0]:
            parts.append(out[:, w - stride:].reshape(-1, 2))
            lasts.extend([stride] * out.shape[0])
        v = parts[0] if len(parts) == 1 else np.concatenate(parts)
        times = self._frame_time(np.arange(self._produced, self._produced + v.shape[0]))
        last = np.zeros(v.shape[0], dtype=bool)
        last[np.cumsum(lasts) - 1] = True
        return self._deliver(times, np.ascontiguousarray(v).view(np.complex128)[:, 0], last)

    def _deliver(self, times: np.ndarray, v: np.ndarray, last: np.ndarray,
                 cov: np.ndarray | None = None) -> StreamOutput:
        """The next frames' network velocities (vx + i vy): through the direction fusion (which
        holds each back until the second half of its span has come) to the integration."""
        self._produced += times.shape[0]
        if self._raw_outputs:
            return StreamOutput(times, v.view(np.float64).reshape(-1, 2), np.zeros((times.shape[0], 2)), last)
        if self._fusion is not None:
            times, v, last, cov = self._fusion.add_velocity(times, v, last, cov)
            if times.shape[0] == 0:
                return _EMPTY
        return self._integrate(times, v, last, cov)

    def _integrate(self, times: np.ndarray, v: np.ndarray, last: np.ndarray,
                   cov: np.ndarray | None = None) -> StreamOutput:
        """Trapezoidal positions of the next frames (``core.integrate.integrate_velocity``) from
        their (K,) velocities vx + i vy (one operation for both axes), accumulated step by step
        from the last position (the same sums however the stream was chunked); with (K, 2)
        complex covariances (xx + i yy, xy), the sigmas (``core.uncertainty``)."""
        n = times.shape[0]
        both = np.empty(n + 1, dtype=np.complex128)    # the previous frame's velocity, then these
        both[1:] = v
        dt = np.empty(n)
        if self._v_last is None:                       # the first frame is the start position
            both[0], dt[0] = both[1], 0.0
        else:
            assert self._t_first is not None
            both[0], dt[0] = self._v_last, times[0] - (self._t_first + (self._emitted - 1) / self.rate_hz)
        np.subtract(times[1:], times[:-1], out=dt[1:])
        steps = np.empty(n + 1, dtype=np.complex128)
        steps[0] = self._xy
        steps[1:] = 0.5 * (both[1:] + both[:-1]) * dt
        xy = np.cumsum(steps)[1:]
        self._xy, self._v_last = xy[-1], both[-1]
        self._emitted += n
        sigma_v = sigma_xy = None
        if cov is not None:
            parts = np.ascontiguousarray(cov).view(np.float64)[:, 0:3]     # (xx, yy, xy) of (xx + i yy, xy)
            added = np.empty((n + 1, 3))
            added[0] = self._pvar
            added[1:] = parts * (self._correlation_s * dt)[:, None]
            pcov = np.cumsum(added, axis=0)[1:]
            self._pvar = pcov[-1]
            v_out, xy_out = both[1:].view(np.float64).reshape(-1, 2), xy.view(np.float64).reshape(-1, 2)
            total_v, total_xy = self._drift.add_covariances(times, xy_out, v_out)   # + the network's, below
            for total, net in ((total_v, parts), (total_xy, pcov)):
                total[:, 0, 0] += net[:, 0]
                total[:, 1, 1] += net[:, 1]
                total[:, 0, 1] += net[:, 2]
                total[:, 1, 0] += net[:, 2]
            sigma_v, corr_v = sigmas_and_correlation(total_v)
            sigma_xy, corr_xy = sigmas_and_correlation(total_xy)
            corr = np.empty((n, 2))
            corr[:, 0], corr[:, 1] = corr_v, corr_xy
            return StreamOutput(times, v_out, xy_out, last, sigma_v, sigma_xy, np.sqrt(parts[:, 0:2]), corr)
        return StreamOutput(times, both[1:].view(np.float64).reshape(-1, 2), xy.view(np.float64).reshape(-1, 2), last,
                            sigma_v, sigma_xy)

    def finish(self) -> StreamOutput:
        """The stream has ended: emit the frames still waiting (held velocity after the last
        window centre; a per-frame model's tail from a window flush with the end)."""
        if self._deciding and self._t_first is not None:
            self._decide()
        parts = [self._drain(), self._place_held()]
        n = self._features.total
        if n < self.window:
            return parts[0]
        if self._produced < n:
            times = self._frame_time(np.arange(self._produced, n))
            cov = None
            if self._window_mean:
                assert self._centre is not None
                v = np.full(times.shape[0], self._centre[1])
                if self._centre[2] is not None:
                    cov = np.repeat(self._centre[2][None], times.shape[0], axis=0)
            else:
                out = self._run(np.array([n - self.window]))[0][0]
                v = np.ascontiguousarray(out[self.window - (n - self._produced):]).view(np.complex128)[:, 0]
            last = np.zeros(times.shape[0], dtype=bool)
            last[-1] = True
            parts.append(self._deliver(times, v, last, cov))
        if self._fusion is not None:
            times, v, last, cov = self._fusion.finish(n)
            if times.shape[0]:
                parts.append(self._integrate(times, v, last, cov))
        return concat_outputs(parts)


def _slerp(a: np.ndarray, b: np.ndarray, frac: np.ndarray) -> np.ndarray:
    """(K, 4) unit quaternions a fraction (K, 1) of the way along the geodesic from (K, 4) unit
    ``a`` to ``b``, the short way round: the rotation scipy's Slerp gives (a (a^-1 b)^frac),
    written as the great-circle arc on the 4-sphere, a cos(f θ) + p sin(f θ), p the unit
    direction of b away from a."""
    d = (a * b) @ _ONES4
    sign = np.copysign(1.0, d)                    # -b is the same rotation, nearer
    d *= sign
    perp = b * sign - d * a
    s = np.sqrt((perp * perp) @ _ONES4)           # sin θ, θ the arc from a to b
    angle = frac * np.arctan2(s, d)
    # b = a (s = 0): angle 0, and the arc's second term vanishes
    return a * np.cos(angle) + perp * (np.sin(angle) / np.maximum(s, 1e-300))


# windows released together with the direction fusion on (StreamingPredictor's release_windows)
RELEASE_WINDOWS_FUSED = 5
_ONES4 = np.ones((4, 1))
_LEFT_RIGHT = np.array([0, 1])
_ZERO4 = (0.0, 0.0, 0.0, 0.0)
_SCALARS = (float, int, np.floating, np.integer)

# Every quantity the stream needs of a unit quaternion q = (w, x, y, z) is quadratic in it, so one
# outer product q q^T and one matrix product give them all: the device->world rotation matrix R
# (row-major, 9 columns), the yaw phasor (w + i z)^2 = w^2 - z^2 + 2 w z i, the flipped phasor
# (x + i y)^2 and the tilt term x^2 + y^2 (core.input_frames.heading_terms).
_QUADRATIC_4x4 = np.zeros((4, 4, 14))
for _m, _terms in enumerate([
        {(0, 0): 1, (1, 1): 1, (2, 2): -1, (3, 3): -1}, {(1, 2): 2, (0, 3): -2}, {(1, 3): 2, (0, 2): 2},
        {(1, 2): 2, (0, 3): 2}, {(0, 0): 1, (1, 1): -1, (2, 2): 1, (3, 3): -1}, {(2, 3): 2, (0, 1): -2},
        {(1, 3): 2, (0, 2): -2}, {(2, 3): 2, (0, 1): 2}, {(0, 0): 1, (1, 1): -1, (2, 2): -1, (3, 3): 1},
        {(0, 0): 1, (3, 3): -1}, {(0, 3): 2}, {(1, 1): 1, (2, 2): -1}, {(1, 2): 2}, {(1, 1): 1, (2, 2): 1}]):
    for (_k, _l), _c in _terms.items():   # half on q_k q_l, half on q_l q_k (the same product)
        _QUADRATIC_4x4[_k, _l, _m] += _c / 2
        _QUADRATIC_4x4[_l, _k, _m] += _c / 2
_QUADRATIC = _QUADRATIC_4x4.reshape(16, 14)


def _quadratic_terms(quat_wxyz: np.ndarray) -> np.ndarray:
    """(K, 14): the (K, 4) unit quaternions' rotation matrices (9), then the real and imaginary
    parts of (w + i z)^2 and of (x + i y)^2, then x^2 + y^2."""
    outer = quat_wxyz[:, :, None] * quat_wxyz[:, None, :]
    return outer.reshape(-1, 16) @ _QUADRATIC


def _shape_ok(values, k: int, columns: int) -> bool:
    """(K, columns), or (columns,) for a single sample."""
    shape = np.shape(values)
    return shape == (k, columns) or (k == 1 and shape == (columns,))


def _cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """(K, 3) cross products, written out (np.cross's axis handling dominates a few rows)."""
    ax, ay, az = a[:, 0], a[:, 1], a[:, 2]
    bx, by, bz = b[:, 0], b[:, 1], b[:, 2]
    return np.stack([ay * bz - az * by, az * bx - ax * bz, ax * by - ay * bx], axis=1)


_EMPTY = StreamOutput(np.empty(0), np.empty((0, 2)), np.empty((0, 2)), np.empty(0, dtype=bool))


def concat_outputs(parts: list[StreamOutput]) -> StreamOutput:
    parts = [p for p in parts if len(p)]
    if not parts:
        return _EMPTY
    sigma = parts[0].sigma_v_m_s is not None

    def joined(name: str) -> np.ndarray | None:
        arrays = [getattr(p, name) for p in parts]
        return np.concatenate(arrays) if sigma and all(a is not None for a in arrays) else None

    return StreamOutput(np.concatenate([p.time_s for p in parts]), np.concatenate([p.v_m_s for p in parts]),
                        np.concatenate([p.xy_m for p in parts]), np.concatenate([p.window_last for p in parts]),
                        joined("sigma_v_m_s"), joined("sigma_xy_m"), joined("sigma_v_net_m_s"), joined("corr_m"))


def _world_covariance(log_var: np.ndarray, turn: np.ndarray | None) -> np.ndarray:
    """(B, 2) complex (xx + i yy, xy) world covariances, (m/s)^2, from (B, 2) log-variances in the
    output frame turned by (B,) unit phasors ``turn`` (``core.uncertainty.turned_variances``)."""
    if log_var.shape[0] == 1:   # a live stream's one window: the same operations on Python floats
        lo, hi = log_var[0].tolist()
        a, b = np.exp(np.array([min(max(lo, -30.0), 30.0), min(max(hi, -30.0), 30.0)])).tolist()
        one = np.empty((1, 2), dtype=np.complex128)
        if turn is None:
            one[0, 0], one[0, 1] = complex(a, b), 0.0
        else:
            phasor = complex(turn[0])
            c, s = phasor.real, phasor.imag
            one[0, 0], one[0, 1] = complex(c * c * a + s * s * b, s * s * a + c * c * b), c * s * (a - b)
        return one
    xx, yy, xy = turned_variances(log_var, None if turn is None else turn.real, None if turn is None else turn.imag)
    out = np.empty((log_var.shape[0], 2), dtype=np.complex128)
    out[:, 0] = xx + 1j * yy
    out[:, 1] = xy
    return out
