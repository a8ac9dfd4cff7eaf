"""`ronin prepare`."""

from __future__ import annotations

import sys

import click


@click.command()
@click.argument("dataset", type=click.Choice(["indoor-location"]))
@click.argument("source", type=click.Path(exists=True, file_okay=False))
@click.option("-o", "--output", "out_dir", required=True, type=click.Path(file_okay=False),
              help="Folder to write the traces, lists, floor plans and folds into (created).")
@click.option("--folds", type=click.IntRange(min=2, max=20), default=5, show_default=True,
              help="Cross-validation folds, whole floors each.")
@click.option("-q", "--quiet", is_flag=True, help="No progress bar.")
def prepare(dataset, source, out_dir, folds, quiet):
    """Turn a copy of a public dataset into a folder `ronin evaluate` and `ronin train` read.

    \b
    indoor-location: the Indoor Location Competition 2.0 sample data (MIT licence), SOURCE its
    repository (a clone, its git directory, or an unpacked download). Writes every trace
    (SITE_FLOOR_ID.txt), all.txt, floors/SITE_FLOOR.txt, maps/SITE_FLOOR.json and
    folds/fold_K.txt (whole floors per fold; train.txt / val.txt hold fold 0 out).
    Then: ronin evaluate --gt OUT --list OUT/val.txt  (scored at the waypoints).
    """
    from ronin_cli.io.datasets import prepare_indoor_location

    with click.progressbar(length=1, label="copying", file=sys.stderr, hidden=quiet, show_pos=True) as bar:
        def progress(done: int, total: int) -> None:
            bar.length = total
            bar.update(done - bar.pos)

        result = prepare_indoor_location(source, out_dir, folds, on_progress=progress)
    click.echo(f"{out_dir}: {result.traces} traces on {len(result.floors)} floors"
               + (f" ({result.missing} not in the copy, left out)" if result.missing else ""))
    for k, floors in enumerate(result.folds):
        click.echo(f"  fold {k}: {', '.join(floors)} ({sum(result.floors[f] for f in floors)} traces)")
