"""The ``ronin`` command. Commands only parse options, call one library function and print."""

from __future__ import annotations

import functools
import math
import os
import sys

import click

from ronin_cli import __version__
from ronin_cli.choices import ALIGN_MODES, LOG_FORMATS, METHODS, ORIENTATIONS, PLACEMENTS
from ronin_cli.errors import RoninError
from ronin_training.registry import ARCHITECTURES  # a plain table: no torch, no numpy


class RoninGroup(click.Group):
    """Turns the user's mistakes (RoninError) into one-line messages and a non-zero exit."""

    def invoke(self, ctx):
        try:
            return super().invoke(ctx)
        except RoninError as exc:
            raise click.ClickException(str(exc)) from None


@click.group(cls=RoninGroup, context_settings={"help_option_names": ["-h", "--help"]})
@click.version_option(__version__, prog_name="ronin")
def cli() -> None:
    """RoNIN inertial navigation: where a person walked, from their phone's IMU alone.

    \b
      ronin predict phone_log.csv -o traj.csv       trajectory from an IMU log
      ronin evaluate --gt sequence_folder            predict + the paper's metrics
      ronin evaluate --gt DIR --list val.txt         a whole dataset, table and report
      ronin info model.onnx                          what a model says about itself
      ronin info recording.zip                       what the readers make of a log
      ronin benchmark --gt DIR --group val=val.txt -o out/   the paper's Table 2, report.html
      ronin stream log.csv                           positions as the samples arrive
      ronin verify resnet                            a model against its golden vectors
    """


def _parse_start(value: str) -> tuple[float, float]:
    try:
        x, y = (float(v) for v in value.split(","))
    except ValueError:
        raise click.BadParameter(f"expected X,Y in metres, got {value!r}", param_hint="--start") from None
    if not (math.isfinite(x) and math.isfinite(y)):
        raise click.BadParameter(f"expected finite X,Y in metres, got {value!r}", param_hint="--start")
    return x, y


PLOT_EXTENSIONS = (".png", ".pdf", ".svg", ".jpg", ".jpeg")


def _check_plot_output(path: str, inputs: tuple[str, ...]) -> None:
    """--plot / --report: the extension, matplotlib and the folder, before any work."""
    from ronin_cli.io.writers import check_output_path

    if not path.lower().endswith(PLOT_EXTENSIONS):
        raise RoninError(f"unknown plot file type (use {', '.join(PLOT_EXTENSIONS)})", path=path)
    _require_matplotlib()
    check_output_path(path, inputs)


def _require_matplotlib() -> None:
    try:
        import matplotlib  # noqa: F401
    except ImportError:
        raise RoninError("plots need matplotlib", hint="pip install 'ronin-inertial[plot]'") from None


def _check_max_gap(max_gap_s: float) -> None:
    if not math.isfinite(max_gap_s) or max_gap_s <= 0:
        raise click.BadParameter(f"must be a positive number of seconds, got {max_gap_s}", param_hint="--max-gap")


COLUMNS_HELP = ("Read a CSV log of any layout by this column map instead of detecting its format: "
                "per quantity its columns (header names, or #N positions in a file without a header; a "
                "leading - negates an axis) and unit after a colon, quantities separated by ';'. "
                "time=COL[:s|ms|us|ns|datetime]; gyro=X,Y,Z[:rad/s|deg/s] (or gyro_raw=... for an "
                "uncalibrated gyro: its bias is measured where the phone lies still and removed); "
                "acc=X,Y,Z[:m/s2|g] (device axes, gravity included, +9.8 up at rest); optional quat=W,X,Y,Z "
                "and mag=X,Y,Z[:uT|nT|G]. "
                "E.g. 'time=ts:ms; gyro=gx,gy,gz:deg/s; acc=-ax,-ay,-az:g'.")


def _merge_columns(func):
    """``--columns MAP`` travels as the format ``columns=MAP`` (checked here, read by read_log)."""
    @functools.wraps(func)
    def wrapper(*args, columns=None, **kwargs):
        if columns is not None:
            from ronin_cli.io.mapped_csv import PREFIX, ColumnMap

            if kwargs.get("fmt"):
                raise click.BadParameter("give --columns or --format, not both", param_hint="--columns")
            ColumnMap.parse(columns)
            kwargs["fmt"] = PREFIX + columns
        return func(*args, **kwargs)
    return wrapper


def _predict_options(func):
    func = _merge_columns(func)
    options = [
        click.option("--model", "model", default=None, metavar="NAME|PATH",
                     help="A shipped model (resnet, resnet_int8, resnet_light, lstm, tcn, ionet, ridi) or an "
                          ".onnx file. Implies --method model."),
        click.option("--method", "methods", multiple=True, type=click.Choice(METHODS),
                     help="model (a RoNIN network), pdr (step counting, 0.67 m/step) or ndi (naive "
                          "double integration). Default: the shipped ResNet when present, else pdr."),
        click.option("--format", "fmt", type=click.Choice(LOG_FORMATS), default=None,
                     help="Input log format (default: detected from the content)."),
        click.option("--columns", "columns", default=None, metavar="MAP", help=COLUMNS_HELP),
        click.option("--orientation", type=click.Choice(ORIENTATIONS), default="auto", show_default=True,
                     help="Device orientation: the log's own, or estimated by an AHRS from gyro + "
                          "accelerometer (ahrs) and magnetometer (ahrs-mag). auto = the log's own "
                          "while its yaw follows its own gyro (within 0.5 deg/s RMS), else the AHRS "
                          "without magnetometer; the output's notes say which and why."),
        click.option("--stride", type=click.IntRange(min=1, max=100_000), default=None,
                     help="Frames between model windows (default: the model's own)."),
        click.option("--threads", type=click.IntRange(min=1, max=64), default=None,
                     help="onnxruntime threads (default: all cores)."),
        click.option("--max-gap", "max_gap_s", type=float, default=1.0, show_default=True,
                     help="Longest gap between samples (s) that is interpolated; longer is an error."),
        click.option("--heading/--no-heading", "heading_flag", default=None,
                     help="Estimate the body heading (heading_rad, rad, same world frame) with the "
                          "heading network (trained on simulated walks only; within 90 deg of the walking "
                          "direction on 0.80-0.99 of the frames of 6 of OxIOD's 8 hand-held val walks, "
                          "mostly backwards on the other two: models/notes/heading_real_walks.md). "
                          "Default: on where a heading network is shipped; --heading-model implies it."),
        click.option("--heading-model", default=None, metavar="NAME|PATH",
                     help="The body-heading ONNX model (default: the shipped one)."),
        click.option("--direction-span", "direction_span_s", type=click.FloatRange(min=0.0, max=3600.0),
                     default=None, metavar="SECONDS",
                     help="A velocity network's walking direction: the device heading (turns at the "
                          "gyro's rate) plus the network's offset from it averaged over this many "
                          "seconds; 0 = the network's own direction. Default: the model's own "
                          "(ronin.direction_span_s in its metadata, chosen on validation walks: 10 s "
                          "for the shipped ResNets and LSTM, 0 for the TCN and RIDI; 0 where a "
                          "model has none; models/notes/direction_fusion.md)."),
        click.option("--speed-floor", "speed_floor", type=click.FloatRange(min=0.0, max=1.5), default=None,
                     metavar="RATIO",
                     help="Where steps are steady (4 or more in 4 s, 0.3-1.2 s apart), raise a velocity "
                          "network's speed to at least RATIO x the step speed (0.67 m x cadence), its "
                          "direction kept; 0 = off. Default: the model's own (ronin.speed_floor; off "
                          "where it has none; models/notes/speed_floor.md)."),
    ]
    for option in reversed(options):
        func = option(func)
    return func


def _heading_choice(flag: bool | None, heading_model: str | None) -> str:
    from ronin_cli.shipped import HEADING_MODEL, shipped_model_path

    if heading_model:
        return heading_model
    if flag is False:
        return "off"
    if flag is None:  # on where one is shipped (models/notes/heading_real_walks.md: its rule, session 16)
        return "auto"
    if shipped_model_path(HEADING_MODEL) is None:
        raise RoninError("no heading model is shipped", hint="Pass one with --heading-model PATH")
    return "auto"


def _config(model, methods, orientation, stride, threads, start=(0.0, 0.0), heading="auto",
            direction_span_s=None, speed_floor=None):
    from ronin_cli.predict import PredictConfig, default_method

    chosen = list(methods) or (["model"] if model else [default_method()])
    return [PredictConfig(method=m, model=model if m == "model" else None, stride=stride,
                          threads=threads, orientation=orientation, start_xy_m=start, heading=heading,
                          direction_span_s=direction_span_s, speed_floor=speed_floor)
            for m in chosen]


def _executor_options(func):
    options = [
        click.option("--jobs", type=click.IntRange(min=1, max=256), default=1, show_default=True,
                     help="Local worker processes (each runs one sequence at a time, one thread)."),
        click.option("--scheduler", default=None, metavar="ADDRESS",
                     help="Run on a Dask distributed cluster instead: its scheduler's address "
                          "(tcp://host:8786), or local:N for a local cluster of N workers. Workers "
                          "need ronin-inertial installed and the data at the same paths."),
    ]
    for option in reversed(options):
        func = option(func)
    return func


def _executor(jobs: int, scheduler: str | None):
    from ronin_cli.executors import Executor

    if scheduler and jobs > 1:
        raise click.BadParameter("give --jobs or --scheduler, not both", param_hint="--scheduler")
    return Executor(jobs=jobs, scheduler=scheduler)


@cli.command()
@click.argument("logs", nargs=-1, required=True, type=click.Path())
@click.option("-o", "--output", required=True, type=click.Path(),
              help="Trajectory file to write; '-' writes to stdout. With several LOGS: a folder "
                   "(created), one NAME.csv (or .tum) per log.")
@click.option("--output-format", type=click.Choice(["csv", "tum"]), default=None,
              help="csv: time_s,x_m,y_m,vx_m_s,vy_m_s; tum: 't x y z qx qy qz qw' for evo. "
                   "Default: tum for a .tum/.txt output, else csv.")
@click.option("--start", default="0,0", show_default=True, help="First position X,Y in metres.")
@click.option("--plot", "plot_path", type=click.Path(), default=None, help="Also draw the trajectory (PNG).")
@click.option("-q", "--quiet", is_flag=True, help="Print nothing but errors.")
@click.option("--chunked", is_flag=True,
              help="Read a ronin CSV log block by block and write the trajectory as it goes: constant "
                   "memory for logs of any length (a model, no heading; orientation auto is judged on "
                   "the first minute).")
@_executor_options
@_predict_options
def predict(logs, output, output_format, start, plot_path, quiet, chunked, jobs, scheduler, model, methods, fmt,
            orientation, stride, threads, max_gap_s, heading_flag, heading_model, direction_span_s, speed_floor):
    """Predict the trajectory of each IMU log in LOGS.

    A log is a ronin CSV, a RoNIN data.hdf5 (or its folder), an OxIOD imuN.csv (or its folder),
    a phone app's export (Sensor Logger zip, folder, JSON or SQLite; phyphox; GetSensorData;
    SensorLog), or any other CSV read by a --columns map. The trajectory has one row per frame
    at the model's rate (the log's own rate for pdr/ndi).

    \b
    Input units and frames: gyro rad/s, acceleration m/s^2 with gravity, device frame.
    Output: time_s (s, the log's clock), x_m, y_m (m) and vx_m_s, vy_m_s (m/s) in the
    gravity-aligned world frame of the device orientation (z up, yaw arbitrary: only
    relative headings are meaningful), starting at --start.
    \b
    Many logs: ronin predict a.csv b.csv c.csv -o out/ --jobs 2
    """
    if len(methods) > 1:
        raise click.BadParameter("predict takes one --method", param_hint="--method")
    _check_max_gap(max_gap_s)
    executor = _executor(jobs, scheduler)
    config = _config(model, methods, orientation, stride, threads, _parse_start(start),
                     _heading_choice(heading_flag, heading_model), direction_span_s, speed_floor)[0]
    if len(logs) > 1:
        _predict_many(list(logs), output, output_format, plot_path, quiet, config, fmt, max_gap_s, executor)
        return
    log = logs[0]
    if chunked:
        _predict_chunked(log, output, output_format, plot_path, quiet, config, fmt, heading_flag)
        return
    from ronin_cli.io import read_log
    from ronin_cli.io.writers import check_output_path, write_trajectory_csv, write_tum
    from ronin_cli.predict import predict as run_predict

    inputs = tuple(p for p in (log, model, heading_model) if p)
    check_output_path(output, inputs)
    if plot_path:
        _check_plot_output(plot_path, inputs + (output,))
    imu = read_log(log, fmt, max_gap_s=max_gap_s)
    traj = run_predict(imu, config)
    kind = output_format or ("tum" if output.endswith((".tum", ".txt")) else "csv")
    if kind == "tum":
        write_tum(output, traj.time_s, traj.xy_m, traj.heading_rad)
    else:
        write_trajectory_csv(output, traj.time_s, traj.xy_m, traj.v_m_s, traj.heading_rad)
    if plot_path:
        from ronin_cli.report import plot_trajectory

        plot_trajectory(plot_path, traj.xy_m, f"{os.path.basename(log)} ({traj.method})")
    if not quiet:
        from ronin_cli.core.metrics import path_length

        click.echo(f"{log}: {traj.method}, {traj.xy_m.shape[0]} frames at {traj.rate_hz:g} Hz, "
                   f"{traj.time_s[-1] - traj.time_s[0]:.1f} s, {path_length(traj.xy_m):.1f} m travelled "
                   f"-> {output}", err=True)
        for note in traj.notes:
            click.echo(f"  {note}", err=True)


def _predict_chunked(log, output, output_format, plot_path, quiet, config, fmt, heading_flag) -> None:
    from ronin_cli.chunked import predict_csv_chunked
    from ronin_cli.io.writers import check_output_path

    if config.method != "model":
        raise click.BadParameter("--chunked runs a model (it streams windows)", param_hint="--chunked")
    if plot_path or heading_flag or output == "-" or output_format == "tum" or (fmt and fmt != "ronin-csv"):
        raise click.BadParameter("--chunked writes a trajectory CSV file from a ronin CSV log (no --plot, "
                                 "--heading, stdout or TUM)", param_hint="--chunked")
    if config.speed_floor:
        raise click.BadParameter("--chunked does not apply the speed floor (it needs the steps around "
                                 "each frame); leave --speed-floor out", param_hint="--speed-floor")
    check_output_path(output, (log,))
    done = predict_csv_chunked(log, output, config.model, config.orientation, config.stride,
                               config.threads, config.start_xy_m, direction_span_s=config.direction_span_s)
    if not quiet:
        click.echo(f"{log}: {done['rows_in']:,} samples -> {done['rows_out']:,} trajectory rows ({done['model']}, "
                   f"orientation {done['orientation']}, chunked) -> {output}\n"
                   f"  {done['orientation_note']}", err=True)
        for note in done["notes"]:
            click.echo(f"  {note}", err=True)


def _predict_many(logs, out_dir, output_format, plot_path, quiet, config, fmt, max_gap_s, executor) -> None:
    from ronin_cli.batch_predict import predict_many

    if plot_path:
        raise click.BadParameter("--plot draws one log; with several, use `ronin benchmark` or "
                                 "`ronin evaluate --report`", param_hint="--plot")
    if out_dir == "-" or (os.path.exists(out_dir) and not os.path.isdir(out_dir)):
        raise RoninError("with several logs, -o must be a folder", path=out_dir)
    real_out = os.path.realpath(out_dir)
    for log in logs:
        if os.path.realpath(log) == real_out:
            raise RoninError("the output folder is one of the inputs", path=out_dir)
    with click.progressbar(length=len(logs), label="predicting", file=sys.stderr, show_pos=True,
                           hidden=quiet) as bar:
        outcomes = predict_many(logs, out_dir, config, fmt, max_gap_s, output_format or "csv", executor,
                                on_done=lambda _o: bar.update(1))
    failed = [o for o in outcomes if o.error]
    if not quiet:
        for o in outcomes:
            if not o.error:
                click.echo(f"{o.log}: {o.summary} -> {o.output}", err=True)
    for o in failed:
        click.echo(f"FAILED {o.log}: {o.error}", err=True)
    if failed:
        raise click.ClickException(f"{len(failed)} of {len(logs)} log(s) failed (see above)")


def _format_table(results) -> str:
    with_heading = any(r.heading is not None for r in results)
    extra = f" {'hdg MAE':>8} {'dev MAE':>8}" if with_heading else ""
    header = (f"{'sequence':<32} {'method':<14} {'ATE m':>8} {'RTE m':>8} {'APE m':>8} "
              f"{'RTEd m':>8} {'length m':>9} {'pred m':>8} {'dur s':>7}{extra}  alignment")
    lines = [header, "-" * len(header)]
    for r in results:
        m = r.metrics
        cells = ""
        if with_heading:
            h = r.heading
            cells = "".join(f" {v:8.1f}" if v is not None else f" {'-':>8}"
                            for v in ((h.mae_deg, h.baseline_mae_deg) if h else (None, None)))
        pred_len = f"{r.pred_length_m:8.1f}" if r.pred_length_m is not None else f"{'-':>8}"
        lines.append(f"{r.sequence[:32]:<32} {r.method[:14]:<14} {m.ate_m:8.2f} {m.rte_m:8.2f} "
                     f"{m.ate_dist_m:8.2f} {m.rte_dist_m:8.2f} {m.length_m:9.1f} {pred_len} {m.duration_s:7.1f}"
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
                     f"{mean['duration_s']:7.1f}{cells}")
    return "\n".join(lines)


@cli.command()
@click.argument("pred", required=False, type=click.Path())
@click.option("--gt", "gt_path", required=True, type=click.Path(),
              help="Ground truth: a time_s,x_m,y_m CSV, a RoNIN data.hdf5 with pose/, an OxIOD "
                   "sequence; with --list, the dataset folder.")
@click.option("--list", "list_path", type=click.Path(), default=None,
              help="Dataset mode: evaluate every sequence named in this file (one per line) under --gt.")
@click.option("--align", type=click.Choice(ALIGN_MODES), default="first5m", show_default=True,
              help="Rigid 2-D alignment before scoring: first5m = on the first >=5 s and >=5 m of "
                   "travel; first5 = first 5 s (the paper's baselines); full = whole trajectory; "
                   "none = only the start point is matched.")
@click.option("--json", "json_path", type=click.Path(), default=None, help="Write the metrics as JSON.")
@click.option("--report", "report_dir", type=click.Path(), default=None,
              help="Write plots to this folder: per sequence trajectory + error, and the ratio of "
                   "sequences under ATE/RTE thresholds.")
@click.option("--sync-gt", is_flag=True,
              help="Re-pair a ground truth whose clock lags the IMU: the lag is measured from the "
                   "turns both see (yaw-rate cross-correlation) and removed when it is 0.5 s or "
                   "more. Without it such a lag is only reported. Needs a log that carries its "
                   "ground truth (OxIOD folder, RoNIN HDF5).")
@click.option("--gps-max-accuracy", type=click.FloatRange(min=0, min_open=True), default=20.0,
              show_default=True, help="GPS ground truth (Location.csv): drop fixes whose horizontal "
                                      "accuracy is worse than this many metres.")
@click.option("-q", "--quiet", is_flag=True, help="No progress bar.")
@_executor_options
@_predict_options
def evaluate(pred, gt_path, list_path, align, json_path, report_dir, sync_gt, gps_max_accuracy, quiet, jobs,
             scheduler, model, methods, fmt, orientation, stride, threads, max_gap_s, heading_flag, heading_model,
             direction_span_s, speed_floor):
    """Score trajectories against ground truth with the paper's metrics.

    \b
    PRED is a trajectory CSV from `ronin predict`, or an IMU log (then it is predicted first).
    Without PRED, --gt must hold IMU and ground truth (RoNIN HDF5, OxIOD sequence folder).
    ATE: RMS position error (m) over x and y components, the paper's figure; APE: RMS of the
    error distance (= ATE * sqrt 2), what evo_ape reports as its RMSE. RTE / RTEd: the same over
    every 60 s window (end-point error scaled to 60 s for shorter sequences). length / pred: the
    ground truth's and the prediction's path lengths (m). A sparse ground truth (waypoints, GPS)
    is scored at its own times.
    With a ground-truth body heading: hdg MAE is the heading network's mean angle error (deg),
    its heading rotated into the ground-truth world by the yaw the recording states (info.json
    yaw_offset_rad) or else by the trajectory alignment's rotation; dev MAE is the paper's
    baseline, the device heading aligned to the body heading on the first 5 s. The JSON also
    has the MSE of (sin, cos).
    """
    from ronin_cli import evaluate as ev
    from ronin_cli.io.writers import check_output_path

    _check_max_gap(max_gap_s)
    inputs = tuple(p for p in (pred, gt_path, list_path, model, heading_model) if p)
    if json_path:
        check_output_path(json_path, inputs)
    if report_dir:
        if os.path.exists(report_dir) and not os.path.isdir(report_dir):
            raise RoninError("the report folder is an existing file", path=report_dir,
                             hint="Name a folder (it is created)")
        if os.path.realpath(report_dir) in {os.path.realpath(p) for p in inputs}:
            raise RoninError("the report folder is an input", path=report_dir)
        _require_matplotlib()
    configs = _config(model, methods, orientation, stride, threads,
                      heading=_heading_choice(heading_flag, heading_model), direction_span_s=direction_span_s,
                      speed_floor=speed_floor)
    executor = _executor(jobs, scheduler)
    if (jobs > 1 or scheduler) and not list_path:
        raise click.BadParameter("--jobs / --scheduler spread the sequences of --list", param_hint="--jobs")
    by_method: dict[str, list] = {}
    failures: list[tuple[str, str]] = []
    if list_path:
        names = ev.read_list(list_path)
        if not os.path.isdir(gt_path):
            raise RoninError("with --list, --gt must be the dataset folder", path=gt_path)
        total = len(names) * len(configs)
        with click.progressbar(length=total, label="evaluating", file=sys.stderr,
                               show_pos=True, hidden=quiet) as bar:
            for config in configs:
                dataset = ev.evaluate_dataset(gt_path, names, config, align,
                                              on_progress=lambda _name: bar.update(1),
                                              max_gap_s=max_gap_s, sync_gt=sync_gt, executor=executor)
                failures += dataset.failures
                for r in dataset.results:
                    by_method.setdefault(r.method, []).append(r)
    else:
        for config in configs:
            result = _evaluate_one(ev, pred, gt_path, config, align, fmt, max_gap_s, sync_gt, gps_max_accuracy)
            by_method.setdefault(result.method, []).append(result)
    results = [r for rs in by_method.values() for r in rs]
    click.echo(_format_table(results))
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
        click.echo(_format_means(by_method))
    for name, message in failures:
        click.echo(f"FAILED {name}: {message}", err=True)
    if json_path:
        from ronin_cli.io.writers import write_json

        payload = ev.DatasetResult(results=results, failures=failures).to_json()
        payload["mean_by_method"] = {m: ev.DatasetResult(rs, []).mean() for m, rs in by_method.items()}
        write_json(json_path, payload)
    if report_dir:
        _write_report(report_dir, by_method)
    if failures:
        raise click.ClickException(f"{len(failures)} sequence(s) failed (see above)")


def _evaluate_one(ev, pred, gt_path, config, align, fmt, max_gap_s, sync_gt=False, gps_max_accuracy=20.0):
    if pred is None:
        result, _ = ev.evaluate_log_path(gt_path, config, align, fmt, max_gap_s, sync_gt)
        return result
    return ev.evaluate_pred_path(pred, gt_path, config, align, fmt, max_gap_s, gps_max_accuracy)


def _write_report(report_dir: str, by_method: dict) -> None:
    from ronin_cli.report import plot_sequence, plot_threshold_ratio

    os.makedirs(report_dir, exist_ok=True)
    for method, results in by_method.items():
        for r in results:
            plot_sequence(os.path.join(report_dir, f"{r.sequence}_{method}.png"), r)
    plot_threshold_ratio(os.path.join(report_dir, "threshold_ratio.png"), by_method)
    click.echo(f"report written to {report_dir}", err=True)


MODEL_SUFFIXES = (".onnx", ".ort")
APP_FORMATS = ("sensor-logger", "phyphox", "sensorlog", "getsensordata")   # recordings that may carry GPS


@cli.command()
@click.argument("model", metavar="MODEL|LOG", type=click.Path())
@click.option("--format", "fmt", type=click.Choice(LOG_FORMATS), default=None,
              help="A log's format (default: detected from the content).")
@click.option("--columns", default=None, metavar="MAP", help="A log read by a column map (see predict --help).")
@click.option("--max-gap", "max_gap_s", type=float, default=1.0, show_default=True,
              help="A log's longest gap between samples (s) that is interpolated.")
@_merge_columns
def info(model, fmt, max_gap_s):
    """Show what the ONNX model MODEL says about itself (its ronin.* metadata), or what the
    readers make of the IMU log LOG: its format, clock and rate, sensors, which orientation
    --orientation auto would use and why, its ground truth and the reader's notes."""
    from ronin_cli.shipped import available_models

    if not (model.lower().endswith(MODEL_SUFFIXES) or (not os.path.exists(model) and model in available_models())):
        from ronin_cli.io import read_log
        from ronin_cli.log_info import describe_log

        _check_max_gap(max_gap_s)
        log = read_log(model, fmt, max_gap_s=max_gap_s)
        gps = None
        if log.ground_truth is None and log.format in APP_FORMATS:
            from ronin_cli.io import read_ground_truth

            try:
                gps = read_ground_truth(model)[1]
            except RoninError:
                gps = None                      # the recording has no (usable) GPS: said as "none"
        for line in describe_log(log, gps):
            click.echo(line)
        return
    from ronin_cli.inference.model import load_model
    from ronin_cli.shipped import resolve_model

    loaded = load_model(resolve_model(model))
    session = loaded.session
    click.echo(f"model: {loaded.info.path}")
    for key, value in sorted(loaded.info.metadata.items()):
        click.echo(f"  {key}: {value}")
    for i in session.get_inputs():
        click.echo(f"  input  {i.name}: {i.type} {i.shape}")
    for o in session.get_outputs():
        click.echo(f"  output {o.name}: {o.type} {o.shape}")


@cli.command()
@click.option("-o", "--output", "out_dir", required=True, type=click.Path(),
              help="Folder to write into.")
@click.option("--subjects", type=click.IntRange(min=0), default=0, show_default=True,
              help="0: one walk (NAME.csv, NAME_gt.csv, NAME/data.hdf5). N: a RoNIN-layout dataset of N "
                   "people with train/val/test_seen/test_unseen lists, split by subject.")
@click.option("--minutes", type=float, default=2.0, show_default=True,
              help="Length of the walk, or of the whole dataset with --subjects.")
@click.option("--seed", type=int, default=0, show_default=True, help="Random seed.")
@click.option("--rate", "rate_hz", type=float, default=200.0, show_default=True, help="IMU rate (Hz).")
@click.option("--name", default="walk", show_default=True, help="File name stem (single walk).")
@click.option("--placement", "placements", multiple=True,
              type=click.Choice(PLACEMENTS),
              help="Only these phone placements (repeatable; default: all five). The phone is still "
                   "re-gripped every 20-90 s, within the placements given.")
@click.option("--overwrite", is_flag=True, help="Write into a folder that already holds files.")
@click.option("-q", "--quiet", is_flag=True, help="No progress bar.")
def simulate(out_dir, subjects, minutes, seed, rate_hz, name, placements, overwrite, quiet):
    """Write SYNTHETIC pedestrian IMU data with ground truth (RoNIN layout).

    A physical model in numpy: walks, turns, stops, sitting, backward/sideways steps, turns on
    the spot and running; per-subject gait; the phone read in hand, swinging, in a pocket, in a bag
    or on the body, with transitions; gyro/accelerometer with bias, drift, scale error and noise;
    a game rotation vector with yaw drift. Useful to try the tools and to train the heading
    network; it is not real data.
    """
    from ronin_cli.simulate import SimConfig, simulate_dataset, simulate_walk, write_sequence

    if not (math.isfinite(minutes) and 0 < minutes <= 24 * 60):
        raise click.BadParameter(f"must be between 0 and 1440 minutes, got {minutes}", param_hint="--minutes")
    if not (math.isfinite(rate_hz) and 20.0 <= rate_hz <= 2000.0):
        raise click.BadParameter(f"must be 20-2000 Hz, got {rate_hz}", param_hint="--rate")
    if subjects and minutes * 60.0 / subjects <= 30.0:
        raise click.BadParameter(f"{minutes:g} minutes over {subjects} subjects leaves each under 30 s (the "
                                 f"shortest sequence written)", param_hint="--minutes")
    if os.path.exists(out_dir) and not os.path.isdir(out_dir):
        raise RoninError("the output is an existing file, not a folder", path=out_dir)
    if not overwrite and os.path.isdir(out_dir):
        taken = os.listdir(out_dir) if subjects else [n for n in (f"{name}.csv", f"{name}_gt.csv", name)
                                                      if os.path.exists(os.path.join(out_dir, n))]
        if taken:
            raise RoninError(f"the output folder already holds {', '.join(sorted(taken)[:3])}"
                             f"{' ...' if len(taken) > 3 else ''}", path=out_dir,
                             hint="Choose an empty folder, or pass --overwrite")
    allowed = tuple(dict.fromkeys(placements)) or PLACEMENTS
    if subjects == 0:
        sequence = simulate_walk(SimConfig(duration_s=minutes * 60.0, seed=seed, rate_hz=rate_hz,
                                           placements=allowed))
        for path in write_sequence(sequence, out_dir, name):
            click.echo(path)
        return
    os.makedirs(out_dir, exist_ok=True)
    with click.progressbar(length=int(minutes * 60), label="simulating", file=sys.stderr,
                           hidden=quiet, show_pos=True) as bar:
        split = simulate_dataset(out_dir, subjects, minutes, seed, rate_hz, placements=allowed,
                                 on_progress=lambda _n, seconds: bar.update(int(seconds)))
    click.echo(f"{out_dir}: {len(split.train)} train, {len(split.val)} val, {len(split.test_seen)} "
               f"test_seen, {len(split.test_unseen)} test_unseen sequences")


def _train_command(config_path, arch, overrides, resume, init_path) -> str:
    """The `ronin train` command line of these options (recorded in the run's train_command.txt)."""
    import shlex

    words = ["ronin", "train"]
    for flag, value in (("--config", config_path), ("--arch", arch)):
        if value:
            words += [flag, value]
    for item in overrides:
        words += ["--set", item]
    for flag, value in (("--resume", resume), ("--init", init_path)):
        if value:
            words += [flag, value]
    return shlex.join(words)


def _require_torch(what: str) -> None:
    import importlib.util

    if importlib.util.find_spec("torch") is None:
        raise RoninError(f"`ronin {what}` needs PyTorch, which is not installed",
                         hint=f"pip install 'ronin-inertial[{'train' if what == 'train' else 'export'}]'")


@cli.command()
@click.option("--config", "config_path", type=click.Path(exists=True, dir_okay=False), default=None,
              help="A TOML file with [run], [data], [model], [optim] tables (see configs/).")
@click.option("--arch", type=click.Choice(list(ARCHITECTURES)), default=None,
              help="Architecture (overrides the config's model.arch; sets the paper's defaults).")
@click.option("--set", "overrides", multiple=True, metavar="SECTION.KEY=VALUE",
              help="Override one config value, e.g. --set optim.lr=3e-4 --set run.out_dir=runs/x.")
@click.option("--resume", type=click.Path(exists=True, dir_okay=False), default=None,
              help="Continue from a checkpoint (its saved config, with any --set optim.KEY=VALUE "
                   "applied: e.g. a new optim.max_minutes, counted from this start).")
@click.option("--init", "init_path", type=click.Path(exists=True, dir_okay=False), default=None,
              help="Start a new run from the weights of this checkpoint (fine-tuning).")
def train(config_path, arch, overrides, resume, init_path):
    """Train a RoNIN network (PyTorch). Checkpoints, config.toml and log.csv go to run.out_dir.

    Runs unchanged under `torchrun --nproc_per_node N -m ronin_cli.cli train ...`
    (DistributedDataParallel; gloo on CPU, nccl on GPU).
    """
    from ronin_training.config import load_config
    from ronin_training.registry import architecture

    config = load_config(config_path, tuple(overrides), arch)
    if architecture(config.model.arch).trainer == "sklearn":  # RIDI: scikit-learn, no torch
        if resume or init_path:
            raise RoninError("RIDI trains in one pass: --resume / --init do not apply")
        from ronin_training.ridi import train_ridi

        click.echo(train_ridi(config, log=lambda msg: click.echo(msg, err=True)))
        return
    _require_torch("train")
    from ronin_training.train import train as run_train

    if resume and any(not item.startswith("optim.") for item in overrides):
        raise RoninError("a resumed run takes only --set optim.KEY=VALUE (its data and model are "
                         "fixed)", path=resume)
    result = run_train(config, resume=resume, log=lambda msg: click.echo(msg, err=True), init=init_path,
                       resume_overrides=tuple(overrides) if resume else (),
                       command=_train_command(config_path, arch, overrides, resume, init_path))
    click.echo(result.best_checkpoint)


@cli.command()
@click.option("--gt", "gt_root", required=True, type=click.Path(exists=True, file_okay=False),
              help="The dataset folder: one sequence per sub-folder (OxIOD folders, RoNIN HDF5).")
@click.option("--group", "groups", multiple=True, required=True, metavar="NAME=LIST",
              help="A row group of the table, e.g. seen=seen.txt: LIST is a list file (one sequence "
                   "per line) or comma-separated sequence names. Repeat for unseen=..., etc.")
@click.option("--method", "methods", multiple=True, metavar="NAME[=MODEL.onnx]",
              help="ndi, pdr, ridi, ionet, resnet, lstm, tcn, or NAME=path.onnx for any velocity / "
                   "polar model. Repeat. Default: the paper's seven (those shipped).")
@click.option("-o", "--output", "out_dir", required=True, type=click.Path(file_okay=False),
              help="Folder for results.json, table.md, report.html, plots/ and runs/ (per-task rows).")
@click.option("--align", type=click.Choice(ALIGN_MODES), default="first5m", show_default=True,
              help="Rigid 2-D alignment before scoring, the same for every method (see `ronin evaluate`).")
@click.option("--orientation", type=click.Choice(ORIENTATIONS), default="auto", show_default=True,
              help="Device orientation for the methods that use one (not IONet).")
@click.option("--sync-gt", is_flag=True, help="Remove a measured ground-truth clock lag (see `ronin evaluate`).")
@click.option("--resume", is_flag=True, help="Keep the rows of tasks an earlier run of this folder finished.")
@click.option("-q", "--quiet", is_flag=True, help="No progress bar.")
@_executor_options
def benchmark(gt_root, groups, methods, out_dir, align, orientation, sync_gt, resume, quiet, jobs, scheduler):
    """The paper's Table 2 on any dataset: every method on every sequence of each group.

    \b
      ronin benchmark --gt ../shared/oxiod --group val=../shared/oxiod/splits/val.txt -o bench/
      ronin benchmark --gt DIR --group seen=seen.txt --group unseen=unseen.txt --jobs 2 -o out/

    ATE / RTE in metres (component RMS, the paper's definition) per method and group, mean and
    median, best in bold; Table 3 (body heading) when the ground truth has one; the fraction of
    sequences under each threshold; interactive per-sequence plots in report.html (offline).
    A failed sequence is listed and left out of the means (n/N in the table).
    """
    from ronin_cli.benchmark import default_methods, method_spec, parse_group, run_benchmark

    executor = _executor(jobs, scheduler)
    parsed = dict(parse_group(g, gt_root) for g in groups)
    specs = [method_spec(m, orientation) for m in (methods or default_methods())]
    names = [s.name for s in specs]
    if len(set(names)) != len(names):
        raise click.BadParameter(f"a method is named twice ({', '.join(names)})", param_hint="--method")
    bar = click.progressbar(length=1, label="benchmark", file=sys.stderr, show_pos=True, hidden=quiet)

    def start(todo, done):
        bar.length = max(todo, 1)
        if done and not quiet:
            click.echo(f"resuming: {done} task(s) already done", err=True)
        bar.render_progress()

    def finished(row):
        bar.label = f"{row['method']} {row['sequence']}"[:40]
        bar.update(1)

    with bar:
        result = run_benchmark(gt_root, parsed, specs, out_dir, align, executor, resume, sync_gt,
                               on_done=finished, on_start=start)
    with open(os.path.join(out_dir, "table.md"), encoding="utf-8") as handle:
        click.echo(handle.read())
    for row in result.failures():
        click.echo(f"FAILED {row['method']} / {row['sequence']}: {row['error']}", err=True)
    click.echo(f"wrote {os.path.join(out_dir, 'report.html')}, results.json, table.md", err=True)


@cli.command()
@click.argument("source", default="-", type=click.Path(allow_dash=True))
@click.option("--model", default=None, metavar="NAME|PATH", help="A velocity model (default: the shipped ResNet).")
@click.option("--orientation", type=click.Choice(["device", "ahrs", "auto"]), default=None,
              help="device: the qw,qx,qy,qz columns; ahrs: estimated as the samples come; auto: "
                   "predict's rule (the device's own unless its yaw departs from its gyro), judged "
                   "on the first minute, which the output waits for. Default: device when the "
                   "header has them, else ahrs.")
@click.option("--stride", type=click.IntRange(min=1), default=None, help="Frames between windows (the model's).")
@click.option("--follow", is_flag=True, help="Keep reading SOURCE as it grows (a log being written), "
                                             "until Ctrl-C or --idle-timeout.")
@click.option("--idle-timeout", type=click.FloatRange(min=0, min_open=True), default=None,
              help="With --follow: stop after this many seconds without new lines.")
@click.option("--every-frame", is_flag=True, help="One output row per frame, not one per window.")
@click.option("--start", default="0,0", show_default=True, help="First position X,Y in metres.")
@click.option("--direction-span", "direction_span_s", type=click.FloatRange(min=0.0, max=3600.0), default=None,
              metavar="SECONDS", help="As `ronin predict --direction-span` (default: the model's own); a "
                                      "span holds each row back by half of it.")
def stream(source, model, orientation, stride, follow, idle_timeout, every_frame, start, direction_span_s):
    """Trajectory of a live IMU stream: ronin CSV lines in, positions out as they are final.

    \b
    SOURCE: a ronin CSV (header time_s,gyro_x,gyro_y,gyro_z,acc_x,acc_y,acc_z[,qw,qx,qy,qz]),
    '-' for stdin (default). Units: s, rad/s, m/s^2 with gravity, device frame.
    Output (stdout, flushed): time_s,x_m,y_m,vx_m_s,vy_m_s in the world frame of the orientation,
    one row per model window (every --stride frames), or per frame with --every-frame.
    Fed a whole log, the rows are those of `ronin predict --orientation device` on it. With a
    walking-direction span (the shipped ResNet records 10 s) a row comes half the span (5 s)
    after its sample, since the offset is averaged over the seconds around it.
    """
    from ronin_cli.stream_io import run_stream

    run_stream(source, model, orientation, stride, follow, idle_timeout, every_frame, _parse_start(start),
               direction_span_s=direction_span_s)


@cli.command()
@click.argument("model", metavar="MODEL")
@click.option("--vectors", "vectors_path", type=click.Path(dir_okay=False), default=None,
              help="The golden-vectors JSON (default: models/golden/<model>.json beside the model).")
@click.option("--write", "write", is_flag=True, help="Write the vectors of MODEL instead of checking them.")
def verify(model, vectors_path, write):
    """Check MODEL (a shipped name or .onnx) against its golden vectors, stage by stage.

    \b
    Stages: features (resampled, world-frame inputs), windows (as fed to the network),
    outputs, per-frame velocity, positions. The vectors file documents the preprocessing
    contract a port must follow (see ronin_cli/golden.py); `--write` regenerates it.
    """
    from ronin_cli.golden import verify as run_verify
    from ronin_cli.golden import write_golden
    from ronin_cli.shipped import resolve_model

    path = resolve_model(model)
    if write:
        click.echo(f"wrote {write_golden(path, vectors_path)}")
        return
    checks = run_verify(path, vectors_path)
    for c in checks:
        click.echo(f"{c.stage:<14} max |diff| {c.max_abs_diff:.2e}  (tolerance {c.tolerance:.0e})  "
                   f"{'ok' if c.ok else 'MISMATCH'}")
    failed = [c.stage for c in checks if not c.ok]
    if failed:
        raise click.ClickException(f"{path}: does not match its golden vectors at {', '.join(failed)}")
    click.echo(f"{path}: matches its golden vectors")


@cli.command(name="export")
@click.argument("checkpoint", type=click.Path(exists=True, dir_okay=False))
@click.option("-o", "--output", required=True, type=click.Path(), help="The .onnx file to write.")
@click.option("--training-data", default=None, help="Text for ronin.training_data (default: from the config).")
@click.option("--stride", type=click.IntRange(min=1), default=None,
              help="Default inference stride stored in the model (window-mean models such as the "
                   "ResNet and LSTM: window/40; the per-frame TCN: window/4).")
@click.option("--verify-on", "verify_log", type=click.Path(exists=True), default=None,
              help="Also compare ONNX and PyTorch on windows of this real IMU log.")
@click.option("--int8", "int8", is_flag=True,
              help="Write the int8 model (static QDQ: uint8 activations, int8 per-channel weights, "
                   "first and last layers fp32) to --output; needs --calibrate-on/--calibrate-list.")
@click.option("--calibrate-on", "calibrate_root", type=click.Path(exists=True, file_okay=False), default=None,
              help="Dataset folder of the calibration sequences (training data, never test data).")
@click.option("--calibrate-list", "calibrate_list", type=click.Path(exists=True, dir_okay=False), default=None,
              help="List file naming the calibration sequences under --calibrate-on.")
@click.option("--calibration-windows", type=click.IntRange(min=16), default=2000, show_default=True,
              help="Windows drawn (evenly over the sequences) for calibration.")
@click.option("--calibration-method", type=click.Choice(["minmax", "percentile", "entropy"]),
              default="percentile", show_default=True, help="How activation ranges are chosen.")
@click.option("--mobile", is_flag=True,
              help="Also write OUTPUT.ort (onnxruntime-mobile format) and OUTPUT.required_operators.config.")
@click.option("--direction-span", "direction_span_s", type=click.FloatRange(min=0.0, max=3600.0), default=None,
              metavar="SECONDS", help="Record the walking-direction fusion the model should run with "
                                      "(ronin.direction_span_s; `ronin predict --direction-span`). "
                                      "Default: none recorded (the network's own direction).")
@click.option("--mirror-average", is_flag=True,
              help="Export a velocity network as the mean of itself and its mirror image (the world "
                   "reflected y -> -y, as optim.mirror trains): less of its own noise, two network "
                   "runs per window.")
def export_command(checkpoint, output, training_data, stride, verify_log, int8, calibrate_root, calibrate_list,
                   calibration_windows, calibration_method, mobile, direction_span_s, mirror_average):
    """Export a training CHECKPOINT to a self-describing ONNX model (opset 17).

    A .pt checkpoint of `ronin train` (PyTorch), or a RIDI ridi.npz (scikit-learn, exported
    with onnx alone; checked against its numpy reference to 1e-3 m/s).

    Verifies onnxruntime against PyTorch (random inputs at two batch sizes, two lengths for
    sequence models, and real windows with --verify-on); refuses to write a model that differs
    by more than 1e-4. With --int8 the fp32 model is exported and checked first, then quantised.
    """
    import tempfile

    if int8 and not (calibrate_root and calibrate_list):
        raise click.BadParameter("--int8 needs --calibrate-on DATA and --calibrate-list LIST", param_hint="--int8")
    target = output
    staging = None
    if int8:  # the fp32 model first, in a temporary file beside the output
        staging = tempfile.mkdtemp(dir=os.path.dirname(os.path.abspath(output)) or ".")
        target = os.path.join(staging, "fp32.onnx")
    try:
        if checkpoint.endswith(".npz"):  # a RIDI model (scikit-learn): onnx only, no torch
            if mirror_average:
                raise click.BadParameter("is for the PyTorch velocity networks, not RIDI",
                                         param_hint="--mirror-average")
            from ronin_export.ridi_onnx import export_ridi

            windows = _device_heading_windows(verify_log) if verify_log else None
            report = export_ridi(checkpoint, target, training_data, stride, windows)
        else:
            _require_torch("export")
            from ronin_export.onnx_export import export_checkpoint

            real = None
            if verify_log:
                from ronin_cli.core.features import model_inputs
                from ronin_cli.io import read_log

                real = model_inputs(read_log(verify_log), 100.0).features
            report = export_checkpoint(checkpoint, target, training_data, stride, real, mirror_average)
        for line in report.checks:
            click.echo(f"  {line}", err=True)
        click.echo(f"{target if not int8 else 'fp32'}: {report.architecture}, {report.parameters:,} parameters, "
                   f"max |onnx - reference| {report.max_abs_diff:.2e}", err=int8)
        if int8:
            from ronin_cli.evaluate import read_list
            from ronin_export.quantize import calibration_windows as windows_of
            from ronin_export.quantize import quantize_int8

            names = read_list(calibrate_list)
            data = windows_of(target, calibrate_root, names, calibration_windows)
            quant = quantize_int8(target, output, data, calibration_method,
                                  source=f"{os.path.basename(calibrate_list)} ({len(names)} sequences)")
            click.echo(f"{output}: {quant.size_bytes / 1e6:.2f} MB; {quant.description}")
    finally:
        if staging:
            import shutil

            shutil.rmtree(staging, ignore_errors=True)
    if direction_span_s is not None:
        from ronin_export.direction_span import set_direction_span

        set_direction_span(output, direction_span_s)
        click.echo(f"{output}: ronin.direction_span_s = {direction_span_s:g}", err=True)
    if mobile:
        from ronin_export.quantize import convert_to_ort

        click.echo(f"{convert_to_ort(output)}: onnxruntime-mobile (ORT format)")


def _device_heading_windows(log_path: str, window: int = 200, count: int = 16):
    """``count`` windows of a real log in the device-heading frame, at 100 Hz (export checks)."""
    import numpy as np

    from ronin_cli.core.features import model_inputs
    from ronin_cli.core.frame import model_windows
    from ronin_cli.io import read_log

    inputs = model_inputs(read_log(log_path), 100.0)
    n = inputs.features.shape[0]
    if n < window:
        return None
    starts = np.linspace(0, n - window, count).astype(np.int64)
    return model_windows(inputs.features, starts, window, "device_heading", inputs.quat_wxyz)


def main() -> None:
    from ronin_cli.entry import main as entry

    entry()


if __name__ == "__main__":
    main()
