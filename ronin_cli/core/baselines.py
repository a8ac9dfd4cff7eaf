"""The paper's two methods without learning.

- NDI (naive double integration): gravity-removed acceleration rotated into the world frame by
  the device orientation, integrated twice from rest.
- PDR (pedestrian dead reckoning): steps detected as peaks of the low-passed acceleration
  magnitude; each step moves 0.67 m along the device heading.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.signal import butter, find_peaks, sosfiltfilt

from ronin_cli.core.input_frames import device_heading_rad, to_world
from ronin_cli.core.integrate import integrate_velocity
from ronin_cli.imulog import GRAVITY_M_S2


def ndi_velocity(time_s: np.ndarray, acc_m_s2: np.ndarray, quat_wxyz: np.ndarray) -> np.ndarray:
    """(N, 2) horizontal velocity, m/s, world frame, by integrating linear acceleration from rest."""
    acc_world = to_world(acc_m_s2, quat_wxyz)
    linear = acc_world[:, :2]  # gravity lies on z: removing it leaves the horizontal part as is
    return integrate_velocity(time_s, linear)


@dataclass(frozen=True)
class PdrConfig:
    step_length_m: float = 0.67        # the paper's fixed step length
    lowpass_hz: float = 3.0            # walking cadence is 1.5-2.5 Hz
    min_step_interval_s: float = 0.3   # at most ~3.3 steps per second
    min_prominence_m_s2: float = 0.6   # a heel strike lifts |acc| by well over this


def detect_steps(time_s: np.ndarray, acc_m_s2: np.ndarray, config: PdrConfig = PdrConfig()) -> np.ndarray:
    """Indices of detected steps: peaks of the low-passed acceleration magnitude above gravity."""
    rate_hz = 1.0 / float(np.median(np.diff(time_s)))
    magnitude = np.linalg.norm(acc_m_s2, axis=1)
    sos = butter(2, min(config.lowpass_hz, 0.45 * rate_hz), fs=rate_hz, output="sos")
    smooth = sosfiltfilt(sos, magnitude) if magnitude.shape[0] > 15 else magnitude
    peaks, _ = find_peaks(smooth, height=GRAVITY_M_S2 + 0.2 * config.min_prominence_m_s2,
                          distance=max(1, int(config.min_step_interval_s * rate_hz)),
                          prominence=config.min_prominence_m_s2)
    return peaks


def pdr_positions(time_s: np.ndarray, acc_m_s2: np.ndarray, quat_wxyz: np.ndarray,
                  config: PdrConfig = PdrConfig()) -> tuple[np.ndarray, np.ndarray]:
    """(N, 2) positions (from the origin) and (N,) device heading from step counting.

    Each step's 0.67 m is spread evenly over the time since the previous step (or one median
    step period for the first), so the trajectory has a position at every frame.
    """
    heading = device_heading_rad(quat_wxyz)
    steps = detect_steps(time_s, acc_m_s2, config)
    n = time_s.shape[0]
    if steps.size == 0:
        return np.zeros((n, 2)), heading
    step_xy = config.step_length_m * np.stack([np.cos(heading[steps]), np.sin(heading[steps])], 1)
    cumulative = np.cumsum(step_xy, axis=0)
    period = float(np.median(np.diff(time_s[steps]))) if steps.size > 1 else 0.5
    knot_t = np.concatenate([[time_s[steps[0]] - period], time_s[steps]])
    knot_xy = np.concatenate([np.zeros((1, 2)), cumulative])
    pos = np.stack([np.interp(time_s, knot_t, knot_xy[:, c]) for c in range(2)], axis=1)
    return pos, heading
