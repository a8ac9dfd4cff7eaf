"""`ronin verify`."""

from __future__ import annotations

import click


@click.command()
@click.argument("model", metavar="MODEL")
@click.option("--vectors", "vectors_path", type=click.Path(dir_okay=False), default=None,
              help="The golden-vectors JSON (default: models/golden/<model>.json beside the model).")
@click.option("--write", "write", is_flag=True, help="Write the vectors of MODEL instead of checking them.")
def verify(model, vectors_path, write):
    """Check MODEL (a shipped name or .onnx) against its golden vectors, stage by stage.

    \b
    Stages: features (resampled, world-frame inputs), windows (as fed to the network),
    outputs, per-frame velocity, positions. The vectors file documents the preprocessing
    contract a port must follow (docs/edge.md); `--write` regenerates it. An int8 model's
    tolerance is one quantisation step of its output layer's inputs, carried through that
    layer (written into its vectors); the CPU line says which integer kernels ran.
    """
    from ronin_cli.golden import verify as run_verify
    from ronin_cli.golden import write_golden
    from ronin_cli.shipped import resolve_model

    path = resolve_model(model)
    if write:
        click.echo(f"wrote {write_golden(path, vectors_path)}")
        return
    checks = run_verify(path, vectors_path)
    from ronin_cli.golden import int8_kernel_path

    click.echo(f"CPU: {int8_kernel_path()}")
    for c in checks:
        click.echo(f"{c.stage:<14} max |diff| {c.max_abs_diff:.2e}  (tolerance {c.tolerance:.2g})  "
                   f"{'ok' if c.ok else 'MISMATCH'}")
    failed = [c.stage for c in checks if not c.ok]
    if failed:
        raise click.ClickException(f"{path}: does not match its golden vectors at {', '.join(failed)}")
    click.echo(f"{path}: matches its golden vectors")

