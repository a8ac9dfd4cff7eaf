"""The ``ronin`` console script: signals first, then the CLI.

Installed before anything heavy is imported, so that Ctrl-C during start-up (numpy, scipy and
pandas take a second to import) ends quietly and SIGTERM unwinds like Ctrl-C: every temp file of
an interrupted write is removed by the writer's own clean-up.
"""

from __future__ import annotations

import signal
import sys


def _terminate(signum, frame):  # noqa: ARG001 - signal handler signature
    raise SystemExit(128 + signum)


def main() -> None:
    signal.signal(signal.SIGTERM, _terminate)
    try:
        from ronin_cli.cli import cli

        cli(prog_name="ronin")
    except KeyboardInterrupt:
        print("ronin: interrupted", file=sys.stderr)
        sys.exit(130)


if __name__ == "__main__":
    main()
