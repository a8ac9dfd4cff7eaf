"""A model card's key facts, read from the Markdown card beside the model (``models/<name>.md``).

Cards follow one layout (title, a summary paragraph, then ``## Model details``, ``## Intended use``,
``## Out-of-scope use``, ``## Training data``, ``## Evaluation``, ``## Limitations and known failure
cases``, ``## Reproduce``, ``## Citation``); ``ronin info MODEL`` prints the parts a user needs first.
"""

from __future__ import annotations

import os
import re
from dataclasses import dataclass, field


@dataclass(frozen=True)
class CardFacts:
    path: str
    title: str
    summary: str
    sections: dict[str, list[str]] = field(default_factory=dict)   # heading -> its bullets or paragraph
    validation_mean: str | None = None                             # the evaluation table's mean row, in words


def card_path(model_path: str) -> str | None:
    """The card of ``model_path``: ``<stem>.md`` beside it, else the fp32 model's for an int8 file
    without a card of its own; None where there is none."""
    folder, name = os.path.split(os.path.abspath(model_path))
    stem = os.path.splitext(name)[0]
    for candidate in (stem, stem[:-len("_int8")] if stem.endswith("_int8") else None):
        if candidate:
            path = os.path.join(folder, candidate + ".md")
            if os.path.isfile(path):
                return path
    return None


def read_card(path: str) -> CardFacts:
    """The title, summary, sections and validation mean of the card at ``path``."""
    with open(path, encoding="utf-8") as handle:
        lines = handle.read().splitlines()
    title = next((ln[2:].strip() for ln in lines if ln.startswith("# ")), os.path.basename(path))
    sections: dict[str, list[str]] = {}
    summary: list[str] = []
    current: list[str] | None = None
    in_code = False
    for line in lines:
        if line.startswith("```"):
            in_code = not in_code
        if in_code or line.startswith("```"):
            continue
        if line.startswith("## "):
            current = sections.setdefault(line[3:].strip(), [])
        elif current is None and line.strip() and not line.startswith("# "):
            summary.append(line.strip())
        elif current is not None and line.strip():
            if line.startswith("- "):
                current.append(line[2:].strip())
            elif current and not line.startswith(("|", "#")) and not current[-1].endswith(":"):
                current[-1] += " " + line.strip()
            elif not line.startswith("|"):
                current.append(line.strip())
    mean = None
    for line in lines:
        if re.match(r"\|\s*\*\*mean\*\*\s*\|", line):
            cells = [c.strip().strip("*") for c in line.strip("|").split("|")]
            if len(cells) >= 5:
                mean = f"ATE {cells[1]} / RTE {cells[2]} m (PDR {cells[3]} / {cells[4]})"
            break
    return CardFacts(path, title, " ".join(summary), sections, mean)


def key_facts(model_path: str, width: int = 100) -> list[str]:
    """Lines for ``ronin info``: the card's summary, details, intended use, training data, the
    validation mean and the first limitations; empty where the model has no card."""
    path = card_path(model_path)
    if path is None:
        return []
    card = read_card(path)
    out = [f"card: {card.path}", f"  {card.title}", *_wrap(card.summary, width, "  ")]
    for heading, label, limit in (("Model details", "details", 4), ("Intended use", "intended use", 2),
                                  ("Out-of-scope use", "not for", 2), ("Training data", "training data", 1)):
        items = card.sections.get(heading, [])[:limit]
        if items:
            out.append(f"  {label}:")
            for item in items:
                out += _wrap(item, width, "    - ", "      ")
    if card.validation_mean:
        out.append(f"  OxIOD validation (mean of 8 walks): {card.validation_mean}")
    limits = card.sections.get("Limitations and known failure cases", [])[:2]
    if limits:
        out.append("  limitations:")
        for item in limits:
            out += _wrap(item, width, "    - ", "      ")
    return out


def _wrap(text: str, width: int, first: str, rest: str | None = None) -> list[str]:
    import textwrap

    return textwrap.wrap(text, width, initial_indent=first, subsequent_indent=rest if rest is not None else first) or []
