"""Training on sparse positions: a loss on the network's integrated displacement between waypoint
times, for walks whose ground truth is a few surveyed points (the Indoor Location Competition's
traces) instead of a dense track.

The runtime turns a velocity network's window-mean outputs into positions by placing each output at
its window's centre, interpolating linearly to every frame and integrating (trapezoids). That is a
linear map, so the displacement between two waypoint times is ``weights @ v``: ``weights`` (J, K)
from the trace's clock alone, ``v`` (K, 2) the windows' velocities in the phone's world frame. The
waypoints live on the floor's map, whose yaw against the phone's world is unknown (and drifts with
the phone's orientation source), so the loss first turns the predicted displacements by the one yaw
that best fits the true ones (Procrustes, not differentiated) and then takes the mean squared error
of each interval's mean velocity: ``|R d_j - D_j|^2 / T_j^2`` (m/s)^2, comparable to the dense
velocity loss. With a single interval only the speed is learnt.

That loss shrinks the speed wherever the predicted directions scatter about the true ones: the
scale that minimises it is the mean cosine of their angles, not 1. On the indoor traces they
scatter widely (with the shipped ResNet, the median interval is 16 deg off after the trace's best
yaw and a quarter are off by more than 85 deg: the rotation vector's magnetometer in a mall), so
the ``"length"`` loss compares lengths instead: ``(|d_j| - |D_j|)^2 / T_j^2``, blind to any heading
error, learns the speed alone and leaves the direction to the dense labels.

A free yaw also hides a walk predicted backwards: turned by 180 deg it fits as well as the right
one. With a magnetometer-referenced orientation (``data.sparse_orientation = "device"``) the
phone's world is the map's to within a few degrees (the indoor traces: PDR's best yaw has a
median of -2 deg, 94 % of traces within 30 deg), so ``sparse_max_yaw_deg`` clips the fitted yaw and
the loss teaches the direction too (a network that walks a phone held flat backwards, as the
shipped ResNet does on a quarter of one mall floor's traces, pays for it). ``"both"``: the mean of
the two losses; its speed lies between the two optima, still short of the walker's. ``"split"``:
the mean of the length loss and the displacement loss of the predicted displacement set to the
true length, which teaches the direction alone: the speed comes from the length loss only.
"""

from __future__ import annotations

import os
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from ronin_cli.core.features import features_in_frame, model_inputs
from ronin_cli.core.input_frames import HEADING_FRAMES, model_windows, phasor_cumsum, window_yaw_rad
from ronin_cli.errors import RoninError
from ronin_cli.io import read_log

EDGE_S = 1.0   # seconds a waypoint may lie outside the IMU's span and still count


@dataclass(frozen=True)
class SparseTrace:
    """One walk's network inputs and its waypoint intervals.

    windows: (K, 6, W) float32 inputs as the model is fed them; yaw_rad: (K,) the heading each
    window was turned by (outputs are turned back by it; 0 for a world-frame model); weights:
    (J, K) float32, interval j's displacement (m) = weights[j] @ v (m/s); disp_m: (J, 2) the
    waypoints' displacements (map metres); dur_s: (J,) the intervals' lengths."""
    name: str
    windows: np.ndarray
    yaw_rad: np.ndarray
    weights: np.ndarray
    disp_m: np.ndarray
    dur_s: np.ndarray


def integration_weights(frame_time_s: np.ndarray, centre_s: np.ndarray, marks_s: np.ndarray) -> np.ndarray:
    """(J, K): the displacement between consecutive ``marks_s`` (J + 1,) of the runtime's track,
    as a linear function of the K window velocities placed at ``centre_s`` (held at the ends),
    interpolated to every frame of ``frame_time_s`` and integrated by trapezoids."""
    n, k = frame_time_s.shape[0], centre_s.shape[0]
    right = np.clip(np.searchsorted(centre_s, frame_time_s, side="right"), 1, k - 1)
    left = right - 1
    span = np.maximum(centre_s[right] - centre_s[left], 1e-12)
    frac = np.clip((frame_time_s - centre_s[left]) / span, 0.0, 1.0)
    interp = np.zeros((n, k))
    interp[np.arange(n), left] = 1.0 - frac
    interp[np.arange(n), right] += frac
    position = np.zeros((n, k))           # position at each frame as a function of the velocities
    dt = np.diff(frame_time_s)[:, None]
    position[1:] = np.cumsum(0.5 * (interp[1:] + interp[:-1]) * dt, axis=0)
    hi = np.clip(np.searchsorted(frame_time_s, marks_s), 1, n - 1)
    w = np.clip((marks_s - frame_time_s[hi - 1]) / np.maximum(frame_time_s[hi] - frame_time_s[hi - 1], 1e-12), 0, 1)
    at = (1.0 - w)[:, None] * position[hi - 1] + w[:, None] * position[hi]
    return np.diff(at, axis=0).astype(np.float32)


def prepare_trace(path: str, window: int, frame: str, rate_hz: float, stride: int,
                  orientation: str = "auto") -> SparseTrace:
    """The :class:`SparseTrace` of the log at ``path`` (waypoints as its ground truth), windows
    every ``stride`` frames at ``rate_hz``, through the runtime's own feature code."""
    log = read_log(path)
    gt = log.ground_truth
    if gt is None or gt.time_s.shape[0] < 2:
        raise RoninError("has fewer than two waypoints", path=path)
    inputs = model_inputs(log, rate_hz, orientation)
    features = features_in_frame(inputs, frame)
    n = features.shape[0]
    if n < window + stride:
        raise RoninError("is shorter than a window and a stride", path=path)
    starts = np.arange(0, n - window + 1, stride)
    t = inputs.uniform.time_s
    centre = t[starts] + 0.5 * (window - 1) / rate_hz
    # a waypoint tapped just before the first sample or after the last is kept (the walker stands
    # there): within EDGE_S it is moved onto the span
    keep = (gt.time_s >= t[0] - EDGE_S) & (gt.time_s <= t[-1] + EDGE_S)
    marks, pos = np.clip(gt.time_s[keep], t[0], t[-1]), gt.pos_m[keep, :2]
    if marks.shape[0] < 2:
        raise RoninError("its waypoints fall outside the IMU's span", path=path)
    yaw = (window_yaw_rad(phasor_cumsum(inputs.quat_wxyz), starts, window, frame) if frame in HEADING_FRAMES
           else np.zeros(starts.shape[0]))
    return SparseTrace(name=os.path.basename(path), windows=model_windows(features, starts, window, frame,
                                                                          inputs.quat_wxyz),
                       yaw_rad=yaw.astype(np.float32), weights=integration_weights(t, centre, marks),
                       disp_m=np.diff(pos, axis=0).astype(np.float32), dur_s=np.diff(marks).astype(np.float32))


def load_traces(root: str, names: list[str], window: int, frame: str, rate_hz: float, stride: int,
                orientation: str = "auto", log: Callable[[str], None] = print) -> list[SparseTrace]:
    """Every usable trace of ``names`` under ``root`` (a trace the readers refuse is skipped, said)."""
    out = []
    for name in names:
        try:
            out.append(prepare_trace(os.path.join(root, name), window, frame, rate_hz, stride, orientation))
        except RoninError as exc:
            log(f"  skip {name}: {exc}")
    return out


def crop(trace: SparseTrace, first: int, count: int) -> SparseTrace:
    """Intervals ``first .. first + count - 1`` of ``trace`` with only the windows they use."""
    rows = trace.weights[first:first + count]
    used = np.flatnonzero(np.abs(rows).sum(axis=0) > 0)
    cols = slice(int(used[0]), int(used[-1]) + 1) if used.size else slice(0, 1)
    return SparseTrace(trace.name, trace.windows[cols], trace.yaw_rad[cols], rows[:, cols],
                       trace.disp_m[first:first + count], trace.dur_s[first:first + count])


def fitted_yaw(pred_disp, true_disp):
    """The yaw (rad, torch scalar) turning the (J, 2) predicted displacements onto the true ones
    in the least-squares sense."""
    import torch

    cross = (pred_disp[:, 0] * true_disp[:, 1] - pred_disp[:, 1] * true_disp[:, 0]).sum()
    dot = (pred_disp * true_disp).sum()
    return torch.atan2(cross, dot)


def sparse_windows(traces: list[SparseTrace]):
    """The (sum K, 6, W) torch inputs of ``traces``' windows, in order (for one joint forward pass)."""
    import torch

    return torch.from_numpy(np.concatenate([t.windows for t in traces]))


def sparse_loss(net, traces: list[SparseTrace], kind: str = "displacement", max_yaw_deg: float = 180.0,
                balance=None):
    """Mean over the traces' intervals of ``|R d_j - D_j|^2 / T_j^2`` (``kind`` "displacement", the
    yaw of ``R`` fitted and clipped to +-``max_yaw_deg``), of ``(|d_j| - |D_j|)^2 / T_j^2``
    ("length"), or of their mean ("both"), (m/s)^2; see the module docstring. ``balance`` (a
    ``training.speed_balance.SpeedBalance``) weights each interval at its true mean speed."""
    return sparse_loss_of_outputs(net(sparse_windows(traces)), traces, kind, max_yaw_deg, balance)


def sparse_loss_of_outputs(out, traces: list[SparseTrace], kind: str = "displacement", max_yaw_deg: float = 180.0,
                           balance=None):
    """``sparse_loss`` from the network's outputs on ``sparse_windows(traces)``: (sum K, 2), or
    (sum K, T, 2) for a per-frame model (averaged over T)."""
    import torch

    if out.ndim == 3:
        out = out.mean(dim=1)
    out = out.float()
    yaw = torch.from_numpy(np.concatenate([t.yaw_rad for t in traces]))
    c, s = torch.cos(yaw), torch.sin(yaw)
    v = torch.stack([c * out[:, 0] - s * out[:, 1], s * out[:, 0] + c * out[:, 1]], dim=1)   # world frame
    losses, at = [], 0
    for t in traces:
        k = t.windows.shape[0]
        d = torch.from_numpy(t.weights) @ v[at:at + k]
        at += k
        true = torch.from_numpy(t.disp_m)
        dur2 = torch.from_numpy(t.dur_s) ** 2
        length_loss = displacement_loss = None
        if kind in ("length", "both", "split"):
            length = torch.sqrt((d ** 2).sum(dim=1) + 1e-8)
            length_loss = (length - true.norm(dim=1)) ** 2 / dur2
        if kind in ("displacement", "both", "split"):
            limit = float(np.radians(max_yaw_deg))
            theta = torch.clamp(fitted_yaw(d.detach(), true), -limit, limit)
            if kind == "split":   # the direction alone: the predicted displacement at the true length
                d = d / torch.sqrt((d ** 2).sum(dim=1, keepdim=True) + 1e-8) * true.norm(dim=1, keepdim=True)
            ct, st = torch.cos(theta), torch.sin(theta)
            turned = torch.stack([ct * d[:, 0] - st * d[:, 1], st * d[:, 0] + ct * d[:, 1]], dim=1)
            displacement_loss = ((turned - true) ** 2).sum(dim=1) / dur2
        if length_loss is not None and displacement_loss is not None:
            losses.append(0.5 * (length_loss + displacement_loss))
        else:
            losses.append(length_loss if length_loss is not None else displacement_loss)
    per_interval = torch.cat(losses)
    if balance is None:
        return per_interval.mean()
    weight = torch.from_numpy(balance.weights(np.concatenate([interval_speed_m_s(t) for t in traces]))).to(out.device)
    return (per_interval * weight).sum() / weight.sum()


def interval_speed_m_s(trace: SparseTrace) -> np.ndarray:
    """(J,) m/s: each waypoint interval's straight-line mean speed."""
    return np.linalg.norm(trace.disp_m, axis=1) / np.maximum(trace.dur_s, 1e-3)


def sample_crops(traces: list[SparseTrace], count: int, intervals: int, rng: np.random.Generator) -> list[SparseTrace]:
    """``count`` random crops of up to ``intervals`` consecutive intervals, each of a random trace."""
    picked = rng.integers(0, len(traces), size=count)
    out = []
    for i in picked:
        t = traces[int(i)]
        j = t.dur_s.shape[0]
        n = min(intervals, j)
        out.append(crop(t, int(rng.integers(0, j - n + 1)), n))
    return out


def sparse_validation(model, traces: list[SparseTrace], batch: int = 16, kind: str = "displacement",
                      max_yaw_deg: float = 180.0) -> float:
    """The displacement loss over every interval of ``traces`` (no crops), without gradients."""
    import torch

    model.eval()
    total, count = 0.0, 0
    with torch.no_grad():
        for i in range(0, len(traces), batch):
            part = traces[i:i + batch]
            n = sum(t.dur_s.shape[0] for t in part)
            total += float(sparse_loss(model, part, kind, max_yaw_deg)) * n
            count += n
    model.train()
    return total / max(count, 1)
