"""The walk plan: what the person does second by second (speed, turns, heading offset, sitting, running)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ronin_cli.simulate.config import MOTIONS, SimConfig
from ronin_cli.simulate.signals import smooth


@dataclass
class Plan:
    speed: np.ndarray       # (N,) m/s along the motion direction (>= 0)
    turn: np.ndarray        # (N,) rad/s of the motion direction
    offset: np.ndarray      # (N,) body heading minus motion direction, rad
    sit: np.ndarray         # (N,) 0..1
    running: np.ndarray     # (N,) 0..1
    motion: np.ndarray      # (N,) int index into MOTIONS


def walk_plan(rng: np.random.Generator, n: int, rate: float, config: SimConfig, end_standing_s: float = 0.0) -> Plan:
    """The plan of ``n`` samples: standing for ``config.start_standing_s``, then motions drawn
    by ``config.motion_weights``, and standing again for the last ``end_standing_s``."""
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
    if end_standing_s > 0:   # a segment that another joins: the walker ends standing still
        tail = slice(max(0, n - int(end_standing_s * rate)), n)
        for values in (speed, turn, offset, sit, running):
            values[tail] = 0.0
        motion[tail] = MOTIONS.index("stand")
    return Plan(speed=smooth(speed, 0.5 * rate), turn=smooth(turn, 0.25 * rate),
                 offset=smooth(offset, 0.4 * rate), sit=smooth(sit, 0.6 * rate),
                 running=smooth(running, 0.5 * rate), motion=motion)
