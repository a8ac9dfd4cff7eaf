"""The one recipe from a log to a network's inputs, shared by prediction, the heading network,
training data and export checks: resample to the model's rate, choose the orientation, rotate
gyro and acceleration into its world."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ronin_cli.core.input_frames import world_frame_features
from ronin_cli.core.orientation import choose_orientation
from ronin_cli.core.resample import resample_log
from ronin_cli.imulog import ImuLog


@dataclass(frozen=True)
class ModelInputs:
    """uniform: the log on the model's uniform clock; quat_wxyz (N, 4): the orientation used
    (device -> world); features (N, 6) float32: world-frame gyro (rad/s) then acceleration
    (m/s^2, gravity included); orientation_note: which orientation and why."""

    uniform: ImuLog
    quat_wxyz: np.ndarray
    features: np.ndarray
    orientation_note: str


def model_inputs(log: ImuLog, rate_hz: float, orientation: str = "auto") -> ModelInputs:
    """``log`` resampled to ``rate_hz``, its orientation (``--orientation`` mode) and features."""
    uniform = resample_log(log, rate_hz)
    quat, note = choose_orientation(uniform, orientation)
    return ModelInputs(uniform, quat, world_frame_features(uniform.gyro_rad_s, uniform.acc_m_s2, quat), note)


def features_in_frame(inputs: ModelInputs, frame: str) -> np.ndarray:
    """(N, 6) float32 inputs for a model in ``frame``: the world-frame features, or for a
    ``device`` frame model (IONet) the raw device-frame gyro and acceleration."""
    if frame == "device":
        return np.concatenate([inputs.uniform.gyro_rad_s, inputs.uniform.acc_m_s2], axis=1).astype(np.float32)
    return inputs.features
