"""Judge a candidate velocity model against the shipped default by the placement-mix rule
(`models/notes/placement_mix.md`, clauses (a)-(e)), both measured in one session by the same commands.

    python benchmarks/placement_rule.py --candidate runs/x.onnx [--shipped models/ronin_resnet.onnx] \
        [--out runs/rule] [--pdr runs/ship/val_baselines.json]

For each model (skipped where its JSON is already in ``--out``): ``ronin evaluate`` on the OxIOD
val split, ``benchmarks/direction_fusion_check.py --spans 10`` (the phone turned 0/45/90/180 deg,
and the simulator's five placements) and ``benchmarks/speed_response.py`` (replayed faster walks).
The clauses, against the shipped model's numbers of the same run:
(a) val mean ATE and RTE at most ``--margin`` m above the shipped, and below PDR on at least as many
walks by ATE and by RTE; (b) the turned mean ATE at most ``--margin`` above; (c) the simulator's
mean at most ``--sim-ratio`` x the shipped's and lower in swing, pocket and bag (``--lower-in``); (d) the 1.5x and
1.75x replay ratios at most ``--speed-drop`` below; (e) the simulator's reading and body walks at
most ``--reading-body-ratio`` x the shipped's. Prints both models' numbers, each clause and the
verdict; exits 0 when every clause holds, 1 otherwise. Export the candidate as the default is
(``ronin export CKPT -o M --stride 10 --direction-span 10``).
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
from dataclasses import dataclass

import numpy as np

REPO = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
RONIN = [sys.executable, "-m", "ronin_cli.entry"]   # the CLI of this interpreter, activated venv or not
TURNED_DEG = ("0", "45", "90", "180")
WORSE_PLACEMENTS = ("swing", "pocket", "bag")


@dataclass(frozen=True)
class Limits:
    margin_m: float = 0.05
    sim_ratio: float = 0.85
    speed_drop: float = 0.03
    reading_body_ratio: float = 1.10
    lower_in: tuple[str, ...] = WORSE_PLACEMENTS   # clause (c): placements the candidate must be lower in


@dataclass(frozen=True)
class Scores:
    """One model's numbers for the rule: metres, counts of val walks, speed ratios."""
    val_ate_m: float
    val_rte_m: float
    below_pdr_ate: int
    below_pdr_rte: int
    turned_ate_m: float
    sim_ate_m: dict[str, float]
    replay_ratio: dict[float, float]

    @property
    def sim_mean_m(self) -> float:
        return float(np.mean(list(self.sim_ate_m.values())))


def scores_from(val: dict, fusion: dict, speed: dict, pdr: dict) -> Scores:
    """Scores from the three commands' JSON (``ronin evaluate --json``, ``direction_fusion_check.py
    --out``, ``speed_response.py --out``) and PDR's ``ronin evaluate --json`` on the same walks."""
    pdr_by_name = {s["sequence"]: s for s in pdr["sequences"] if s["method"] == "pdr"}
    walks = val["sequences"]
    missing = [s["sequence"] for s in walks if s["sequence"] not in pdr_by_name]
    if missing:
        raise ValueError(f"no PDR result for {', '.join(missing)}")
    return Scores(
        val_ate_m=float(np.mean([s["ate_m"] for s in walks])),
        val_rte_m=float(np.mean([s["rte_m"] for s in walks])),
        below_pdr_ate=sum(s["ate_m"] < pdr_by_name[s["sequence"]]["ate_m"] for s in walks),
        below_pdr_rte=sum(s["rte_m"] < pdr_by_name[s["sequence"]]["rte_m"] for s in walks),
        turned_ate_m=float(np.mean([fusion["oxiod"]["10"][a]["ate_m"] for a in TURNED_DEG])),
        sim_ate_m={k: float(v) for k, v in fusion["sim"]["10"].items()},
        replay_ratio={float(r["replay"]): float(r["ratio"]) for r in next(iter(speed.values()))},
    )


def judge(shipped: Scores, candidate: Scores, limits: Limits = Limits()) -> dict[str, tuple[bool, str]]:
    """Each clause: (holds, what was compared)."""
    s, c, lim = shipped, candidate, limits
    clauses = {}
    clauses["a"] = (c.val_ate_m <= s.val_ate_m + lim.margin_m and c.val_rte_m <= s.val_rte_m + lim.margin_m
                    and c.below_pdr_ate >= s.below_pdr_ate and c.below_pdr_rte >= s.below_pdr_rte,
                    f"val {c.val_ate_m:.2f} / {c.val_rte_m:.2f} m (limits {s.val_ate_m + lim.margin_m:.2f} / "
                    f"{s.val_rte_m + lim.margin_m:.2f}), below PDR {c.below_pdr_ate} / {c.below_pdr_rte} "
                    f"(need {s.below_pdr_ate} / {s.below_pdr_rte})")
    clauses["b"] = (c.turned_ate_m <= s.turned_ate_m + lim.margin_m,
                    f"turned mean {c.turned_ate_m:.2f} m (limit {s.turned_ate_m + lim.margin_m:.2f})")
    worse = [p for p in lim.lower_in if not c.sim_ate_m[p] < s.sim_ate_m[p]]
    clauses["c"] = (c.sim_mean_m <= lim.sim_ratio * s.sim_mean_m and not worse,
                    f"sim mean {c.sim_mean_m:.2f} m (limit {lim.sim_ratio * s.sim_mean_m:.2f}); "
                    f"not lower in: {', '.join(worse) or 'none'}")
    low = [r for r in (1.5, 1.75) if c.replay_ratio[r] < s.replay_ratio[r] - lim.speed_drop]
    clauses["d"] = (not low, "replay 1.5x / 1.75x " + " / ".join(f"{c.replay_ratio[r]:.3f}" for r in (1.5, 1.75))
                    + " (limits " + " / ".join(f"{s.replay_ratio[r] - lim.speed_drop:.3f}" for r in (1.5, 1.75)) + ")")
    over = [p for p in ("reading", "body") if c.sim_ate_m[p] > lim.reading_body_ratio * s.sim_ate_m[p]]
    clauses["e"] = (not over, "sim reading / body " + " / ".join(f"{c.sim_ate_m[p]:.2f}" for p in ("reading", "body"))
                    + " m (limits " + " / ".join(f"{lim.reading_body_ratio * s.sim_ate_m[p]:.2f}"
                                                 for p in ("reading", "body")) + ")")
    return clauses


def _run(command: list[str], log_path: str) -> None:
    with open(log_path, "w") as log:
        done = subprocess.run(command, cwd=REPO, stdout=log, stderr=subprocess.STDOUT)
    if done.returncode:
        sys.exit(f"failed ({done.returncode}): {' '.join(command)}; see {log_path}")


def measure(model: str, name: str, out: str, speed_config: str) -> tuple[dict, dict, dict]:
    """The three measurements of ``model`` as JSON, written to ``out`` under ``name`` (reused if there)."""
    paths = {k: os.path.join(out, f"{k}_{name}.json") for k in ("val", "fusion", "speed")}
    commands = {
        "val": [*RONIN, "evaluate", "--gt", "../shared/oxiod", "--list", "../shared/oxiod/splits/val.txt",
                "--model", model, "--no-heading", "--jobs", "1", "-q", "--json", paths["val"]],
        "fusion": [sys.executable, "benchmarks/direction_fusion_check.py", "--model", model, "--spans", "10",
                   "--out", paths["fusion"]],
        "speed": [sys.executable, "benchmarks/speed_response.py", "--model", model, "--config", speed_config,
                  "--out", paths["speed"]],
    }
    for key, command in commands.items():
        if not os.path.isfile(paths[key]):
            print(f"{name}: {key} ...", flush=True)
            _run(command, paths[key][:-5] + ".log")
    loaded = []
    for key in ("val", "fusion", "speed"):
        with open(paths[key]) as f:
            loaded.append(json.load(f))
    return loaded[0], loaded[1], loaded[2]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--candidate", required=True, help="the candidate's .onnx")
    parser.add_argument("--shipped", default="models/ronin_resnet.onnx")
    parser.add_argument("--out", default="runs/rule", help="folder for the measurements (reused when present)")
    parser.add_argument("--pdr", default="runs/ship/val_baselines.json",
                        help="PDR on the val walks (ronin evaluate --method pdr --json); made if missing")
    parser.add_argument("--speed-config", default="configs/resnet_oxiod_dh_drop.toml",
                        help="the config whose val walks speed_response.py replays")
    parser.add_argument("--margin", type=float, default=Limits.margin_m, help="m, clauses (a) and (b)")
    parser.add_argument("--sim-ratio", type=float, default=Limits.sim_ratio, help="clause (c)")
    parser.add_argument("--speed-drop", type=float, default=Limits.speed_drop, help="clause (d)")
    parser.add_argument("--reading-body-ratio", type=float, default=Limits.reading_body_ratio, help="clause (e)")
    parser.add_argument("--lower-in", default=",".join(WORSE_PLACEMENTS),
                        help="clause (c): the simulated placements the candidate must be lower in (comma-separated)")
    args = parser.parse_args()
    unknown = [p for p in args.lower_in.split(",") if p and p not in ("reading", "swing", "pocket", "bag", "body")]
    if unknown:
        parser.error(f"--lower-in: unknown placement(s) {', '.join(unknown)}")
    for model in (args.candidate, args.shipped):
        if not os.path.isfile(os.path.join(REPO, model)):
            parser.error(f"model not found: {model}")
    os.makedirs(os.path.join(REPO, args.out), exist_ok=True)
    if not os.path.isfile(os.path.join(REPO, args.pdr)):
        os.makedirs(os.path.dirname(os.path.join(REPO, args.pdr)), exist_ok=True)   # a fresh runs/
        _run([*RONIN, "evaluate", "--gt", "../shared/oxiod", "--list", "../shared/oxiod/splits/val.txt",
              "--method", "pdr", "--no-heading", "-q", "--json", args.pdr], os.path.join(args.out, "pdr.log"))
    with open(os.path.join(REPO, args.pdr)) as f:
        pdr = json.load(f)
    names = {"shipped": args.shipped, "candidate": args.candidate}
    scores = {k: scores_from(*measure(m, os.path.splitext(os.path.basename(m))[0], os.path.join(REPO, args.out),
                                      args.speed_config), pdr) for k, m in names.items()}
    for k, sc in scores.items():
        print(f"{k:9s} {names[k]}: val {sc.val_ate_m:.2f} / {sc.val_rte_m:.2f} m, below PDR {sc.below_pdr_ate} / "
              f"{sc.below_pdr_rte}, turned {sc.turned_ate_m:.2f}, sim "
              + " / ".join(f"{v:.2f}" for v in sc.sim_ate_m.values()) + f" ({sc.sim_mean_m:.2f}), replay "
              + " / ".join(f"{sc.replay_ratio[r]:.3f}" for r in (1.5, 1.75)))
    clauses = judge(scores["shipped"], scores["candidate"],
                    Limits(args.margin, args.sim_ratio, args.speed_drop, args.reading_body_ratio,
                           tuple(p for p in args.lower_in.split(",") if p)))
    for key, (holds, text) in clauses.items():
        print(f"({key}) {'holds' if holds else 'FAILS'}: {text}")
    passed = all(holds for holds, _ in clauses.values())
    print("verdict:", "every clause holds" if passed else "not every clause holds: not shipped")
    sys.exit(0 if passed else 1)


if __name__ == "__main__":
    main()
