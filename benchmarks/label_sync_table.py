"""The label synchronisation of every training/validation sequence, as a markdown section.

    python benchmarks/label_sync_table.py --config configs/resnet.toml --out runs/label_sync.md

Reads the prepared sequences (the training cache, prepared on a miss) and lists per sequence the
ground-truth lag measured from the turns, the refinement against the accelerometer, the
coherence, and whether the sequence was used.
"""

from __future__ import annotations

import argparse
import os
import re
import sys

sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))

from ronin_training.config import load_config  # noqa: E402
from ronin_training.data import load_sequences, read_names  # noqa: E402


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--config", required=True)
    ap.add_argument("--out", required=True)
    ap.add_argument("--cache-version", type=int, default=None,
                    help="read the cache entries of an older data version (what a finished run trained on)")
    args = ap.parse_args()
    if args.cache_version is not None:
        import ronin_training.data

        ronin_training.data.CACHE_VERSION = args.cache_version
    config = load_config(args.config)
    lines = ["## Label synchronisation (measured per sequence, kept in the training cache)", "",
             "Lag: the ground truth's delay against the IMU from cross-correlated yaw rates "
             "(`ronin_cli/core/sync.py`), removed; then the velocity's own delay against the "
             "accelerometer (`training/label_alignment.py`), removed. Coherence: agreement of 1 s velocity "
             "changes with the accelerometer before -> after (sequences under "
             f"{config.data.min_coherence} are skipped).", "",
             "| split | sequence | yaw-rate lag (s) | velocity refinement (s) | coherence | used |",
             "| --- | --- | ---: | ---: | --- | --- |"]
    for split, path in (("train", config.data.train_list), ("val", config.data.val_list)):
        skipped: dict[str, str] = {}
        names = read_names(path)
        def note_skip(message: str, skipped: dict[str, str] = skipped) -> None:
            skipped.__setitem__(*message.strip()[5:].split(": ", 1))
        seqs = {s.name: s for s in load_sequences(names, config.data, log=note_skip)}
        for name in names:
            if name not in seqs:
                lines.append(f"| {split} | {name} | | | | no: {skipped.get(name, '?')} |")
                continue
            notes = " ".join(seqs[name].notes)
            lag = re.search(r"ground-truth lag ([+-][\d.]+) s", notes)
            fine = re.search(r"refined by ([+-][\d.]+) s .*?coherence ([\d.]+) -> ([\d.]+)", notes)
            lines.append(f"| {split} | {name} | {lag.group(1) if lag else '-'} | "
                         f"{fine.group(1) if fine else '-'} | "
                         f"{fine.group(2) + ' -> ' + fine.group(3) if fine else '-'} | yes |")
    os.makedirs(os.path.dirname(args.out) or ".", exist_ok=True)
    with open(args.out, "w", encoding="utf-8") as handle:
        handle.write("\n".join(lines) + "\n")
    print(args.out)


if __name__ == "__main__":
    main()
