"""Draw the placement-mix candidates side by side: OxIOD validation ATE and the simulator's five
placements, from the JSON the rule's commands wrote (``benchmarks/placement_rule.py``'s folder).

    python benchmarks/placement_mix_plot.py \
        --entry "shipped=runs/rule_s13/val_ronin_resnet.json,runs/rule_s13/fusion_ronin_resnet.json" \
        --entry "5th=runs/rule_s13/val_sim5b.json,runs/rule_s13/fusion_sim5b.json" \
        [--pdr runs/ship/val_baselines.json] -o models/notes/placement_mix.png

Each ``--entry`` is ``LABEL=VAL_JSON,FUSION_JSON``: ``ronin evaluate --json`` on the val split and
``benchmarks/direction_fusion_check.py --out`` (its ``sim`` block at span 10 s). Where those files are
gone (``runs/`` does not survive a new machine), ``--numbers LABEL=ATE,RTE,READING,SWING,POCKET,BAG,BODY``
draws the numbers as a note's table gives them, and ``--pdr-numbers ATE,RTE`` PDR's. Entries are drawn
in the order given, ``--entry`` ones first. Left: mean val ATE and RTE (m), PDR's as dashed lines;
right: ATE (m) per simulated placement.
"""

from __future__ import annotations

import argparse
import json

import numpy as np

PLACEMENTS = ("reading", "swing", "pocket", "bag", "body")


def _load(path: str) -> dict:
    with open(path) as handle:
        return json.load(handle)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--entry", action="append", default=[], metavar="LABEL=VAL_JSON,FUSION_JSON")
    parser.add_argument("--numbers", action="append", default=[],
                        metavar="LABEL=ATE,RTE,READING,SWING,POCKET,BAG,BODY",
                        help="metres, as a note's table gives them")
    parser.add_argument("--pdr", help="PDR's ronin evaluate --json on the same val walks (dashed lines)")
    parser.add_argument("--pdr-numbers", metavar="ATE,RTE", help="PDR's val means (m), instead of --pdr")
    parser.add_argument("--span", default="10", help="the direction span (s) of the fusion JSON to draw")
    parser.add_argument("-o", "--output", required=True, help="PNG to write")
    args = parser.parse_args()

    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    labels, val, sim = [], [], []
    for entry in args.entry:
        label, _, paths = entry.partition("=")
        val_path, _, fusion_path = paths.partition(",")
        if not (label and val_path and fusion_path):
            parser.error(f"--entry {entry!r}: expected LABEL=VAL_JSON,FUSION_JSON")
        walks = _load(val_path)["sequences"]
        labels.append(label)
        val.append((np.mean([w["ate_m"] for w in walks]), np.mean([w["rte_m"] for w in walks])))
        sim.append([_load(fusion_path)["sim"][args.span][p] for p in PLACEMENTS])
    for entry in args.numbers:
        label, _, text = entry.partition("=")
        try:
            values = [float(v) for v in text.split(",")]
        except ValueError:
            values = []
        if not label or len(values) != 2 + len(PLACEMENTS):
            parser.error(f"--numbers {entry!r}: expected LABEL=ATE,RTE,{','.join(p.upper() for p in PLACEMENTS)}")
        labels.append(label)
        val.append((values[0], values[1]))
        sim.append(values[2:])
    if not labels:
        parser.error("give at least one --entry or --numbers")

    fig, (left, right) = plt.subplots(1, 2, figsize=(12, 4.2), gridspec_kw={"width_ratios": [1, 2.2]})
    x = np.arange(len(labels))
    for k, (name, offset) in enumerate((("ATE", -0.2), ("RTE", 0.2))):
        left.bar(x + offset, [v[k] for v in val], 0.4, label=name)
    pdr_means = None
    if args.pdr:
        pdr = [w for w in _load(args.pdr)["sequences"] if w["method"] == "pdr"]
        pdr_means = [float(np.mean([w[name] for w in pdr])) for name in ("ate_m", "rte_m")]
    elif args.pdr_numbers:
        pdr_means = [float(v) for v in args.pdr_numbers.split(",")]
    if pdr_means:
        for mean, name, style in zip(pdr_means, ("ATE", "RTE"), ("--", ":")):
            left.axhline(mean, color="k", ls=style, lw=1, label=f"PDR {name}")
    left.set_xticks(x, labels, rotation=30, ha="right")
    left.set_ylabel("OxIOD val, mean (m)")
    left.set_ylim(0, 1.3 * max(left.get_ylim()[1], 1.0))
    left.legend(fontsize=8, ncol=2, loc="upper center")
    width = 0.8 / len(labels)
    for i, label in enumerate(labels):
        right.bar(np.arange(len(PLACEMENTS)) + (i - (len(labels) - 1) / 2) * width, sim[i], width, label=label)
    right.set_xticks(np.arange(len(PLACEMENTS)), PLACEMENTS)
    right.set_ylabel(f"simulator ATE (m), direction span {args.span} s")
    right.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(args.output, dpi=110)
    print(f"wrote {args.output}")


if __name__ == "__main__":
    main()
