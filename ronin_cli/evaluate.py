"""``ronin evaluate`` as library functions: trajectories against ground truth -> metrics."""

from __future__ import annotations

import os
from collections.abc import Callable
from dataclasses import asdict, dataclass, replace

import numpy as np

from ronin_cli.core.align import Alignment, align_trajectory
from ronin_cli.core.metrics import PositionMetrics, heading_errors, path_length, position_metrics
from ronin_cli.core.resample import interp_angle, interp_vectors, slerp_quats_wxyz
from ronin_cli.core.sync import ClockOffset, estimate_clock_offset, yaw_rate_from_quats, yaw_rate_from_travel
from ronin_cli.core.uncertainty import UncertaintyMetrics, uncertainty_metrics
from ronin_cli.errors import RoninError
from ronin_cli.imulog import UNIX_AFTER_S, GroundTruth, ImuLog
from ronin_cli.io import read_log
from ronin_cli.predict import PredictConfig, Trajectory, predict

MIN_OVERLAP_S = 1.0
HEADING_ALIGN_S = 5.0
REPORTED_LAG_S = 0.5   # a measured ground-truth lag at least this large is reported (and removed with sync_gt)


@dataclass(frozen=True)
class HeadingMetrics:
    """Body heading against ground truth: MSE of (sin, cos) and mean angle error (degrees).

    The network's heading lives in the world of the phone's orientation, the ground truth in the
    tracker's; ``alignment`` says how the two were related: ``recorded`` (the yaw between the two
    worlds that the recording states, ``GroundTruth.phone_world_yaw_rad``) or ``trajectory`` (the
    rotation of the trajectory alignment, the one the position metrics use). The baseline is the
    paper's: the device heading aligned to the body heading by one yaw on the first 5 s.
    """

    mse: float | None
    mae_deg: float | None
    baseline_mse: float | None
    baseline_mae_deg: float | None
    alignment: str | None = None


def _align_first_seconds(time_s: np.ndarray, pred_rad: np.ndarray, gt_rad: np.ndarray) -> np.ndarray:
    first = (time_s - time_s[0]) <= HEADING_ALIGN_S
    offset = np.angle(np.mean(np.exp(1j * (gt_rad[first] - pred_rad[first]))))
    return pred_rad + offset


def heading_metrics(time_s: np.ndarray, gt_rad: np.ndarray, pred_rad: np.ndarray | None,
                    device_rad: np.ndarray | None, phone_to_gt_yaw_rad: float = 0.0,
                    alignment: str | None = None) -> HeadingMetrics:
    """Scores on the (N,) clock ``time_s`` of the ground-truth heading (rad) against the network's
    heading ``pred_rad`` (phone world, rotated by ``phone_to_gt_yaw_rad`` into the ground truth's)
    and the device heading ``device_rad`` (aligned on the first 5 s)."""
    values: list[float | None] = []
    if pred_rad is None:
        values += [None, None]
    else:
        values += list(heading_errors(pred_rad + phone_to_gt_yaw_rad, gt_rad))
    if device_rad is None:
        values += [None, None]
    else:
        values += list(heading_errors(_align_first_seconds(time_s, device_rad, gt_rad), gt_rad))
    return HeadingMetrics(values[0], values[1], values[2], values[3],
                          alignment=alignment if pred_rad is not None else None)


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
    heading: HeadingMetrics | None = None
    pred_length_m: float | None = None   # the prediction's path length over the scored span
    length_ratio: float | None = None    # predicted / true path length, like for like (``length_ratio``)
    gt_lag_s: float | None = None       # measured delay of the ground truth (reliable measurements only)
    gt_lag_removed: bool = False
    uncertainty: UncertaintyMetrics | None = None   # a trajectory with learned sigmas, dense ground truth
    # sparse ground truth: the whole aligned trajectory over the scored span (pred_xy_m holds it
    # at the fixes' times only); None where pred_xy_m is the whole track
    track_xy_m: np.ndarray | None = None
    floorplan: dict | None = None   # ``floorplan_shares`` of the track and of the truth on a plan
    # (M, 2) the position sigmas at the track's frames, in the trajectory's own frame (turn them by
    # ``alignment.rotation_deg`` to draw them over the aligned track); None without sigmas
    track_sigma_xy_m: np.ndarray | None = None
    track_corr_xy: np.ndarray | None = None   # (M,) their x-y correlations, where known

    @property
    def aligned_track_m(self) -> np.ndarray:
        """(M, 2) the aligned prediction at every frame of the scored span (m)."""
        return self.pred_xy_m if self.track_xy_m is None else self.track_xy_m

    def row(self) -> dict:
        """The JSON row of the ``--json`` report."""
        m = asdict(self.metrics)
        row = {"sequence": self.sequence, "ate_m": m["ate_m"], "rte_m": m["rte_m"],
               "ate_dist_m": m["ate_dist_m"], "rte_dist_m": m["rte_dist_m"],
               "duration_s": m["duration_s"], "length_m": m["length_m"], "method": self.method,
               "ape_rmse_m": m["ate_dist_m"], "pred_length_m": self.pred_length_m,
               "length_ratio": self.length_ratio,
               "alignment": self.alignment.describe(), "gt_lag_s": self.gt_lag_s,
               "gt_lag_removed": self.gt_lag_removed}
        if self.heading is not None:
            h = self.heading
            row.update({"heading_mse": h.mse, "heading_mae_deg": h.mae_deg,
                        "baseline_heading_mse": h.baseline_mse, "baseline_heading_mae_deg": h.baseline_mae_deg,
                        "heading_alignment": h.alignment})
        if self.uncertainty is not None:
            row.update(asdict(self.uncertainty))
        if self.floorplan is not None:
            row.update(self.floorplan)
        return row


@dataclass(frozen=True)
class DatasetResult:
    results: list[SequenceResult]
    failures: list[tuple[str, str]]   # (sequence, error message)

    def mean(self) -> dict:
        keys = ("ate_m", "rte_m", "ate_dist_m", "rte_dist_m", "duration_s", "length_m", "pred_length_m", "heading_mse",
                "heading_mae_deg", "baseline_heading_mse", "baseline_heading_mae_deg", "v_inside_1_sigma",
                "v_inside_2_sigma", "position_nees", "position_inside_2_sigma", "v_nll", "floorplan_pred_blocked",
                "floorplan_gt_blocked")
        rows = [r.row() for r in self.results]
        out = {}
        for k in keys:
            values = [r[k] for r in rows if r.get(k) is not None]
            if values or k in keys[:6]:   # the position figures always, the others where present
                out[k] = float(np.mean(values)) if values else float("nan")
        ratios = [r["length_ratio"] for r in rows if r.get("length_ratio") is not None]
        if ratios:
            out["length_ratio_median"] = float(np.median(ratios))
        return out

    def to_json(self) -> dict:
        return {"sequences": [r.row() for r in self.results], "mean": self.mean(),
                "failed": [{"sequence": s, "error": e} for s, e in self.failures]}


def evaluate_trajectory(name: str, traj_time_s: np.ndarray, pred_xy_m: np.ndarray,
                        gt_t0_s: float, gt: GroundTruth, align: str, method: str,
                        notes: tuple[str, ...] = (), heading_rad: np.ndarray | None = None,
                        device_heading_rad: np.ndarray | None = None,
                        gt_path: str | None = None) -> SequenceResult:
    """Align and score a trajectory (absolute times) against ground truth (times from ``gt_t0_s``).
    ``gt_path`` names the ground-truth file in errors about it (else ``name``).

    The ground truth is interpolated at the trajectory's times inside the span both cover; a
    sparse one (waypoints, 1 Hz GPS: ``is_sparse``) is scored at its own times instead.
    """
    gt_time = gt_t0_s + gt.time_s
    notes = tuple(notes) + tuple(gt.notes)
    if np.any(np.diff(gt_time) <= 0):
        raise RoninError("the ground truth's timestamps are not strictly increasing", path=name,
                         hint="Sort it by time and drop repeated rows")
    gt_span, traj_span = float(np.ptp(gt_time)), float(np.ptp(traj_time_s))
    for ratio, unit in ((1e3, "milliseconds"), (1e6, "microseconds"), (1e9, "nanoseconds")):
        if traj_span > 0 and 0.5 * ratio < gt_span / traj_span < 2 * ratio:
            raise RoninError(f"the ground truth spans {gt_span:g} time units against the trajectory's "
                             f"{traj_span:.1f} s: its time looks like {unit}", path=gt_path or name,
                             hint=f"Divide its time by {ratio:g}")
        if gt_span > 0 and 0.5 * ratio < traj_span / gt_span < 2 * ratio:
            raise RoninError(f"the trajectory spans {traj_span:g} time units against the ground truth's "
                             f"{gt_span:.1f} s: its time looks like {unit}", path=name,
                             hint=f"Divide its time by {ratio:g}")
    if is_sparse(traj_time_s, gt_time):
        # Waypoints or 1 Hz GPS: score at the ground truth's own times (interpolating it between
        # waypoints would invent a straight walk); the prediction is interpolated there.
        keep = (gt_time >= traj_time_s[0]) & (gt_time <= traj_time_s[-1])
        if keep.sum() < 2 or np.ptp(gt_time[keep]) < MIN_OVERLAP_S:
            if min(traj_time_s[-1], gt_time[-1]) <= max(traj_time_s[0], gt_time[0]):
                raise _no_overlap(traj_time_s, gt_time, name)
            raise RoninError(f"only {int(keep.sum())} of the ground truth's {gt_time.shape[0]} fixes fall within "
                             f"the trajectory ({traj_time_s[0]:.2f}-{traj_time_s[-1]:.2f} s); a score needs two, "
                             f"at least {MIN_OVERLAP_S:g} s apart", path=name,
                             hint="The walk is too short to score at its fixes")
        t = gt_time[keep]
        notes += _partial_overlap_note(float(np.ptp(t)), traj_span, gt_span)
        gt_xy = gt.pos_m[keep, :2]
        pred_at = np.stack([np.interp(t, traj_time_s, pred_xy_m[:, c]) for c in range(2)], axis=1)
        notes += (f"sparse ground truth: scored at its {t.shape[0]} own times (median "
                  f"{np.median(np.diff(t)):.1f} s apart); RTE over pairs of them at least 60 s apart",)
        aligned, alignment = align_trajectory(t, pred_at, gt_xy, align)
        metrics = position_metrics(t, aligned, gt_xy)
        notes += _alignment_warnings(alignment, aligned, gt_xy, t)
        scored = (traj_time_s >= t[0]) & (traj_time_s <= t[-1])
        return SequenceResult(sequence=name, method=method, metrics=metrics, alignment=alignment, time_s=t,
                              pred_xy_m=aligned, gt_xy_m=gt_xy, notes=notes,
                              track_xy_m=alignment.apply(pred_xy_m[scored]),
                              pred_length_m=path_length(pred_xy_m[scored]),
                              length_ratio=length_ratio(aligned, gt_xy))
    inside = (traj_time_s >= gt_time[0]) & (traj_time_s <= gt_time[-1])
    if inside.sum() < 2 or np.ptp(traj_time_s[inside]) < MIN_OVERLAP_S:
        raise _no_overlap(traj_time_s, gt_time, name)
    t = traj_time_s[inside]
    notes += _partial_overlap_note(float(np.ptp(t)), traj_span, gt_span)
    gt_xy = np.stack([np.interp(t, gt_time, gt.pos_m[:, c]) for c in range(2)], axis=1)
    aligned, alignment = align_trajectory(t, pred_xy_m[inside], gt_xy, align)
    metrics = position_metrics(t, aligned, gt_xy)
    notes += _alignment_warnings(alignment, aligned, gt_xy, t)
    heading = None
    if gt.heading_rad is not None and (heading_rad is not None or device_heading_rad is not None):
        gt_heading = interp_angle(t, gt_time, gt.heading_rad)
        if gt.phone_world_yaw_rad is not None:
            to_gt, how = -gt.phone_world_yaw_rad, "recorded"
        else:
            to_gt, how = np.radians(alignment.rotation_deg), "trajectory"
        heading = heading_metrics(t, gt_heading, None if heading_rad is None else heading_rad[inside],
                                  None if device_heading_rad is None else device_heading_rad[inside],
                                  to_gt, how)
    grid = np.arange(t[0], t[-1] + 1e-9, LENGTH_STEP_S)
    on_grid = [np.stack([np.interp(grid, t, xy[:, c]) for c in range(2)], axis=1) for xy in (aligned, gt_xy)]
    return SequenceResult(sequence=name, method=method, metrics=metrics, alignment=alignment,
                          time_s=t, pred_xy_m=aligned, gt_xy_m=gt_xy, notes=notes, heading=heading,
                          pred_length_m=path_length(aligned), length_ratio=length_ratio(*on_grid))


def floorplan_shares(result: SequenceResult, grid) -> dict:
    """Where on the ``io.floorplan.OccupancyGrid`` the aligned prediction's frames and the ground
    truth's points fall: the fractions in rooms, outside the floor and on wall lines, each
    ``floorplan_pred_*`` / ``floorplan_gt_*``, and ``floorplan_pred_blocked`` (their sum: the
    positions a walker could not be at, as ``predict --floorplan`` counts them). Only meaningful
    where the ground truth is in the plan's metres (the indoor-location traces' waypoints are)."""
    from ronin_cli.io.floorplan import FREE, OUTSIDE, ROOM, WALL

    out = {}
    for who, xy in (("pred", result.aligned_track_m), ("gt", result.gt_xy_m)):
        cells = grid.lookup(np.asarray(xy, dtype=np.float64))
        for name, code in (("room", ROOM), ("outside", OUTSIDE), ("wall", WALL)):
            out[f"floorplan_{who}_{name}"] = float(np.mean(cells == code)) if cells.size else 0.0
        out[f"floorplan_{who}_blocked"] = float(np.mean(cells != FREE)) if cells.size else 0.0
    return out


LENGTH_STEP_S = 1.0   # path lengths for the ratio: positions a second apart (the sway within a step aside)


def length_ratio(pred_xy_m: np.ndarray, gt_xy_m: np.ndarray) -> float | None:
    """Predicted / true path length of two (N, 2) tracks sampled at the same times (a dense ground
    truth every ``LENGTH_STEP_S``, a sparse one at its own times); None where the truth hardly moves."""
    truth = path_length(gt_xy_m)
    if truth < 1.0:
        return None
    return float(path_length(pred_xy_m) / truth)


PARTIAL_OVERLAP = 0.9   # scored span under this fraction of either input's span: say so


def _partial_overlap_note(scored_s: float, traj_span_s: float, gt_span_s: float) -> tuple[str, ...]:
    """A note when the span both cover is much shorter than the trajectory's or the ground truth's
    (a trajectory cut short, a ground truth that starts late): the figures describe that span only."""
    if scored_s >= PARTIAL_OVERLAP * max(traj_span_s, gt_span_s):
        return ()
    return (f"warning: scored on the {scored_s:.1f} s both cover only: the trajectory spans {traj_span_s:.1f} s, "
            f"the ground truth {gt_span_s:.1f} s",)


SPARSE_GT_STEP_S = 0.25   # a ground truth sampled more coarsely than this is scored at its own times


def is_sparse(traj_time_s: np.ndarray, gt_time_s: np.ndarray) -> bool:
    """Waypoints or 1 Hz GPS against a 100 Hz trajectory."""
    if gt_time_s.shape[0] < 2:
        return False
    gt_step = float(np.median(np.diff(gt_time_s)))
    traj_step = float(np.median(np.diff(traj_time_s))) if traj_time_s.shape[0] > 1 else 0.0
    return gt_step > SPARSE_GT_STEP_S and gt_step > 2 * traj_step




def _no_overlap(traj_time_s: np.ndarray, gt_time: np.ndarray, name: str) -> RoninError:
    hint = "Both must use the same clock (the IMU log's time_s)"
    if (traj_time_s[0] >= UNIX_AFTER_S) != (gt_time[0] >= UNIX_AFTER_S):
        names = ("trajectory", "ground truth")
        unix, zero = names if traj_time_s[0] >= UNIX_AFTER_S else names[::-1]
        hint = (f"The {unix} is on UNIX time and the {zero} on a clock from 0, and both must use the IMU "
                "log's clock: for an app's GPS, pass the whole export (folder or zip) as --gt so that its start "
                "time is known (phyphox: meta/time.csv)")
    spans = (f"trajectory ({traj_time_s[0]:.2f}-{traj_time_s[-1]:.2f} s) and ground truth "
             f"({gt_time[0]:.2f}-{gt_time[-1]:.2f} s)")
    overlap = min(traj_time_s[-1], gt_time[-1]) - max(traj_time_s[0], gt_time[0])
    if overlap > 0:   # on one clock, but too short a walk to score
        return RoninError(f"{spans} overlap for {overlap:.2f} s, under the {MIN_OVERLAP_S:g} s a score needs",
                          path=name, hint="A sequence this short cannot be scored")
    return RoninError(f"{spans} do not overlap in time", path=name, hint=hint)


def _alignment_warnings(alignment: Alignment, aligned: np.ndarray, gt_xy: np.ndarray,
                        time_s: np.ndarray) -> tuple[str, ...]:
    """A note when the start segment the alignment was fitted on moved in the ground truth but not
    in the prediction (GPS wandering while the walker stood, or a method that saw no walking): its
    rotation is then noise."""
    if alignment.mode not in ("first5", "first5m"):
        return ()
    end = int(np.searchsorted(time_s, time_s[0] + alignment.segment_s, side="right"))
    end = max(end, 2)
    pred_travel = path_length(aligned[:end])
    gt_travel = path_length(gt_xy[:end])
    if gt_travel >= 3.0 and pred_travel < 0.3 * gt_travel:
        return (f"warning: the {alignment.mode} alignment was fitted on {gt_travel:.1f} m of ground-truth "
                f"travel while the prediction moved {pred_travel:.1f} m (GPS wandering at the start, or a "
                f"method that saw no walking, e.g. PDR counting no steps on a trolley): "
                f"its rotation is unreliable; try --align full",)
    return ()


def sequence_name(path: str) -> str:
    path = os.path.normpath(path)
    base = os.path.basename(path)
    if base in ("data.hdf5",) or base.startswith("imu"):
        return os.path.basename(os.path.dirname(os.path.abspath(path)))
    return base


# The turns must be resolved in the ground truth: a fix at least once a second (1 Hz GPS, a tracker).
# Between waypoints seconds apart the interpolated path turns only at the waypoints, and the turn-rate
# correlation then finds a lag of its own making (on the Indoor Location traces, "removing" it made
# every method's waypoint error larger).
LAG_MAX_GT_STEP_S = 1.0


def measure_gt_lag(traj: Trajectory, gt_t0_s: float, gt: GroundTruth) -> ClockOffset | None:
    """The ground truth's delay against the log, from the turns both see: the log's world-frame
    gyro z against the tracker's yaw rate (its orientation, or its direction of travel). None
    when the log is too short to tell or the ground truth too sparse to show its turns (fixes
    more than ``LAG_MAX_GT_STEP_S`` apart: waypoints)."""
    t = traj.time_s - gt_t0_s
    if t.shape[0] < 4 * traj.rate_hz or gt.time_s.shape[0] < 4:
        return None
    if float(np.median(np.diff(gt.time_s))) > LAG_MAX_GT_STEP_S:
        return None
    rate = traj.rate_hz
    device_rate = traj.yaw_rate_rad_s
    if gt.quat_wxyz is not None:
        gt_rate = yaw_rate_from_quats(slerp_quats_wxyz(t, gt.time_s, gt.quat_wxyz), rate)
        source = "orientation"
    else:
        pos = np.stack([np.interp(t, gt.time_s, gt.pos_m[:, c]) for c in range(2)], axis=1)
        gt_rate, source = yaw_rate_from_travel(pos, rate), "travel direction"
    return estimate_clock_offset(device_rate, gt_rate, rate, source=source)


def evaluate_log_path(path: str, config: PredictConfig, align: str,
                      fmt: str | None = None, max_gap_s: float = 1.0,
                      sync_gt: bool = False) -> tuple[SequenceResult, Trajectory]:
    """Predict a log that carries its own ground truth (RoNIN HDF5, OxIOD folder) and score it.

    The ground truth's clock is checked against the log's (``measure_gt_lag``); a reliable lag of
    ``REPORTED_LAG_S`` or more is stated in the notes and, with ``sync_gt``, removed before scoring.
    """
    log = read_log(path, fmt, max_gap_s=max_gap_s)
    if log.ground_truth is None:
        raise _no_ground_truth(log, path)
    return evaluate_log(log, sequence_name(path), config, align, sync_gt)


def evaluate_log(log: ImuLog, name: str, config: PredictConfig, align: str,
                 sync_gt: bool = False) -> tuple[SequenceResult, Trajectory]:
    """``evaluate_log_path`` on a log already read (``name`` labels the result)."""
    if log.ground_truth is None:
        raise _no_ground_truth(log, name)
    if log.ground_truth.heading_rad is None and config.heading == "auto":
        config = replace(config, heading="off")  # nothing to score a heading against
    traj = predict(log, config)
    gt = log.ground_truth
    notes = traj.notes
    offset = measure_gt_lag(traj, log.t0_s, gt)
    lag = offset.lag_s if offset is not None and offset.reliable else None
    removed = False
    if offset is not None and lag is not None and abs(lag) >= REPORTED_LAG_S:
        if sync_gt:
            gt = replace(gt, time_s=gt.time_s - lag)
            removed = True
            notes += (f"ground truth re-paired: its measured lag of {lag:+.2f} s was removed",)
        else:
            notes += (f"the ground truth appears to lag the IMU by {lag:+.2f} s (turn-rate correlation "
                      f"{offset.correlation:.2f}); --sync-gt removes it",)
    result = evaluate_trajectory(name, traj.time_s, traj.xy_m, log.t0_s, gt, align,
                                 traj.method, notes, traj.heading_rad, traj.device_heading_rad)
    uncertainty = None
    dense = not is_sparse(traj.time_s, log.t0_s + gt.time_s)
    if traj.sigma_v_m_s is not None and traj.sigma_xy_m is not None and traj.window_s and dense:
        uncertainty = uncertainty_metrics(traj.time_s, traj.v_m_s, traj.sigma_v_m_s, traj.xy_m, traj.sigma_xy_m,
                                          log.t0_s + gt.time_s, gt.pos_m[:, :2],
                                          np.radians(result.alignment.rotation_deg), traj.window_s,
                                          traj.corr_v, traj.corr_xy)
    track_sigma = track_corr = None
    if traj.sigma_xy_m is not None:
        t = (result.time_s if result.track_xy_m is None else
             traj.time_s[(traj.time_s >= result.time_s[0]) & (traj.time_s <= result.time_s[-1])])
        track_sigma = interp_vectors(t, traj.time_s, traj.sigma_xy_m)
        if traj.corr_xy is not None:
            track_corr = np.interp(t, traj.time_s, traj.corr_xy)
    return replace(result, gt_lag_s=lag, gt_lag_removed=removed, uncertainty=uncertainty,
                   track_sigma_xy_m=track_sigma, track_corr_xy=track_corr), traj


def _no_ground_truth(log, where: str) -> RoninError:
    problem = log.ground_truth_problem()
    if problem:
        return RoninError(f"its ground truth is unusable: {problem}", path=where)
    return RoninError("holds no ground truth", path=where,
                      hint="Pass the ground truth with --gt, or a log that carries it")


def evaluate_pred_path(pred: str, gt_path: str, config: PredictConfig, align: str, fmt: str | None = None,
                       max_gap_s: float = 1.0, gps_max_accuracy_m: float = 20.0) -> SequenceResult:
    """Score ``pred`` (a trajectory file, or an IMU log that is predicted first) against the ground
    truth in ``gt_path`` (any format ``io.read_ground_truth`` reads)."""
    from ronin_cli.io import read_ground_truth, read_trajectory

    gt_t0, gt = read_ground_truth(gt_path, gps_max_accuracy_m)
    trajectory = read_trajectory(pred)
    if trajectory is not None:
        time_s, xy, note = trajectory
        return evaluate_trajectory(sequence_name(pred), time_s, xy, gt_t0, gt, align, "trajectory", (note,),
                                   gt_path=gt_path)
    traj = predict(read_log(pred, fmt, max_gap_s=max_gap_s), config)
    return evaluate_trajectory(sequence_name(pred), traj.time_s, traj.xy_m, gt_t0, gt, align, traj.method,
                               traj.notes, traj.heading_rad, traj.device_heading_rad, gt_path=gt_path)


def _evaluate_named(args: tuple) -> tuple[str, SequenceResult | None, str | None]:
    """One sequence of ``evaluate_dataset`` (a top-level function: executors pickle it)."""
    root, name, config, align, max_gap_s, sync_gt = args
    try:
        result, _ = evaluate_log_path(os.path.join(root, name), config, align, max_gap_s=max_gap_s, sync_gt=sync_gt)
        return name, result, None
    except RoninError as exc:
        return name, None, str(exc)
    except Exception as exc:  # noqa: BLE001 - one broken sequence must not end a dataset run
        first = str(exc).splitlines()[0][:160] if str(exc) else ""
        return name, None, f"{os.path.join(root, name)}: unexpected {type(exc).__name__}: {first}"


def evaluate_dataset(root: str, names: list[str], config: PredictConfig, align: str,
                     on_progress: Callable[[str], None] | None = None,
                     max_gap_s: float = 1.0, sync_gt: bool = False, executor=None) -> DatasetResult:
    """Evaluate every sequence ``root/name``; a failing sequence is recorded and skipped.
    ``executor`` (``ronin_cli.executors.Executor``): where the sequences run (default: here, one
    after another); results keep the order of ``names`` whatever it is."""
    from ronin_cli.executors import SERIAL, run_all

    if executor is not None and (executor.jobs > 1 or executor.scheduler) and config.threads is None:
        config = replace(config, threads=1)  # side-by-side workers: one onnxruntime thread each
    args = [(root, name, config, align, max_gap_s, sync_gt) for name in names]
    outcomes = run_all(_evaluate_named, args, executor or SERIAL,
                       None if on_progress is None else (lambda _i, out: on_progress(out[0])))
    results = [r for _, r, _ in outcomes if r is not None]
    failures = [(name, error) for name, _, error in outcomes if error is not None]
    return DatasetResult(results=results, failures=failures)


@dataclass
class MethodsResult:
    """Every method's results on the same ground truth: ``by_method`` keeps the methods' order."""
    by_method: dict[str, list[SequenceResult]]
    failures: list[tuple[str, str]]   # (sequence, error message)

    @property
    def results(self) -> list[SequenceResult]:
        return [r for rs in self.by_method.values() for r in rs]

    def to_json(self) -> dict:
        payload = DatasetResult(results=self.results, failures=self.failures).to_json()
        payload["mean_by_method"] = {m: DatasetResult(rs, []).mean() for m, rs in self.by_method.items()}
        return payload


def evaluate_methods(configs: list[PredictConfig], gt_path: str, align: str, *, pred: str | None = None,
                     names: list[str] | None = None, fmt: str | None = None, max_gap_s: float = 1.0,
                     sync_gt: bool = False, gps_max_accuracy_m: float = 20.0, executor=None,
                     on_progress: Callable[[str], None] | None = None) -> MethodsResult:
    """``ronin evaluate`` as a library call: each method of ``configs`` on the dataset folder
    ``gt_path`` (the sequences ``names``), or on one sequence: the trajectory or log ``pred``
    scored against ``gt_path``, or, without ``pred``, the log that carries its own ground truth."""
    by_method: dict[str, list[SequenceResult]] = {}
    failures: list[tuple[str, str]] = []
    for config in configs:
        if names is not None:
            dataset = evaluate_dataset(gt_path, names, config, align, on_progress=on_progress,
                                       max_gap_s=max_gap_s, sync_gt=sync_gt, executor=executor)
            failures += dataset.failures
            found = dataset.results
        elif pred is None:
            found = [evaluate_log_path(gt_path, config, align, fmt, max_gap_s, sync_gt)[0]]
        else:
            found = [evaluate_pred_path(pred, gt_path, config, align, fmt, max_gap_s, gps_max_accuracy_m)]
        for result in found:
            by_method.setdefault(result.method, []).append(result)
    return MethodsResult(by_method, failures)
