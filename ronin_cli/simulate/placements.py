"""Where the phone is: the placement schedule and each placement's pose (position, orientation)."""

from __future__ import annotations

import numpy as np
from scipy.spatial.transform import Rotation

from ronin_cli.simulate.config import PLACEMENTS, SimConfig
from ronin_cli.simulate.rotations import about, from_columns, wxyz
from ronin_cli.simulate.signals import lag, wander


def placement_schedule(rng, n: int, rate: float, config: SimConfig) -> list[tuple[int, str]]:
    allowed = list(config.placements)
    schedule = [(0, str(rng.choice(allowed)))]
    i = int(rng.uniform(*config.placement_dwell_s) * rate)
    while i < n and len(allowed) > 1:
        choices = [p for p in allowed if p != schedule[-1][1]]
        schedule.append((i, str(rng.choice(choices))))
        i += int(rng.uniform(*config.placement_dwell_s) * rate)
    return schedule


def placement_pose(name: str, rng, body_xy, chest_z, heading, phase, gait, subject, rate):
    """World position (N, 3) and device->world quaternion (N, 4) of the phone in one placement."""
    n = heading.shape[0]
    yaw = about(2, heading)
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
        hand_yaw = (rng.normal(0.0, np.radians(15.0)) + wander(rng, n, np.radians(15.0), 3.0, rate)
                    + np.radians(3.0) * np.sin(stride) * gait)
        rel = about(2, -np.pi / 2 + hand_yaw) * about(0, tilt) * about(2, grip)
        # the hand follows the chest's surge and bounce, lagging a little
        pos = at(0.3 - 0.003 * np.sin(phase) * gait, -0.05 + zeros, -0.25 + 0.005 * np.cos(phase) * gait)
    elif name == "swing":
        side = rng.choice([-1.0, 1.0])
        swing = np.radians(subject.arm_swing_deg) * np.sin(stride) * gait
        arm = 0.6
        pos = at(arm * np.sin(swing), side * 0.22 + zeros, -0.12 - arm * np.cos(swing))
        # Columns: device x, y (top edge, pointing down), z (screen, facing away from the body).
        hanging = from_columns(np.array([[side, 0.0, 0.0], [0.0, 0.0, -1.0], [0.0, side, 0.0]]).T)
        if rng.random() < 0.5:
            hanging = hanging * about(1, np.pi)  # screen towards the leg
        twist = about(2, rng.normal(0.0, np.radians(20.0)))  # the wrist's turn about the arm
        rel = about(1, swing) * twist * hanging
    elif name == "pocket":
        side = rng.choice([-1.0, 1.0])
        thigh = np.radians(28.0) * np.sin(stride + (np.pi if side > 0 else 0.0)) * gait
        hip = -0.25 * subject.height_m
        pos = at(0.06 + 0.25 * np.sin(thigh), side * 0.12 + zeros, hip - 0.25 * np.cos(thigh))
        upright = from_columns(np.array([[0.0, 1.0, 0.0], [0.0, 0.0, 1.0], [1.0, 0.0, 0.0]]).T)
        flips = [Rotation.identity(), about(2, np.pi), about(0, np.pi), about(1, np.pi)]
        fixed = upright * flips[int(rng.integers(0, 4))]
        twist = about(2, rng.uniform(-np.pi / 4, np.pi / 4))  # twisted about the thigh in the pocket
        rel = about(1, -thigh) * twist * fixed
    elif name == "bag":
        heading_lag = lag(np.unwrap(heading), 0.8, rate)
        yaw = about(2, heading_lag)
        fwd_l = np.stack([np.cos(heading_lag), np.sin(heading_lag), np.zeros(n)], 1)
        left_l = np.stack([-np.sin(heading_lag), np.cos(heading_lag), np.zeros(n)], 1)
        jiggle = 1.5 * subject.bounce_m * np.cos(phase - 0.8) * gait
        centre = lag(base, 0.25, rate)
        pos = centre + (-0.1) * fwd_l + rng.choice([-1, 1]) * 0.3 * left_l + (-0.15 + jiggle)[:, None] * up
        q = rng.normal(size=4)
        fixed = Rotation.from_quat(q / np.linalg.norm(q), scalar_first=True)
        swing = np.radians(8.0) * np.sin(phase - 0.5) * gait
        shift = about(2, wander(rng, n, np.radians(40.0), 20.0, rate))  # contents settle and turn
        rel = about(0, swing) * shift * fixed
    elif name == "body":
        upright = from_columns(np.array([[0.0, 1.0, 0.0], [0.0, 0.0, 1.0], [1.0, 0.0, 0.0]]).T)
        tilt = np.radians(rng.uniform(-10, 10)) + np.radians(1.5) * np.sin(phase) * gait
        way = about(1, float(rng.choice([0.0, np.pi])))  # screen out or in (armband, clip)
        rel = about(1, tilt) * upright * way
        pos = at(0.12 + zeros, -0.1 + zeros, 0.0 + zeros)
    else:
        raise ValueError(f"unknown placement {name!r} (choose from {', '.join(PLACEMENTS)})")
    return pos, wxyz(yaw * rel)
