"""`ronin info`."""

from __future__ import annotations

import os

import click

from ronin_cli.choices import LOG_FORMATS
from ronin_cli.cli.options import check_max_gap, merge_columns
from ronin_cli.errors import RoninError

MODEL_SUFFIXES = (".onnx", ".ort")
APP_FORMATS = ("sensor-logger", "phyphox", "sensorlog", "getsensordata")   # recordings that may carry GPS


@click.command()
@click.argument("model", metavar="MODEL|LOG", type=click.Path())
@click.option("--format", "fmt", type=click.Choice(LOG_FORMATS), default=None,
              help="A log's format (default: detected from the content).")
@click.option("--columns", default=None, metavar="MAP", help="A log read by a column map (see predict --help).")
@click.option("--max-gap", "max_gap_s", type=float, default=1.0, show_default=True,
              help="A log's longest gap between samples (s) that is interpolated.")
@merge_columns
def info(model, fmt, max_gap_s):
    """Show what the ONNX model MODEL says about itself (its card's key facts and its ronin.*
    metadata), or what the
    readers make of the IMU log LOG: its format, clock and rate, sensors, which orientation
    --orientation auto would use and why (and any steady yaw drift it would take out against the
    magnetometer), its ground truth and the reader's notes."""
    from ronin_cli.shipped import available_models

    if not (model.lower().endswith(MODEL_SUFFIXES) or (not os.path.exists(model) and model in available_models())):
        from ronin_cli.io import read_log
        from ronin_cli.log_info import describe_log

        check_max_gap(max_gap_s)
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
    from ronin_cli.model_card import key_facts

    for line in key_facts(loaded.info.path):
        click.echo(line)
    click.echo("metadata:")
    for key, value in sorted(loaded.info.metadata.items()):
        click.echo(f"  {key}: {value}")
    for i in session.get_inputs():
        click.echo(f"  input  {i.name}: {i.type} {i.shape}")
    for o in session.get_outputs():
        click.echo(f"  output {o.name}: {o.type} {o.shape}")

