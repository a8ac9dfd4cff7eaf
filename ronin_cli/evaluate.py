"""``ronin evaluate`` as library functions: trajectories against ground truth -> metrics."""

from __future__ import annotations

import os
from dataclasses import asdict, dataclass
from typing import Callable

import numpy as np

from ronin_cli.core.align import Alignment, align_trajectory
from ronin_cli.core.metrics import PositionMetrics, position_metrics
from ronin_cli.errors import RoninError
from ronin_cli.imulog import GroundTruth
from ronin_cli.io import read_log
from ronin_cli.predict import PredictConfig, Trajectory, predict

MIN_OVERLAP_S = 1.0


@dataclass(frozen=True)
class SequenceResult:
    """One sequence's evaluation; arrays are kept for plots (time_s (N,), xy (N, 2))."""

    sequence: str
    method: str
    metrics: PositionMetrics
    alignment: Alignment
    time_s: np.ndarray
    pred_xy_m: np.ndarray
    gt_xy_m: np.ndarray
    notes: tuple[str, ...]

    def row(self) -> dict:
        """The JSON row of the ``--json`` report."""
        m = asdict(self.metrics)
        return {"sequence": self.sequence, "ate_m": m["ate_m"], "rte_m": m["rte_m"],
                "ate_dist_m": m["ate_dist_m"], "rte_dist_m": m["rte_dist_m"],
                "duration_s": m["duration_s"], "length_m": m["length_m"], "method": self.method,
                "alignment": self.alignment.describe()}


@dataclass(frozen=True)
class DatasetResult:
    results: list[SequenceResult]
    failures: list[tuple[str, str]]   # (sequence, error message)

    def mean(self) -> dict:
        keys = ("ate_m", "rte_m", "ate_dist_m", "rte_dist_m", "duration_s", "length_m")
        rows = [r.row() for r in self.results]
        return {k: float(np.mean([r[k] for r in rows])) if rows else float("nan") for k in keys}

    def to_json(self) -> dict:
        return {"sequences": [r.row() for r in self.results], "mean": self.mean(),
                "failed": [{"sequence": s, "error": e} for s, e in self.failures]}


def evaluate_trajectory(name: str, traj_time_s: np.ndarray, pred_xy_m: np.ndarray,
                        gt_t0_s: float, gt: GroundTruth, align: str, method: str,
                        notes: tuple[str, ...] = ()) -> SequenceResult:
    """Align and score a trajectory (absolute times) against ground truth (times from ``gt_t0_s``).

    The ground truth is interpolated at the trajectory's times inside the span both cover.
    """
    gt_time = gt_t0_s + gt.time_s
    inside = (traj_time_s >= gt_time[0]) & (traj_time_s <= gt_time[-1])
    if inside.sum() < 2 or np.ptp(traj_time_s[inside]) < MIN_OVERLAP_S:
        raise RoninError(
            f"trajectory ({traj_time_s[0]:.2f}-{traj_time_s[-1]:.2f} s) and ground truth "
            f"({gt_time[0]:.2f}-{gt_time[-1]:.2f} s) do not overlap in time",
            hint="Both must use the same clock (the IMU log's time_s)")
    t = traj_time_s[inside]
    gt_xy = np.stack([np.interp(t, gt_time, gt.pos_m[:, c]) for c in range(2)], axis=1)
    aligned, alignment = align_trajectory(t, pred_xy_m[inside], gt_xy, align)
    metrics = position_metrics(t, aligned, gt_xy)
    return SequenceResult(sequence=name, method=method, metrics=metrics, alignment=alignment,
                          time_s=t, pred_xy_m=aligned, gt_xy_m=gt_xy, notes=notes)


def sequence_name(path: str) -> str:
    path = os.path.normpath(path)
    base = os.path.basename(path)
    if base in ("data.hdf5",) or base.startswith("imu"):
        return os.path.basename(os.path.dirname(os.path.abspath(path)))
    return base


def evaluate_log_path(path: str, config: PredictConfig, align: str,
                      fmt: str | None = None, max_gap_s: float = 1.0) -> tuple[SequenceResult, Trajectory]:
    """Predict a log that carries its own ground truth (RoNIN HDF5, OxIOD folder) and score it."""
    log = read_log(path, fmt, max_gap_s=max_gap_s)
    if log.ground_truth is None:
        raise RoninError("holds no ground truth", path=path,
                         hint="Pass the ground truth with --gt, or a log that carries it")
    traj = predict(log, config)
    result = evaluate_trajectory(sequence_name(path), traj.time_s, traj.xy_m, log.t0_s,
                                 log.ground_truth, align, traj.method, traj.notes)
    return result, traj


def read_list(list_path: str) -> list[str]:
    """Sequence names from a list file: one per line, blank lines and ``#`` comments ignored."""
    if not os.path.exists(list_path):
        raise RoninError("list file not found", path=list_path)
    with open(list_path, encoding="utf-8") as handle:
        names = [ln.split("#", 1)[0].strip() for ln in handle]
    names = [n for n in names if n]
    if not names:
        raise RoninError("list file names no sequences", path=list_path)
    return names


def evaluate_dataset(root: str, names: list[str], config: PredictConfig, align: str,
                     on_progress: Callable[[str], None] | None = None,
                     max_gap_s: float = 1.0) -> DatasetResult:
    """Evaluate every sequence ``root/name``; a failing sequence is recorded and skipped."""
    results, failures = [], []
    for name in names:
        try:
            result, _ = evaluate_log_path(os.path.join(root, name), config, align,
                                          max_gap_s=max_gap_s)
            results.append(result)
        except RoninError as exc:
            failures.append((name, str(exc)))
        if on_progress is not None:
            on_progress(name)
    return DatasetResult(results=results, failures=failures)
