"""Options and checks that several commands share."""

from __future__ import annotations

import functools
import math

import click

from ronin_cli.choices import LOG_FORMATS, METHODS, ORIENTATIONS
from ronin_cli.errors import RoninError


def parse_start(value: str) -> tuple[float, float]:
    try:
        x, y = (float(v) for v in value.split(","))
    except ValueError:
        raise click.BadParameter(f"expected X,Y in metres, got {value!r}", param_hint="--start") from None
    if not (math.isfinite(x) and math.isfinite(y)):
        raise click.BadParameter(f"expected finite X,Y in metres, got {value!r}", param_hint="--start")
    return x, y


PLOT_EXTENSIONS = (".png", ".pdf", ".svg", ".jpg", ".jpeg")


def check_plot_output(path: str, inputs: tuple[str, ...]) -> None:
    """--plot / --report: the extension, matplotlib and the folder, before any work."""
    from ronin_cli.io.writers import check_output_path

    if not path.lower().endswith(PLOT_EXTENSIONS):
        raise RoninError(f"unknown plot file type (use {', '.join(PLOT_EXTENSIONS)})", path=path)
    require_matplotlib()
    check_output_path(path, inputs)


def require_matplotlib() -> None:
    try:
        import matplotlib  # noqa: F401
    except ImportError:
        raise RoninError("plots need matplotlib", hint="pip install 'ronin-inertial[plot]'") from None


def check_max_gap(max_gap_s: float) -> None:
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


def merge_columns(func):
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


def predict_options(func):
    func = merge_columns(func)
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


def heading_choice(flag: bool | None, heading_model: str | None) -> str:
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


def predict_configs(model, methods, orientation, stride, threads, start=(0.0, 0.0), heading="auto",
            direction_span_s=None, speed_floor=None):
    from ronin_cli.predict import PredictConfig, default_method

    chosen = list(methods) or (["model"] if model else [default_method()])
    return [PredictConfig(method=m, model=model if m == "model" else None, stride=stride,
                          threads=threads, orientation=orientation, start_xy_m=start, heading=heading,
                          direction_span_s=direction_span_s, speed_floor=speed_floor)
            for m in chosen]


def executor_options(func):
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


def make_executor(jobs: int, scheduler: str | None):
    from ronin_cli.executors import Executor

    if scheduler and jobs > 1:
        raise click.BadParameter("give --jobs or --scheduler, not both", param_hint="--scheduler")
    return Executor(jobs=jobs, scheduler=scheduler)


def require_torch(what: str) -> None:
    import importlib.util

    if importlib.util.find_spec("torch") is None:
        raise RoninError(f"`ronin {what}` needs PyTorch, which is not installed",
                         hint=f"pip install 'ronin-inertial[{'train' if what == 'train' else 'export'}]'")
