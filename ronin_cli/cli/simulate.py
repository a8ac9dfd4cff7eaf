"""`ronin simulate`."""

from __future__ import annotations

import math
import os
import sys
from dataclasses import replace

import click

from ronin_cli.choices import PLACEMENTS
from ronin_cli.errors import RoninError


@click.command()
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
@click.option("--speed-range", "speed_range", type=(float, float), default=None, metavar="LO HI",
              help="Walking speeds (m/s) drawn per straight segment; default 0.5 1.6. Cadence and step "
                   "length rise with speed as in a real walk.")
@click.option("--overwrite", is_flag=True, help="Write into a folder that already holds files.")
@click.option("-q", "--quiet", is_flag=True, help="No progress bar.")
def simulate(out_dir, subjects, minutes, seed, rate_hz, name, placements, speed_range, overwrite, quiet):
    """Write SYNTHETIC pedestrian IMU data with ground truth (RoNIN layout).

    A physical model in numpy: walks, turns, stops, sitting, backward/sideways steps, turns on
    the spot and running; per-subject gait; the phone read in hand, swinging, in a pocket, in a bag
    or on the body, with transitions; gyro/accelerometer with bias, drift, scale error and noise;
    a game rotation vector with yaw drift. Useful to try the tools and to train the heading
    network; it is not real data.
    """
    from ronin_cli.simulate import SEGMENT_S, SimConfig, simulate_dataset, simulate_segments, write_walk

    if not (math.isfinite(minutes) and 0 < minutes <= 24 * 60):
        raise click.BadParameter(f"must be between 0 and 1440 minutes, got {minutes}", param_hint="--minutes")
    if not (math.isfinite(rate_hz) and 20.0 <= rate_hz <= 2000.0):
        raise click.BadParameter(f"must be 20-2000 Hz, got {rate_hz}", param_hint="--rate")
    if speed_range is not None and not (0.2 <= speed_range[0] < speed_range[1] <= 2.5):
        raise click.BadParameter(f"needs 0.2 <= LO < HI <= 2.5 m/s, got {speed_range[0]:g} {speed_range[1]:g}",
                                 param_hint="--speed-range")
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
    if subjects == 0:   # one walk, written segment by segment (memory: one segment's)
        config = SimConfig(duration_s=minutes * 60.0, seed=seed, rate_hz=rate_hz, placements=allowed)
        if speed_range is not None:
            config = replace(config, speed_range_m_s=speed_range)
        with click.progressbar(length=int(minutes * 60), label="simulating", file=sys.stderr,
                               hidden=quiet or minutes * 60 <= SEGMENT_S, show_pos=True) as bar:
            paths = write_walk(simulate_segments(config), out_dir, name,
                               on_piece=lambda piece: bar.update(int(round(piece.time_s.shape[0] / rate_hz))))
        for path in paths:
            click.echo(path)
        return
    os.makedirs(out_dir, exist_ok=True)
    with click.progressbar(length=int(minutes * 60), label="simulating", file=sys.stderr,
                           hidden=quiet, show_pos=True) as bar:
        split = simulate_dataset(out_dir, subjects, minutes, seed, rate_hz, placements=allowed,
                                 speed_range_m_s=speed_range, on_progress=lambda _n, seconds: bar.update(int(seconds)))
    click.echo(f"{out_dir}: {len(split.train)} train, {len(split.val)} val, {len(split.test_seen)} "
               f"test_seen, {len(split.test_unseen)} test_unseen sequences")
    for note in split.notes:
        click.echo(f"  note: {note}", err=True)

