"""A floor under a network's speed from step counting: steady steps mean the walker moves.

Where a walker takes steady steps (at least ``min_steps`` within ``window_s``, every interval
``min_interval_s``-``max_interval_s``) the floor is ``ratio x step_length_m x cadence``; elsewhere
(standing, fidgeting, a trolley) there is none. A velocity whose speed, averaged over the same
window, is under the floor is scaled up to it (at most ``max_scale`` times), its direction kept.
Off by default (docs/methods.md says why); a model records its ratio in
``ronin.speed_floor`` (0 or absent: off).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ronin_cli.core.baselines import PdrConfig, detect_steps


@dataclass(frozen=True)
class SpeedFloorConfig:
    ratio: float = 0.75            # of the step speed (PDR's fixed step length x cadence)
    step_length_m: float = PdrConfig.step_length_m
    window_s: float = 4.0          # centred on each frame, for both the cadence and the network's speed
    min_steps: int = 4
    min_interval_s: float = 0.3
    max_interval_s: float = 1.2
    max_scale: float = 3.0


def step_speed_floor(time_s: np.ndarray, acc_m_s2: np.ndarray,
                     config: SpeedFloorConfig = SpeedFloorConfig()) -> np.ndarray:
    """(N,) speed floor in m/s at each of the (N,) frames from the (N, 3) specific force: 0 where
    the steps around the frame are too few or irregular."""
    steps_t = time_s[detect_steps(time_s, acc_m_s2)]
    floor = np.zeros(time_s.shape[0])
    if steps_t.shape[0] < max(2, config.min_steps):
        return floor
    half = config.window_s / 2
    first = np.searchsorted(steps_t, time_s - half, side="left")
    last = np.searchsorted(steps_t, time_s + half, side="right") - 1      # inclusive
    count = last - first + 1
    intervals = np.diff(steps_t)
    irregular = np.concatenate([[0], np.cumsum((intervals < config.min_interval_s)
                                               | (intervals > config.max_interval_s))])
    steady = count >= config.min_steps
    idx_first, idx_last = np.clip(first, 0, steps_t.shape[0] - 1), np.clip(last, 0, steps_t.shape[0] - 1)
    steady &= (irregular[idx_last] - irregular[idx_first]) == 0      # intervals first..last-1
    span = steps_t[idx_last] - steps_t[idx_first]
    cadence = np.where(steady & (span > 0), (count - 1) / np.maximum(span, 1e-9), 0.0)
    floor[steady] = config.ratio * config.step_length_m * cadence[steady]
    return floor


def apply_speed_floor(time_s: np.ndarray, velocity_m_s: np.ndarray, floor_m_s: np.ndarray,
                      config: SpeedFloorConfig = SpeedFloorConfig()) -> tuple[np.ndarray, float]:
    """((N, 2) velocity with its window-mean speed raised to ``floor_m_s`` where it is under it,
    fraction of the frames raised)."""
    speed = np.linalg.norm(velocity_m_s, axis=1)
    dt = np.diff(time_s, prepend=time_s[0])
    integral = np.cumsum(speed * dt)                       # metres travelled up to each frame
    half = config.window_s / 2
    lo = np.searchsorted(time_s, time_s - half, side="left")
    hi = np.searchsorted(time_s, time_s + half, side="right") - 1
    duration = time_s[hi] - time_s[lo]
    mean_speed = np.where(duration > 0, (integral[hi] - integral[lo]) / np.maximum(duration, 1e-9), speed)
    raise_ = floor_m_s > mean_speed
    scale = np.ones_like(speed)
    scale[raise_] = np.minimum(floor_m_s[raise_] / np.maximum(mean_speed[raise_], 1e-9), config.max_scale)
    return velocity_m_s * scale[:, None], float(raise_.mean()) if raise_.size else 0.0
