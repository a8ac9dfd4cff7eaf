"""``python -m ronin_cli``: the ``ronin`` command."""

from ronin_cli.entry import main

main()
