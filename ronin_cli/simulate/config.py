"""What a simulated walk is made of: the subject, the configuration and the sequence it yields."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ronin_cli.choices import PLACEMENTS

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
