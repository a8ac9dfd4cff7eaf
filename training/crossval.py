"""Grouped K-fold cross-validation of a training recipe: ``ronin train --config C --folds K``.

The pool is every sequence of the recipe's ``data.train_list`` and ``data.val_list`` (and, with
sparse positions, every trace of ``data.sparse_train_list`` and ``data.sparse_val_list``, folded by
floor the same way and scored at their waypoints). Sequences are
grouped so that one recording scenario, subject, device or floor never sits on both sides
(``group_of``: OxIOD's name without its ``_seqN``, an Indoor Location trace's site and floor), and
the groups are dealt into K folds of similar size (``ronin_cli.io.datasets.assign_folds``, the
same folds every run). For fold k the recipe trains on the other folds, with every seventh of
their sequences (at least two) kept aside to choose checkpoints, is exported as the recipe's
``[export]`` table says, and is scored with PDR beside it on fold k through ``ronin evaluate``'s
own code, the ground truth re-paired where it is mis-timed against the IMU (``ronin evaluate
--sync-gt``: the lag both methods' logs show in their turns; some OxIOD walks lag by seconds, one
by 26 s, and scored as recorded they measure the clock, not the method). Results go to
``<run.out_dir>/cv/``: ``results.json`` (every row, the folds, the summary) and ``table.md`` (per
category: mean ATE / RTE and their spread, the median ratio of predicted to true path length).

``--score-stage NAME`` also scores a staged recipe's earlier stage on the same held-out folds
(method ``stage:NAME``: the recipe without the stages after it, at no cost in training; a fold
already done gains the rows).

Compare two recipes on the same folds with ``python -m ronin_training.crossval A.json B.json``: the
mean difference per category and its standard error over folds. A recipe change is adopted only
when its mean beats the current one by more than that standard error.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import re
from collections.abc import Callable
from dataclasses import dataclass
from functools import partial

import numpy as np

from ronin_cli.errors import ConfigError
from ronin_cli.io.datasets import assign_folds
from ronin_cli.io.sequence_list import read_list

# OxIOD's recording scenarios, by the prefix of the sequence folders' names
OXIOD_CATEGORIES = (
    ("hand-held", ("handheld_",)),
    ("office floors", ("large_scale_",)),
    ("other phones", ("multi_devices_",)),
    ("other users", ("multi_users_",)),
    ("pocket", ("pocket_", "test_multi-attachments_pocket")),
    ("bag", ("handbag_", "test_multi-attachments_handbag")),
    ("trolley", ("trolley_",)),
    ("running", ("running_",)),
)
TRACE = re.compile(r"^(site[^_]+_[^_]+)_[0-9a-f]+(\.txt)?$")
INNER_VAL_EVERY = 7
ALL = {"dense": "all", "sparse": "all sparse-position walks"}   # the summary's whole-dataset rows
FAILED = "failed"   # the pseudo-method of a sequence no method could score


def group_of(name: str) -> str:
    """The group a sequence belongs to: OxIOD's folder name without ``_seqN``; an Indoor Location
    trace's site and floor; else the name itself."""
    match = TRACE.match(name)
    if match:
        return match.group(1)
    return re.sub(r"_seq\d+$", "", name)


def category_of(name: str) -> str:
    """The category a sequence is reported under (OxIOD's scenarios; a trace's floor)."""
    for category, prefixes in OXIOD_CATEGORIES:
        if name.startswith(prefixes):
            return category
    return group_of(name)


def plan_folds(names: list[str], k: int) -> list[list[str]]:
    """``names`` dealt into ``k`` folds, whole groups each (the same folds whatever the order of ``names``)."""
    groups: dict[str, list[str]] = {}
    for name in names:
        groups.setdefault(group_of(name), []).append(name)
    dealt = assign_folds({g: len(v) for g, v in groups.items()}, k)
    return [[n for g in sorted(fold) for n in sorted(groups[g])] for fold in dealt]


def inner_split(names: list[str]) -> tuple[list[str], list[str]]:
    """(train, validation) of a fold's training sequences: every seventh kept aside (at least
    two), to choose checkpoints by; never the held-out fold."""
    ordered = sorted(names)
    val = ordered[::INNER_VAL_EVERY]
    if len(val) < 2 and len(ordered) > 2:
        val = ordered[:2]
    train = [n for n in ordered if n not in set(val)]
    return train, val


@dataclass(frozen=True)
class FoldRun:
    """What one fold hands back: the exported model and the evaluation's rows."""
    model_path: str
    rows: list[dict]


# How a fold's rows were scored; a kept fold scored otherwise has its model scored again.
SCORING = "first5m, dense ground truth re-paired, waypoints as recorded"

# (fold_dir, the fold's overrides, root, held-out names) -> rows of methods beside the fold's model
ExtraScorer = Callable[[str, tuple[str, ...], str, list[str]], list[dict]]


def run_crossval(config_path: str, overrides: tuple[str, ...], k: int,
                 train_fold: Callable[[str, tuple[str, ...]], str],
                 evaluate_fold: Callable[[str, str, list[str]], list[dict]],
                 log: Callable[[str], None], only_folds: tuple[int, ...] = (), dense: bool = True,
                 extra_methods: tuple[str, ...] = (), score_extra: ExtraScorer | None = None) -> dict:
    """Cross-validate the recipe ``config_path``. ``train_fold(out_dir, overrides)`` trains and
    exports one fold's model and returns its ONNX path; ``evaluate_fold(model, root, names)``
    scores it (and the baselines) on the held-out names, one row per method and sequence. Folds
    whose ``fold_K/rows.json`` exists are kept (a run resumes). ``dense=False`` folds only the
    sparse-position traces and trains every fold on the config's dense lists as they are (for a
    recipe's tail started from weights that already trained on them). ``score_extra`` adds the
    rows of ``extra_methods`` to each fold trained (or kept) that lacks them. Returns the results."""
    from ronin_training.config import load_config

    base = load_config(config_path, overrides)
    folds: list[list[str]] = [[] for _ in range(k)]
    if dense:
        names = sorted(set(read_list(base.data.train_list, error=ConfigError))
                       | set(read_list(base.data.val_list, error=ConfigError)))
        folds = plan_folds(names, k)
    sparse_folds: list[list[str]] = [[] for _ in range(k)]
    if base.data.sparse_root and base.data.sparse_train_list:   # sparse-position walks: folded by floor too
        pool = set(read_list(base.data.sparse_train_list, error=ConfigError))
        if base.data.sparse_val_list:
            pool |= set(read_list(base.data.sparse_val_list, error=ConfigError))
        sparse_folds = plan_folds(sorted(pool), k)
    elif not dense:
        raise ConfigError("folding only the sparse-position traces needs data.sparse_root and "
                          "data.sparse_train_list", path=config_path)
    cv_dir = os.path.join(base.out_dir, "cv")
    os.makedirs(cv_dir, exist_ok=True)
    rows: list[dict] = []
    for index, test in enumerate(folds):
        fold_dir = os.path.join(cv_dir, f"fold_{index}")
        done_path = os.path.join(fold_dir, "rows.json")
        if only_folds and index not in only_folds:
            continue
        fold_overrides = overrides + (f'run.out_dir="{os.path.join(fold_dir, "run")}"',)
        sparse_test = sparse_folds[index]
        fresh = not os.path.exists(done_path)
        rescored = False
        if not fresh:
            with open(done_path, encoding="utf-8") as handle:
                fold_rows = json.load(handle)
            log(f"fold {index}: already done")
            model = os.path.join(fold_dir, "model.onnx")
            if any(r.get("scored") != SCORING for r in fold_rows) and os.path.exists(model):
                log(f"fold {index}: scored otherwise than {SCORING!r}: scoring its model again")
                fold_rows = _score_fold(index, base, test, sparse_test, partial(evaluate_fold, model))
                rescored = True
        else:
            os.makedirs(fold_dir, exist_ok=True)
            if dense:
                train, val = inner_split([n for f, fold in enumerate(folds) if f != index for n in fold])
                _write_lists(fold_dir, {"train.txt": train, "val.txt": val, "test.txt": test})
                log(f"fold {index}: {len(train)} training, {len(val)} validation, {len(test)} held-out sequences "
                    f"({', '.join(sorted({group_of(n) for n in test}))})")
                fold_overrides += (f'data.train_list="{os.path.join(fold_dir, "train.txt")}"',
                                   f'data.val_list="{os.path.join(fold_dir, "val.txt")}"')
            if sparse_test:
                s_train, s_val = inner_split([n for f, fold in enumerate(sparse_folds) if f != index for n in fold])
                _write_lists(fold_dir, {"sparse_train.txt": s_train, "sparse_val.txt": s_val,
                                        "sparse_test.txt": sparse_test})
                log(f"  sparse positions: {len(s_train)} training, {len(s_val)} validation, {len(sparse_test)} "
                    f"held-out traces ({', '.join(sorted({group_of(n) for n in sparse_test}))})")
                fold_overrides += (f'data.sparse_train_list="{os.path.join(fold_dir, "sparse_train.txt")}"',
                                   f'data.sparse_val_list="{os.path.join(fold_dir, "sparse_val.txt")}"')
            model = train_fold(fold_dir, fold_overrides)
            fold_rows = _score_fold(index, base, test, sparse_test, partial(evaluate_fold, model))
        missing = [m for m in extra_methods if not any(r["method"] == m for r in fold_rows)]
        if missing and score_extra is not None:
            log(f"fold {index}: scoring {', '.join(missing)}")
            fold_rows += [row for row in _score_fold(index, base, test, sparse_test,
                                                     partial(score_extra, fold_dir, fold_overrides))
                          if row["method"] in missing]
        if fresh or rescored or missing:
            with open(done_path, "w", encoding="utf-8") as handle:
                json.dump(fold_rows, handle)
        rows += fold_rows
    results = {"config": config_path, "overrides": list(overrides), "folds": folds if dense else sparse_folds,
               "sparse_folds": sparse_folds, "dense": dense,
               "rows": rows, "summary": summarise(rows, len(folds))}
    with open(os.path.join(cv_dir, "results.json"), "w", encoding="utf-8") as handle:
        json.dump(results, handle, indent=1)
    with open(os.path.join(cv_dir, "table.md"), "w", encoding="utf-8") as handle:
        handle.write(table(results))
    return results


def _score_fold(index: int, base, test: list[str], sparse_test: list[str],
                evaluate: Callable[[str, list[str]], list[dict]]) -> list[dict]:
    """Fold ``index``'s rows, ``evaluate(root, names)`` on its held-out dense walks and traces."""
    rows = []
    for root, names, dataset in ((base.data.root, test, "dense"), (base.data.sparse_root, sparse_test, "sparse")):
        if names:
            rows += [dict(row, fold=index, category=category_of(row["sequence"]), dataset=dataset, scored=SCORING)
                     for row in evaluate(root, names)]
    return rows


def _write_lists(fold_dir: str, lists: dict[str, list[str]]) -> None:
    """One sequence list per file name in ``fold_dir``, a name a line."""
    for file_name, listed in lists.items():
        with open(os.path.join(fold_dir, file_name), "w", encoding="utf-8") as handle:
            handle.write("\n".join(listed) + "\n")


def _stats(values: list[float]) -> dict:
    arr = np.asarray([v for v in values if v is not None and math.isfinite(v)], dtype=np.float64)
    if arr.size == 0:
        return {"n": 0}
    return {"n": int(arr.size), "mean": float(arr.mean()), "std": float(arr.std(ddof=1)) if arr.size > 1 else 0.0,
            "median": float(np.median(arr))}


def _fold_se(values: list[float]) -> float:
    """The standard error of a mean over folds: their std / sqrt K."""
    return float(np.std(values, ddof=1) / math.sqrt(len(values))) if len(values) > 1 else float("nan")


# The walker's mean speed (true path length / scored duration, m/s) binned for the length table.
SPEED_BINS_M_S = (0.0, 0.8, 1.0, 1.2, 1.4, float("inf"))
SPEED_BIN_LABELS = tuple(f"under {hi:.1f} m/s" if lo == 0 else f"{lo:.1f} m/s and over" if math.isinf(hi)
                         else f"{lo:.1f}-{hi:.1f} m/s" for lo, hi in zip(SPEED_BINS_M_S[:-1], SPEED_BINS_M_S[1:]))


def speed_bin(row: dict) -> str | None:
    """``row``'s walker speed bin ("1.0-1.2 m/s"), or None where the row has no length or duration."""
    length, duration = row.get("length_m"), row.get("duration_s")
    if not length or not duration:
        return None
    index = int(np.searchsorted(SPEED_BINS_M_S, length / duration, side="right")) - 1
    return SPEED_BIN_LABELS[index] if 0 <= index < len(SPEED_BIN_LABELS) else None


def summarise(rows: list[dict], folds: int) -> dict:
    """Per method and category: ATE / RTE mean, std and median over sequences, the median path
    length ratio; per method overall: the same, plus the standard error of the mean over folds
    (the std of the fold means / sqrt K)."""
    out: dict[str, dict] = {}
    failed = list({r["sequence"]: r for r in rows if r["method"] == FAILED}.values())   # once per sequence
    if failed:   # sequences that could not be scored: counted per category, never averaged
        out[FAILED] = {c: {"count": sum(r["category"] == c for r in failed)}
                       for c in sorted({r["category"] for r in failed})}
        for r in failed:
            label = ALL[r.get("dataset", "dense")]
            out[FAILED].setdefault(label, {"count": 0})["count"] += 1
    for method in sorted({r["method"] for r in rows} - {FAILED}):
        mine = [r for r in rows if r["method"] == method]
        cats: dict[str, dict] = {}
        for category in sorted({r["category"] for r in mine}):
            part = [r for r in mine if r["category"] == category]
            cats[category] = {"ate_m": _stats([r["ate_m"] for r in part]), "rte_m": _stats([r["rte_m"] for r in part]),
                              "length_ratio": _stats([r.get("length_ratio") for r in part])}
        for dataset in sorted({r.get("dataset", "dense") for r in mine}):
            part = [r for r in mine if r.get("dataset", "dense") == dataset]
            fold_means = [float(np.mean([r["ate_m"] for r in part if r["fold"] == f]))
                          for f in range(folds) if any(r["fold"] == f for r in part)]
            fold_rte = [float(np.mean([r["rte_m"] for r in part if r["fold"] == f]))
                        for f in range(folds) if any(r["fold"] == f for r in part)]
            cats[ALL[dataset]] = {"ate_m": _stats([r["ate_m"] for r in part]),
                                  "rte_m": _stats([r["rte_m"] for r in part]),
                                  "length_ratio": _stats([r.get("length_ratio") for r in part]),
                                  "length_ratio_by_speed": {
                                      b: _stats([r.get("length_ratio") for r in part if speed_bin(r) == b])
                                      for b in SPEED_BIN_LABELS if any(speed_bin(r) == b for r in part)},
                                  "fold_ate_m": fold_means, "fold_rte_m": fold_rte,
                                  "fold_se_ate_m": _fold_se(fold_means), "fold_se_rte_m": _fold_se(fold_rte)}
        out[method] = cats
    return out


def table(results: dict) -> str:
    """Markdown: per category and method, ATE / RTE mean +- std (n) and the median length ratio."""
    summary = results["summary"]
    methods = sorted(m for m in summary if m != FAILED)
    failed = summary.get(FAILED, {})
    alls = [a for a in ALL.values() if any(a in summary[m] for m in methods)]
    categories = sorted({c for m in methods for c in summary[m] if c not in alls}) + alls
    lines = [f"Cross-validation of `{results['config']}` over {len(results['folds'])} folds "
             f"({', '.join(results['overrides']) or 'the recipe as written'}); ATE / RTE in metres, "
             "mean +- std over the sequences, and the median ratio of predicted to true path length; failed: "
             "sequences no method could score (too short to score at their fixes, unreadable).", "",
             "| category | failed | " + " | ".join(methods) + " |", "| --- | ---: |" + " ---: |" * len(methods)]
    for category in categories:
        cells = [str(failed[category]["count"]) if category in failed else "-"]
        for m in methods:
            s = summary[m].get(category)
            if not s or not s["ate_m"].get("n"):
                cells.append("-")
                continue
            a, r, q = s["ate_m"], s["rte_m"], s["length_ratio"]
            ratio = f", length {q['median']:.2f}" if q.get("n") else ""
            cells.append(f"{a['mean']:.2f} +- {a['std']:.2f} / {r['mean']:.2f} +- {r['std']:.2f} (n {a['n']}{ratio})")
        lines.append(f"| {category} | " + " | ".join(cells) + " |")
    lines.append("")
    for m in methods:
        for label in alls:
            if label not in summary[m]:
                continue
            s = summary[m][label]
            means = ", ".join(f"{v:.2f}" for v in s["fold_ate_m"])
            lines.append(f"- {m}, {label}: fold means ATE {means}; standard error over folds "
                         f"{s['fold_se_ate_m']:.3f} m (ATE), {s['fold_se_rte_m']:.3f} m (RTE).")
    for label in alls:
        bins = [b for b in SPEED_BIN_LABELS
                if any(b in summary[m].get(label, {}).get("length_ratio_by_speed", {}) for m in methods)]
        if not bins:
            continue
        lines += ["", f"{label}: median predicted / true path length by the walker's mean speed (true path "
                      "length over the scored time; 1.00 is right), and the sequences in each bin.", "",
                  "| walker speed | " + " | ".join(methods) + " |", "| --- |" + " ---: |" * len(methods)]
        for b in bins:
            cells = []
            for m in methods:
                q = summary[m].get(label, {}).get("length_ratio_by_speed", {}).get(b, {})
                cells.append(f"{q['median']:.2f} (n {q['n']})" if q.get("n") else "-")
            lines.append(f"| {b} | " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


def compare(a: dict, b: dict, method_a: str | None = None, method_b: str | None = None) -> list[str]:
    """Lines comparing two cross-validations on the same folds: per category the mean ATE / RTE of
    B minus A, and overall the fold-paired difference with its standard error."""
    if a["folds"] != b["folds"]:
        raise ConfigError("the two runs do not share their folds")
    ma = method_a or next(x for x in sorted(a["summary"]) if x not in ("pdr", "baseline", FAILED))
    mb = method_b or next(x for x in sorted(b["summary"]) if x not in ("pdr", "baseline", FAILED))
    for method, run in ((ma, a), (mb, b)):
        if method not in run["summary"]:
            raise ConfigError(f"no method {method!r} in {run['config']} (methods: {', '.join(sorted(run['summary']))})")
    out = [f"B ({b['config']}, {mb}) minus A ({a['config']}, {ma}); negative is better for B"]
    for category in sorted(set(a["summary"][ma]) & set(b["summary"][mb])):
        sa, sb = a["summary"][ma][category], b["summary"][mb][category]
        if sa["ate_m"].get("n") and sb["ate_m"].get("n"):
            out.append(f"  {category:<16} ATE {sb['ate_m']['mean'] - sa['ate_m']['mean']:+.3f}  "
                       f"RTE {sb['rte_m']['mean'] - sa['rte_m']['mean']:+.3f}")
    for label in ALL.values():   # each dataset's fold means, paired fold by fold
        if label not in a["summary"][ma] or label not in b["summary"][mb]:
            continue
        for key, name in (("fold_ate_m", "ATE"), ("fold_rte_m", "RTE")):
            fa, fb = np.asarray(a["summary"][ma][label][key]), np.asarray(b["summary"][mb][label][key])
            if fa.size != fb.size or fa.size == 0:
                continue
            da = fb - fa
            se = float(np.std(da, ddof=1) / math.sqrt(da.size)) if da.size > 1 else float("nan")
            verdict = ("B is better by more than its standard error" if da.mean() < -se else
                       "B is worse by more than its standard error" if da.mean() > se else "no difference shown")
            out.append(f"  {label}: fold-paired {name} difference {da.mean():+.3f} m, standard error {se:.3f} m "
                       f"({da.size} folds): {verdict}")
    return out


def evaluation_rows(model_path: str, root: str, names: list[str], threads: int | None = 1,
                    baseline: str | None = None) -> list[dict]:
    """The held-out fold's rows for the fold's model and PDR (and the ``baseline`` model, method
    ``baseline``: one that never trained on the held-out walks), through ``ronin evaluate``'s code."""
    from ronin_cli.predict import PredictConfig

    configs = [("model", PredictConfig(method="model", model=model_path, heading="off", threads=threads)),
               ("pdr", PredictConfig(method="pdr", heading="off"))]
    if baseline:
        configs.append(("baseline", PredictConfig(method="model", model=baseline, heading="off", threads=threads)))
    return _method_rows(configs, root, names)


def _method_rows(configs: list, root: str, names: list[str]) -> list[dict]:
    """One row per (method, ``PredictConfig``) of ``configs`` and sequence, failures as ``FAILED``
    rows; scored as ``SCORING`` says."""
    from ronin_cli.evaluate import evaluate_methods

    rows = []
    for method, config in configs:
        done = evaluate_methods([config], root, "first5m", names=names, sync_gt=True)
        for r in done.results:
            row = r.row()
            rows.append({"sequence": row["sequence"], "method": method, "ate_m": row["ate_m"], "rte_m": row["rte_m"],
                         "length_m": row.get("length_m"), "duration_s": row.get("duration_s"),
                         "pred_length_m": row.get("pred_length_m"),
                         "length_ratio": row.get("length_ratio"),
                         "gt_lag_removed_s": r.gt_lag_s if r.gt_lag_removed else None})
        for name, error in done.failures:   # every failure is counted (summarise counts a sequence once)
            rows.append({"sequence": name, "method": FAILED, "ate_m": float("nan"), "rte_m": float("nan"),
                         "error": f"{method}: {error}"})
    return rows


def main() -> None:
    parser = argparse.ArgumentParser(description=compare.__doc__)
    parser.add_argument("a", help="results.json of the current recipe")
    parser.add_argument("b", nargs="?", help="results.json of the candidate (default: A itself, two of its methods)")
    parser.add_argument("--method-a", help="A's method (default: its network; 'baseline' for --baseline's model)")
    parser.add_argument("--method-b", help="B's method (default: its network)")
    args = parser.parse_args()
    with open(args.a, encoding="utf-8") as ha:
        a = json.load(ha)
    b = a
    if args.b:
        with open(args.b, encoding="utf-8") as hb:
            b = json.load(hb)
    print("\n".join(compare(a, b, args.method_a, args.method_b)))


if __name__ == "__main__":
    main()


__all__ = ["category_of", "compare", "group_of", "plan_folds", "run_crossval"]


def train_and_export(config_path: str, fold_dir: str, overrides: tuple[str, ...],
                     log: Callable[[str], None], init: str | None = None, from_stage: str | None = None) -> str:
    """Train one fold of ``config_path`` (its overrides name the fold's lists and folder; a staged
    recipe from ``from_stage`` on, starting from ``init``) and export it as the recipe's
    ``[export]`` table says; returns ``fold_dir/model.onnx``."""
    from ronin_training.stages import train_config_or_recipe

    checkpoint = train_config_or_recipe(config_path, overrides, log, init=init, from_stage=from_stage)
    model = os.path.join(fold_dir, "model.onnx")
    export_as_recipe(config_path, checkpoint, model, log)
    return model


def export_as_recipe(config_path: str, checkpoint: str, model: str, log: Callable[[str], None]) -> None:
    """Export ``checkpoint`` to the ONNX file ``model`` as the recipe's ``[export]`` table says."""
    from ronin_export.pipeline import ExportOptions, export_model
    from ronin_training.stages import export_settings

    settings = export_settings(config_path)
    for line in export_model(checkpoint, model, ExportOptions(stride=settings.stride,
                                                             direction_span_s=settings.direction_span_s), log=log):
        log(line)
    if settings.frame:
        from ronin_export.heading_frame import set_heading_frame

        set_heading_frame(model, settings.frame)


def reused_start(config_path: str, overrides: tuple[str, ...], reuse_dir: str, from_stage: str,
                 fold_dir: str) -> str:
    """The checkpoint a fold of a recipe's tail (``from_stage`` on) starts from: the one the stage
    before ``from_stage`` handed on in the same fold of the earlier cross-validation whose
    ``run.out_dir`` is ``reuse_dir``. That fold must hold out the same walks (its lists are compared)."""
    from ronin_training.stages import handed_on, load_recipe

    fold = os.path.basename(os.path.normpath(fold_dir))
    earlier = os.path.join(reuse_dir, "cv", fold)
    for name in ("test.txt", "sparse_test.txt"):
        mine, theirs = os.path.join(fold_dir, name), os.path.join(earlier, name)
        if os.path.exists(mine) != os.path.exists(theirs) or (
                os.path.exists(mine) and read_list(mine, error=ConfigError) != read_list(theirs, error=ConfigError)):
            raise ConfigError(f"{fold} of {reuse_dir} does not hold out the same walks ({name})", path=theirs,
                              hint="Reuse a cross-validation of the same lists and the same --folds K")
    recipe = load_recipe(config_path, overrides + (f'run.out_dir="{os.path.join(earlier, "run")}"',))
    names = [s.name for s in recipe.stages] if recipe is not None else []
    if recipe is None or from_stage not in names or names.index(from_stage) == 0:
        raise ConfigError(f"--reuse-folds needs a staged recipe and a --from-stage after its first stage "
                          f"(stages: {', '.join(names) or 'none'})", path=config_path)
    checkpoint = handed_on(recipe.stages[names.index(from_stage) - 1], None)
    if not os.path.exists(checkpoint):
        raise ConfigError(f"{fold} of {reuse_dir} has no checkpoint to start {from_stage!r} from", path=checkpoint)
    return checkpoint


def stage_method(stage: str) -> str:
    """The method name of a recipe stage's weights scored beside its end (``stage:NAME``)."""
    return f"stage:{stage}"


def stage_scorer(config_path: str, stages: tuple[str, ...], log: Callable[[str], None],
                 threads: int | None = None) -> ExtraScorer:
    """An ``ExtraScorer`` that scores the weights each of ``stages`` handed on in a fold's run
    (exported once to ``fold_dir/stage_NAME.onnx``) as method ``stage:NAME``."""
    from ronin_cli.predict import PredictConfig
    from ronin_training.stages import handed_on, load_recipe

    recipe = load_recipe(config_path)
    known = [s.name for s in recipe.stages] if recipe is not None else []
    unknown = [s for s in stages if s not in known]
    if unknown:
        raise ConfigError(f"--score-stage {', '.join(unknown)}: not a stage of this recipe "
                          f"(stages: {', '.join(known) or 'none, it is not a staged recipe'})", path=config_path)

    def score(fold_dir: str, fold_overrides: tuple[str, ...], root: str, names: list[str]) -> list[dict]:
        fold_recipe = load_recipe(config_path, fold_overrides)
        assert fold_recipe is not None
        configs = []
        for stage in fold_recipe.stages:
            if stage.name not in stages:
                continue
            model = os.path.join(fold_dir, f"stage_{stage.name}.onnx")
            if not os.path.exists(model):
                checkpoint = handed_on(stage, None)
                if not os.path.exists(checkpoint):
                    raise ConfigError(f"the fold has no {stage.name!r} checkpoint to score", path=checkpoint)
                export_as_recipe(config_path, checkpoint, model, log)
            configs.append((stage_method(stage.name),
                            PredictConfig(method="model", model=model, heading="off", threads=threads)))
        return _method_rows(configs, root, names)

    return score
