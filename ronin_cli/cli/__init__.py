"""The ``ronin`` command: one module per command, each parsing its options and calling one
library function. Shared options live in ``options.py``."""

from __future__ import annotations

import click

from ronin_cli import __version__
from ronin_cli.cli.benchmark import benchmark
from ronin_cli.cli.evaluate import evaluate
from ronin_cli.cli.export import export_command
from ronin_cli.cli.info import info
from ronin_cli.cli.predict import predict
from ronin_cli.cli.prepare import prepare
from ronin_cli.cli.simulate import simulate
from ronin_cli.cli.stream import stream
from ronin_cli.cli.train import train
from ronin_cli.cli.verify import verify
from ronin_cli.errors import RoninError


class RoninGroup(click.Group):
    """Turns the user's mistakes (RoninError) and what the system refuses about a named file (a
    folder without write permission, a full disk) into one-line messages and a non-zero exit."""

    def invoke(self, ctx):
        try:
            return super().invoke(ctx)
        except RoninError as exc:
            raise click.ClickException(str(exc)) from None
        except OSError as exc:
            if not exc.filename:
                raise
            raise click.ClickException(f"{exc.filename}: {exc.strerror or exc}") from None


@click.group(cls=RoninGroup, context_settings={"help_option_names": ["-h", "--help"], "max_content_width": 110})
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
      ronin simulate -o out/                         a synthetic walk
      ronin prepare indoor-location REPO -o data/    a public dataset, ready to evaluate
      ronin train --config configs/resnet.toml       train a network (PyTorch)
      ronin export run/best.pt -o model.onnx         checkpoint -> ONNX (PyTorch)

    Documentation: the docs/ folder of the source distribution.
    """


for command in (predict, evaluate, info, simulate, prepare, train, benchmark, stream, verify, export_command):
    cli.add_command(command)


def main() -> None:
    from ronin_cli.entry import main as entry

    entry()
