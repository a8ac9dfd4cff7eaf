"""Training data: sequences read and normalised by the runtime's own code, windows as views.

Each sequence is read with ``ronin_cli.io.read_log``, resampled and rotated into the world frame
by ``ronin_cli.core`` (the one implementation of the frame normalisation), and paired with
ground-truth velocities in the same frame. Features are computed once per sequence and cached;
all sequences are concatenated so a batch is one fancy index into a strided view.
"""

from __future__ import annotations

import hashlib
import json
import os
from dataclasses import asdict, dataclass

import numpy as np
from scipy.spatial.transform import Rotation

from ronin_cli.core.features import model_inputs
from ronin_cli.core.input_frames import (
    HEADING_FRAMES,
    phasor_cumsum,
    rotate_about_z,
    rotate_windows_about_z,
    span_yaw_rad,
    to_world,
    window_yaw_rad,
    world_frame_features,
)
from ronin_cli.core.integrate import velocity_from_positions
from ronin_cli.core.polar import motion_heading_rad
from ronin_cli.core.resample import resample_ground_truth
from ronin_cli.core.sync import estimate_clock_offset, yaw_rate_from_quats, yaw_rate_from_travel
from ronin_cli.errors import ConfigError, DataError, RoninError
from ronin_cli.imulog import GroundTruth
from ronin_cli.io import read_log
from ronin_cli.io.sequence_list import read_list
from ronin_training.config import DataConfig
from ronin_training.label_alignment import (
    fit_yaw_offset,
    refine_lag_by_acceleration,
    shift_frames,
    valid_velocity_mask,
    yaw_correction_from_acceleration,
)

# Coarse lags under this are left to the accelerometer refinement (OxIOD Vicon: 0.2-0.3 s on
# some devices; a correctly timed simulated walk measures up to 0.05 s off when its tracker is on
# the body, not the phone).
MIN_APPLIED_LAG_S = 0.1
CACHE_VERSION = 6  # 5: auto orientation from evidence; 6: coarse lags under MIN_APPLIED_LAG_S left to the refinement


class SkippedSequence(DataError):
    """A sequence that cannot serve as training data (the reason is the message)."""


@dataclass(frozen=True)
class PreparedSequence:
    name: str
    features: np.ndarray   # (N, 6) float32 world-frame gyro (rad/s) + acceleration (m/s^2)
    velocity: np.ndarray   # (N, 2) float32 ground-truth velocity (m/s) in the features' frame
    notes: tuple[str, ...]
    valid: np.ndarray | None = None  # (N,) bool: False where the ground truth jumps
    heading: np.ndarray | None = None  # (N,) float32 body heading (rad) in the features' frame
    quat_wxyz: np.ndarray | None = None  # (N, 4) float32 orientation the features were rotated with
    gt_lag_s: float = 0.0              # measured delay of the ground truth, removed (s)


def synchronise_ground_truth(uniform, quat_wxyz: np.ndarray, config: DataConfig) -> tuple[GroundTruth, float, str]:
    """The ground truth re-paired with the IMU by its measured clock offset (ronin_cli.core.sync).

    The world-frame yaw rate of the phone and the tracker's yaw rate (its orientation, or its
    direction of travel without one) are cross-correlated; a reliable lag of more than half a
    frame is removed by moving the ground truth's clock and resampling it onto the IMU's.
    Returns (ground truth, lag removed in s, note).
    """
    gt = uniform.ground_truth
    imu_rate = to_world(uniform.gyro_rad_s, quat_wxyz)[:, 2]
    if gt.quat_wxyz is not None:
        gt_rate, source = yaw_rate_from_quats(gt.quat_wxyz, config.rate_hz), "orientation"
    else:
        gt_rate, source = yaw_rate_from_travel(gt.pos_m[:, :2], config.rate_hz), "travel direction"
    offset = estimate_clock_offset(imu_rate, gt_rate, config.rate_hz, config.max_sync_lag_s, source)
    summary = (f"ground-truth lag {offset.lag_s:+.2f} s from the {source} (correlation "
               f"{offset.correlation:.2f}, next best {offset.second_best:.2f})")
    if not offset.reliable:
        return gt, 0.0, summary + ": unreliable, not applied"
    if abs(offset.lag_s) < MIN_APPLIED_LAG_S:
        return gt, 0.0, summary + f": below {MIN_APPLIED_LAG_S:g} s, not applied"
    shifted = GroundTruth(time_s=gt.time_s - offset.lag_s, pos_m=gt.pos_m, quat_wxyz=gt.quat_wxyz,
                          heading_rad=gt.heading_rad, phone_world_yaw_rad=gt.phone_world_yaw_rad)
    return resample_ground_truth(shifted, uniform.time_s), offset.lag_s, summary + ": removed"


def _outside(gt_time_s: np.ndarray, time_s: np.ndarray, lag_s: float) -> np.ndarray:
    """(N,) frames the shifted ground truth does not cover (held values there are not labels)."""
    return (time_s < gt_time_s[0] - lag_s) | (time_s > gt_time_s[-1] - lag_s)


def prepare_sequence(path: str, config: DataConfig) -> PreparedSequence:
    """Read one sequence and put its inputs and targets into one frame (``config.target_frame``).

    ``phone``: features in the phone orientation's world (what inference sees); ground-truth
    velocities rotated into it by the fitted, time-varying yaw offset. ``ground_truth``: the
    ground-truth world for both, with the phone's orientation ``R_gt X^-1`` from the frame fit.
    """
    log = read_log(path)
    if log.ground_truth is None:
        raise SkippedSequence("no ground truth")
    inputs = model_inputs(log, config.rate_hz, config.orientation)
    uniform, quat = inputs.uniform, inputs.quat_wxyz
    notes = [inputs.orientation_note]
    lag = 0.0
    gt = uniform.ground_truth
    if config.sync_ground_truth:
        original_time = gt.time_s
        gt, lag, sync_note = synchronise_ground_truth(uniform, quat, config)
        notes.append(sync_note)
    v_gt = velocity_from_positions(uniform.time_s, gt.pos_m[:, :2])
    valid = valid_velocity_mask(v_gt, config.rate_hz)
    if lag:
        valid &= ~_outside(original_time, uniform.time_s, lag)
    known = gt.phone_world_yaw_rad  # recorded by the simulator; for other data the frame fit estimates it
    fit = None
    if known is None or config.target_frame == "ground_truth":
        if gt.quat_wxyz is None:
            raise SkippedSequence("ground truth has no orientation to relate the two frames")
        fit = fit_yaw_offset(gt.quat_wxyz, quat, config.rate_hz)
        if fit.tilt_residual_deg > config.max_tilt_residual_deg:
            raise SkippedSequence(f"frame fit fails (median residual tilt {fit.tilt_residual_deg:.0f} deg)")
        notes.append(f"frame fit residual tilt {fit.tilt_residual_deg:.1f} deg")
    heading = None
    if config.target_frame == "phone":
        features = inputs.features
        # The rotation taking ground-truth-world vectors into the phone's world.
        to_phone = np.full(v_gt.shape[0], known) if fit is None else -fit.yaw_offset_rad
        if fit is None:
            notes.append(f"phone-to-ground-truth yaw {np.degrees(-known):+.1f} deg from info.json")
        velocity = rotate_about_z(v_gt, to_phone)
        phi = 0.0
        if fit is not None and config.sync_ground_truth:
            acc_xy = features[:, 3:5].astype(np.float64)
            fine, coherence, at_zero = refine_lag_by_acceleration(acc_xy, velocity, valid, config.rate_hz)
            if fine:
                velocity, valid = shift_frames(velocity, fine), shift_frames(valid, fine)
                valid[max(0, valid.shape[0] - fine):] = False   # frames whose label was held at an edge
                valid[:max(0, -fine)] = False
                lag += fine / config.rate_hz
            notes.append(f"velocity lag refined by {fine / config.rate_hz:+.2f} s against the "
                         f"accelerometer (coherence {at_zero:.2f} -> {coherence:.2f})")
        if fit is not None:
            # The hand-eye fit leaves a yaw it cannot observe; the accelerometer pins it down. (A
            # recorded offset needs no correction, and the tracker of a body-worn ground truth
            # does not move like the phone, so the accelerometer would mislead there.)
            phi, coherence = yaw_correction_from_acceleration(features[:, 3:5].astype(np.float64), velocity,
                                                              valid, config.rate_hz)
            if coherence < config.min_coherence:
                raise SkippedSequence(f"ground-truth velocity does not match the accelerometer "
                                      f"(coherence {coherence:.2f} < {config.min_coherence})")
            velocity = rotate_about_z(velocity, phi)
            notes.append(f"yaw correction {np.degrees(phi):+.1f} deg (coherence {coherence:.2f})")
        if gt.heading_rad is not None:
            heading = np.angle(np.exp(1j * (gt.heading_rad + to_phone + phi)))
    elif config.target_frame == "ground_truth":
        from scipy.spatial.transform import Rotation

        phone_in_gt = (Rotation.from_quat(gt.quat_wxyz, scalar_first=True) * fit.marker_to_phone.inv())
        features = world_frame_features(uniform.gyro_rad_s, uniform.acc_m_s2,
                                        phone_in_gt.as_quat(scalar_first=True))
        velocity = v_gt
        heading = gt.heading_rad
        quat = phone_in_gt.as_quat(scalar_first=True)
    else:
        raise ValueError(f"unknown target_frame {config.target_frame!r} (phone, ground_truth)")
    if (~valid).any():
        notes.append(f"{(~valid).mean() * 100:.1f}% of frames masked around ground-truth jumps")
    return PreparedSequence(name=os.path.basename(os.path.normpath(path)),
                            features=features.astype(np.float32),
                            velocity=velocity.astype(np.float32), notes=tuple(notes), valid=valid,
                            heading=None if heading is None else heading.astype(np.float32),
                            quat_wxyz=np.asarray(quat, dtype=np.float32), gt_lag_s=float(lag))


def _source_stamp(path: str) -> list:
    """Size and modification time of every file of a sequence, so a rewritten sequence (a
    regenerated simulated dataset reuses its names) is prepared again instead of read stale."""
    files = [path] if os.path.isfile(path) else sorted(
        os.path.join(root, f) for root, _, names in os.walk(path) for f in names)
    return [[os.path.relpath(f, path) if f != path else "", os.path.getsize(f), int(os.path.getmtime(f))]
            for f in files]


def _cache_key(name: str, config: DataConfig) -> str:
    relevant = {k: v for k, v in asdict(config).items() if k in
                ("rate_hz", "orientation", "target_frame", "max_tilt_residual_deg", "min_coherence",
                 "sync_ground_truth", "max_sync_lag_s")}
    stamp = _source_stamp(os.path.join(config.root, name))
    digest = hashlib.sha1(json.dumps([CACHE_VERSION, name, relevant, stamp], sort_keys=True).encode())
    return f"{name}-{digest.hexdigest()[:10]}.npz"


def load_sequences(names: list[str], config: DataConfig, log=print) -> list[PreparedSequence]:
    """Prepared sequences for ``names`` under ``config.root``, cached in ``config.cache_dir``."""
    os.makedirs(config.cache_dir, exist_ok=True)
    out = []
    for name in names:
        cache = os.path.join(config.cache_dir, _cache_key(name, config))
        if os.path.exists(cache):
            with np.load(cache) as z:
                if "skipped" in z:
                    log(f"  skip {name}: {str(z['skipped'])}")
                    continue
                out.append(PreparedSequence(name, z["features"], z["velocity"], tuple(z["notes"]),
                                            z["valid"], z["heading"] if "heading" in z else None,
                                            z["quat_wxyz"], float(z["gt_lag_s"])))
            continue
        try:
            seq = prepare_sequence(os.path.join(config.root, name), config)
        except RoninError as exc:   # SkippedSequence, or a sequence the readers refuse
            log(f"  skip {name}: {exc}")
            _save_cache(cache, skipped=str(exc))
            continue
        extra = {} if seq.heading is None else {"heading": seq.heading}
        _save_cache(cache, features=seq.features, velocity=seq.velocity, notes=np.array(seq.notes),
                    valid=seq.valid, quat_wxyz=seq.quat_wxyz, gt_lag_s=seq.gt_lag_s, **extra)
        out.append(seq)
    return out


def _save_cache(cache: str, **arrays) -> None:
    # A temporary name of this process's own: two trainings started together fill the same cache.
    tmp = f"{cache}.{os.getpid()}.tmp.npz"
    np.savez(tmp, **arrays)
    os.replace(tmp, cache)


def to_device(features: np.ndarray, quat_wxyz: np.ndarray) -> np.ndarray:
    """(N, 6) world-frame gyro + acceleration turned back into the device frame by the (N, 4)
    device->world orientation they were rotated with: the raw IMU, float32."""
    inverse = Rotation.from_quat(np.asarray(quat_wxyz, dtype=np.float64), scalar_first=True).inv()
    f = features.astype(np.float64)
    return np.concatenate([inverse.apply(f[:, :3]), inverse.apply(f[:, 3:])], axis=1).astype(np.float32)


def read_names(list_path: str) -> list[str]:
    """Sequence names from a list file (``ronin_cli.io.sequence_list.read_list``); a bad list is a
    ``ConfigError``."""
    return read_list(list_path, error=ConfigError)


def part_edges(length, parts: int) -> np.ndarray:
    """Frame offsets (..., parts + 1) that cut a span of ``length`` frames (an int or an array of
    them) into ``parts`` consecutive, equal-as-can-be pieces: ``(k * length) // parts``. The one
    rule the parts' targets and the loss on the network's parts share."""
    return (np.asarray(length)[..., None] * np.arange(parts + 1)) // parts


class WindowBank:
    """All sequences concatenated; windows are (start, length) into strided views.

    ``batch(starts)`` returns inputs (B, 6, window) float32 and targets: the mean ground-truth
    velocity (B, 2) over the last ``target_span`` frames of each window (the whole window for the
    ResNet's strided velocity loss, the integration span for the latent velocity loss).
    """

    def __init__(self, sequences: list[PreparedSequence], window: int, frame: str = "hacf",
                 rate_hz: float = 100.0):
        if not sequences:
            raise ValueError("no training sequences")
        self.window = window
        self.frame = frame
        self.rate_hz = rate_hz
        self.phasor_cumsum = None
        if frame in HEADING_FRAMES:
            self.phasor_cumsum = phasor_cumsum(np.concatenate([s.quat_wxyz for s in sequences]))
        if frame == "device":  # the raw IMU: the world-frame features turned back into the device
            self.features = np.concatenate([to_device(s.features, s.quat_wxyz) for s in sequences], axis=0)
        else:
            self.features = np.concatenate([s.features for s in sequences], axis=0)
        velocity = np.concatenate([s.velocity for s in sequences], axis=0).astype(np.float64)
        valid = np.concatenate([s.valid if s.valid is not None else np.ones(s.features.shape[0], bool)
                                for s in sequences])
        velocity[~valid] = 0.0
        self.cum_invalid = np.concatenate([[0], np.cumsum(~valid)])
        self.speed = np.linalg.norm(velocity, axis=1).astype(np.float32)
        self.heading = np.concatenate([s.heading if s.heading is not None else
                                       np.full(s.features.shape[0], np.nan, np.float32) for s in sequences])
        self.cum_velocity = np.concatenate([np.zeros((1, 2)), np.cumsum(velocity, axis=0)])
        self.motion_heading = None
        if frame == "device":  # IONet's polar targets need the walking direction
            self.motion_heading = np.concatenate([
                motion_heading_rad(s.velocity, rate_hz, s.valid) for s in sequences]).astype(np.float64)
        self.views = np.lib.stride_tricks.sliding_window_view(self.features, window, axis=0)
        bounds = np.cumsum([0] + [s.features.shape[0] for s in sequences])
        self.sequence_bounds = list(zip(bounds[:-1], bounds[1:]))

    def starts(self, stride: int, rng: np.random.Generator | None = None,
               stride_range: tuple[int, int] | None = None) -> np.ndarray:
        """Window starts every ``stride`` frames (random phase with ``rng``) or every k frames,
        k drawn from ``stride_range``, never crossing a sequence boundary."""
        out = []
        for begin, end in self.sequence_bounds:
            last = end - self.window
            if last < begin:
                continue
            if stride_range is not None and rng is not None:
                steps = rng.integers(stride_range[0], stride_range[1] + 1,
                                     size=(last - begin) // stride_range[0] + 2)
                s = begin + int(rng.integers(0, stride_range[0])) + np.concatenate([[0], np.cumsum(steps)])
                out.append(s[s <= last])
            else:
                phase = int(rng.integers(0, stride)) if rng is not None else 0
                out.append(np.arange(begin + phase, last + 1, stride))
        starts = np.concatenate(out).astype(np.int64)
        clean = (self.cum_invalid[starts + self.window] - self.cum_invalid[starts]) == 0
        return starts[clean]

    def stretched_batch(self, starts: np.ndarray, speed: np.ndarray, gravity_m_s2: float = 9.80665,
                        parts: int = 0, stride: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
        """Windows of the same motion played ``speed`` times faster (B,), with their targets.

        Each window is centred where ``starts`` puts it and samples the recording every
        ``speed`` frames (linear interpolation), covering ``speed * window`` frames of it (moved
        inward where that would cross its sequence's ends). A motion replayed s times faster has
        s times the velocity and angular rate and s^2 times the acceleration; gravity, on world z
        in both frames, stays: ``acc' = s^2 (acc - g e_z) + g e_z``. The target is the mean
        velocity over the span covered, times s. Returns inputs (B, 6, window) and targets (B, 2)
        in the bank's frame, as :meth:`batch` does (a window that would cross masked frames keeps
        speed 1: callers drop nothing). With ``parts`` the targets are (B, 1 + parts, 2): the
        span's mean velocity, then that of each of its ``parts`` equal pieces (as
        :meth:`part_velocities` for the whole window), all times s.

        ``stride`` (B,): longer or shorter steps at the same cadence, the other half of a faster
        walk (people walk faster by longer steps and a higher cadence together; ``speed`` alone is
        only the cadence). The motion's horizontal part is scaled by k: the world-frame
        horizontal acceleration and the target velocity times k; the rotation rates and the
        vertical bounce stay.
        """
        w = self.window
        speed = np.asarray(speed, dtype=np.float64)
        bounds = np.array(self.sequence_bounds)
        seq = np.searchsorted(bounds[:, 1], starts, side="right")
        begin, end = bounds[seq, 0], bounds[seq, 1]
        span = np.minimum(speed * w, end - begin - 1.0)
        speed = span / w
        # centre of frames start..start+w-1, moved inward so that the span stays in its sequence
        centre = np.clip(starts + 0.5 * (w - 1), begin + 0.5 * (span - 1), end - 1 - 0.5 * (span - 1))
        lo = np.clip(np.round(centre + 0.5 - 0.5 * span).astype(np.int64), begin, end - 1)
        hi = np.clip(lo + np.round(span).astype(np.int64), lo + 1, end)
        masked = (self.cum_invalid[hi] - self.cum_invalid[lo]) > 0
        if masked.any():  # keep the plain window there (its frames are known clean)
            speed[masked] = 1.0
            centre[masked] = starts[masked] + 0.5 * (w - 1)
            lo[masked], hi[masked] = starts[masked], starts[masked] + w
        position = centre[:, None] + (np.arange(w)[None, :] - 0.5 * (w - 1)) * speed[:, None]  # (B, W)
        base = np.clip(np.floor(position).astype(np.int64), 0, self.features.shape[0] - 2)
        frac = (position - base)[..., None].astype(np.float32)
        x = self.features[base] * (1 - frac) + self.features[base + 1] * frac   # (B, W, 6)
        s = speed[:, None].astype(np.float32)
        x[..., :3] *= s[..., None]
        x[..., 3:] *= (s ** 2)[..., None]
        x[..., 5] += (1 - s ** 2) * gravity_m_s2
        scale = speed if stride is None else speed * np.asarray(stride, dtype=np.float64)
        if stride is not None:
            x[..., 3:5] *= np.asarray(stride, dtype=np.float32)[:, None, None]
        x = np.ascontiguousarray(x.transpose(0, 2, 1))
        y = scale[:, None] * (self.cum_velocity[hi] - self.cum_velocity[lo]) / (hi - lo)[:, None]
        if parts:
            edges = lo[:, None] + part_edges(hi - lo, parts)   # (B, parts + 1)
            pieces = (self.cum_velocity[edges[:, 1:]] - self.cum_velocity[edges[:, :-1]]) \
                / np.maximum(edges[:, 1:] - edges[:, :-1], 1)[..., None]
            y = np.concatenate([y[:, None], scale[:, None, None] * pieces], axis=1)   # (B, 1 + parts, 2)
        if self.phasor_cumsum is not None:
            yaw = span_yaw_rad(self.phasor_cumsum, lo, hi, self.frame)
            x = rotate_windows_about_z(x, -yaw)
            y = rotate_about_z(y, -(yaw[:, None] if parts else yaw))
        return x, y.astype(np.float32)

    def polar_batch(self, starts: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Inputs (B, 6, window) and IONet targets (B, 2): each window's displacement length (m)
        and change of walking direction (rad), as ``ronin_cli.core.polar`` defines them."""
        if self.motion_heading is None:
            raise ValueError("polar targets need a bank in the device frame")
        x = np.ascontiguousarray(self.views[starts], dtype=np.float32)
        end = starts + self.window
        mean_v = (self.cum_velocity[end] - self.cum_velocity[starts]) / self.window
        length = np.linalg.norm(mean_v, axis=1) * self.window / self.rate_hz
        turn = self.motion_heading[end - 1] - self.motion_heading[starts]
        return x, np.stack([length, turn], axis=1).astype(np.float32)

    def heading_batch(self, starts: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Inputs (B, 6, window), per-frame (sin, cos) of the body heading (B, window, 2), and the
        speed at each window's first frame (B,), m/s."""
        x = np.ascontiguousarray(self.views[starts], dtype=np.float32)
        index = starts[:, None] + np.arange(self.window)[None, :]
        h = self.heading[index]
        y = np.stack([np.sin(h), np.cos(h)], axis=-1).astype(np.float32)
        return x, y, self.speed[starts]

    def part_velocities(self, starts: np.ndarray, parts: int, span: int | None = None) -> np.ndarray:
        """(B, parts, 2) float32: the mean ground-truth velocity over each of ``parts`` equal,
        consecutive pieces of every window's last ``span`` frames (default: the whole window), in
        the bank's frame (turned like ``batch``'s target)."""
        span = span or self.window
        edges = (starts + self.window - span)[:, None] + part_edges(span, parts)  # (B, parts + 1)
        length = (edges[:, 1:] - edges[:, :-1])[..., None]
        y = (self.cum_velocity[edges[:, 1:]] - self.cum_velocity[edges[:, :-1]]) / length
        if self.phasor_cumsum is not None:
            yaw = window_yaw_rad(self.phasor_cumsum, starts, self.window, self.frame)
            y = rotate_about_z(y, -yaw[:, None])
        return y.astype(np.float32)

    def target_speed(self, starts: np.ndarray, target_span: int | None = None) -> np.ndarray:
        """(B,) m/s: the speed of ``batch``'s target velocity for each start (no inputs read)."""
        span = target_span or self.window
        end = starts + self.window
        return np.linalg.norm((self.cum_velocity[end] - self.cum_velocity[end - span]) / span, axis=1)

    def batch(self, starts: np.ndarray, target_span: int | None = None) -> tuple[np.ndarray, np.ndarray]:
        """Inputs (B, 6, window) and target velocities (B, 2), both in the bank's frame (a
        ``device_heading`` bank turns each window and its target by minus its device heading,
        exactly as the runtime does)."""
        span = target_span or self.window
        x = np.ascontiguousarray(self.views[starts], dtype=np.float32)
        end = starts + self.window
        y = (self.cum_velocity[end] - self.cum_velocity[end - span]) / span
        if self.phasor_cumsum is not None:
            yaw = window_yaw_rad(self.phasor_cumsum, starts, self.window, self.frame)
            x = rotate_windows_about_z(x, -yaw)
            y = rotate_about_z(y, -yaw)
        return x, y.astype(np.float32)
