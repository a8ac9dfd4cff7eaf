"""Walking direction as the device's heading plus the network's offset from it, low-passed.

A device-heading network estimates, per window, the offset between where the phone points and
where the person walks. While the phone stays in one grip that offset is near constant, and the
network's estimate of it is noisy (12-24 deg RMS in the hand on OxIOD). ``fuse_direction`` keeps
the network's speed and takes the direction from the device heading (turns at the gyro's rate)
plus the network's offset averaged over ``span_s`` seconds, each frame weighted by the network's
speed: a complementary filter, the gyro for fast changes of direction, the network for slow ones.
How the span is measured: ``benchmarks/direction_fusion_check.py`` (docs/methods.md).
"""

from __future__ import annotations

import numpy as np

from ronin_cli.core.input_frames import Frame, phasor_cumsum, span_yaw_rad, yaw_of_sums


def centred_device_heading_rad(quat_wxyz: np.ndarray, window: int, frame: str = Frame.DEVICE_HEADING) -> np.ndarray:
    """(N,) device heading (rad, world frame) of the ``window``-frame span centred on each frame
    (shortened at the ends), by the same phasor mean the device-heading frame turns windows by."""
    n = quat_wxyz.shape[0]
    centre = np.arange(n)
    lo = np.clip(centre - window // 2, 0, n)
    hi = np.clip(lo + window, 1, n)
    lo = np.minimum(lo, hi - 1)
    return span_yaw_rad(phasor_cumsum(quat_wxyz), lo, hi, frame)


def box_mean(values: np.ndarray, frames: int) -> np.ndarray:
    """(N, ...) centred running mean over ``frames`` frames (fewer at the ends) of (N, ...) values."""
    n = values.shape[0]
    if frames <= 1 or n == 0:
        return values
    sums = np.concatenate([np.zeros((1,) + values.shape[1:], dtype=values.dtype), np.cumsum(values, axis=0)])
    centre = np.arange(n)
    lo = np.clip(centre - frames // 2, 0, n)
    hi = np.clip(centre + (frames - frames // 2), 0, n)
    count = (hi - lo).reshape((n,) + (1,) * (values.ndim - 1))
    return (sums[hi] - sums[lo]) / count


def fuse_direction(velocity_m_s: np.ndarray, quat_wxyz: np.ndarray, rate_hz: float, span_s: float,
                   window: int, frame: str = Frame.DEVICE_HEADING) -> np.ndarray:
    """(N, 2) world-frame velocity (m/s): the (N, 2) network velocity's speed, walking along the
    device heading (``centred_device_heading_rad`` over ``window`` frames of the (N, 4)
    device->world ``quat_wxyz``) plus the network's offset from it averaged over ``span_s``
    seconds. Where the averaged offset has no direction (standing still throughout the span) the
    network's own direction is kept. ``span_s`` <= 0 returns the velocity unchanged."""
    velocity_m_s = np.asarray(velocity_m_s, dtype=np.float64)
    if span_s <= 0 or velocity_m_s.shape[0] == 0:
        return velocity_m_s
    v = velocity_m_s[:, 0] + 1j * velocity_m_s[:, 1]
    heading = np.exp(1j * centred_device_heading_rad(quat_wxyz, window, frame))
    offset = box_mean(v * np.conj(heading), span_frames(span_s, rate_hz))
    fused = _along_offset(v, heading, offset)
    return np.stack([fused.real, fused.imag], axis=1)


def span_frames(span_s: float, rate_hz: float) -> int:
    """Frames the offset is averaged over: ``span_s`` at ``rate_hz``, at least one."""
    return max(1, int(round(span_s * rate_hz)))


class _Sums:
    """Running sums of a stream of values (zero first), by absolute index from ``base`` on, in
    a buffer reused in place: each append is one in-place accumulation from the last sum (one
    sequential accumulation, so the sums have the same bits however a stream was cut into
    pieces), without a concatenation per piece."""

    def __init__(self, columns: int | None):
        self._shape = () if columns is None else (columns,)
        self._data = np.zeros((256,) + self._shape, dtype=np.complex128)
        self._start, self._end = 0, 1      # held sums: _data[_start:_end], the first at index base
        self.base = 0

    @property
    def values(self) -> np.ndarray:
        return self._data[self._start:self._end]

    @property
    def end(self) -> int:
        """Index of the last sum held (the sum of that many values)."""
        return self.base + self._end - self._start - 1

    def append(self, values: np.ndarray) -> None:
        k = values.shape[0]
        if self._end + k > self._data.shape[0]:
            held = self._end - self._start
            if held + k > self._data.shape[0] // 2:
                grown = np.zeros((2 * (held + k),) + self._shape, dtype=np.complex128)
                grown[:held] = self._data[self._start:self._end]
                self._data = grown
            else:
                self._data[:held] = self._data[self._start:self._end]
            self._start, self._end = 0, held
        chunk = self._data[self._end - 1:self._end + k]
        chunk[1:] = values
        np.cumsum(chunk, axis=0, out=chunk)
        self._end += k

    def drop_before(self, index: int) -> None:
        """Forget the sums before absolute ``index``."""
        drop = index - self.base
        if drop > 0:
            self._start += drop
            self.base = index


def _along_offset(v: np.ndarray, heading: np.ndarray, mean_offset: np.ndarray) -> np.ndarray:
    """(K,) complex fused velocity: speed |v| along ``heading`` turned by the averaged offset's
    direction; the network's own direction where that average has none."""
    magnitude = np.abs(mean_offset)
    if magnitude.min(initial=np.inf) > 1e-6:   # walking throughout: the first branch below, alone
        return np.abs(v) * (heading * mean_offset / magnitude)
    direction = np.where(magnitude > 1e-6, heading * mean_offset / np.maximum(magnitude, 1e-12),
                         v / np.maximum(np.abs(v), 1e-12))
    return np.abs(v) * direction


class StreamingDirection:
    """``fuse_direction`` for a stream, frame by frame in order, in bounded memory.

    ``add_phasors`` takes each new frame's ``core.input_frames.heading_terms`` columns (only ``(w + i z)^2``
    unless ``frame`` is ``device_heading_flip``: all three), ``add_velocity`` each frame's final
    network velocity (vx + i vy) with its time and row flag, and returns the frames whose fused
    velocity is now final: those with ``span_frames - span_frames // 2`` frames of velocity after
    them (about half the span of extra latency). ``finish(total)`` releases the rest with the
    windows shortened at the end, exactly as ``fuse_direction`` does on the whole log. Memory: a
    window of phasor sums and a span of offset sums.
    """

    def __init__(self, span_frames: int, window: int, frame: str = Frame.DEVICE_HEADING):
        self.span = max(1, int(span_frames))
        self.window = int(window)
        self.frame = frame
        columns = 3 if frame == Frame.DEVICE_HEADING_FLIP else 1
        self._c = _Sums(columns)                               # phasor running sums
        self._phasor_frames = 0
        self._headings = np.zeros(0, dtype=np.complex128)      # unit heading phasors, frames h_base..
        self._h_base = 0
        self._o = _Sums(None)                                  # offset running sums
        self._v = np.zeros(0, dtype=np.complex128)             # pending velocities, frames v_base..
        self._times = np.zeros(0)
        self._last = np.zeros(0, dtype=bool)
        self._extra: np.ndarray | None = None                   # values travelling with the velocities
        self._v_base = 0

    @property
    def _heading_end(self) -> int:
        return self._h_base + self._headings.shape[0]

    @property
    def _offset_end(self) -> int:
        return self._o.end

    def add_phasors(self, terms: np.ndarray) -> None:
        """Append (K, columns) complex phasor terms of the next frames."""
        if terms.shape[0] == 0:
            return
        self._c.append(terms)
        self._phasor_frames += terms.shape[0]
        if self._phasor_frames >= self.window:   # the centred window of these frames is complete
            self._add_headings(self._phasor_frames - (self.window - self.window // 2) + 1, self._phasor_frames)

    def _add_headings(self, end: int, total: int) -> None:
        """Headings of frames up to ``end`` from windows clipped to ``total`` frames."""
        first = self._heading_end
        n = end - first
        if n <= 0:
            return
        w, half = self.window, self.window // 2
        c = self._c.values
        if first >= half and end - 1 - half + w <= total:   # every window whole: slices, no clipping
            a = first - half - self._c.base
            sums = c[a + w:a + w + n] - c[a:a + n]
            count: np.ndarray | int = w
        else:   # the first and last half-window: spans shortened at the ends
            frames = np.arange(first, end)
            lo = np.minimum(np.maximum(frames - half, 0), total)
            hi = np.minimum(np.maximum(lo + w, 1), total)
            lo = np.minimum(lo, hi - 1)
            sums = c[hi - self._c.base] - c[lo - self._c.base]
            count = hi - lo
        self._headings = np.concatenate([self._headings, np.exp(1j * yaw_of_sums(sums, count, self.frame))])
        self._c.drop_before(min(max(end - half, 0), total))   # the next frame's lo

    def headings_of(self, frames: np.ndarray | int) -> np.ndarray:
        """(K,) unit heading phasors e^(i yaw) of (K,) frames (or one frame) whose heading is made
        and whose velocity is not yet released (a window's centre frame, while its window runs)."""
        if isinstance(frames, int):   # one window of a live stream
            index = frames - self._h_base
            if not 0 <= index < self._headings.shape[0]:
                raise IndexError(f"the heading of frame {frames} is not held")
            return self._headings[index:index + 1]
        index = frames - self._h_base
        if index.min() < 0 or index.max() >= self._headings.shape[0]:
            raise IndexError("a heading asked for is not held")
        return self._headings[index]

    def add_velocity(self, time_s: np.ndarray, v: np.ndarray, last: np.ndarray, extra: np.ndarray | None = None):
        """Append the next frames' (K,) times, complex velocities and row flags (and (K, C) values
        that travel with them: a velocity covariance); returns (times, fused velocities, flags,
        extra or None) of the frames now final (possibly none)."""
        self._v = np.concatenate([self._v, v])
        self._times = np.concatenate([self._times, time_s])
        self._last = np.concatenate([self._last, last])
        if extra is not None:
            self._extra = extra if self._extra is None else np.concatenate([self._extra, extra])
        return self._release(None)

    def finish(self, total: int):
        """The stream ended at ``total`` frames: (times, fused velocities, flags, extra) of the rest."""
        self._add_headings(total, total)
        return self._release(total)

    def _release(self, total: int | None):
        velocity_end = self._v_base + self._v.shape[0]
        offset_end = min(velocity_end, self._heading_end)
        if offset_end > self._offset_end:
            new_v = self._v[self._offset_end - self._v_base: offset_end - self._v_base]
            heads = self._headings[self._offset_end - self._h_base: offset_end - self._h_base]
            self._o.append(new_v * np.conj(heads))
        ahead = self.span - self.span // 2
        end = self._offset_end if total is not None else self._offset_end - ahead + 1
        if end <= self._v_base:
            return self._times[:0], self._v[:0], self._last[:0], None if self._extra is None else self._extra[:0]
        limit = total if total is not None else self._offset_end
        count = end - self._v_base
        first_lo = self._v_base - self.span // 2
        o = self._o.values
        if first_lo >= 0 and end - 1 + ahead <= limit:   # every span whole: slices, no clipping
            a = first_lo - self._o.base
            mean = (o[a + self.span:a + self.span + count] - o[a:a + count]) / self.span
        else:
            frames = np.arange(self._v_base, end)
            lo = np.minimum(np.maximum(frames - self.span // 2, 0), limit)
            hi = np.minimum(np.maximum(frames + ahead, 0), limit)
            mean = (o[hi - self._o.base] - o[lo - self._o.base]) / (hi - lo)
        fused = _along_offset(self._v[:count], self._headings[self._v_base - self._h_base: end - self._h_base], mean)
        out = (self._times[:count], fused, self._last[:count], None if self._extra is None else self._extra[:count])
        self._v, self._times, self._last = self._v[count:], self._times[count:], self._last[count:]
        if self._extra is not None:
            self._extra = self._extra[count:]
        self._v_base = end
        drop = end - self._h_base
        self._headings, self._h_base = self._headings[drop:], end
        self._o.drop_before(max(end - self.span // 2, 0))
        return out
