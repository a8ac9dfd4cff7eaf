"""From velocities to positions."""

from __future__ import annotations

import numpy as np


def integrate_velocity(time_s: np.ndarray, v_m_s: np.ndarray,
                       start_xy_m: tuple[float, float] = (0.0, 0.0)) -> np.ndarray:
    """(N, 2) positions from (N, 2) velocities at (N,) times by the trapezoidal rule."""
    dt = np.diff(time_s)[:, None]
    steps = 0.5 * (v_m_s[1:] + v_m_s[:-1]) * dt
    pos = np.empty_like(v_m_s, dtype=np.float64)
    pos[0] = start_xy_m
    pos[1:] = np.asarray(start_xy_m)[None, :] + np.cumsum(steps, axis=0)
    return pos


def velocity_from_positions(time_s: np.ndarray, pos_m: np.ndarray) -> np.ndarray:
    """(N, C) velocities by central differences of (N, C) positions (one-sided at the ends)."""
    return np.gradient(pos_m, time_s, axis=0)
