"""Grouped cross-validation: folds keep a scenario, subject, device or floor on one side; each
fold trains without its held-out sequences; the table states mean and spread; a run resumes."""

from __future__ import annotations

import json
import os

import pytest

from ronin_cli.errors import ConfigError
from ronin_training.crossval import category_of, compare, group_of, inner_split, plan_folds, run_crossval

OXIOD = ([f"handheld_data1_seq{k}" for k in (2, 3, 4)] + [f"large_scale_floor1_seq{k}" for k in range(1, 11)]
         + [f"large_scale_floor4_seq{k}" for k in range(1, 13)]
         + [f"multi_devices_iPhone_5_seq{k}" for k in range(1, 7)]
         + [f"multi_users_user2_seq{k}" for k in range(6, 10)]
         + ["pocket_data1_seq5", "test_multi-attachments_handbag", "trolley_data2_seq1", "running_data1_seq6"])


def test_groups_and_categories():
    assert group_of("large_scale_floor4_seq11") == "large_scale_floor4"
    assert group_of("multi_users_user2_seq9") == "multi_users_user2"
    assert group_of("site1_F2_5dd9e7d6c5b77e0006b17306.txt") == "site1_F2"
    assert category_of("large_scale_floor1_seq3") == "office floors"
    assert category_of("test_multi-attachments_handbag") == "bag"
    assert category_of("multi_devices_nexus_5_seq2") == "other phones"
    assert category_of("site2_B1_5dd9e7d6c5b77e0006b17306.txt") == "site2_B1"


def test_folds_keep_every_group_on_one_side_and_cover_the_pool():
    folds = plan_folds(OXIOD, 4)
    assert sorted(n for f in folds for n in f) == sorted(OXIOD)
    for i, fold in enumerate(folds):
        others = {group_of(n) for j, f in enumerate(folds) if j != i for n in f}
        assert not {group_of(n) for n in fold} & others
    sizes = [len(f) for f in folds]
    assert max(sizes) - min(sizes) <= 6
    assert plan_folds(list(reversed(OXIOD)), 4) == folds   # the same folds whatever the order
    train, val = inner_split(folds[1] + folds[2])
    assert len(val) >= 2 and not set(train) & set(val)


def test_crossval_trains_each_fold_without_its_held_out_walks_and_resumes(tmp_path):
    (tmp_path / "train.txt").write_text("\n".join(OXIOD[:-6]) + "\n")
    (tmp_path / "val.txt").write_text("\n".join(OXIOD[-6:]) + "\n")
    config = tmp_path / "c.toml"
    config.write_text(f'[run]\nout_dir = "{tmp_path / "run"}"\n[data]\nroot = "{tmp_path}"\n'
                      f'train_list = "{tmp_path / "train.txt"}"\nval_list = "{tmp_path / "val.txt"}"\n')
    trained = []

    def train_fold(fold_dir, overrides):
        listed = {k: v.strip('"') for k, v in (o.split("=", 1) for o in overrides)}
        train = open(listed["data.train_list"]).read().split()
        val = open(listed["data.val_list"]).read().split()
        test = open(os.path.join(fold_dir, "test.txt")).read().split()
        assert not set(test) & (set(train) | set(val))
        assert listed["run.out_dir"].startswith(fold_dir)
        trained.append(fold_dir)
        return os.path.join(fold_dir, "model.onnx")

    def evaluate_fold(model, root, names):
        return [{"sequence": n, "method": m, "ate_m": 1.0 + 0.1 * len(n) % 3 + (m == "pdr"), "rte_m": 2.0,
                 "length_ratio": 0.9} for n in names for m in ("model", "pdr")]

    results = run_crossval(str(config), (), 3, train_fold, evaluate_fold, log=lambda _m: None)
    assert len(trained) == 3
    assert len(results["rows"]) == 2 * len(OXIOD)
    summary = results["summary"]
    assert summary["pdr"]["all"]["ate_m"]["mean"] == pytest.approx(summary["model"]["all"]["ate_m"]["mean"] + 1)
    assert set(summary["model"]) >= {"office floors", "hand-held", "bag", "all"}
    assert summary["model"]["all"]["length_ratio"]["median"] == pytest.approx(0.9)
    table = (tmp_path / "run" / "cv" / "table.md").read_text()
    assert "office floors" in table and "+-" in table and "standard error over folds" in table
    again = run_crossval(str(config), (), 3, train_fold, evaluate_fold, log=lambda _m: None)
    assert len(trained) == 3 and again["summary"] == summary          # every fold was done: nothing trains
    lines = compare(results, json.loads(json.dumps(again)))
    paired = next(line for line in lines if line.startswith("  all: fold-paired ATE"))
    assert "+0.000" in paired and "no difference shown" in paired and "(3 folds)" in paired
    worse = json.loads(json.dumps(again))
    worse["summary"]["model"]["all"]["fold_ate_m"] = [x + 0.5 + 0.01 * k for k, x in
                                                     enumerate(worse["summary"]["model"]["all"]["fold_ate_m"])]
    assert "worse by more than its standard error" in next(
        line for line in compare(results, worse) if line.startswith("  all: fold-paired ATE"))


def _dense_and_sparse_recipe(tmp_path):
    """A config over the OXIOD names (dense) and nine traces on three floors (sparse positions)."""
    traces = [f"site{s}_{f}_{k:024x}.txt" for s, f in ((1, "F1"), (1, "F2"), (2, "B1")) for k in range(3)]
    (tmp_path / "train.txt").write_text("\n".join(OXIOD[:-6]) + "\n")
    (tmp_path / "val.txt").write_text("\n".join(OXIOD[-6:]) + "\n")
    (tmp_path / "sparse.txt").write_text("\n".join(traces) + "\n")
    config = tmp_path / "c.toml"
    config.write_text(f'[run]\nout_dir = "{tmp_path / "run"}"\n[data]\nroot = "{tmp_path / "dense"}"\n'
                      f'train_list = "{tmp_path / "train.txt"}"\nval_list = "{tmp_path / "val.txt"}"\n'
                      f'sparse_root = "{tmp_path / "sparse"}"\nsparse_train_list = "{tmp_path / "sparse.txt"}"\n')
    return traces, config


def test_sparse_position_walks_are_folded_by_floor_and_scored_on_their_own(tmp_path):
    traces, config = _dense_and_sparse_recipe(tmp_path)
    seen_roots = []

    def train_fold(fold_dir, overrides):
        listed = {k: v.strip('"') for k, v in (o.split("=", 1) for o in overrides)}
        train = set(open(listed["data.sparse_train_list"]).read().split())
        test = set(open(os.path.join(fold_dir, "sparse_test.txt")).read().split())
        assert not {group_of(n) for n in train} & {group_of(n) for n in test}   # a floor on one side
        return "m.onnx"

    def evaluate_fold(model, root, names):
        seen_roots.append(os.path.basename(root))
        return [{"sequence": n, "method": "model", "ate_m": 2.0, "rte_m": 2.0} for n in names]

    results = run_crossval(str(config), (), 3, train_fold, evaluate_fold, log=lambda _m: None)
    assert seen_roots.count("sparse") == 3 and seen_roots.count("dense") == 3
    summary = results["summary"]["model"]
    assert summary["all sparse-position walks"]["ate_m"]["n"] == len(traces)
    assert summary["all"]["ate_m"]["n"] == len(OXIOD)
    assert {"site1_F1", "site1_F2", "site2_B1"} <= set(summary)


def test_a_tail_from_trained_weights_folds_only_the_sparse_walks(tmp_path):
    traces, config = _dense_and_sparse_recipe(tmp_path)
    seen_roots = []

    def train_fold(fold_dir, overrides):
        listed = {k: v.strip('"') for k, v in (o.split("=", 1) for o in overrides)}
        assert "data.train_list" not in listed and "data.val_list" not in listed   # the config's dense lists
        return "m.onnx"

    def evaluate_fold(model, root, names):
        seen_roots.append(os.path.basename(root))
        return [{"sequence": n, "method": m, "ate_m": a, "rte_m": a}
                for n in names for m, a in (("model", 2.0 + 0.1 * len(seen_roots)), ("baseline", 3.0))]

    results = run_crossval(str(config), (), 3, train_fold, evaluate_fold, log=lambda _m: None, dense=False)
    assert seen_roots == ["sparse"] * 3 and results["folds"] == results["sparse_folds"]
    summary = results["summary"]
    assert "all" not in summary["model"] and summary["model"]["all sparse-position walks"]["ate_m"]["n"] == 9
    paired = "\n".join(compare(results, results, "baseline", "model"))
    assert "B is better by more than its standard error" in paired   # 2.1-2.3 against 3.0 on every fold
    with pytest.raises(ConfigError):
        compare(results, results, "nonesuch", "model")
    config.write_text(f'[run]\nout_dir = "{tmp_path / "run2"}"\n[data]\nroot = "{tmp_path / "dense"}"\n'
                      f'train_list = "{tmp_path / "train.txt"}"\nval_list = "{tmp_path / "val.txt"}"\n')
    with pytest.raises(ConfigError, match="sparse"):
        run_crossval(str(config), (), 3, train_fold, evaluate_fold, log=lambda _m: None, dense=False)


def test_sequences_no_method_scored_are_counted_not_compared():
    from ronin_training.crossval import compare, summarise, table

    rows = [{"sequence": f"site1_F1_{k:024x}", "method": m, "ate_m": a, "rte_m": a, "fold": k % 2,
             "category": "site1_F1", "dataset": "sparse"} for k in range(4) for m, a in (("model", 3.0), ("pdr", 2.0))]
    rows += [{"sequence": f"large_scale_floor1_seq{k}", "method": m, "ate_m": a, "rte_m": a, "fold": k % 2,
              "category": "office floors", "dataset": "dense"}
             for k in range(4) for m, a in (("model", 1.0), ("pdr", 2.0))]
    rows += [{"sequence": "site1_F1_" + "f" * 24, "method": "failed", "ate_m": float("nan"), "rte_m": float("nan"),
              "fold": 0, "category": "site1_F1", "dataset": "sparse", "error": "too short"}] * 2   # model and PDR
    summary = summarise(rows, 2)
    assert summary["failed"]["site1_F1"]["count"] == 1 and summary["failed"]["all sparse-position walks"]["count"] == 1
    results = {"config": "c.toml", "overrides": [], "folds": [[], []], "summary": summary}
    text = table(results)
    assert "| site1_F1 | 1 | 3.00" in text and "| office floors | - | 1.00" in text and "nan" not in text
    assert "model" in compare(results, results)[0]     # the network, never the failed pseudo-method


def test_length_ratio_is_tabled_by_the_walkers_speed():
    from ronin_training.crossval import speed_bin, summarise, table

    # walkers at 0.7, 1.1 and 1.5 m/s (length over duration); the network short only when fast
    rows = [{"sequence": f"site1_F1_{k:024x}", "method": m, "ate_m": 1.0, "rte_m": 1.0, "fold": k % 2,
             "category": "site1_F1", "dataset": "sparse", "length_m": 60.0 * v, "duration_s": 60.0,
             "length_ratio": r}
            for k, (v, model_ratio) in enumerate([(0.7, 1.0), (1.1, 1.0), (1.5, 0.8), (1.5, 0.9)])
            for m, r in (("model", model_ratio), ("pdr", 1.1))]
    assert [speed_bin(r) for r in rows[::2]] == ["under 0.8 m/s", "1.0-1.2 m/s", "1.4 m/s and over",
                                                 "1.4 m/s and over"]
    assert speed_bin({"length_m": 10.0}) is None
    by_speed = summarise(rows, 2)["model"]["all sparse-position walks"]["length_ratio_by_speed"]
    assert list(by_speed) == ["under 0.8 m/s", "1.0-1.2 m/s", "1.4 m/s and over"]
    assert by_speed["1.4 m/s and over"]["median"] == pytest.approx(0.85) and by_speed["1.4 m/s and over"]["n"] == 2
    text = table({"config": "c.toml", "overrides": [], "folds": [[], []], "summary": summarise(rows, 2)})
    assert "| 1.4 m/s and over | 0.85 (n 2) | 1.10 (n 2) |" in text


def test_an_earlier_stage_is_scored_beside_the_folds_without_training_again(tmp_path):
    traces, config = _dense_and_sparse_recipe(tmp_path)
    trained, asked = [], []

    def train_fold(fold_dir, overrides):
        trained.append(fold_dir)
        return os.path.join(fold_dir, "model.onnx")

    def evaluate_fold(model, root, names):
        return [{"sequence": n, "method": m, "ate_m": 1.0, "rte_m": 2.0} for n in names for m in ("model", "pdr")]

    def score_extra(fold_dir, overrides, root, names):
        assert f'run.out_dir="{os.path.join(fold_dir, "run")}"' in overrides
        asked.append((fold_dir, root))
        return [{"sequence": n, "method": "stage:settle", "ate_m": 3.0, "rte_m": 4.0} for n in names]

    first = run_crossval(str(config), (), 3, train_fold, evaluate_fold, log=lambda _m: None)
    assert "stage:settle" not in first["summary"] and len(trained) == 3
    both = run_crossval(str(config), (), 3, train_fold, evaluate_fold, log=lambda _m: None,
                        extra_methods=("stage:settle",), score_extra=score_extra)
    assert len(trained) == 3                                    # the folds were kept, not trained again
    assert both["summary"]["stage:settle"]["all"]["ate_m"]["mean"] == pytest.approx(3.0)
    assert both["summary"]["stage:settle"]["all"]["ate_m"]["n"] == len(OXIOD)
    assert {root for _, root in asked} == {str(tmp_path / "dense"), str(tmp_path / "sparse")}
    again = run_crossval(str(config), (), 3, train_fold, evaluate_fold, log=lambda _m: None,
                         extra_methods=("stage:settle",), score_extra=score_extra)
    assert len(asked) == 6 and again["summary"] == both["summary"]   # scored once per fold and dataset


def test_a_stage_to_score_must_be_one_of_the_recipe(tmp_path, monkeypatch):
    from ronin_training.crossval import stage_scorer

    monkeypatch.setenv("OXIOD_DIR", str(tmp_path))

    with pytest.raises(ConfigError, match="not a stage of this recipe"):
        stage_scorer("configs/resnet.toml", ("settled",), log=lambda _m: None)
    stage_scorer("configs/resnet.toml", ("settle",), log=lambda _m: None)


def test_a_tail_reuses_each_folds_own_earlier_stage_and_refuses_other_folds(tmp_path):
    from ronin_training.crossval import reused_start

    config = tmp_path / "staged.toml"
    config.write_text(f'[run]\nout_dir = "{tmp_path / "new"}"\n[data]\nroot = "{tmp_path}"\n'
                      f'train_list = "{tmp_path / "train.txt"}"\nval_list = "{tmp_path / "val.txt"}"\n'
                      '[[stage]]\nname = "first"\ntake = "best"\n[[stage]]\nname = "tail"\ntake = "last"\n')
    earlier = tmp_path / "old" / "cv" / "fold_1"
    (earlier / "run" / "first").mkdir(parents=True)
    (earlier / "run" / "first" / "best.pt").write_bytes(b"weights")
    (earlier / "test.txt").write_text("walk_a\nwalk_b\n")
    fold_dir = tmp_path / "new" / "cv" / "fold_1"
    fold_dir.mkdir(parents=True)
    (fold_dir / "test.txt").write_text("walk_a\nwalk_b\n")
    start = reused_start(str(config), (), str(tmp_path / "old"), "tail", str(fold_dir))
    assert start == str(earlier / "run" / "first" / "best.pt")
    with pytest.raises(ConfigError, match="after its first stage"):
        reused_start(str(config), (), str(tmp_path / "old"), "first", str(fold_dir))
    (fold_dir / "test.txt").write_text("walk_a\nwalk_c\n")     # that fold trained on walk_c
    with pytest.raises(ConfigError, match="does not hold out the same walks"):
        reused_start(str(config), (), str(tmp_path / "old"), "tail", str(fold_dir))


def test_a_fold_scored_under_another_protocol_has_its_kept_model_scored_again(tmp_path):
    traces, config = _dense_and_sparse_recipe(tmp_path)
    trained, scored = [], []

    def train_fold(fold_dir, overrides):
        trained.append(fold_dir)
        model = os.path.join(fold_dir, "model.onnx")
        open(model, "wb").close()
        return model

    def evaluate_fold(model, root, names):
        scored.append(model)
        return [{"sequence": n, "method": m, "ate_m": 1.0, "rte_m": 2.0} for n in names for m in ("model", "pdr")]

    run_crossval(str(config), (), 3, train_fold, evaluate_fold, log=lambda _m: None)
    assert len(trained) == 3 and len(scored) == 6          # each fold: its dense walks and its traces
    fold_rows = tmp_path / "run" / "cv" / "fold_1" / "rows.json"
    old = [{k: v for k, v in r.items() if k != "scored"} for r in json.loads(fold_rows.read_text())]
    fold_rows.write_text(json.dumps(old))                  # as an earlier protocol left it
    again = run_crossval(str(config), (), 3, train_fold, evaluate_fold, log=lambda _m: None)
    assert len(trained) == 3 and len(scored) == 8          # fold 1 scored again, nothing trained
    assert all(r["scored"] == json.loads(fold_rows.read_text())[0]["scored"] for r in again["rows"])
