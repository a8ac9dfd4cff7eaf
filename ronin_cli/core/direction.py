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


def _running_sums(total: np.ndarray, values: np.ndarray) -> np.ndarray:
    """``total + values[0]``, ``+ values[1]``, ...: one sequential accumulation, so the sums have the
    same bits however a stream was cut into pieces."""
    return np.cumsum(np.concatenate([np.asarray(total)[None], values]), axis=0)[1:]


def _along_offset(v: np.ndarray, heading: np.ndarray, mean_offset: np.ndarray) -> np.ndarray:
    """(K,) complex fused velocity: speed |v| along ``heading`` turned by the averaged offset's
    direction; the network's own direction where that average has none."""
    magnitude = np.abs(mean_offset)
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
        self._c = np.zeros((1, columns), dtype=np.complex128)  # phasor running sums, index c_base..
        self._c_base = 0
        self._phasor_frames = 0
        self._headings = np.zeros(0, dtype=np.complex128)      # unit heading phasors, frames h_base..
        self._h_base = 0
        self._o = np.zeros(1, dtype=np.complex128)             # offset running sums, index o_base..
        self._o_base = 0
        self._v = np.zeros(0, dtype=np.complex128)             # pending velocities, frames v_base..
        self._times = np.zeros(0)
        self._last = np.zeros(0, dtype=bool)
        self._v_base = 0

    @property
    def _heading_end(self) -> int:
        return self._h_base + self._headings.shape[0]

    @property
    def _offset_end(self) -> int:
        return self._o_base + self._o.shape[0] - 1

    def add_phasors(self, terms: np.ndarray) -> None:
        """Append (K, columns) complex phasor terms of the next frames."""
        if terms.shape[0] == 0:
            return
        self._c = np.concatenate([self._c, _running_sums(self._c[-1], terms)])
        self._phasor_frames += terms.shape[0]
        if self._phasor_frames >= self.window:   # the centred window of these frames is complete
            self._add_headings(self._phasor_frames - (self.window - self.window // 2) + 1, self._phasor_frames)

    def _add_headings(self, end: int, total: int) -> None:
        """Headings of frames up to ``end`` from windows clipped to ``total`` frames."""
        frames = np.arange(self._heading_end, end)
        if frames.shape[0] == 0:
            return
        lo = np.clip(frames - self.window // 2, 0, total)
        hi = np.clip(lo + self.window, 1, total)
        lo = np.minimum(lo, hi - 1)
        sums = self._c[hi - self._c_base] - self._c[lo - self._c_base]
        self._headings = np.concatenate([self._headings, np.exp(1j * yaw_of_sums(sums, hi - lo, self.frame))])
        keep = max(int(np.clip(end - self.window // 2, 0, total)) - self._c_base, 0)  # the next frame's lo
        self._c, self._c_base = self._c[keep:], self._c_base + keep

    def add_velocity(self, time_s: np.ndarray, v: np.ndarray, last: np.ndarray):
        """Append the next frames' (K,) times, complex velocities and row flags; returns (times,
        fused velocities, flags) of the frames now final (possibly none)."""
        self._v = np.concatenate([self._v, v])
        self._times = np.concatenate([self._times, time_s])
        self._last = np.concatenate([self._last, last])
        return self._release(None)

    def finish(self, total: int):
        """The stream ended at ``total`` frames: (times, fused velocities, flags) of the rest."""
        self._add_headings(total, total)
        return self._release(total)

    def _release(self, total: int | None):
        velocity_end = self._v_base + self._v.shape[0]
        offset_end = min(velocity_end, self._heading_end)
        if offset_end > self._offset_end:
            new_v = self._v[self._offset_end - self._v_base: offset_end - self._v_base]
            heads = self._headings[self._offset_end - self._h_base: offset_end - self._h_base]
            self._o = np.concatenate([self._o, _running_sums(self._o[-1], new_v * np.conj(heads))])
        ahead = self.span - self.span // 2
        end = self._offset_end if total is not None else self._offset_end - ahead + 1
        if end <= self._v_base:
            return self._times[:0], self._v[:0], self._last[:0]
        frames = np.arange(self._v_base, end)
        limit = total if total is not None else self._offset_end
        lo = np.clip(frames - self.span // 2, 0, limit)
        hi = np.clip(frames + ahead, 0, limit)
        mean = (self._o[hi - self._o_base] - self._o[lo - self._o_base]) / (hi - lo)
        count = end - self._v_base
        fused = _along_offset(self._v[:count], self._headings[self._v_base - self._h_base: end - self._h_base], mean)
        out = (self._times[:count], fused, self._last[:count])
        self._v, self._times, self._last = self._v[count:], self._times[count:], self._last[count:]
        self._v_base = end
        drop = end - self._h_base
        self._headings, self._h_base = self._headings[drop:], end
        keep = max(end - self.span // 2, 0) - self._o_base
        if keep > 0:
            self._o, self._o_base = self._o[keep:], self._o_base + keep
        return out
