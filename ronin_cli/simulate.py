"""A small pedestrian IMU simulator (numpy only). Its output is SYNTHETIC.

Model, in order:
1. A walk plan: straight walks at 0.6-1.6 m/s, turns of random angle and radius, stops. Speed
   and turn rate are piecewise constant commands smoothed with a Gaussian kernel, so that the
   body's acceleration stays human (below ~1.5 m/s^2).
2. Gait: step frequency rises with speed (0.9 + 0.8 v Hz); the phone bounces vertically at the
   step frequency (2 cm), surges forward (1.5 cm) and sways sideways at the stride frequency
   (2 cm), scaled to zero when standing; a second harmonic sharpens the heel strikes.
3. The phone is held in front of the body, top edge forward, screen tilted towards the face
   (30-45 deg), with a small yaw offset to the walking direction and a wobble at the step rate.
4. Sensors at ``rate_hz``: specific force (gravity included) and angular rate in the device frame
   from the exact motion, with per-device scale error, bias, bias random walk and white noise;
   a game-rotation-vector-like orientation with an arbitrary yaw origin and a slow yaw drift.
5. Ground truth: the body tracker's position (on the chest, no gait sway) and orientation (yaw
   = the body heading), in the tracker's world frame, which differs from the game rotation
   vector's world by a yaw (recorded as ``yaw_offset_rad``).
"""

from __future__ import annotations

import json
import os
from dataclasses import asdict, dataclass

import numpy as np

from ronin_cli.imulog import GRAVITY_M_S2


@dataclass(frozen=True)
class SimConfig:
    duration_s: float = 120.0
    rate_hz: float = 200.0
    seed: int = 0
    speed_range_m_s: tuple[float, float] = (0.6, 1.6)
    stop_probability: float = 0.15
    gyro_noise_rad_s: float = 0.01
    gyro_bias_rad_s: float = 0.005
    gyro_bias_walk_rad_s2: float = 2e-5
    acc_noise_m_s2: float = 0.05
    acc_bias_m_s2: float = 0.08
    scale_error: float = 0.01
    yaw_drift_deg_per_10min: float = 15.0


@dataclass(frozen=True)
class SimSequence:
    """All arrays on one (N,) clock ``time_s``; see the module docstring for frames."""

    config: SimConfig
    time_s: np.ndarray
    gyro_rad_s: np.ndarray          # (N, 3) measured, device frame
    acc_m_s2: np.ndarray            # (N, 3) measured, device frame, gravity included
    game_rv_wxyz: np.ndarray        # (N, 4) device -> drifting game world
    device_quat_wxyz: np.ndarray    # (N, 4) true device -> tracker world
    phone_pos_m: np.ndarray         # (N, 3) true phone position, tracker world
    body_pos_m: np.ndarray          # (N, 3) tracker position (ground truth), tracker world
    body_quat_wxyz: np.ndarray      # (N, 4) tracker orientation, tracker world
    body_heading_rad: np.ndarray    # (N,) walking-body heading, tracker world
    true_gyro_rad_s: np.ndarray     # (N, 3) noise-free angular rate, device frame
    true_acc_world_m_s2: np.ndarray  # (N, 3) phone acceleration, tracker world (no gravity)
    yaw_offset_rad: float           # game world yaw relative to the tracker world at t = 0
    gyro_bias_rad_s: np.ndarray     # (3,) initial gyro bias
    acc_bias_m_s2: np.ndarray       # (3,)


def _smooth(values: np.ndarray, sigma_samples: float) -> np.ndarray:
    radius = int(4 * sigma_samples)
    kernel = np.exp(-0.5 * (np.arange(-radius, radius + 1) / sigma_samples) ** 2)
    kernel /= kernel.sum()
    padded = np.pad(values, radius, mode="edge")
    return np.convolve(padded, kernel, mode="valid")


def _walk_plan(rng: np.random.Generator, n: int, rate_hz: float, config: SimConfig):
    """Commanded speed (m/s) and turn rate (rad/s) per sample, piecewise constant."""
    speed = np.zeros(n)
    turn = np.zeros(n)
    i = int(3.0 * rate_hz)  # stand still for 3 s at the start
    lo, hi = config.speed_range_m_s
    walking_speed = rng.uniform(lo, hi)
    while i < n:
        kind = rng.choice(["straight", "turn", "stop"],
                          p=[0.6 - config.stop_probability / 2, 0.4 - config.stop_probability / 2,
                             config.stop_probability])
        if kind == "stop":
            length = int(rng.uniform(1.5, 5.0) * rate_hz)
            walking_speed = rng.uniform(lo, hi)
        elif kind == "straight":
            length = int(rng.uniform(3.0, 12.0) * rate_hz)
            speed[i:i + length] = walking_speed
        else:
            angle = rng.choice([-1, 1]) * rng.uniform(np.pi / 6, np.pi)
            radius = rng.uniform(0.5, 6.0)
            duration = abs(angle) * radius / walking_speed
            length = max(int(duration * rate_hz), int(1.0 * rate_hz))
            speed[i:i + length] = walking_speed
            turn[i:i + length] = angle / (length / rate_hz)
        i += length
    return speed, turn


def _quat_multiply(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    aw, ax, ay, az = np.moveaxis(a, -1, 0)
    bw, bx, by, bz = np.moveaxis(b, -1, 0)
    return np.stack([aw * bw - ax * bx - ay * by - az * bz,
                     aw * bx + ax * bw + ay * bz - az * by,
                     aw * by - ax * bz + ay * bw + az * bx,
                     aw * bz + ax * by - ay * bx + az * bw], axis=-1)


def _quat_about(axis: int, angle: np.ndarray) -> np.ndarray:
    q = np.zeros(np.shape(angle) + (4,))
    q[..., 0] = np.cos(angle / 2)
    q[..., 1 + axis] = np.sin(angle / 2)
    return q


def _rotate(quat_wxyz: np.ndarray, vectors: np.ndarray) -> np.ndarray:
    """Rotate (N, 3) vectors by (N, 4) unit quaternions."""
    w = quat_wxyz[:, :1]
    u = quat_wxyz[:, 1:]
    t = 2.0 * np.cross(u, vectors)
    return vectors + w * t + np.cross(u, t)


def _conj(q: np.ndarray) -> np.ndarray:
    return q * np.array([1.0, -1.0, -1.0, -1.0])


def body_angular_rate(time_s: np.ndarray, quat_wxyz: np.ndarray) -> np.ndarray:
    """(N, 3) body-frame angular rate of a smooth (N, 4) quaternion track: 2 vec(q* dq/dt)."""
    q_dot = np.gradient(quat_wxyz, time_s, axis=0)
    return 2.0 * _quat_multiply(_conj(quat_wxyz), q_dot)[:, 1:]


def simulate_walk(config: SimConfig = SimConfig()) -> SimSequence:
    """Simulate one walk (see the module docstring)."""
    rng = np.random.default_rng(config.seed)
    rate = config.rate_hz
    dt = 1.0 / rate
    n = int(config.duration_s * rate) + 1
    t = np.arange(n) * dt

    speed_cmd, turn_cmd = _walk_plan(rng, n, rate, config)
    speed = _smooth(speed_cmd, 0.5 * rate)
    turn = _smooth(turn_cmd, 0.25 * rate)
    heading = rng.uniform(-np.pi, np.pi) + np.cumsum(turn) * dt
    forward = np.stack([np.cos(heading), np.sin(heading), np.zeros(n)], axis=1)
    left = np.stack([-np.sin(heading), np.cos(heading), np.zeros(n)], axis=1)
    body = np.cumsum(speed[:, None] * forward, axis=0) * dt
    body[:, 2] = 1.3  # chest height of the tracker

    step_hz = 0.9 + 0.8 * speed
    phase = 2 * np.pi * np.cumsum(step_hz) * dt
    gait = np.clip(speed / 0.8, 0.0, 1.0)
    bounce = gait * (0.02 * np.cos(phase) + 0.004 * np.cos(2 * phase))
    surge = gait * 0.015 * np.sin(phase + 0.5)
    sway = gait * 0.02 * np.sin(phase / 2)
    reach = 0.35  # phone held in front of the chest
    phone = body + (reach + surge)[:, None] * forward + sway[:, None] * left
    phone[:, 2] = 1.1 + bounce

    yaw_in_hand = rng.normal(0.0, np.radians(8.0)) + np.radians(3.0) * np.sin(phase / 2) * gait
    tilt = np.radians(rng.uniform(30.0, 45.0)) + np.radians(2.0) * np.sin(phase) * gait
    # Device y (top edge) along the walking direction: yaw heading - 90 deg, then tilt about x.
    device_quat = _quat_multiply(_quat_about(2, heading - np.pi / 2 + yaw_in_hand),
                                 _quat_about(0, tilt))
    true_gyro = body_angular_rate(t, device_quat)
    acc_world = np.gradient(np.gradient(phone, t, axis=0), t, axis=0)
    specific_force_world = acc_world + np.array([0.0, 0.0, GRAVITY_M_S2])
    true_acc_device = _rotate(_conj(device_quat), specific_force_world)

    gyro_bias = rng.normal(0.0, config.gyro_bias_rad_s, 3)
    acc_bias = rng.normal(0.0, config.acc_bias_m_s2, 3)
    bias_walk = np.cumsum(rng.normal(0.0, config.gyro_bias_walk_rad_s2 * np.sqrt(dt), (n, 3)), axis=0)
    gyro = ((1 + rng.normal(0, config.scale_error, 3)) * true_gyro + gyro_bias + bias_walk
            + rng.normal(0.0, config.gyro_noise_rad_s, (n, 3)))
    acc = ((1 + rng.normal(0, config.scale_error, 3)) * true_acc_device + acc_bias
           + rng.normal(0.0, config.acc_noise_m_s2, (n, 3)))

    yaw_offset = float(rng.uniform(-np.pi, np.pi))
    drift = np.radians(config.yaw_drift_deg_per_10min) * rng.choice([-1, 1]) * t / 600.0
    game_rv = _quat_multiply(_quat_about(2, yaw_offset + drift), device_quat)
    body_quat = _quat_about(2, heading)
    return SimSequence(
        config=config, time_s=t, gyro_rad_s=gyro, acc_m_s2=acc, game_rv_wxyz=game_rv,
        device_quat_wxyz=device_quat, phone_pos_m=phone, body_pos_m=body,
        body_quat_wxyz=body_quat, body_heading_rad=np.angle(np.exp(1j * heading)),
        true_gyro_rad_s=true_gyro, true_acc_world_m_s2=acc_world, yaw_offset_rad=yaw_offset,
        gyro_bias_rad_s=gyro_bias, acc_bias_m_s2=acc_bias,
    )


def write_sequence(seq: SimSequence, out_dir: str, name: str = "walk") -> list[str]:
    """Write ``NAME.csv`` (ronin CSV), ``NAME_gt.csv`` and ``NAME/data.hdf5`` + ``info.json``."""
    import h5py

    os.makedirs(out_dir, exist_ok=True)
    imu_path = os.path.join(out_dir, f"{name}.csv")
    imu = np.concatenate([seq.time_s[:, None], seq.gyro_rad_s, seq.acc_m_s2, seq.game_rv_wxyz], 1)
    np.savetxt(imu_path, imu, fmt=["%.4f"] + ["%.6f"] * 6 + ["%.7f"] * 4, delimiter=",",
               header="time_s,gyro_x,gyro_y,gyro_z,acc_x,acc_y,acc_z,qw,qx,qy,qz", comments="")
    gt_path = os.path.join(out_dir, f"{name}_gt.csv")
    np.savetxt(gt_path, np.concatenate([seq.time_s[:, None], seq.body_pos_m], 1), fmt="%.4f",
               delimiter=",", header="time_s,x_m,y_m,z_m", comments="")
    folder = os.path.join(out_dir, name)
    os.makedirs(folder, exist_ok=True)
    h5_path = os.path.join(folder, "data.hdf5")
    with h5py.File(h5_path, "w") as f:
        synced = f.create_group("synced")
        synced["time"] = seq.time_s
        synced["gyro_uncalib"] = seq.gyro_rad_s
        synced["gyro"] = seq.gyro_rad_s - seq.gyro_bias_rad_s
        synced["acce"] = seq.acc_m_s2
        synced["game_rv"] = seq.game_rv_wxyz
        pose = f.create_group("pose")
        pose["tango_pos"] = seq.body_pos_m
        pose["tango_ori"] = seq.body_quat_wxyz
        pose["body_heading"] = seq.body_heading_rad
    info = {"synthetic": True, "simulator": "ronin_cli.simulate", "config": asdict(seq.config),
            "imu_init_gyro_bias": seq.gyro_bias_rad_s.tolist(),
            "imu_acce_bias": [0.0, 0.0, 0.0], "imu_acce_scale": [1.0, 1.0, 1.0],
            "yaw_offset_rad": seq.yaw_offset_rad}
    info_path = os.path.join(folder, "info.json")
    with open(info_path, "w", encoding="utf-8") as handle:
        json.dump(info, handle, indent=2)
    return [imu_path, gt_path, h5_path, info_path]
