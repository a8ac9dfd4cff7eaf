"""IONet's polar displacement (Chen et al., AAAI 2018): what a window's (delta_l, delta_psi) means,
for the training targets and for the runtime's integration, in one place.

A window of W frames (duration T = W / rate) has
- ``delta_l_m``: the length of its displacement, |p(end) - p(start)| = |mean velocity| * T;
- ``delta_psi_rad``: the change of the walking direction over it, psi(last frame) - psi(first)
  ((W - 1) / rate seconds apart),
  where psi is the direction of the ground-truth velocity smoothed over ~1 s (held where the
  person is nearly still, where a direction means nothing).

IONet chains non-overlapping windows. Windows here overlap (stride 10 of 200 frames), so the
runtime reads each window as mean rates, speed = delta_l / T and turn rate = delta_psi / T at
the window's centre time, interpolates them to every frame and integrates the turn rate into a
heading: any stride gives the same trajectory, and with stride = W it is IONet's chain.
"""

from __future__ import annotations

import numpy as np
from scipy.ndimage import gaussian_filter1d

MIN_DIRECTION_SPEED_M_S = 0.2   # below this the walking direction is held, not measured
DIRECTION_SMOOTHING_S = 0.5     # Gaussian sigma of the velocity whose direction is psi


def motion_heading_rad(velocity_m_s: np.ndarray, rate_hz: float,
                       valid: np.ndarray | None = None) -> np.ndarray:
    """(N,) unwrapped direction of travel (rad) of one sequence's (N, 2) velocity.

    The velocity is smoothed (Gaussian, sigma 0.5 s); where its speed is under 0.2 m/s (or the
    frame is not ``valid``) the last measured direction is held (the first one before any).
    """
    v = np.asarray(velocity_m_s, dtype=np.float64)
    smooth = gaussian_filter1d(v, DIRECTION_SMOOTHING_S * rate_hz, axis=0, mode="nearest")
    measured = np.linalg.norm(smooth, axis=1) >= MIN_DIRECTION_SPEED_M_S
    if valid is not None:
        measured &= np.asarray(valid, dtype=bool)
    n = v.shape[0]
    if not measured.any():
        return np.zeros(n)
    index = np.where(measured, np.arange(n), -1)
    index = np.maximum.accumulate(index)
    index[index < 0] = int(np.argmax(measured))       # before the first measured frame
    psi = np.unwrap(np.arctan2(smooth[measured, 1], smooth[measured, 0]))
    rank = np.cumsum(measured) - 1                    # position of each frame's source in psi
    return psi[rank[index]]


def polar_velocity(time_s: np.ndarray, centre_s: np.ndarray, delta_l_m: np.ndarray,
                   delta_psi_rad: np.ndarray, window: int, rate_hz: float,
                   start_heading_rad: float = 0.0) -> tuple[np.ndarray, np.ndarray]:
    """Per-frame velocity (N, 2) m/s and heading (N,) rad from (K,) outputs of ``window``-frame
    windows at ``rate_hz``.

    The length covers the window's W / rate seconds, the turn its first to last frame,
    (W - 1) / rate seconds. ``centre_s`` (K,) are the windows' centre times on the (N,) clock
    ``time_s``; speeds and turn rates are linearly interpolated between centres (held at the
    ends) and the turn rate integrated (trapezoid) from ``start_heading_rad`` at the first frame.
    """
    speed = np.interp(time_s, centre_s, np.maximum(delta_l_m, 0.0) * rate_hz / window)
    turn_rate = np.interp(time_s, centre_s, delta_psi_rad * rate_hz / max(window - 1, 1))
    dt = np.diff(time_s)
    heading = start_heading_rad + np.concatenate([[0.0], np.cumsum(0.5 * (turn_rate[1:] + turn_rate[:-1]) * dt)])
    return np.stack([speed * np.cos(heading), speed * np.sin(heading)], axis=1), heading
