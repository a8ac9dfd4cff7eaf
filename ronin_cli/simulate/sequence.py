"""One simulated sequence: plan, gait, placements, then the sensors and the ground truth."""

from __future__ import annotations

import math
from collections.abc import Iterator
from dataclasses import dataclass, field, replace

import numpy as np

from ronin_cli.imulog import GRAVITY_M_S2
from ronin_cli.simulate.config import SimConfig, SimSequence, Subject
from ronin_cli.simulate.placements import placement_pose, placement_schedule
from ronin_cli.simulate.rotations import about, body_angular_rate, nlerp, rotation, wxyz
from ronin_cli.simulate.signals import smooth, smoothstep
from ronin_cli.simulate.walk import walk_plan

DEFAULT_CONFIG = SimConfig()

# A walk longer than SEGMENT_S is simulated as consecutive segments of at most that length (memory
# then stays that of one segment, however long the walk): the walker stands still for JOIN_STAND_S
# at the end of one and the start of the next, where the motion joins without a jump (position,
# direction, sensor biases and drifts carry over; the phone is re-gripped with the usual blend).
SEGMENT_S = 600.0
JOIN_STAND_S = 3.0


@dataclass
class _Carry:
    """What one segment hands the next: the walk's constants and where its motion ended."""

    subject: Subject
    gyro_bias: np.ndarray
    acc_bias: np.ndarray
    gyro_scale: np.ndarray
    acc_scale: np.ndarray
    yaw_offset: float
    drift_rate: float
    tracker_yaw: float
    direction: float = 0.0
    body_xy: np.ndarray = field(default_factory=lambda: np.zeros(2))
    phase: float = 0.0
    bias_walk: np.ndarray = field(default_factory=lambda: np.zeros(3))
    wander: float = 0.0
    phone_pos: np.ndarray = field(default_factory=lambda: np.zeros(3))
    phone_quat: np.ndarray = field(default_factory=lambda: np.array([1.0, 0.0, 0.0, 0.0]))


def simulate_walk(config: SimConfig = DEFAULT_CONFIG) -> SimSequence:
    """Simulate one sequence (see the module docstring); a walk longer than ``SEGMENT_S`` is
    its segments (``simulate_segments``) joined into one."""
    pieces = list(simulate_segments(config))
    return pieces[0] if len(pieces) == 1 else _joined(pieces)


def simulate_segments(config: SimConfig = DEFAULT_CONFIG) -> Iterator[SimSequence]:
    """The walk of ``config`` as consecutive pieces on one clock (one piece up to ``SEGMENT_S``),
    each made only when asked for: a writer that takes them one at a time holds one segment."""
    rng = np.random.default_rng(config.seed)
    n = int(config.duration_s * config.rate_hz) + 1
    count = 1 if config.duration_s <= SEGMENT_S else math.ceil(config.duration_s / SEGMENT_S)
    bounds = np.linspace(0, n, count + 1).round().astype(int)
    carry = None
    for k in range(count):
        piece, carry = _segment(config, rng, int(bounds[k]), int(bounds[k + 1] - bounds[k]), carry, k == count - 1)
        yield piece
        del piece   # not held while the next one is made


def _segment(config: SimConfig, rng, first: int, n: int, carry: _Carry | None,
             last: bool) -> tuple[SimSequence, _Carry]:
    """Samples ``first`` .. ``first + n - 1`` of the walk, from where ``carry`` left it (None: the
    walk's start, its constants drawn here), and what the next segment starts from."""
    subject = carry.subject if carry else (config.subject or Subject.draw(rng, f"subject{config.seed}"))
    rate = config.rate_hz
    dt = 1.0 / rate
    t = (first + np.arange(n)) * dt

    plan_config = config if carry is None else replace(config, start_standing_s=JOIN_STAND_S)
    plan = walk_plan(rng, n, rate, plan_config, end_standing_s=0.0 if last else JOIN_STAND_S)
    direction = (carry.direction if carry else rng.uniform(-np.pi, np.pi)) + np.cumsum(plan.turn) * dt
    heading = direction + plan.offset
    move = np.stack([np.cos(direction), np.sin(direction)], axis=1)
    body_xy = np.cumsum(plan.speed[:, None] * move, axis=0) * dt
    if carry:
        body_xy += carry.body_xy

    step_hz = subject.cadence_scale * ((0.9 + 0.8 * np.minimum(plan.speed, 1.8)) * (1 - plan.running)
                                       + (2.6 + 0.1 * plan.speed) * plan.running)
    phase = 2 * np.pi * np.cumsum(step_hz) * dt + (carry.phase if carry else 0.0)
    gait = np.clip(plan.speed / 0.5, 0.0, 1.0)
    bounce_amp = subject.bounce_m * (1 + 1.5 * plan.running) * gait
    chest_z = (0.75 * subject.height_m - 0.45 * plan.sit + bounce_amp * np.cos(phase)
               + 0.05 * bounce_amp * np.cos(2 * phase))
    fwd = np.stack([np.cos(heading), np.sin(heading)], 1)
    left = np.stack([-np.sin(heading), np.cos(heading)], 1)
    # Inverted pendulum: the body is slowest at the top of its bounce (phase 0) and fastest at the
    # bottom, so its forward offset is -sin(phase); the forward acceleration then leads the vertical
    # by a quarter step, as on OxIOD's real walks (+1.4 rad measured). With the sign reversed the
    # walks look played backwards, and networks trained on real walks read them as walking backwards.
    chest_xy = (body_xy - (0.3 * subject.bounce_m * gait * np.sin(phase))[:, None] * fwd
                + (subject.sway_m * gait * np.sin(phase / 2))[:, None] * left)

    schedule = placement_schedule(rng, n, rate, config)
    previous = (carry.phone_pos, carry.phone_quat) if carry else None
    phone, device_quat = _placed_phone(schedule, rng, chest_xy, chest_z, heading, phase, gait, subject, rate,
                                       previous)

    true_gyro = body_angular_rate(t, device_quat)
    acc_world = np.gradient(np.gradient(phone, t, axis=0), t, axis=0)
    true_acc_device = rotation(device_quat).inv().apply(acc_world + np.array([0.0, 0.0, GRAVITY_M_S2]))

    if carry is None:
        carry = _Carry(subject=subject, gyro_bias=rng.normal(0.0, config.gyro_bias_rad_s, 3),
                       acc_bias=rng.normal(0.0, config.acc_bias_m_s2, 3),
                       gyro_scale=1 + rng.normal(0, config.scale_error, 3),
                       acc_scale=1 + rng.normal(0, config.scale_error, 3), yaw_offset=0.0, drift_rate=0.0,
                       tracker_yaw=0.0)
        fresh = True
    else:
        fresh = False
    bias_walk = np.cumsum(rng.normal(0.0, config.gyro_bias_walk_rad_s2 * np.sqrt(dt), (n, 3)), axis=0) + carry.bias_walk
    gyro = (carry.gyro_scale * true_gyro + carry.gyro_bias + bias_walk
            + rng.normal(0.0, config.gyro_noise_rad_s, (n, 3)))
    acc = carry.acc_scale * true_acc_device + carry.acc_bias + rng.normal(0.0, config.acc_noise_m_s2, (n, 3))

    if fresh:
        carry.yaw_offset = float(rng.uniform(-np.pi, np.pi))
        carry.drift_rate = np.radians(rng.uniform(*config.yaw_drift_deg_per_10min)) * rng.choice([-1, 1]) / 600.0
    wander = smooth(np.cumsum(rng.normal(0, np.radians(0.02), n)), 2.0 * rate)
    yaw = carry.yaw_offset + carry.drift_rate * t + wander - wander[0]
    if not fresh:   # the wander goes on from where the segment before left it
        yaw += carry.wander
    game_rv = wxyz(about(2, yaw) * rotation(device_quat))

    if fresh:
        carry.tracker_yaw = float(rng.normal(0.0, np.radians(5.0)))
    body_pos = np.concatenate([chest_xy, chest_z[:, None]], axis=1)
    body_quat = wxyz(about(2, heading + carry.tracker_yaw) * about(1, np.radians(3.0) * np.sin(phase) * gait))
    piece = SimSequence(
        config=config, subject=subject, time_s=t, gyro_rad_s=gyro, acc_m_s2=acc, game_rv_wxyz=game_rv,
        device_quat_wxyz=device_quat, phone_pos_m=phone, body_pos_m=body_pos, body_quat_wxyz=body_quat,
        body_heading_rad=np.angle(np.exp(1j * heading)), true_gyro_rad_s=true_gyro,
        true_acc_world_m_s2=acc_world, yaw_offset_rad=carry.yaw_offset, tracker_yaw_rad=carry.tracker_yaw,
        gyro_bias_rad_s=carry.gyro_bias, acc_bias_m_s2=carry.acc_bias, acc_scale=carry.acc_scale,
        placement_schedule=tuple(((first + start) / rate, name) for start, name in schedule), motion=plan.motion,
    )
    carry = replace(carry, direction=float(direction[-1]), body_xy=body_xy[-1].copy(), phase=float(phase[-1]),
                    bias_walk=bias_walk[-1].copy(), wander=carry.wander + float(wander[-1] - wander[0]),
                    phone_pos=phone[-1].copy(),
                    phone_quat=device_quat[-1].copy())
    return piece, carry


def _joined(pieces: list[SimSequence]) -> SimSequence:
    """One SimSequence of consecutive pieces."""
    def cat(name: str) -> np.ndarray:
        return np.concatenate([getattr(p, name) for p in pieces])

    motion = None if pieces[0].motion is None else cat("motion")
    return replace(pieces[0], time_s=cat("time_s"), gyro_rad_s=cat("gyro_rad_s"), acc_m_s2=cat("acc_m_s2"),
                   game_rv_wxyz=cat("game_rv_wxyz"), device_quat_wxyz=cat("device_quat_wxyz"),
                   phone_pos_m=cat("phone_pos_m"), body_pos_m=cat("body_pos_m"), body_quat_wxyz=cat("body_quat_wxyz"),
                   body_heading_rad=cat("body_heading_rad"), true_gyro_rad_s=cat("true_gyro_rad_s"),
                   true_acc_world_m_s2=cat("true_acc_world_m_s2"), motion=motion,
                   placement_schedule=tuple(entry for p in pieces for entry in p.placement_schedule))


# Seconds of walk a placement's pose is computed from before it begins: its lagging followers (a
# bag trails the body by up to 0.8 s) settle from their start in 8 s, so the pose has no start-up.
POSE_WARMUP_S = 8.0
BLEND_S = 1.5   # a change of placement blends the old pose into the new one over this time


def _placed_phone(schedule, rng, chest_xy, chest_z, heading, phase, gait, subject, rate, previous=None):
    """(N, 3) world position and (N, 4) device->world quaternion of the phone through the
    placement ``schedule`` [(start sample, placement), ...]. One pose per placement occurrence
    (the grip is drawn afresh whenever the phone is placed), computed only over the samples it
    is seen in (from ``POSE_WARMUP_S`` before its start to the end of the next one's blend), so
    time and memory grow linearly with the walk; each change blends over ``BLEND_S``. ``previous``:
    the (3,) position and (4,) quaternion the phone had just before (an earlier segment's last),
    held and blended from as a change of placement is."""
    n = heading.shape[0]
    blend = int(BLEND_S * rate)
    warmup = int(POSE_WARMUP_S * rate)
    phone = np.empty((n, 3))
    quat = np.empty((n, 4))
    if previous is not None:
        phone[:], quat[:] = previous
    for k, (start, name) in enumerate(schedule):
        stop = min(n, schedule[k + 1][0] + blend) if k + 1 < len(schedule) else n
        lo = max(0, start - warmup)
        seen = slice(lo, stop)
        pos_k, quat_k = placement_pose(name, rng, chest_xy[seen], chest_z[seen], heading[seen], phase[seen],
                                       gait[seen], subject, rate)
        pos_k, quat_k = pos_k[start - lo:], quat_k[start - lo:]
        end = start if k == 0 and previous is None else min(start + blend, stop)   # the blend from the previous pose
        if end > start:
            w = smoothstep(np.arange(end - start) / blend)
            # one sign for the new pose's whole track, the one that holds half-way through the blend
            middle = int(np.argmin(np.abs(w - 0.5)))
            if float(np.sum(quat[start + middle] * quat_k[middle])) < 0:
                quat_k = -quat_k
            phone[start:end] += w[:, None] * (pos_k[:end - start] - phone[start:end])
            quat[start:end] = nlerp(quat[start:end], quat_k[:end - start], w)
        phone[end:stop] = pos_k[end - start:]
        quat[end:stop] = quat_k[end - start:]
    return phone, quat
