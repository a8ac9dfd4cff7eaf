"""Sequence lists: the files that name a dataset's sequences (``train.txt``, ``val.txt``), one per
line. The one reader of them, for the runtime, the benchmarks and training alike."""

from __future__ import annotations

import os

from ronin_cli.errors import RoninError


def read_list(list_path: str, error: type[RoninError] = RoninError) -> list[str]:
    """Sequence names from a list file: one per line, blank lines and ``#`` comments ignored.
    A missing, binary or empty list raises ``error`` (``ConfigError`` for a training config)."""
    if not os.path.exists(list_path):
        raise error("no such sequence list", path=list_path,
                    hint="A list holds one sequence folder name per line (e.g. OXIOD_DIR/splits/train.txt)")
    if os.path.isdir(list_path):
        raise error("is a folder, expected a list file (one sequence name per line)", path=list_path)
    with open(list_path, "rb") as handle:
        raw = handle.read()
    try:
        text = raw.decode("utf-8-sig")
    except UnicodeDecodeError:
        text = raw.decode("latin-1")   # never fails: every byte is a character
    if "\x00" in text:
        raise error("is a binary file, expected a list file (one sequence name per line)", path=list_path)
    names = [ln.split("#", 1)[0].strip() for ln in text.splitlines()]
    names = [n for n in names if n]
    if not names:
        raise error("the list names no sequences", path=list_path)
    return names
