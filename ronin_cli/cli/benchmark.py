"""`ronin benchmark`."""

from __future__ import annotations

import os
import sys

import click

from ronin_cli.choices import ALIGN_MODES, ORIENTATIONS
from ronin_cli.cli.options import executor_options, make_executor


@click.command()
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
@click.option("--outage", default=None, metavar="S,S,...",
              help="Also fuse fixes from the ground truth every S seconds and score the rest (e.g. 10,30,60,120).")
@click.option("-q", "--quiet", is_flag=True, help="No progress bar.")
@executor_options
def benchmark(gt_root, groups, methods, out_dir, align, orientation, sync_gt, resume, outage, quiet, jobs, scheduler):
    """The paper's Table 2 on any dataset: every method on every sequence of each group.

    \b
      ronin benchmark --gt $OXIOD_DIR --group val=$OXIOD_DIR/splits/val.txt -o bench/
      ronin benchmark --gt DIR --group seen=seen.txt --group unseen=unseen.txt --jobs 2 -o out/

    ATE / RTE in metres (component RMS, the paper's definition) per method and group, mean and
    median, best in bold; Table 3 (body heading) when the ground truth has one; the fraction of
    sequences under each threshold; interactive per-sequence plots in report.html (offline).
    A failed sequence is listed and left out of the means (n/N in the table).
    """
    from ronin_cli.benchmark import default_methods, method_spec, parse_group, run_benchmark

    executor = make_executor(jobs, scheduler)
    try:
        outage_every = [float(x) for x in outage.split(",")] if outage else None
    except ValueError:
        raise click.BadParameter(f"expected seconds like 10,30,60, got {outage!r}", param_hint="--outage") from None
    if outage_every and not all(0 < e <= 3600 for e in outage_every):
        raise click.BadParameter("each interval between 0 and 3600 s", param_hint="--outage")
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
                               on_done=finished, on_start=start, outage_every_s=outage_every)
    with open(os.path.join(out_dir, "table.md"), encoding="utf-8") as handle:
        click.echo(handle.read())
    for row in result.failures():
        click.echo(f"FAILED {row['method']} / {row['sequence']}: {row['error']}", err=True)
    click.echo(f"wrote {os.path.join(out_dir, 'report.html')}, results.json, table.md", err=True)

