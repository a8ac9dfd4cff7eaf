"""`ronin evaluate`."""

from __future__ import annotations

import os
import sys
from dataclasses import replace

import click
import numpy as np

from ronin_cli.choices import ALIGN_MODES
from ronin_cli.cli.options import (
    check_max_gap,
    executor_options,
    heading_choice,
    make_executor,
    predict_configs,
    predict_options,
    require_matplotlib,
)
from ronin_cli.errors import RoninError


def _format_table(results) -> str:
    with_heading = any(r.heading is not None for r in results)
    extra = f" {'hdg MAE':>8} {'dev MAE':>8}" if with_heading else ""
    header = (f"{'sequence':<32} {'method':<14} {'ATE m':>8} {'RTE m':>8} {'APE m':>8} "
              f"{'RTEd m':>8} {'length m':>9} {'pred m':>8} {'ratio':>6} {'dur s':>7}{extra}  alignment")
    lines = [header, "-" * len(header)]
    for r in results:
        m = r.metrics
        cells = ""
        if with_heading:
            h = r.heading
            cells = "".join(f" {v:8.1f}" if v is not None else f" {'-':>8}"
                            for v in ((h.mae_deg, h.baseline_mae_deg) if h else (None, None)))
        pred_len = f"{r.pred_length_m:8.1f}" if r.pred_length_m is not None else f"{'-':>8}"
        ratio = f"{r.length_ratio:6.2f}" if r.length_ratio is not None else f"{'-':>6}"
        lines.append(f"{r.sequence[:32]:<32} {r.method[:14]:<14} {m.ate_m:8.2f} {m.rte_m:8.2f} "
                     f"{m.ate_dist_m:8.2f} {m.rte_dist_m:8.2f} {m.length_m:9.1f} {pred_len} {ratio} {m.duration_s:7.1f}"
                     f"{cells}  {r.alignment.describe()}")
    return "\n".join(lines)


def _format_means(by_method: dict) -> str:
    from ronin_cli.evaluate import DatasetResult

    lines = []
    for method, results in by_method.items():
        if not results:
            continue
        mean = DatasetResult(results, []).mean()
        cells = ""
        if any(r.heading is not None for r in results):
            cells = "".join(f" {mean[k]:8.1f}" if k in mean else f" {'-':>8}"
                            for k in ("heading_mae_deg", "baseline_heading_mae_deg"))
        lines.append(f"{'mean (' + str(len(results)) + ' seq)':<32} {method[:14]:<14} "
                     f"{mean['ate_m']:8.2f} {mean['rte_m']:8.2f} {mean['ate_dist_m']:8.2f} "
                     f"{mean['rte_dist_m']:8.2f} {mean['length_m']:9.1f} "
                     f"{mean['pred_length_m'] if 'pred_length_m' in mean else float('nan'):8.1f} "
                     f"{mean.get('length_ratio_median', float('nan')):6.2f} "
                     f"{mean['duration_s']:7.1f}{cells}")
    return "\n".join(lines)


def _format_floorplan(by_method: dict) -> str:
    """The floor-plan table: per sequence and method, the shares (%) of the aligned walk's frames
    in rooms, outside the floor, on walls and in any of them, and of the truth's points in any."""
    cols = (("rooms %", "floorplan_pred_room"), ("outside %", "floorplan_pred_outside"),
            ("walls %", "floorplan_pred_wall"), ("blocked %", "floorplan_pred_blocked"),
            ("truth %", "floorplan_gt_blocked"))
    header = f"{'floor plan: sequence':<32} {'method':<14}" + "".join(f" {c:>9}" for c, _ in cols)
    lines = [header, "-" * len(header)]
    for method, results in by_method.items():
        rows = [(r.sequence, r.floorplan) for r in results]
        if len(results) > 1:
            rows.append((f"mean ({len(results)} seq)", {k: float(np.mean([r.floorplan[k] for r in results]))
                                                        for _, k in cols}))
        for name, shares in rows:
            lines.append(f"{name[:32]:<32} {method[:14]:<14}" + "".join(f" {100 * shares[k]:9.1f}" for _, k in cols))
    lines.append("blocked: in a room, outside the floor or on a wall; truth: the ground truth's own points there "
                 "(near 0 when the plan and the truth share a frame)")
    return "\n".join(lines)


@click.command()
@click.argument("pred", required=False, type=click.Path())
@click.option("--gt", "gt_path", required=True, type=click.Path(),
              help="Ground truth (CSV, HDF5, OxIOD, TUM, GPS...; docs/formats.md); with --list, the dataset folder.")
@click.option("--list", "list_path", type=click.Path(), default=None,
              help="Evaluate every sequence this file names (one per line) under --gt.")
@click.option("--align", type=click.Choice(ALIGN_MODES), default="first5m", show_default=True,
              help="Alignment before scoring: first 5 s and 5 m, first 5 s, whole walk, start point only.")
@click.option("--json", "json_path", type=click.Path(), default=None, help="Write the metrics as JSON.")
@click.option("--report", "report_dir", type=click.Path(), default=None,
              help="Write plots to this folder (per sequence, and the threshold ratios).")
@click.option("--floorplan", "floorplan", type=click.Path(), default=None, metavar="PLAN",
              help="GeoJSON plan in the truth's metres: the aligned walk's share in rooms, on walls.")
@click.option("--sync-gt", is_flag=True,
              help="Remove a ground-truth lag of 0.5 s or more, seen in the turns (not waypoints).")
@click.option("--gps-max-accuracy", type=click.FloatRange(min=0, min_open=True), default=20.0,
              show_default=True, help="Drop GPS fixes less accurate than this (m).")
@click.option("-q", "--quiet", is_flag=True, help="No progress bar.")
@executor_options
@predict_options
def evaluate(pred, gt_path, list_path, align, json_path, report_dir, floorplan, sync_gt, gps_max_accuracy, quiet, jobs,
             scheduler, model, methods, fmt, orientation, stride, threads, max_gap_s, heading_flag, heading_model,
             direction_span_s, speed_floor):
    """Score trajectories against ground truth with the paper's metrics (docs/metrics.md).

    \b
    PRED: a trajectory from `ronin predict`, or an IMU log (predicted first). Without PRED,
    --gt holds both (RoNIN HDF5, OxIOD folder). ATE / RTE (m): the paper's component RMS
    over the whole walk / every 60 s; APE / RTEd: the same as distances (evo's RMSE).
    """
    from ronin_cli import evaluate as ev
    from ronin_cli.io.writers import check_output_path

    check_max_gap(max_gap_s)
    inputs = tuple(p for p in (pred, gt_path, list_path, model, heading_model) if p)
    if json_path:
        check_output_path(json_path, inputs)
    if report_dir:
        if os.path.exists(report_dir) and not os.path.isdir(report_dir):
            raise RoninError("the report folder is an existing file", path=report_dir,
                             hint="Name a folder (it is created)")
        if os.path.realpath(report_dir) in {os.path.realpath(p) for p in inputs}:
            raise RoninError("the report folder is an input", path=report_dir)
        require_matplotlib()
    grid = None
    if floorplan:
        from ronin_cli.io.floorplan import rasterise, read_floorplan

        if not os.path.isfile(floorplan):
            raise RoninError("no such floor plan", path=floorplan)
        grid = rasterise(read_floorplan(floorplan))
    configs = predict_configs(model, methods, orientation, stride, threads,
                      heading=heading_choice(heading_flag, heading_model), direction_span_s=direction_span_s,
                      speed_floor=speed_floor)
    executor = make_executor(jobs, scheduler)
    if (jobs > 1 or scheduler) and not list_path:
        raise click.BadParameter("--jobs / --scheduler spread the sequences of --list", param_hint="--jobs")
    if pred is None and not list_path:
        _require_imu(gt_path)
    names = None
    if list_path:
        from ronin_cli.io.sequence_list import read_list

        names = read_list(list_path)
        if not os.path.isdir(gt_path):
            raise RoninError("with --list, --gt must be the dataset folder", path=gt_path)
    total = len(names or ()) * len(configs)
    with click.progressbar(length=max(total, 1), label="evaluating", file=sys.stderr, show_pos=True,
                           hidden=quiet or not names) as bar:
        done = ev.evaluate_methods(configs, gt_path, align, pred=pred, names=names, fmt=fmt, max_gap_s=max_gap_s,
                                   sync_gt=sync_gt, gps_max_accuracy_m=gps_max_accuracy, executor=executor,
                                   on_progress=lambda _name: bar.update(1))
    if grid is not None:
        done.by_method = {m: [replace(r, floorplan=ev.floorplan_shares(r, grid)) for r in rs]
                          for m, rs in done.by_method.items()}
    by_method, failures = done.by_method, done.failures
    results = [r for rs in by_method.values() for r in rs]
    to_stderr = json_path == "-"   # stdout carries the JSON alone
    click.echo(_format_table(results), err=to_stderr)
    lagging = {(r.sequence, r.gt_lag_s, r.gt_lag_removed) for r in results
               if r.gt_lag_s is not None and abs(r.gt_lag_s) >= ev.REPORTED_LAG_S}
    shown = ("warning", "GPS", "sparse ground truth", "ground truth:")
    for r in results:
        for note in r.notes:
            if note.startswith(shown):
                click.echo(f"note {r.sequence}: {note}", err=True)
    for name, lag, removed in sorted(lagging):
        click.echo(f"note {name}: the ground truth lags the IMU by {lag:+.2f} s"
                   + (" (removed)" if removed else " (not removed; --sync-gt re-pairs it)"), err=True)
    if len(results) > 1:
        click.echo(_format_means(by_method), err=to_stderr)
    if grid is not None:
        click.echo(_format_floorplan(by_method), err=to_stderr)
    for name, message in failures:
        click.echo(f"FAILED {name}: {message}", err=True)
    if json_path:
        from ronin_cli.io.writers import write_json

        write_json(json_path, done.to_json())
    if report_dir:
        _write_report(report_dir, by_method, grid)
    if failures:
        raise click.ClickException(f"{len(failures)} sequence(s) failed (see above)")


def _write_report(report_dir: str, by_method: dict, grid=None) -> None:
    from ronin_cli.report import plot_sequence, plot_threshold_ratio

    os.makedirs(report_dir, exist_ok=True)
    for method, results in by_method.items():
        for r in results:
            plot_sequence(os.path.join(report_dir, f"{r.sequence}_{method}.png"), r, grid)
    plot_threshold_ratio(os.path.join(report_dir, "threshold_ratio.png"), by_method)
    click.echo(f"report written to {report_dir}", err=True)



def _require_imu(gt_path: str) -> None:
    """Without PRED, --gt must hold the IMU log too: a ground truth alone is said so plainly."""
    from ronin_cli.io import detect_format, read_ground_truth

    if not os.path.isfile(gt_path):
        return
    try:
        detect_format(gt_path)
    except RoninError:
        try:
            read_ground_truth(gt_path)
        except RoninError:
            raise RoninError("is neither an IMU log nor a ground truth", path=gt_path) from None
        raise RoninError("holds a ground truth but no IMU samples to predict from", path=gt_path,
                         hint="Pass the trajectory or the IMU log to score as PRED: ronin evaluate PRED --gt "
                              f"{gt_path}") from None
