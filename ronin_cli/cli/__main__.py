"""``python -m ronin_cli.cli`` (what ``torchrun -m ronin_cli.cli train ...`` starts)."""

from ronin_cli.cli import main

main()
