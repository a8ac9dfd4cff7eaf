"""``ronin predict`` as a library function: IMU log -> trajectory."""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass, field, replace

import numpy as np

from ronin_cli.choices import METHODS, Task  # noqa: F401 - re-exported
from ronin_cli.core.baselines import PdrConfig, ndi_velocity, pdr_positions
from ronin_cli.core.direction import fuse_direction
from ronin_cli.core.features import features_in_frame, model_inputs
from ronin_cli.core.input_frames import HEADING_FRAMES, Frame, device_heading_rad, to_world
from ronin_cli.core.integrate import integrate_velocity, velocity_from_positions
from ronin_cli.core.orientation import ORIENTATIONS, choose_orientation  # noqa: F401 - re-exported
from ronin_cli.core.resample import interp_angle
from ronin_cli.core.speed_floor import SpeedFloorConfig, apply_speed_floor, step_speed_floor
from ronin_cli.errors import RoninError
from ronin_cli.imulog import ImuLog
from ronin_cli.inference.model import ModelInfo
from ronin_cli.shipped import DEFAULT_MODEL, HEADING_MODEL, resolve_model, shipped_model_path


@dataclass(frozen=True)
class PredictConfig:
    """How to turn a log into a trajectory.

    method: ``model`` (an ONNX network), ``pdr`` or ``ndi``.
    model: shipped name or ONNX path (method ``model``); None = the shipped default.
    stride: frames between windows (None = the model's default).
    threads: onnxruntime intra-op threads (None = onnxruntime's choice).
    orientation: ``auto`` (the log's own orientation when its yaw agrees with its own gyro, else
        AHRS without magnetometer; see ``core.orientation.choose_orientation``), ``device``,
        ``ahrs`` or ``ahrs-mag`` (AHRS with magnetometer).
    rate_hz: resampling rate for the baselines (None = the log's own rate, rounded).
    start_xy_m: the trajectory's first position.
    heading: body-heading model: ``auto`` (the shipped one when present), ``off``, or a name/path.
    direction_span_s: a velocity model's walking direction is the device heading plus the
        network's offset from it averaged over this many seconds (``core.direction``); 0 = the
        network's own direction; None = the model's own recommendation (``ronin.direction_span_s``
        in its metadata, chosen on validation data at export; 0 where it has none).
    speed_floor: a velocity model's speed is raised to this fraction of the step speed where
        steps are steady (``core.speed_floor``); 0 = off; None = the model's own
        (``ronin.speed_floor``; off where it has none).
    """

    method: str = "model"
    model: str | None = None
    stride: int | None = None
    threads: int | None = None
    orientation: str = "auto"
    rate_hz: float | None = None
    start_xy_m: tuple[float, float] = (0.0, 0.0)
    batch_size: int = 512
    pdr: PdrConfig = field(default_factory=PdrConfig)
    heading: str = "auto"
    direction_span_s: float | None = None
    speed_floor: float | None = None


@dataclass(frozen=True)
class Trajectory:
    """A predicted trajectory on a uniform clock.

    time_s: (N,) absolute seconds (the log's t0 + offset); xy_m (N, 2) positions and v_m_s (N, 2)
    velocities in the world frame of the orientation used; heading_rad (N,) or None.
    """

    time_s: np.ndarray
    xy_m: np.ndarray
    v_m_s: np.ndarray
    heading_rad: np.ndarray | None       # (N,) body heading from the heading network, or None
    device_heading_rad: np.ndarray       # (N,) yaw of the device's pointing direction
    yaw_rate_rad_s: np.ndarray           # (N,) world-frame angular rate about z (the turns), rad/s
    method: str
    rate_hz: float
    notes: tuple[str, ...]
    timings_s: dict[str, float]
    # a model with a covariance output: (N, 2) standard deviations of vx, vy (m/s) and of x, y (m)
    sigma_v_m_s: np.ndarray | None = None
    sigma_xy_m: np.ndarray | None = None
    # the network's own velocity sigmas, without the heading's drift: what a filter with a heading
    # state of its own (core.fusion, core.map_filter) takes
    sigma_v_net_m_s: np.ndarray | None = None
    window_s: float | None = None        # the model's window (s): what its velocity is a mean over
    # (N,) correlation coefficients of the vx / vy errors and of the x / y errors (with the sigmas,
    # each frame's ellipse); None: not known (a filter's output, a file without them)
    corr_v: np.ndarray | None = None
    corr_xy: np.ndarray | None = None
    corr_v_net: np.ndarray | None = None  # the network's own (``sigma_v_net_m_s``'s)

    @property
    def network_sigma_v_m_s(self) -> np.ndarray | None:
        """(N, 2) the network's own velocity sigmas, m/s (the written ones where it has no others), or None."""
        return self.sigma_v_net_m_s if self.sigma_v_net_m_s is not None else self.sigma_v_m_s


def default_method() -> str:
    """``model`` once a default model is shipped, PDR until then."""
    return "model" if shipped_model_path(DEFAULT_MODEL) else "pdr"


def predict(log: ImuLog, config: PredictConfig = PredictConfig(),
            on_stage: Callable[[str], None] | None = None) -> Trajectory:
    """Trajectory of a validated log by the configured method. Errors name the log's file when
    they have no file of their own (a log shorter than the model's window, a stride...).
    ``on_stage`` hears what is being done as each long stage starts (a progress line)."""
    try:
        return _predict(log, config, on_stage or (lambda _stage: None))
    except RoninError as exc:
        if exc.path is None:
            raise RoninError(exc.detail, path=log.source, hint=exc.hint) from None
        raise


def _predict(log: ImuLog, config: PredictConfig, on_stage: Callable[[str], None]) -> Trajectory:
    if config.method not in METHODS:
        raise RoninError(f"unknown method '{config.method}'", hint=f"Choose one of {', '.join(METHODS)}")
    timings: dict[str, float] = {}
    tick = time.perf_counter()
    model = None
    if config.method == "model":
        from ronin_cli.inference.model import load_model

        model = load_model(resolve_model(config.model or DEFAULT_MODEL), threads=config.threads)
        if model.info.task not in (Task.VELOCITY, Task.POLAR):
            raise RoninError(f"model task is '{model.info.task}', not velocity (or polar)",
                             path=model.info.path)
        rate = model.info.sample_rate_hz
    else:
        rate = config.rate_hz or float(np.round(log.rate_hz))
    minutes = log.duration_s / 60.0
    on_stage(f"resampling {minutes:.1f} min to {rate:g} Hz and choosing the orientation")
    inputs = model_inputs(log, rate, config.orientation)
    uniform, quat = inputs.uniform, inputs.quat_wxyz
    notes = list(log.notes) + [f"resampled to {rate:g} Hz", inputs.orientation_note]
    timings["preprocess"] = time.perf_counter() - tick

    tick = time.perf_counter()
    t = uniform.time_s
    heading = None
    sigma_v = sigma_xy = None
    v_cov = xy_cov = None                # (N, 2, 2) the network's velocity and position covariances
    if model is not None:
        from ronin_cli.inference.runner import predict_per_frame

        features = inputs.features
        timings["features"] = time.perf_counter() - tick
        on_stage(f"running {model.info.architecture} over {minutes:.1f} min of windows")
        tick = time.perf_counter()
        if model.info.task == Task.POLAR:
            from ronin_cli.inference.runner import predict_polar

            # IONet's heading is relative; start it along the device's heading over its first window
            start = _mean_angle(device_heading_rad(quat[: model.info.window]))
            raw = features_in_frame(inputs, model.info.frame)
            velocity, _ = predict_polar(model, t, raw, start, stride=config.stride,
                                        batch_size=config.batch_size)
            notes.append("polar model (IONet): raw device-frame IMU, walking direction integrated "
                         "from its turns, started along the device heading")
        elif model.info.covariance_name is not None:
            from ronin_cli.core.uncertainty import position_covariance
            from ronin_cli.inference.runner import predict_covariance_per_frame

            velocity, v_cov = predict_covariance_per_frame(model, t, features, stride=config.stride,
                                                           batch_size=config.batch_size, quat_wxyz=quat)
            xy_cov = position_covariance(t, v_cov, model.info.window / rate)
            notes.append("uncertainty: the model's learned velocity covariance; positions' standard deviation "
                         f"with the velocity errors correlated over one window ({model.info.window / rate:g} s)")
        else:
            velocity = predict_per_frame(model, t, features, stride=config.stride,
                                         batch_size=config.batch_size, quat_wxyz=quat)
        if model.info.task != Task.POLAR:
            span = model.info.direction_span_s if config.direction_span_s is None else config.direction_span_s
            if span > 0:
                frame = model.info.frame if model.info.frame in HEADING_FRAMES else Frame.DEVICE_HEADING
                velocity = fuse_direction(velocity, quat, rate, span, model.info.window, frame)
                notes.append(f"walking direction: the device heading plus the network's offset from it "
                             f"averaged over {span:g} s (--direction-span 0: the network's own)")
            ratio = model.info.speed_floor if config.speed_floor is None else config.speed_floor
            if ratio > 0:
                floor_config = SpeedFloorConfig(ratio=ratio)
                floor = step_speed_floor(t, uniform.acc_m_s2, floor_config)
                velocity, raised = apply_speed_floor(t, velocity, floor, floor_config)
                notes.append(f"speed floor: {ratio:g} x the step speed where steps are steady; raised the "
                             f"speed on {100 * raised:.1f} % of the frames (--speed-floor 0: off)")
        timings["infer"] = time.perf_counter() - tick
        tick = time.perf_counter()
        xy = integrate_velocity(t, velocity, config.start_xy_m)
        method = f"ronin-{model.info.architecture}"
        notes.append(f"model {model.info.path} (v{model.info.version}, stride "
                     f"{config.stride or model.info.stride})")
    elif config.method == "ndi":
        velocity = ndi_velocity(t, uniform.acc_m_s2, quat)
        timings["infer"] = time.perf_counter() - tick
        tick = time.perf_counter()
        xy = integrate_velocity(t, velocity, config.start_xy_m)
        method = "ndi"
    else:
        xy, _device_heading = pdr_positions(t, uniform.acc_m_s2, quat, config.pdr)
        timings["infer"] = time.perf_counter() - tick
        tick = time.perf_counter()
        xy = xy + np.asarray(config.start_xy_m)
        velocity = velocity_from_positions(t, xy)
        method = "pdr"
    timings["integrate"] = time.perf_counter() - tick
    if not (np.isfinite(xy).all() and np.isfinite(velocity).all()):
        raise RoninError(f"the {method} trajectory has NaN/inf values", path=log.source,
                         hint="A corrupt stretch of the log; check it, or try --method pdr")
    sigma_v_net = corr_v = corr_xy = corr_v_net = None
    if v_cov is not None and xy_cov is not None:   # the walking direction's own drift, on top
        from ronin_cli.core.uncertainty import (
            HEADING_RATE_SD_RAD_S,
            HEADING_WALK_RAD2_PER_S,
            heading_covariances,
            sigmas_and_correlation,
        )

        add_v, add_xy = heading_covariances(t, xy, velocity)
        sigma_v_net, corr_v_net = sigmas_and_correlation(v_cov)
        sigma_v, corr_v = sigmas_and_correlation(v_cov + add_v)
        sigma_xy, corr_xy = sigmas_and_correlation(xy_cov + add_xy)
        notes.append(f"uncertainty: with the walking direction's drift from its first metres (a random walk "
                     f"of {HEADING_WALK_RAD2_PER_S:.1e} rad^2/s and a drift rate of sd "
                     f"{math.degrees(HEADING_RATE_SD_RAD_S):.2g} deg/s)")
    heading_path = heading_model_path(config.heading)
    if heading_path is not None:
        on_stage("estimating the body heading")
        tick = time.perf_counter()
        heading, heading_info = predict_heading(log, heading_path, t, config, resampled=(uniform, quat))
        notes.append(f"body heading from {heading_path} (trained on: {heading_info.training_data})")
        timings["heading"] = time.perf_counter() - tick
    return Trajectory(time_s=uniform.t0_s + t, xy_m=xy, v_m_s=velocity, heading_rad=heading,
                      device_heading_rad=device_heading_rad(quat),
                      yaw_rate_rad_s=to_world(uniform.gyro_rad_s, quat)[:, 2], method=method, rate_hz=rate,
                      notes=tuple(notes), timings_s=timings,
                      sigma_v_m_s=sigma_v, sigma_xy_m=sigma_xy, sigma_v_net_m_s=sigma_v_net,
                      window_s=None if model is None else model.info.window / model.info.sample_rate_hz,
                      corr_v=corr_v, corr_xy=corr_xy, corr_v_net=corr_v_net)


def _mean_angle(angles_rad: np.ndarray) -> float:
    return float(np.angle(np.exp(1j * np.asarray(angles_rad)).sum()))


def heading_model_path(choice: str | None) -> str | None:
    """The heading model a ``PredictConfig.heading`` choice names (``auto``: the shipped one when
    present), or None for ``off``."""
    if choice in (None, "off"):
        return None
    if choice == "auto":
        return shipped_model_path(HEADING_MODEL)
    return resolve_model(choice)


# The heading LSTM unrolls 1,000 steps a window: onnxruntime's arena grows by ~4 MB per window of a
# batch (40-minute log, AMD EPYC: peak RSS 663 MB at 64 windows a batch, 403 MB at 8, 385 MB without
# the heading), and the batch size hardly changes its speed.
HEADING_BATCH = 8


def predict_heading(log: ImuLog, model_path: str, time_s: np.ndarray, config: PredictConfig,
                    resampled: tuple[ImuLog, np.ndarray] | None = None) -> tuple[np.ndarray, ModelInfo]:
    """(K,) body heading (rad, world frame of the device orientation) at the (K,) times ``time_s``
    (seconds since the log's t0), from a ``task=heading`` model (per-frame sin, cos), and the
    model's info (what it was trained on travels into the trajectory's notes).

    ``resampled``: the (log, orientation) the trajectory already used. The heading then uses that
    very orientation, resampled to the heading model's rate if it differs, so ``heading_rad`` is in
    the trajectory's world even when the orientation came from an AHRS pass (a second pass at
    another rate would drift differently), and the AHRS is not run twice.
    """
    from ronin_cli.inference.model import load_model
    from ronin_cli.inference.runner import predict_per_frame

    model = load_model(model_path, threads=config.threads)
    if model.info.task != "heading":
        raise RoninError(f"model task is '{model.info.task}', not heading", path=model_path)
    rate = model.info.sample_rate_hz
    if resampled is None:
        inputs = model_inputs(log, rate, config.orientation)
    else:  # the trajectory's own orientation, resampled (never a second AHRS pass)
        inputs = model_inputs(replace(resampled[0], quat_wxyz=resampled[1]), rate, "device")
    uniform, features = inputs.uniform, inputs.features
    sin_cos = predict_per_frame(model, uniform.time_s, features, batch_size=min(config.batch_size, HEADING_BATCH))
    heading = np.arctan2(sin_cos[:, 0], sin_cos[:, 1])
    return interp_angle(time_s, uniform.time_s, heading), model.info
