"""`ronin stream`."""

from __future__ import annotations

import click

from ronin_cli.cli.options import parse_start


@click.command()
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
@click.option("--release-windows", type=click.IntRange(min=1), default=None, metavar="N",
              help="Windows whose rows are made final together (default: 5 with a direction span, "
                   "which already holds rows for seconds; else 1). 1: a row as soon as it can be.")
@click.option("--fuse", "fuse_files", multiple=True, type=click.Path(exists=True, dir_okay=False), metavar="FILE",
              help="Correct with fixes (repeatable): a CSV time_s,x_m,y_m,sigma_m on the stream's clock or a "
                   "ground truth; a forward filter, positions in their frame (docs/uncertainty.md).")
@click.option("--sigmas/--no-sigmas", default=True,
              help="Write a covariance model's sigma columns (default); --no-sigmas saves a little per row.")
def stream(source, model, orientation, stride, follow, idle_timeout, every_frame, start, direction_span_s,
           release_windows, fuse_files, sigmas):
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
    from ronin_cli.io.fixes import read_all_fixes
    from ronin_cli.stream_io import run_stream

    fixes = read_all_fixes(fuse_files, source) if fuse_files else None
    run_stream(source, model, orientation, stride, follow, idle_timeout, every_frame, parse_start(start),
               direction_span_s=direction_span_s, release_windows=release_windows, fixes=fixes, sigmas=sigmas)

