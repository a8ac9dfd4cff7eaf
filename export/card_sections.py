"""Update the notes sections inlined in an existing model card, without the training runs.

    python -m ronin_export.card_sections models/ronin_resnet.md models/notes/placement_mix.md [...]

``benchmarks/ship_models.sh`` (``CARD_ONLY=1``) rebuilds a card from its run folders; those live in
``runs/``, which does not survive a move to a new machine. This rewrites only the inlined copies of
the given notes files: each file's text (image links re-pointed, as ``model_card`` does) replaces
its copy in the card, from the file's title line (its first line) to the line before the next
top-level heading (``# ``) or ``## Training log``; a file whose title is not in the card is added
before ``## Training log``. Everything else in the card is kept as it is.
"""

from __future__ import annotations

import argparse

from ronin_export.model_card import inline_section

END_MARK = "## Training log"


def update_sections(card_path: str, section_paths: list[str]) -> list[str]:
    """Rewrite ``card_path`` with the current text of each section; returns what was done per file."""
    with open(card_path, encoding="utf-8") as handle:
        lines = handle.read().split("\n")
    if END_MARK not in lines:
        raise SystemExit(f"{card_path}: no '{END_MARK}' line: not a model card")
    done = []
    for path in section_paths:
        text = inline_section(path, card_path)
        title = text.split("\n", 1)[0]
        if title in lines:
            start = lines.index(title)
            end = next(i for i in range(start + 1, len(lines))
                       if lines[i].startswith("# ") or lines[i] == END_MARK)
            lines[start:end] = text.split("\n") + [""]
            done.append(f"{path}: replaced")
        else:
            at = lines.index(END_MARK)
            lines[at:at] = text.split("\n") + [""]
            done.append(f"{path}: added before '{END_MARK}'")
    with open(card_path, "w", encoding="utf-8") as handle:
        handle.write("\n".join(lines))
    return done


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("card")
    parser.add_argument("sections", nargs="+")
    args = parser.parse_args()
    for line in update_sections(args.card, args.sections):
        print(line)


if __name__ == "__main__":
    main()
