"""One simulated sequence: plan, gait, placements, then the sensors and the ground truth."""

from __future__ import annotations

import numpy as np

from ronin_cli.imulog import GRAVITY_M_S2
from ronin_cli.simulate.config import SimConfig, SimSequence, Subject
from ronin_cli.simulate.placements import placement_pose, placement_schedule
from ronin_cli.simulate.rotations import about, body_angular_rate, nlerp, rotation, wxyz
from ronin_cli.simulate.signals import smooth, smoothstep
from ronin_cli.simulate.walk import walk_plan

DEFAULT_CONFIG = SimConfig()


def simulate_walk(config: SimConfig = DEFAULT_CONFIG) -> SimSequence:
    """Simulate one sequence (see the module docstring)."""
    rng = np.random.default_rng(config.seed)
    subject = config.subject or Subject.draw(rng, f"subject{config.seed}")
    rate = config.rate_hz
    dt = 1.0 / rate
    n = int(config.duration_s * rate) + 1
    t = np.arange(n) * dt

    plan = walk_plan(rng, n, rate, config)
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
    # Inverted pendulum: the body is slowest at the top of its bounce (phase 0) and fastest at the
    # bottom, so its forward offset is -sin(phase); the forward acceleration then leads the vertical
    # by a quarter step, as on OxIOD's real walks (+1.4 rad measured). With the sign reversed the
    # walks look played backwards, and networks trained on real walks read them as walking backwards.
    chest_xy = (body_xy - (0.3 * subject.bounce_m * gait * np.sin(phase))[:, None] * fwd
                + (subject.sway_m * gait * np.sin(phase / 2))[:, None] * left)

    schedule = placement_schedule(rng, n, rate, config)
    phone, device_quat = _placed_phone(schedule, rng, chest_xy, chest_z, heading, phase, gait, subject, rate)

    true_gyro = body_angular_rate(t, device_quat)
    acc_world = np.gradient(np.gradient(phone, t, axis=0), t, axis=0)
    true_acc_device = rotation(device_quat).inv().apply(acc_world + np.array([0.0, 0.0, GRAVITY_M_S2]))

    gyro_bias = rng.normal(0.0, config.gyro_bias_rad_s, 3)
    acc_bias = rng.normal(0.0, config.acc_bias_m_s2, 3)
    gyro_scale = 1 + rng.normal(0, config.scale_error, 3)
    acc_scale = 1 + rng.normal(0, config.scale_error, 3)
    bias_walk = np.cumsum(rng.normal(0.0, config.gyro_bias_walk_rad_s2 * np.sqrt(dt), (n, 3)), axis=0)
    gyro = gyro_scale * true_gyro + gyro_bias + bias_walk + rng.normal(0.0, config.gyro_noise_rad_s, (n, 3))
    acc = acc_scale * true_acc_device + acc_bias + rng.normal(0.0, config.acc_noise_m_s2, (n, 3))

    yaw_offset = float(rng.uniform(-np.pi, np.pi))
    drift_rate = np.radians(rng.uniform(*config.yaw_drift_deg_per_10min)) * rng.choice([-1, 1]) / 600.0
    wander = smooth(np.cumsum(rng.normal(0, np.radians(0.02), n)), 2.0 * rate)
    game_rv = wxyz(about(2, yaw_offset + drift_rate * t + wander - wander[0]) * rotation(device_quat))

    tracker_yaw = float(rng.normal(0.0, np.radians(5.0)))
    body_pos = np.concatenate([chest_xy, chest_z[:, None]], axis=1)
    body_quat = wxyz(about(2, heading + tracker_yaw) * about(1, np.radians(3.0) * np.sin(phase) * gait))
    return SimSequence(
        config=config, subject=subject, time_s=t, gyro_rad_s=gyro, acc_m_s2=acc, game_rv_wxyz=game_rv,
        device_quat_wxyz=device_quat, phone_pos_m=phone, body_pos_m=body_pos, body_quat_wxyz=body_quat,
        body_heading_rad=np.angle(np.exp(1j * heading)), true_gyro_rad_s=true_gyro,
        true_acc_world_m_s2=acc_world, yaw_offset_rad=yaw_offset, tracker_yaw_rad=tracker_yaw,
        gyro_bias_rad_s=gyro_bias, acc_bias_m_s2=acc_bias, acc_scale=acc_scale,
        placement_schedule=tuple((start / rate, name) for start, name in schedule), motion=plan.motion,
    )


# Seconds of walk a placement's pose is computed from before it begins: its lagging followers (a
# bag trails the body by up to 0.8 s) settle from their start in 8 s, so the pose has no start-up.
POSE_WARMUP_S = 8.0
BLEND_S = 1.5   # a change of placement blends the old pose into the new one over this time


def _placed_phone(schedule, rng, chest_xy, chest_z, heading, phase, gait, subject, rate):
    """(N, 3) world position and (N, 4) device->world quaternion of the phone through the
    placement ``schedule`` [(start sample, placement), ...]. One pose per placement occurrence
    (the grip is drawn afresh whenever the phone is placed), computed only over the samples it
    is seen in (from ``POSE_WARMUP_S`` before its start to the end of the next one's blend), so
    time and memory grow linearly with the walk; each change blends over ``BLEND_S``."""
    n = heading.shape[0]
    blend = int(BLEND_S * rate)
    warmup = int(POSE_WARMUP_S * rate)
    phone = np.empty((n, 3))
    quat = np.empty((n, 4))
    for k, (start, name) in enumerate(schedule):
        stop = min(n, schedule[k + 1][0] + blend) if k + 1 < len(schedule) else n
        lo = max(0, start - warmup)
        seen = slice(lo, stop)
        pos_k, quat_k = placement_pose(name, rng, chest_xy[seen], chest_z[seen], heading[seen], phase[seen],
                                       gait[seen], subject, rate)
        pos_k, quat_k = pos_k[start - lo:], quat_k[start - lo:]
        end = start if k == 0 else min(start + blend, stop)   # the blend from the previous pose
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
