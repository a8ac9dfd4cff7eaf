"""`ronin predict`."""

from __future__ import annotations

import math
import os
import sys

import click

from ronin_cli.cli.options import (
    check_max_gap,
    check_plot_output,
    executor_options,
    heading_choice,
    make_executor,
    parse_start,
    predict_configs,
    predict_options,
)
from ronin_cli.errors import RoninError


@click.command()
@click.argument("logs", nargs=-1, required=True, type=click.Path())
@click.option("-o", "--output", required=True, type=click.Path(),
              help="Trajectory file ('-': stdout); with several LOGS a folder, one file per log.")
@click.option("--output-format", type=click.Choice(["csv", "tum", "geojson", "gpx"]), default=None,
              help="csv, tum (for evo), geojson or gpx (a map: the log's GPS or --origin); "
                   "default: the suffix.")
@click.option("--origin", default=None, metavar="LAT,LON[,HEADING_DEG]",
              help="Map outputs: the start on the Earth (deg), and the compass bearing of the first 5 m.")
@click.option("--start", default=None, help="First position X,Y in metres (default 0,0).")
@click.option("--plot", "plot_path", type=click.Path(), default=None, help="Also draw the trajectory (PNG).")
@click.option("-q", "--quiet", is_flag=True, help="Print nothing but errors.")
@click.option("--fuse", "fuse_sources", multiple=True, metavar="gps|FILE",
              help="Correct with fixes (repeatable): gps, a CSV time_s,x_m,y_m,sigma_m, a ground truth.")
@click.option("--floorplan", "floorplan", type=click.Path(), default=None, metavar="PLAN",
              help="Keep the walk out of a GeoJSON plan's walls from --start (docs/floorplans.md).")
@click.option("--bearing", type=float, default=None, metavar="DEG",
              help="--floorplan: the first 3 m's bearing, deg clockwise from +y.")
@click.option("--chunked", is_flag=True,
              help="Flat memory for a ronin CSV of any length.")
@executor_options
@predict_options
def predict(logs, output, output_format, origin, start, plot_path, quiet, fuse_sources, floorplan, bearing, chunked,
            jobs, scheduler, model,
            methods, fmt, orientation, stride, threads, max_gap_s, heading_flag, heading_model, direction_span_s,
            speed_floor):
    """Predict the trajectory of each IMU log in LOGS (a phone app's export, a ronin CSV, a
    RoNIN HDF5, an OxIOD sequence, or any CSV by --columns; docs/formats.md).

    \b
    Input: gyro rad/s, acceleration m/s^2 with gravity, device frame.
    Output: time_s (s, the log's clock), x_m, y_m (m), vx_m_s, vy_m_s (m/s) in the
    gravity-aligned world frame of the phone's orientation (yaw arbitrary), from --start.
    """
    if len(methods) > 1:
        raise click.BadParameter("predict takes one --method", param_hint="--method")
    check_max_gap(max_gap_s)
    executor = make_executor(jobs, scheduler)
    if floorplan and start is None:
        raise click.BadParameter("where the walk starts on the plan: give --start X,Y in the plan's metres",
                                 param_hint="--start")
    config = predict_configs(model, methods, orientation, stride, threads, parse_start(start or "0,0"),
                     heading_choice(heading_flag, heading_model), direction_span_s, speed_floor)[0]
    map_output = (output_format or output_kind(output)) in ("geojson", "gpx")
    if (len(logs) > 1 or chunked) and map_output:
        raise click.BadParameter("map outputs (GeoJSON, GPX) are written for one log, without --chunked",
                                 param_hint="-o")
    if origin and not map_output:
        raise click.BadParameter("anchors a map output: name a .geojson or .gpx file", param_hint="--origin")
    if len(logs) > 1:
        _predict_many(list(logs), output, output_format, plot_path, quiet, config, fmt, max_gap_s, executor)
        return
    log = logs[0]
    if fuse_sources and (chunked or len(logs) > 1):
        raise click.BadParameter("--fuse corrects one whole log (not --chunked)", param_hint="--fuse")
    if fuse_sources and map_output and (set(fuse_sources) != {"gps"} or origin):
        raise click.BadParameter("a fused map output takes its place on the Earth from --fuse gps alone",
                                 param_hint="--fuse")
    if bearing is not None and not math.isfinite(bearing):
        raise click.BadParameter(f"expected a finite bearing in degrees, got {bearing}", param_hint="--bearing")
    if bearing is not None and not floorplan:
        raise click.BadParameter("the start's direction on a floor plan: give --floorplan too", param_hint="--bearing")
    if floorplan and (chunked or fuse_sources or map_output):
        raise click.BadParameter("a floor plan constrains one whole log in the plan's metres (not with "
                                 "--chunked, --fuse or a map output)", param_hint="--floorplan")
    if floorplan and not os.path.isfile(floorplan):
        raise click.BadParameter(f"no such file: {floorplan}", param_hint="--floorplan")
    if chunked:
        _predict_chunked(log, output, output_format, plot_path, quiet, config, fmt)
        return
    from ronin_cli.io import read_log
    from ronin_cli.io.writers import check_output_path, write_trajectory_csv, write_tum
    from ronin_cli.predict import predict as run_predict

    inputs = tuple(p for p in (log, model, heading_model) if p)
    if not output_format:
        output_kind(output)   # an unknown suffix is refused before any work
    check_output_path(output, inputs)
    if plot_path:
        check_plot_output(plot_path, inputs + (output,))
    if map_output:
        from ronin_cli.io import detect_format
        from ronin_cli.io.geo import check_anchor

        check_anchor(log, fmt or detect_format(log), origin)
    show = _progress_line(quiet)
    show(f"reading {log}")
    imu = read_log(log, fmt, max_gap_s=max_gap_s)
    if not quiet and imu.format == "ronin-csv" and config.method == "model" and \
            imu.time_s[-1] - imu.time_s[0] > LONG_LOG_S:
        click.echo(f"note: a {(imu.time_s[-1] - imu.time_s[0]) / 60:.0f}-minute log is held whole here (memory grows "
                   "with it); --chunked reads it block by block in flat memory", err=True)
    traj = run_predict(imu, config, on_stage=show)
    fused_origin = None
    if fuse_sources:
        from ronin_cli.fused_trajectory import fuse_trajectory

        show("fusing the fixes")
        traj, fused_origin = fuse_trajectory(traj, fuse_sources, log)
    grid = None
    if floorplan:
        from ronin_cli.floorplan_trajectory import constrain_trajectory

        show("keeping the walk on the floor plan")
        traj, grid = constrain_trajectory(traj, floorplan, config.start_xy_m, bearing)
    show("")
    kind = output_format or output_kind(output)
    if kind == "tum":
        write_tum(output, traj.time_s, traj.xy_m, traj.heading_rad)
    elif kind in ("geojson", "gpx"):
        _write_map(output, kind, log, imu, traj, origin, quiet, fused_origin)
    else:
        write_trajectory_csv(output, traj.time_s, traj.xy_m, traj.v_m_s, traj.heading_rad,
                             sigma_v_m_s=traj.sigma_v_m_s, sigma_xy_m=traj.sigma_xy_m,
                             corr_v=traj.corr_v, corr_xy=traj.corr_xy)
    if plot_path:
        from ronin_cli.report import plot_trajectory

        plot_trajectory(plot_path, traj.xy_m, f"{os.path.basename(log)} ({traj.method})", floor_grid=grid,
                        time_s=traj.time_s, sigma_xy_m=traj.sigma_xy_m, corr_xy=traj.corr_xy)
    if not quiet:
        from ronin_cli.core.metrics import path_length

        click.echo(f"{log}: {traj.method}, {traj.xy_m.shape[0]} frames at {traj.rate_hz:g} Hz, "
                   f"{traj.time_s[-1] - traj.time_s[0]:.1f} s, {path_length(traj.xy_m):.1f} m travelled "
                   f"-> {output}", err=True)
        for note in traj.notes:
            click.echo(f"  {note}", err=True)


def _progress_line(quiet: bool):
    """A one-line progress display on stderr when it is a terminal (nothing in pipes and logs)."""
    if quiet or not sys.stderr.isatty():
        return lambda _text: None

    def show(text: str) -> None:
        sys.stderr.write("\r\x1b[K" + (f"ronin: {text}..." if text else ""))
        sys.stderr.flush()

    return show


def _write_map(output, kind, log, imu, traj, origin, quiet, fused_origin=None) -> None:
    import numpy as np

    from ronin_cli.io.geo import Anchor, anchor_for, geo_track, write_geojson, write_gpx

    if fused_origin is not None:   # fused with GPS: the positions are already east-north metres
        anchor = Anchor(fused_origin[0], fused_origin[1], np.eye(2), np.zeros(2), "fused with the recording's GPS")
    else:
        anchor = anchor_for(log, imu.format, traj.time_s, traj.xy_m, imu.t0_s, origin)
    times, latlon = geo_track(traj.time_s, traj.xy_m, anchor)
    if kind == "geojson":
        sigma = corr = None
        if traj.sigma_xy_m is not None:   # the positions' standard deviations, east and north, m
            sigma = np.stack([np.interp(times, traj.time_s, traj.sigma_xy_m[:, c]) for c in range(2)], axis=1)
            if traj.corr_xy is not None:    # the whole covariance, turned into east-north as the anchor turns
                from ronin_cli.core.uncertainty import covariances, sigmas_and_correlation

                cov = covariances(sigma, np.interp(times, traj.time_s, traj.corr_xy))
                sigma, corr = sigmas_and_correlation(anchor.rotation @ cov @ anchor.rotation.T)
            elif fused_origin is None:      # turned into east-north by the anchor: keep the larger
                sigma = np.repeat(sigma.max(axis=1, keepdims=True), 2, axis=1)
        write_geojson(output, times, latlon, {"source": os.path.basename(log), "method": traj.method,
                                              "anchor": anchor.how}, sigma_en_m=sigma, corr_en=corr)
    else:
        write_gpx(output, times, latlon, f"{os.path.basename(log)} ({traj.method})")
    if not quiet:
        click.echo(f"  map: {anchor.how}", err=True)


# a whole-log predict of a ronin CSV longer than this suggests --chunked (160 min: ~870 MB against ~350)
LONG_LOG_S = 3600.0


def _predict_chunked(log, output, output_format, plot_path, quiet, config, fmt) -> None:
    from ronin_cli.chunked import predict_csv_chunked
    from ronin_cli.io.writers import check_output_path

    if config.method != "model":
        raise click.BadParameter("--chunked runs a model (it streams windows)", param_hint="--chunked")
    if plot_path or output == "-" or output_format == "tum" or (fmt and fmt != "ronin-csv"):
        raise click.BadParameter("--chunked writes a trajectory CSV file from a ronin CSV log (no --plot, "
                                 "stdout or TUM)", param_hint="--chunked")
    if config.speed_floor:
        raise click.BadParameter("--chunked does not apply the speed floor (it needs the steps around "
                                 "each frame); leave --speed-floor out", param_hint="--speed-floor")
    check_output_path(output, (log,))
    from ronin_cli.predict import heading_model_path

    done = predict_csv_chunked(log, output, config.model, config.orientation, config.stride,
                               config.threads, config.start_xy_m, direction_span_s=config.direction_span_s,
                               heading_model=heading_model_path(config.heading))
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



OUTPUT_SUFFIXES = {".csv": "csv", ".tum": "tum", ".txt": "tum", ".geojson": "geojson", ".gpx": "gpx"}


def output_kind(path: str) -> str:
    """``csv`` or ``tum`` from the output's suffix (no suffix, or stdout: csv); another suffix is refused."""
    suffix = os.path.splitext(path)[1].lower()
    if path == "-" or not suffix:
        return "csv"
    if suffix not in OUTPUT_SUFFIXES:
        known = ", ".join(f"{s} ({k})" for s, k in OUTPUT_SUFFIXES.items())
        raise RoninError(f"unknown output type {suffix!r}", path=path,
                         hint=f"Write one of {known}, or name the format with --output-format")
    return OUTPUT_SUFFIXES[suffix]
