"""A pedestrian IMU simulator (numpy only) that writes the RoNIN dataset layout. SYNTHETIC data.

Model, in order:
1. A walk plan per subject: straight walks and turns of many radii at 0.3-1.8 m/s, speed
   changes, standing, sitting, short backward and sideways walks, turns on the spot and a little
   running. Commands are piecewise constant and smoothed with Gaussian kernels, so the body's
   acceleration stays human. The body heading follows the walking direction, except when
   stepping backward (heading = direction + 180 deg) or sideways (+-90 deg).
2. Gait, per subject (height, cadence, bounce, sway, arm swing): step frequency tied to speed;
   the chest bounces at the step frequency, surges forward and sways sideways at the stride
   frequency; a second harmonic sharpens the heel strikes; running raises cadence and bounce.
3. Phone placements, changed within a sequence every 20-90 s with a 1.5 s blend (picking the
   phone up, putting it away): ``reading`` (in front of the chest, screen tilted up, held in
   portrait or either landscape grip, the hand's yaw wandering), ``swing`` (in a swinging hand:
   a pendulum at the stride frequency, screen in or out), ``pocket`` (front trouser pocket,
   following the thigh, any of four ways round and twisted about the thigh), ``bag`` (lagging
   the body, jiggling, any orientation, slowly turning as the bag's contents shift) and ``body``
   (fixed to the torso, any way round). Every placement draws its grip afresh, so each time the
   phone is put away or picked up its yaw relative to the body changes: this is what makes the
   heading hard (a device heading aligned on the first seconds is soon wrong).
4. Sensors at ``rate_hz``: specific force (gravity included) and angular rate in the device frame
   from the exact motion, with per-device scale error, bias, gyro bias random walk and white
   noise; a game-rotation-vector orientation with an arbitrary yaw origin and a slow yaw drift
   (10-20 deg over 10 minutes, the paper's figure for Android's game rotation vector).
5. Ground truth as the RoNIN dataset has it: the body-mounted tracker's position and orientation
   (``pose/tango_pos``, ``pose/tango_ori``, tracker mounted with a small yaw to the body), the
   body heading (``pose/body_heading``), and ``info.json`` with the calibration (gyro bias and
   accelerometer bias/scale, as measured, i.e. with small errors) and the alignments.
"""

from __future__ import annotations

import json
import os
from dataclasses import asdict, dataclass, field

import numpy as np

from ronin_cli.imulog import GRAVITY_M_S2

PLACEMENTS = ("reading", "swing", "pocket", "bag", "body")
MOTIONS = ("straight", "turn", "stand", "sit", "backward", "sideways", "spin", "run")


@dataclass(frozen=True)
class Subject:
    """Gait parameters of one simulated person."""

    name: str = "subject0"
    height_m: float = 1.75
    cadence_scale: float = 1.0    # multiplies the step frequency
    bounce_m: float = 0.018       # vertical chest bounce amplitude while walking
    sway_m: float = 0.02          # lateral sway amplitude
    arm_swing_deg: float = 30.0

    @staticmethod
    def draw(rng: np.random.Generator, name: str) -> Subject:
        height = float(rng.uniform(1.55, 1.95))
        return Subject(name=name, height_m=height, cadence_scale=float(rng.uniform(0.88, 1.12) * 1.75 / height) ** 0.5,
                       bounce_m=float(rng.uniform(0.01, 0.025)), sway_m=float(rng.uniform(0.01, 0.035)),
                       arm_swing_deg=float(rng.uniform(15.0, 40.0)))


@dataclass(frozen=True)
class SimConfig:
    duration_s: float = 120.0
    rate_hz: float = 200.0
    seed: int = 0
    subject: Subject | None = None                       # None: drawn from the seed
    speed_range_m_s: tuple[float, float] = (0.5, 1.6)    # walking (backward/sideways: 0.3-0.8, running: 2-3)
    motion_weights: tuple[float, ...] = (0.34, 0.22, 0.08, 0.03, 0.06, 0.06, 0.08, 0.04)  # MOTIONS order
    placements: tuple[str, ...] = PLACEMENTS             # allowed placements
    placement_dwell_s: tuple[float, float] = (20.0, 90.0)
    start_standing_s: float = 3.0
    gyro_noise_rad_s: float = 0.01
    gyro_bias_rad_s: float = 0.005
    gyro_bias_walk_rad_s2: float = 2e-5
    acc_noise_m_s2: float = 0.05
    acc_bias_m_s2: float = 0.08
    scale_error: float = 0.01
    calibration_error: float = 0.1                      # relative error of the recorded calibration
    yaw_drift_deg_per_10min: tuple[float, float] = (10.0, 20.0)


@dataclass(frozen=True)
class SimSequence:
    """All arrays on one (N,) clock ``time_s``; world = the tracker's world frame, z up."""

    config: SimConfig
    subject: Subject
    time_s: np.ndarray
    gyro_rad_s: np.ndarray          # (N, 3) measured, device frame
    acc_m_s2: np.ndarray            # (N, 3) measured, device frame, gravity included
    game_rv_wxyz: np.ndarray        # (N, 4) device -> drifting game world
    device_quat_wxyz: np.ndarray    # (N, 4) true device -> world
    phone_pos_m: np.ndarray         # (N, 3) true phone position
    body_pos_m: np.ndarray          # (N, 3) tracker position (ground truth)
    body_quat_wxyz: np.ndarray      # (N, 4) tracker orientation
    body_heading_rad: np.ndarray    # (N,) body heading
    true_gyro_rad_s: np.ndarray     # (N, 3) noise-free angular rate, device frame
    true_acc_world_m_s2: np.ndarray  # (N, 3) phone acceleration, world (no gravity)
    yaw_offset_rad: float           # game world yaw relative to the world at t = 0
    tracker_yaw_rad: float          # tracker heading minus body heading (mounting)
    gyro_bias_rad_s: np.ndarray     # (3,) initial gyro bias
    acc_bias_m_s2: np.ndarray       # (3,)
    acc_scale: np.ndarray           # (3,) true scale factors (1 + error)
    placement_schedule: tuple[tuple[float, str], ...] = field(default=())
    motion: np.ndarray | None = None  # (N,) index into MOTIONS of the commanded motion


# --- small quaternion helpers (w, x, y, z), numpy only ---

def _qmul(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    aw, ax, ay, az = np.moveaxis(a, -1, 0)
    bw, bx, by, bz = np.moveaxis(b, -1, 0)
    return np.stack([aw * bw - ax * bx - ay * by - az * bz,
                     aw * bx + ax * bw + ay * bz - az * by,
                     aw * by - ax * bz + ay * bw + az * bx,
                     aw * bz + ax * by - ay * bx + az * bw], axis=-1)


def _qabout(axis: int, angle) -> np.ndarray:
    angle = np.asarray(angle, dtype=np.float64)
    q = np.zeros(angle.shape + (4,))
    q[..., 0] = np.cos(angle / 2)
    q[..., 1 + axis] = np.sin(angle / 2)
    return q


def _qconj(q: np.ndarray) -> np.ndarray:
    return q * np.array([1.0, -1.0, -1.0, -1.0])


def _qrotate(q: np.ndarray, v: np.ndarray) -> np.ndarray:
    """Rotate (N, 3) vectors by (N, 4) or (4,) unit quaternions."""
    q = np.broadcast_to(q, v.shape[:-1] + (4,))
    w, u = q[..., :1], q[..., 1:]
    t = 2.0 * np.cross(u, v)
    return v + w * t + np.cross(u, t)


def _qfrom_matrix(m: np.ndarray) -> np.ndarray:
    """Unit quaternion of a proper rotation matrix (3, 3) whose columns are the rotated axes."""
    # Shepperd's method: start from the largest of w^2, x^2, y^2, z^2 for numerical safety.
    trace = np.trace(m)
    candidates = np.array([trace, m[0, 0], m[1, 1], m[2, 2]])
    k = int(np.argmax(candidates))
    if k == 0:
        w = 0.5 * np.sqrt(1 + trace)
        q = [w, (m[2, 1] - m[1, 2]) / (4 * w), (m[0, 2] - m[2, 0]) / (4 * w), (m[1, 0] - m[0, 1]) / (4 * w)]
    else:
        i, j, m3 = k - 1, k % 3, (k + 1) % 3
        v = np.zeros(3)
        v[i] = 0.5 * np.sqrt(1 + m[i, i] - m[j, j] - m[m3, m3])
        v[j] = (m[j, i] + m[i, j]) / (4 * v[i])
        v[m3] = (m[m3, i] + m[i, m3]) / (4 * v[i])
        q = [(m[m3, j] - m[j, m3]) / (4 * v[i]), *v]
    quat = np.asarray(q)
    return quat / np.linalg.norm(quat)


def _nlerp(a: np.ndarray, b: np.ndarray, w: np.ndarray) -> np.ndarray:
    b = np.where((np.sum(a * b, axis=-1) < 0)[..., None], -b, b)
    q = (1 - w)[..., None] * a + w[..., None] * b
    return q / np.linalg.norm(q, axis=-1, keepdims=True)


def body_angular_rate(time_s: np.ndarray, quat_wxyz: np.ndarray) -> np.ndarray:
    """(N, 3) body-frame angular rate of a smooth (N, 4) quaternion track: 2 vec(q* dq/dt)."""
    q = quat_wxyz.copy()
    flip = np.concatenate([[False], np.sum(q[1:] * q[:-1], axis=1) < 0])
    q[np.cumsum(flip) % 2 == 1] *= -1  # keep the track continuous (q and -q are one rotation)
    q_dot = np.gradient(q, time_s, axis=0)
    return 2.0 * _qmul(_qconj(q), q_dot)[:, 1:]


def _smooth(values: np.ndarray, sigma_samples: float) -> np.ndarray:
    radius = max(1, int(4 * sigma_samples))
    kernel = np.exp(-0.5 * (np.arange(-radius, radius + 1) / sigma_samples) ** 2)
    kernel /= kernel.sum()
    return np.convolve(np.pad(values, radius, mode="edge"), kernel, mode="valid")


def _lag(values: np.ndarray, tau_s: float, rate_hz: float) -> np.ndarray:
    """First-order low-pass (a lagging follower), causal; (N,) or (N, C). A convolution with the
    filter's truncated exponential impulse response, so no per-sample loop."""
    length = int(8 * tau_s * rate_hz) + 1
    kernel = np.exp(-np.arange(length) / (tau_s * rate_hz))
    kernel /= kernel.sum()
    flat = values.reshape(values.shape[0], -1)
    padded = np.concatenate([np.repeat(flat[:1], length - 1, axis=0), flat], axis=0)
    out = np.stack([np.convolve(padded[:, c], kernel, mode="valid") for c in range(flat.shape[1])], 1)
    return out.reshape(values.shape)


def _wander(rng: np.random.Generator, n: int, std_rad: float, timescale_s: float, rate_hz: float) -> np.ndarray:
    """(N,) slow zero-mean angle wander: white noise smoothed over ``timescale_s``, scaled to a
    standard deviation of about ``std_rad`` (a hand's or a bag's slow turning)."""
    sigma = timescale_s * rate_hz
    x = _smooth(rng.normal(size=n), sigma)
    return x * (std_rad * np.sqrt(2 * np.sqrt(np.pi) * sigma))


def _smoothstep(x: np.ndarray) -> np.ndarray:
    x = np.clip(x, 0.0, 1.0)
    return x * x * (3 - 2 * x)


@dataclass
class _Plan:
    speed: np.ndarray       # (N,) m/s along the motion direction (>= 0)
    turn: np.ndarray        # (N,) rad/s of the motion direction
    offset: np.ndarray      # (N,) body heading minus motion direction, rad
    sit: np.ndarray         # (N,) 0..1
    running: np.ndarray     # (N,) 0..1
    motion: np.ndarray      # (N,) int index into MOTIONS


def _walk_plan(rng: np.random.Generator, n: int, rate: float, config: SimConfig) -> _Plan:
    speed, turn, offset = np.zeros(n), np.zeros(n), np.zeros(n)
    sit, running, motion = np.zeros(n), np.zeros(n), np.full(n, MOTIONS.index("stand"))
    weights = np.asarray(config.motion_weights, dtype=float)
    weights /= weights.sum()
    lo, hi = config.speed_range_m_s
    walking = rng.uniform(lo, hi)
    i = int(config.start_standing_s * rate)
    while i < n:
        kind = MOTIONS[int(rng.choice(len(MOTIONS), p=weights))]
        if rng.random() < 0.4:
            walking = rng.uniform(lo, hi)  # speed changes between segments
        if kind == "straight":
            length = int(rng.uniform(3.0, 15.0) * rate)
            speed[i:i + length] = walking
        elif kind == "turn":
            angle = rng.choice([-1, 1]) * rng.uniform(np.pi / 8, np.pi)
            radius = rng.uniform(0.5, 10.0)
            length = max(int(abs(angle) * radius / walking * rate), int(1.0 * rate))
            speed[i:i + length] = walking
            turn[i:i + length] = angle / (length / rate)
        elif kind == "stand":
            length = int(rng.uniform(1.5, 8.0) * rate)
        elif kind == "sit":
            length = int(rng.uniform(8.0, 30.0) * rate)
            sit[i + int(rate):i + length - int(rate)] = 1.0
        elif kind in ("backward", "sideways"):
            length = int(rng.uniform(2.0, 6.0) * rate)
            speed[i:i + length] = rng.uniform(0.3, 0.8)
            offset[i:i + length] = np.pi if kind == "backward" else rng.choice([-1, 1]) * np.pi / 2
        elif kind == "spin":
            angle = rng.choice([-1, 1]) * rng.uniform(np.pi / 2, 2 * np.pi)
            length = int(abs(angle) / rng.uniform(0.8, 2.0) * rate) + 1
            turn[i:i + length] = angle / (length / rate)
        else:  # run
            length = int(rng.uniform(5.0, 15.0) * rate)
            speed[i:i + length] = rng.uniform(2.0, 3.0)
            running[i:i + length] = 1.0
        motion[i:i + length] = MOTIONS.index(kind)
        i += length
    return _Plan(speed=_smooth(speed, 0.5 * rate), turn=_smooth(turn, 0.25 * rate),
                 offset=_smooth(offset, 0.4 * rate), sit=_smooth(sit, 0.6 * rate),
                 running=_smooth(running, 0.5 * rate), motion=motion)


def _placement_schedule(rng, n: int, rate: float, config: SimConfig) -> list[tuple[int, str]]:
    allowed = list(config.placements)
    schedule = [(0, str(rng.choice(allowed)))]
    i = int(rng.uniform(*config.placement_dwell_s) * rate)
    while i < n and len(allowed) > 1:
        choices = [p for p in allowed if p != schedule[-1][1]]
        schedule.append((i, str(rng.choice(choices))))
        i += int(rng.uniform(*config.placement_dwell_s) * rate)
    return schedule


def _placement_pose(name: str, rng, body_xy, chest_z, heading, phase, gait, subject, rate):
    """World position (N, 3) and device->world quaternion (N, 4) of the phone in one placement."""
    n = heading.shape[0]
    yaw = _qabout(2, heading)
    fwd = np.stack([np.cos(heading), np.sin(heading), np.zeros(n)], 1)
    left = np.stack([-np.sin(heading), np.cos(heading), np.zeros(n)], 1)
    up = np.array([0.0, 0.0, 1.0])
    base = np.concatenate([body_xy, chest_z[:, None]], axis=1)

    def at(f, lateral, u):
        return base + f[:, None] * fwd + lateral[:, None] * left + u[:, None] * up

    zeros = np.zeros(n)
    stride = phase / 2  # one stride = two steps
    if name == "reading":
        wobble = np.radians(2.0) * np.sin(phase) * gait
        tilt = np.radians(rng.uniform(25.0, 50.0)) + wobble
        grip = float(rng.choice([0.0, np.pi / 2, -np.pi / 2], p=[0.6, 0.2, 0.2]))  # portrait / landscape
        hand_yaw = (rng.normal(0.0, np.radians(15.0)) + _wander(rng, n, np.radians(15.0), 3.0, rate)
                    + np.radians(3.0) * np.sin(stride) * gait)
        rel = _qmul(_qmul(_qabout(2, -np.pi / 2 + hand_yaw), _qabout(0, tilt)), _qabout(2, grip))
        pos = at(0.3 + 0.01 * np.sin(phase) * gait, -0.05 + zeros, -0.25 + 0.005 * np.cos(phase) * gait)
    elif name == "swing":
        side = rng.choice([-1.0, 1.0])
        swing = np.radians(subject.arm_swing_deg) * np.sin(stride) * gait
        arm = 0.6
        pos = at(arm * np.sin(swing), side * 0.22 + zeros, -0.12 - arm * np.cos(swing))
        # Columns: device x, y (top edge, pointing down), z (screen, facing away from the body).
        hanging = _qfrom_matrix(np.array([[side, 0.0, 0.0], [0.0, 0.0, -1.0], [0.0, side, 0.0]]).T)
        if rng.random() < 0.5:
            hanging = _qmul(hanging, _qabout(1, np.pi))  # screen towards the leg
        twist = _qabout(2, rng.normal(0.0, np.radians(20.0)))  # the wrist's turn about the arm
        rel = _qmul(_qmul(_qabout(1, swing), twist), np.broadcast_to(hanging, (n, 4)))
    elif name == "pocket":
        side = rng.choice([-1.0, 1.0])
        thigh = np.radians(28.0) * np.sin(stride + (np.pi if side > 0 else 0.0)) * gait
        hip = -0.25 * subject.height_m
        pos = at(0.06 + 0.25 * np.sin(thigh), side * 0.12 + zeros, hip - 0.25 * np.cos(thigh))
        upright = _qfrom_matrix(np.array([[0.0, 1.0, 0.0], [0.0, 0.0, 1.0], [1.0, 0.0, 0.0]]).T)
        flips = [np.array([1.0, 0, 0, 0]), _qabout(2, np.pi), _qabout(0, np.pi), _qabout(1, np.pi)]
        fixed = _qmul(upright, flips[int(rng.integers(0, 4))])
        twist = _qabout(2, rng.uniform(-np.pi / 4, np.pi / 4))  # twisted about the thigh in the pocket
        rel = _qmul(_qmul(_qabout(1, -thigh), twist), np.broadcast_to(fixed, (n, 4)))
    elif name == "bag":
        heading_lag = _lag(np.unwrap(heading), 0.8, rate)
        yaw = _qabout(2, heading_lag)
        fwd_l = np.stack([np.cos(heading_lag), np.sin(heading_lag), np.zeros(n)], 1)
        left_l = np.stack([-np.sin(heading_lag), np.cos(heading_lag), np.zeros(n)], 1)
        jiggle = 1.5 * subject.bounce_m * np.cos(phase - 0.8) * gait
        centre = _lag(base, 0.25, rate)
        pos = centre + (-0.1) * fwd_l + rng.choice([-1, 1]) * 0.3 * left_l + (-0.15 + jiggle)[:, None] * up
        q = rng.normal(size=4)
        fixed = q / np.linalg.norm(q)
        swing = np.radians(8.0) * np.sin(phase - 0.5) * gait
        shift = _qabout(2, _wander(rng, n, np.radians(40.0), 20.0, rate))  # contents settle and turn
        rel = _qmul(_qmul(_qabout(0, swing), shift), np.broadcast_to(fixed, (n, 4)))
    elif name == "body":
        upright = _qfrom_matrix(np.array([[0.0, 1.0, 0.0], [0.0, 0.0, 1.0], [1.0, 0.0, 0.0]]).T)
        tilt = np.radians(rng.uniform(-10, 10)) + np.radians(1.5) * np.sin(phase) * gait
        way = _qabout(1, float(rng.choice([0.0, np.pi])))  # screen out or in (armband, clip)
        rel = _qmul(_qmul(_qabout(1, tilt), np.broadcast_to(upright, (n, 4))), way)
        pos = at(0.12 + zeros, -0.1 + zeros, 0.0 + zeros)
    else:
        raise ValueError(f"unknown placement {name!r} (choose from {', '.join(PLACEMENTS)})")
    return pos, _qmul(yaw, rel)


def simulate_walk(config: SimConfig = SimConfig()) -> SimSequence:
    """Simulate one sequence (see the module docstring)."""
    rng = np.random.default_rng(config.seed)
    subject = config.subject or Subject.draw(rng, f"subject{config.seed}")
    rate = config.rate_hz
    dt = 1.0 / rate
    n = int(config.duration_s * rate) + 1
    t = np.arange(n) * dt

    plan = _walk_plan(rng, n, rate, config)
    direction = rng.uniform(-np.pi, np.pi) + np.cumsum(plan.turn) * dt
    heading = direction + plan.offset
    move = np.stack([np.cos(direction), np.sin(direction)], axis=1)
    body_xy = np.cumsum(plan.speed[:, None] * move, axis=0) * dt

    step_hz = subject.cadence_scale * ((0.9 + 0.8 * np.minimum(plan.speed, 1.8)) * (1 - plan.running)
                                       + (2.6 + 0.1 * plan.speed) * plan.running)
    phase = 2 * np.pi * np.cumsum(step_hz) * dt
    gait = np.clip(plan.speed / 0.5, 0.0, 1.0)
    bounce_amp = subject.bounce_m * (1 + 1.5 * plan.running) * gait
    chest_z = (0.75 * subject.height_m - 0.45 * plan.sit + bounce_amp * np.cos(phase)
               + 0.05 * bounce_amp * np.cos(2 * phase))
    fwd = np.stack([np.cos(heading), np.sin(heading)], 1)
    left = np.stack([-np.sin(heading), np.cos(heading)], 1)
    chest_xy = (body_xy + (0.3 * subject.bounce_m * gait * np.sin(phase + 0.5))[:, None] * fwd
                + (subject.sway_m * gait * np.sin(phase / 2))[:, None] * left)

    schedule = _placement_schedule(rng, n, rate, config)
    # One pose per placement *occurrence*: the grip is drawn afresh whenever the phone is placed.
    poses = [_placement_pose(name, rng, chest_xy, chest_z, heading, phase, gait, subject, rate)
             for _, name in schedule]
    phone, device_quat = (a.copy() for a in poses[0])
    blend = int(1.5 * rate)
    for (start, _name), (pos_b, quat_b) in zip(schedule[1:], poses[1:]):
        w = _smoothstep((np.arange(n) - start) / blend)
        phone = phone + w[:, None] * (pos_b - phone)
        device_quat = _nlerp(device_quat, quat_b, w)

    true_gyro = body_angular_rate(t, device_quat)
    acc_world = np.gradient(np.gradient(phone, t, axis=0), t, axis=0)
    true_acc_device = _qrotate(_qconj(device_quat), acc_world + np.array([0.0, 0.0, GRAVITY_M_S2]))

    gyro_bias = rng.normal(0.0, config.gyro_bias_rad_s, 3)
    acc_bias = rng.normal(0.0, config.acc_bias_m_s2, 3)
    gyro_scale = 1 + rng.normal(0, config.scale_error, 3)
    acc_scale = 1 + rng.normal(0, config.scale_error, 3)
    bias_walk = np.cumsum(rng.normal(0.0, config.gyro_bias_walk_rad_s2 * np.sqrt(dt), (n, 3)), axis=0)
    gyro = gyro_scale * true_gyro + gyro_bias + bias_walk + rng.normal(0.0, config.gyro_noise_rad_s, (n, 3))
    acc = acc_scale * true_acc_device + acc_bias + rng.normal(0.0, config.acc_noise_m_s2, (n, 3))

    yaw_offset = float(rng.uniform(-np.pi, np.pi))
    drift_rate = np.radians(rng.uniform(*config.yaw_drift_deg_per_10min)) * rng.choice([-1, 1]) / 600.0
    wander = _smooth(np.cumsum(rng.normal(0, np.radians(0.02), n)), 2.0 * rate)
    game_rv = _qmul(_qabout(2, yaw_offset + drift_rate * t + wander - wander[0]), device_quat)

    tracker_yaw = float(rng.normal(0.0, np.radians(5.0)))
    body_pos = np.concatenate([chest_xy, chest_z[:, None]], axis=1)
    body_quat = _qmul(_qabout(2, heading + tracker_yaw), _qabout(1, np.radians(3.0) * np.sin(phase) * gait))
    return SimSequence(
        config=config, subject=subject, time_s=t, gyro_rad_s=gyro, acc_m_s2=acc, game_rv_wxyz=game_rv,
        device_quat_wxyz=device_quat, phone_pos_m=phone, body_pos_m=body_pos, body_quat_wxyz=body_quat,
        body_heading_rad=np.angle(np.exp(1j * heading)), true_gyro_rad_s=true_gyro,
        true_acc_world_m_s2=acc_world, yaw_offset_rad=yaw_offset, tracker_yaw_rad=tracker_yaw,
        gyro_bias_rad_s=gyro_bias, acc_bias_m_s2=acc_bias, acc_scale=acc_scale,
        placement_schedule=tuple((start / rate, name) for start, name in schedule), motion=plan.motion,
    )


def write_sequence(seq: SimSequence, out_dir: str, name: str = "walk", *, csv: bool = True) -> list[str]:
    """Write ``NAME/data.hdf5`` + ``NAME/info.json`` (RoNIN layout) and, with ``csv``,
    ``NAME.csv`` (ronin CSV) and ``NAME_gt.csv``. Returns the paths written."""
    from ronin_cli.io.ronin_csv import write_ground_truth_csv, write_imu_csv
    from ronin_cli.io.ronin_hdf5 import write_ronin_hdf5
    from ronin_cli.io.writers import atomic_output

    os.makedirs(out_dir, exist_ok=True)
    paths = []
    if csv:  # every file through a temp file renamed into place: Ctrl-C leaves no short walk
        imu_path = write_imu_csv(os.path.join(out_dir, f"{name}.csv"), seq.time_s, seq.gyro_rad_s, seq.acc_m_s2,
                                 seq.game_rv_wxyz, fmt=["%.4f"] + ["%.6f"] * 6 + ["%.7f"] * 4)
        gt_path = write_ground_truth_csv(os.path.join(out_dir, f"{name}_gt.csv"), seq.time_s, seq.body_pos_m)
        paths += [imu_path, gt_path]
    folder = os.path.join(out_dir, name)
    os.makedirs(folder, exist_ok=True)
    h5_path = os.path.join(folder, "data.hdf5")
    rng = np.random.default_rng(seq.config.seed + 7919)
    err = seq.config.calibration_error
    measured_gyro_bias = seq.gyro_bias_rad_s + rng.normal(0, err * seq.config.gyro_bias_rad_s, 3)
    measured_acc_bias = seq.acc_bias_m_s2 + rng.normal(0, err * seq.config.acc_bias_m_s2, 3)
    measured_scale = 1.0 / seq.acc_scale + rng.normal(0, err * seq.config.scale_error, 3)
    write_ronin_hdf5(h5_path, seq.time_s, seq.gyro_rad_s, seq.acc_m_s2, seq.game_rv_wxyz,
                     gyro_rad_s=seq.gyro_rad_s - measured_gyro_bias, tango_pos_m=seq.body_pos_m,
                     tango_ori_wxyz=seq.body_quat_wxyz, body_heading_rad=seq.body_heading_rad)
    info = {
        "synthetic": True, "simulator": "ronin_cli.simulate", "subject": asdict(seq.subject),
        "config": {k: v for k, v in asdict(seq.config).items() if k != "subject"},
        "imu_init_gyro_bias": measured_gyro_bias.tolist(),
        "imu_acce_bias": measured_acc_bias.tolist(), "imu_acce_scale": measured_scale.tolist(),
        "yaw_offset_rad": seq.yaw_offset_rad,
        "tango_to_body_yaw_rad": -seq.tracker_yaw_rad,
        "placements": [{"start_s": s, "placement": p} for s, p in seq.placement_schedule],
    }
    info_path = os.path.join(folder, "info.json")
    with atomic_output(info_path) as handle:
        json.dump(info, handle, indent=2)
    return paths + [h5_path, info_path]


@dataclass(frozen=True)
class DatasetSplit:
    train: list[str]
    val: list[str]
    test_seen: list[str]
    test_unseen: list[str]


def simulate_dataset(out_dir: str, subjects: int, minutes: float, seed: int = 0, rate_hz: float = 200.0,
                     sequence_minutes: tuple[float, float] = (3.0, 8.0), unseen_fraction: float = 0.2,
                     on_progress=None) -> DatasetSplit:
    """Write a RoNIN-layout dataset: ``minutes`` of walking spread over ``subjects`` people.

    Each sequence is ``out_dir/<subject>_<k>/data.hdf5`` + ``info.json``. Split by subject as the
    paper does: about ``unseen_fraction`` of the subjects appear only in ``test_unseen.txt``; the
    sequences of the others go to ``train.txt`` / ``val.txt`` / ``test_seen.txt`` (~70/10/20).
    """
    if subjects < 1:
        raise ValueError("subjects must be >= 1")
    rng = np.random.default_rng(seed)
    people = [Subject.draw(rng, f"s{i:02d}") for i in range(subjects)]
    n_unseen = int(round(subjects * unseen_fraction)) if subjects >= 3 else 0
    unseen = {p.name for p in people[subjects - n_unseen:]}
    split = DatasetSplit([], [], [], [])
    per_subject_s = minutes * 60.0 / subjects
    pool: list[str] = []
    for person in people:
        remaining, k, names = per_subject_s, 0, []
        while remaining > 30.0:
            length = min(remaining, float(rng.uniform(*sequence_minutes)) * 60.0)
            name = f"{person.name}_{k:02d}"
            config = SimConfig(duration_s=length, rate_hz=rate_hz, seed=int(rng.integers(0, 2**31 - 1)),
                               subject=person)
            write_sequence(simulate_walk(config), out_dir, name, csv=False)
            names.append(name)
            remaining -= length
            k += 1
            if on_progress is not None:
                on_progress(name, length)
        if person.name in unseen:
            split.test_unseen.extend(names)
            continue
        first = int(rng.integers(0, len(names)))
        split.train.append(names[first])  # every seen subject is in the training set
        pool.extend(n for i, n in enumerate(names) if i != first)
    order = [pool[i] for i in rng.permutation(len(pool))]
    seen_total = len(order) + len(split.train)
    n_test = min(len(order), max(1, round(0.2 * seen_total)))
    n_val = min(len(order) - n_test, max(1, round(0.1 * seen_total)))
    split.test_seen.extend(order[:n_test])
    split.val.extend(order[n_test:n_test + n_val])
    split.train.extend(order[n_test + n_val:])
    from ronin_cli.io.writers import atomic_output

    for list_name in ("train", "val", "test_seen", "test_unseen"):
        with atomic_output(os.path.join(out_dir, f"{list_name}.txt")) as handle:
            handle.write("\n".join(sorted(getattr(split, list_name))) + "\n")
    return split
