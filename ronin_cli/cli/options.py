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


COLUMNS_HELP = "Read any CSV by a column map, e.g. 'time=ts:ms; gyro=gx,gy,gz:deg/s; acc=ax,ay,az:g' (docs/formats.md)."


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
                     help="A shipped model (resnet, resnet_int8, resnet_light, lstm, tcn, ionet, ridi) or .onnx."),
        click.option("--method", "methods", multiple=True, type=click.Choice(METHODS),
                     help="model (a network), pdr (steps) or ndi. Default: the shipped ResNet, else pdr."),
        click.option("--format", "fmt", type=click.Choice(LOG_FORMATS), default=None, metavar="FORMAT",
                     help="Input format (default: detected)."),
        click.option("--columns", "columns", default=None, metavar="MAP", help=COLUMNS_HELP),
        click.option("--orientation", type=click.Choice(ORIENTATIONS), default="auto", show_default=True,
                     help="The log's own, an AHRS (+ magnetometer), or auto (docs/orientation.md)."),
        click.option("--stride", type=click.IntRange(min=1, max=100_000), default=None,
                     help="Frames between windows (default: the model's)."),
        click.option("--threads", type=click.IntRange(min=1, max=64), default=None,
                     help="onnxruntime threads (default: all cores)."),
        click.option("--max-gap", "max_gap_s", type=float, default=1.0, show_default=True,
                     help="Longest gap interpolated (s); longer is an error."),
        click.option("--heading/--no-heading", "heading_flag", default=None,
                     help="Add heading_rad from the body-heading network (default: on if shipped)."),
        click.option("--heading-model", default=None, metavar="NAME|PATH",
                     help="Another body-heading model."),
        click.option("--direction-span", "direction_span_s", type=click.FloatRange(min=0.0, max=3600.0),
                     default=None, metavar="SECONDS",
                     help="Average the network's offset from the device heading over this span (s); 0 = off."),
        click.option("--speed-floor", "speed_floor", type=click.FloatRange(min=0.0, max=1.5), default=None,
                     metavar="RATIO",
                     help="Keep the speed at least RATIO x the step speed (docs/methods.md)."),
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
    if flag is None:  # on where one is shipped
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
                     help="Worker processes (one sequence each at a time)."),
        click.option("--scheduler", default=None, metavar="ADDRESS",
                     help="A Dask scheduler (tcp://host:8786) or local:N instead (docs/batch.md)."),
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
