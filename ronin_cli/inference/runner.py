"""Running a model over a whole log: windows at the model's stride, batched onnxruntime calls,
each output placed at the right time, then interpolated to every frame."""

from __future__ import annotations

from collections.abc import Iterator

import numpy as np

from ronin_cli.core.input_frames import (
    HEADING_FRAMES,
    phasor_cumsum,
    rotate_about_z,
    rotate_windows_about_z,
    window_yaw_rad,
)
from ronin_cli.errors import RoninError
from ronin_cli.inference.model import LoadedModel

DEFAULT_BATCH = 512


def checked_stride(info, stride: int | None) -> int:
    """``stride`` (or the model's own when None) frames between windows, refused unless 1..window."""
    stride = int(stride or info.stride)
    if not 1 <= stride <= info.window:
        raise RoninError(f"stride must be between 1 and the model's window ({info.window} frames), got {stride}",
                         path=info.path, hint="Use a smaller --stride")
    return stride


def window_starts(n_frames: int, window: int, stride: int) -> np.ndarray:
    """Start frames of the windows ``[s, s + window)`` that fit, every ``stride`` frames."""
    if n_frames < window:
        raise RoninError(f"the log has {n_frames} frames at the model rate, shorter than one "
                         f"model window ({window} frames)",
                         hint="Record a longer log, or use --method pdr|ndi")
    return np.arange(0, n_frames - window + 1, stride)


def run_windows(model: LoadedModel, features: np.ndarray, starts: np.ndarray,
                batch_size: int = DEFAULT_BATCH, quat_wxyz: np.ndarray | None = None) -> np.ndarray:
    """Model outputs for the windows of (N, 6) ``features`` starting at (K,) ``starts``.

    Returns (K, 2) for ``window_mean`` models, (K, window, 2) for ``per_frame`` ones, in the
    features' (world) frame (``iter_window_outputs`` says how).
    """
    parts = [out for _begin, out in iter_window_outputs(model, features, starts, batch_size, quat_wxyz)]
    return np.concatenate(parts, axis=0)


def iter_window_outputs(model: LoadedModel, features: np.ndarray, starts: np.ndarray,
                        batch_size: int = DEFAULT_BATCH, quat_wxyz: np.ndarray | None = None
                        ) -> Iterator[tuple[int, np.ndarray]]:
    """(index of the batch's first window, its outputs) batch by batch, so that a long log's
    outputs need not all be held at once.

    Windows are strided views of the features; only one batch at a time is copied out. Outputs
    are (B, 2) for ``window_mean`` models, (B, window, 2) for ``per_frame`` ones, in the features'
    (world) frame: a ``device_heading`` model's windows are rotated by minus each window's device
    heading (from the (N, 4) ``quat_wxyz`` the features were rotated with) on the way in and its
    outputs back on the way out.
    """
    for begin, out, _cov in _window_outputs(model, features, starts, batch_size, quat_wxyz, False):
        yield begin, out


def run_windows_with_covariance(model: LoadedModel, features: np.ndarray, starts: np.ndarray,
                                batch_size: int = DEFAULT_BATCH, quat_wxyz: np.ndarray | None = None
                                ) -> tuple[np.ndarray, np.ndarray]:
    """``run_windows`` of a window-mean model with a covariance output: (K, 2) velocities and
    (K, 2, 2) their covariances, (m/s)^2, both in the features' (world) frame (a heading-frame
    model's diagonal covariance turned with its velocity: R diag(s) R^T)."""
    if model.info.covariance_name is None:
        raise RoninError("the model has no covariance output", path=model.info.path,
                         hint="Fit one with `python -m ronin_training.covariance`")
    outs, covs = [], []
    for _begin, out, cov in _window_outputs(model, features, starts, batch_size, quat_wxyz, True):
        assert cov is not None
        outs.append(out)
        covs.append(cov)
    return np.concatenate(outs, axis=0), np.concatenate(covs, axis=0)


def _window_outputs(model: LoadedModel, features: np.ndarray, starts: np.ndarray, batch_size: int,
                    quat_wxyz: np.ndarray | None, with_covariance: bool
                    ) -> Iterator[tuple[int, np.ndarray, np.ndarray | None]]:
    info = model.info
    yaw = None
    if info.frame in HEADING_FRAMES:
        if quat_wxyz is None:
            raise RoninError(f"a {info.frame} model needs the device orientation", path=info.path)
        yaw = window_yaw_rad(phasor_cumsum(quat_wxyz), starts, info.window, info.frame)
    views = np.lib.stride_tricks.sliding_window_view(features, info.window, axis=0)  # (N-W+1, 6, W)
    if info.fixed_batch is not None:
        batch_size = info.fixed_batch
    for begin in range(0, starts.shape[0], batch_size):
        count = min(batch_size, starts.shape[0] - begin)
        batch = np.ascontiguousarray(views[starts[begin:begin + count]], dtype=np.float32)
        if yaw is not None:
            batch = rotate_windows_about_z(batch, -yaw[begin:begin + count])
        if info.fixed_batch is not None and batch.shape[0] < info.fixed_batch:  # pad the last batch
            batch = np.concatenate([batch, np.repeat(batch[-1:], info.fixed_batch - batch.shape[0], 0)])
        results = _run(model, batch, with_covariance)
        out = results[0][:count].astype(np.float64)
        part = yaw[begin:begin + count] if yaw is not None else None
        if part is not None:
            out = rotate_about_z(out, part if out.ndim == 2 else part[:, None])
        expected = (count, 2) if info.output_timing == "window_mean" else (count, info.window, 2)
        if out.shape != expected:
            raise RoninError(f"model output has shape {out.shape}, expected {expected} for "
                             f"output_timing={info.output_timing}", path=info.path)
        cov = None
        if with_covariance:
            cov = _world_covariance(results[1][:count].astype(np.float64), part)
            out = np.concatenate([out, cov.reshape(count, 4)], axis=1)   # one finiteness check for both
        bad = ~np.isfinite(out)
        if bad.any():
            raise RoninError(f"the model produced NaN/inf for {int(bad.reshape(count, -1).any(1).sum())} of the "
                             f"{count} windows from frame {int(starts[begin])}", path=info.path,
                             hint="The model is broken, or the inputs are far outside what it was trained on")
        yield begin, out[:, :2] if with_covariance else out, cov


def _world_covariance(log_var: np.ndarray, yaw: np.ndarray | None) -> np.ndarray:
    """(K, 2, 2) covariances from (K, 2) log-variances in the output frame turned by (K,) yaw."""
    from ronin_cli.core.uncertainty import turned_variances

    xx, yy, xy = turned_variances(log_var, None if yaw is None else np.cos(yaw), None if yaw is None else np.sin(yaw))
    cov = np.empty((log_var.shape[0], 2, 2))
    cov[:, 0, 0], cov[:, 1, 1] = xx, yy
    cov[:, 0, 1] = cov[:, 1, 0] = xy
    return cov


def _run(model: LoadedModel, batch: np.ndarray, with_covariance: bool = False) -> list[np.ndarray]:
    info = model.info
    names = [info.output_name] + ([info.covariance_name] if with_covariance and info.covariance_name else [])
    try:
        return model.session.run(names, {info.input_name: batch})
    except Exception as exc:  # onnxruntime raises its own types for a graph that fails to run
        raise RoninError(f"the model failed to run ({str(exc).splitlines()[0][:160]})", path=info.path,
                         hint="Re-export it with `ronin export`") from None


def predict_covariance_per_frame(model: LoadedModel, time_s: np.ndarray, features: np.ndarray,
                                 stride: int | None = None, batch_size: int = DEFAULT_BATCH,
                                 quat_wxyz: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
    """``predict_per_frame`` of a window-mean model with a covariance output: (N, 2) velocities
    and (N, 2, 2) their world-frame covariances, (m/s)^2, both interpolated between window
    centres (held at the ends)."""
    info = model.info
    stride = checked_stride(info, stride)
    starts = window_starts(features.shape[0], info.window, stride)
    out, cov = run_windows_with_covariance(model, features, starts, batch_size, quat_wxyz)
    centre_s = 0.5 * (time_s[starts] + time_s[starts + info.window - 1])
    velocity = np.stack([np.interp(time_s, centre_s, out[:, c]) for c in range(2)], axis=1)
    parts = {key: np.interp(time_s, centre_s, cov[:, i, j]) for key, (i, j) in
             {"xx": (0, 0), "yy": (1, 1), "xy": (0, 1)}.items()}
    per_frame = np.empty((time_s.shape[0], 2, 2))
    per_frame[:, 0, 0], per_frame[:, 1, 1] = parts["xx"], parts["yy"]
    per_frame[:, 0, 1] = per_frame[:, 1, 0] = parts["xy"]
    return velocity, per_frame


def predict_per_frame(model: LoadedModel, time_s: np.ndarray, features: np.ndarray,
                      stride: int | None = None, batch_size: int = DEFAULT_BATCH,
                      quat_wxyz: np.ndarray | None = None) -> np.ndarray:
    """(N, 2) model output at every frame of (N, 6) features on the uniform (N,) clock.

    ``window_mean`` outputs (the window's mean velocity) belong to the window's centre time; they
    are linearly interpolated between centres and held at the ends. For ``per_frame`` outputs each
    frame takes its value from the last window that covers it with the most history: the first
    window supplies its whole span, every later window its last ``stride`` frames, and a final
    window flush with the end covers the tail. A per-frame model whose time axis is dynamic runs
    a log shorter than its window as one window of the log's own length.
    """
    info = model.info
    stride = checked_stride(info, stride)
    n = features.shape[0]
    if info.output_timing == "per_frame" and info.dynamic_length and 0 < n < info.window:
        if info.frame in HEADING_FRAMES:
            raise RoninError(f"the log has {n} frames, shorter than the model's window ({info.window})",
                             path=info.path)
        whole = np.ascontiguousarray(features.T[None], dtype=np.float32)  # (1, 6, N)
        out = _run(model, whole)[0][0].astype(np.float64)
        if not np.isfinite(out).all():
            raise RoninError("the model produced NaN/inf", path=info.path)
        return out
    starts = window_starts(n, info.window, stride)
    if info.output_timing == "window_mean":
        out = run_windows(model, features, starts, batch_size, quat_wxyz)
        centre_s = 0.5 * (time_s[starts] + time_s[starts + info.window - 1])
        return np.stack([np.interp(time_s, centre_s, out[:, c]) for c in range(2)], axis=1)
    stride = min(stride, info.window)
    if starts[-1] + info.window < n:
        starts = np.append(starts, n - info.window)
    # Stitched batch by batch (a long log's per-frame outputs are never all held at once): the
    # first window whole, each regular window its last ``stride`` frames, a final window flush with
    # the end the tail.
    window = info.window
    flush = starts[-1] != starts[0] + stride * (starts.shape[0] - 1)
    regular = starts.shape[0] - 1 - int(flush)          # windows 1 .. regular
    last_end = window + regular * stride
    result = np.empty((n, 2))
    for begin, out in iter_window_outputs(model, features, starts, batch_size, quat_wxyz):
        end = begin + out.shape[0]
        if begin == 0:
            result[:window] = out[0]
        lo, hi = max(begin, 1), min(end, regular + 1)
        if lo < hi:
            block = out[lo - begin:hi - begin, window - stride:]          # (m, stride, 2)
            result[window + (lo - 1) * stride: window + (hi - 1) * stride] = block.reshape(-1, 2)
        if last_end < n and end == starts.shape[0]:
            result[last_end:] = out[-1][window - (n - last_end):]
    return result


def predict_polar(model: LoadedModel, time_s: np.ndarray, features_device: np.ndarray,
                  start_heading_rad: float = 0.0, stride: int | None = None,
                  batch_size: int = DEFAULT_BATCH) -> tuple[np.ndarray, np.ndarray]:
    """(N, 2) velocity (m/s) and (N,) walking direction (rad) from a ``task=polar`` model (IONet).

    ``features_device`` (N, 6) are the raw device-frame gyro (rad/s) and acceleration (m/s^2) on
    the uniform (N,) clock; each window's (length m, heading change rad) becomes mean rates at
    its centre (``ronin_cli.core.polar.polar_velocity``), integrated from ``start_heading_rad``.
    The heading is relative: IONet knows no world frame, so its start is the caller's choice.
    """
    from ronin_cli.core.polar import polar_velocity

    info = model.info
    stride = checked_stride(info, stride)
    starts = window_starts(features_device.shape[0], info.window, stride)
    out = run_windows(model, features_device, starts, batch_size)
    centre_s = 0.5 * (time_s[starts] + time_s[starts + info.window - 1])
    return polar_velocity(time_s, centre_s, out[:, 0], out[:, 1], info.window, info.sample_rate_hz,
                          start_heading_rad)
