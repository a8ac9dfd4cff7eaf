"""Every config in configs/ loads, names its data through OXIOD_DIR (or the simulator), and trains
stage after stage in a fixed number of epochs; a staged recipe hands each stage's checkpoint on."""

from __future__ import annotations

import glob
import os

import pytest

from ronin_cli.errors import ConfigError
from ronin_training.config import load_config
from ronin_training.stages import Recipe, Stage, load_recipe, run_recipe

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
CONFIGS = sorted(glob.glob(os.path.join(ROOT, "configs", "*.toml")))
SHIPPED = {"resnet", "resnet_light", "lstm", "tcn", "ionet", "ridi", "heading"}


def test_configs_are_the_shipped_models_recipes():
    assert {os.path.splitext(os.path.basename(p))[0] for p in CONFIGS} == SHIPPED
    for name in SHIPPED - {"ridi"}:
        assert os.path.exists(os.path.join(ROOT, "models", f"ronin_{name}.onnx")), name


@pytest.mark.parametrize("path", CONFIGS, ids=lambda p: os.path.basename(p))
def test_every_config_loads_and_names_its_data_portably(path, monkeypatch):
    monkeypatch.setenv("OXIOD_DIR", "/data/oxiod")
    recipe = load_recipe(path)
    configs = [s.config for s in recipe.stages] if recipe else [load_config(path)]
    for config in configs:
        for where in (config.data.root, config.data.train_list, config.data.val_list):
            assert where.startswith(("/data/oxiod", "runs/")), where
        assert "shared" not in config.data.root
        assert config.optim.max_minutes == 0, "a recipe stops by epochs, never by the clock"
        if config.model.arch != "ridi":   # scikit-learn: one pass, no epochs
            assert 1 <= config.optim.epochs < 100, "every stage states its epochs"
    if recipe:
        assert len({c.out_dir for c in configs}) == len(configs)
        if any(c.data.mix_root for c in configs):
            assert recipe.simulate and recipe.simulate["out_dir"] in {c.data.mix_root for c in configs}


def test_a_config_without_its_dataset_variable_says_so(monkeypatch):
    monkeypatch.delenv("OXIOD_DIR", raising=False)
    with pytest.raises(ConfigError, match="OXIOD_DIR is not set"):
        load_config(os.path.join(ROOT, "configs", "ridi.toml"))


def test_a_recipe_trains_its_stages_in_order_each_from_the_last(tmp_path, monkeypatch):
    monkeypatch.setenv("OXIOD_DIR", str(tmp_path))
    (tmp_path / "all.txt").write_text("site1_F1_" + "0" * 24 + ".txt\n")   # the prepared traces' list
    recipe = load_recipe(os.path.join(ROOT, "configs", "resnet.toml"),
                         (f"run.out_dir={tmp_path / 'r'}", f'data.sparse_train_list="{tmp_path / "all.txt"}"'))
    assert recipe is not None
    recipe = Recipe(recipe.path, recipe.stages, init="start.pt", simulate=None)
    calls = []

    def fake_stage(config, weights):
        calls.append((os.path.basename(config.out_dir), weights, config.optim.lr, config.data.mix_root))
        return os.path.join(config.out_dir, "best.pt")

    final = run_recipe(recipe, fake_stage, log=lambda _m: None)
    names = [c[0] for c in calls]
    assert names == ["oxiod", "speed", "heading_dropout", "speed_range", "placements", "settle",
                     "waypoints", "waypoints_settle"]
    assert calls[0][1] == "start.pt"
    assert calls[1][1].endswith("oxiod/best.pt")          # take = best
    assert calls[5][1].endswith("placements/latest.pt")   # take = last
    assert final.endswith("waypoints_settle/latest.pt")
    assert calls[5][2] == pytest.approx(3e-6) and calls[4][3] and not calls[0][3]
    # only the last two stages train on the sparse positions, with a bounded yaw and the device's orientation
    weights = [s.config.optim.sparse_weight for s in recipe.stages]
    assert weights == [0.0] * 6 + [1.0, 1.0]
    assert all(s.config.data.sparse_orientation == "device" and s.config.optim.sparse_max_yaw_deg == 20.0
               for s in recipe.stages[6:])


def test_from_stage_needs_weights_or_the_earlier_stage(tmp_path, monkeypatch):
    monkeypatch.setenv("OXIOD_DIR", str(tmp_path))
    recipe = load_recipe(os.path.join(ROOT, "configs", "lstm.toml"), (f"run.out_dir={tmp_path / 'r'}",))
    assert recipe is not None
    with pytest.raises(ConfigError, match="no checkpoint"):
        run_recipe(recipe, lambda c, w: "x", log=lambda _m: None, from_stage="latent_parts")
    calls = []
    run_recipe(recipe, lambda c, w: calls.append(w) or "b.pt", log=lambda _m: None,
               from_stage="latent_parts", init="mine.pt")
    assert calls == ["mine.pt"]
    with pytest.raises(ConfigError, match="no stage named"):
        run_recipe(recipe, lambda c, w: "x", log=lambda _m: None, from_stage="nope")


def test_a_stage_with_an_unknown_table_or_take_is_refused(tmp_path):
    bad = tmp_path / "bad.toml"
    bad.write_text('[data]\nroot = "x"\n[[stage]]\nname = "a"\ntake = "middle"\n')
    with pytest.raises(ConfigError, match="take must be one of"):
        load_recipe(str(bad))
    bad.write_text('[data]\nroot = "x"\n[[stage]]\nname = "a"\nrun = { out_dir = "y" }\n')
    with pytest.raises(ConfigError, match="unknown table"):
        load_recipe(str(bad))
    assert isinstance(Stage("a", "best", load_config(None)), Stage)


def _two_stage_recipe(tmp_path, lr_b: str = "1e-5") -> str:
    path = tmp_path / "two.toml"
    path.write_text(f'[run]\nout_dir = "{tmp_path / "r"}"\n[data]\nroot = "{tmp_path}"\ntrain_list = "t.txt"\n'
                    f'val_list = "v.txt"\n[model]\narch = "resnet"\n[optim]\nthreads = 1\n'
                    f'[[stage]]\nname = "a"\noptim = {{ epochs = 2 }}\n'
                    f'[[stage]]\nname = "b"\noptim = {{ epochs = 3, lr = {lr_b} }}\n')
    return str(path)


def _fake_training(calls):
    """A stand-in for training.train.train that writes the checkpoints a real run writes."""
    import torch

    from ronin_training.train import TrainResult, save_checkpoint

    def fake_train(config, resume=None, log=print, init=None, resume_overrides=(), progress=None, command=None):
        calls.append((os.path.basename(config.out_dir), "resume" if resume else "init", resume or init))
        os.makedirs(config.out_dir, exist_ok=True)
        model = torch.nn.Linear(2, 2)
        opt = torch.optim.Adam(model.parameters())
        sched = torch.optim.lr_scheduler.ReduceLROnPlateau(opt)
        for name in ("latest.pt", "best.pt"):
            save_checkpoint(os.path.join(config.out_dir, name), model, opt, sched, config,
                            config.optim.epochs, 0, 1, 0.1)
        return TrainResult(os.path.join(config.out_dir, "best.pt"), model, config.optim.epochs)

    return fake_train


def test_a_rerun_recipe_keeps_finished_stages_and_resumes_the_interrupted_one(tmp_path, monkeypatch):
    import torch

    from ronin_training import train as train_module
    from ronin_training.stages import stage_progress, train_config_or_recipe
    from ronin_training.train import save_checkpoint

    calls: list = []
    monkeypatch.setattr(train_module, "train", _fake_training(calls))
    path = _two_stage_recipe(tmp_path)
    train_config_or_recipe(path, (), log=lambda _m: None)
    assert [c[:2] for c in calls] == [("a", "init"), ("b", "init")]
    recipe = load_recipe(path)
    assert recipe is not None
    stage_a, stage_b = (s.config for s in recipe.stages)
    assert stage_progress(stage_a).done and stage_progress(stage_b).done

    # stage b stopped one epoch in, mid-batch: a rerun keeps a and resumes b from its checkpoint
    model = torch.nn.Linear(2, 2)
    opt = torch.optim.Adam(model.parameters())
    save_checkpoint(os.path.join(stage_b.out_dir, "latest.pt"), model, opt,
                    torch.optim.lr_scheduler.ReduceLROnPlateau(opt), stage_b, 1, 40, 1, 0.1)
    progress = stage_progress(stage_b)
    assert progress is not None and not progress.done and (progress.epoch, progress.batch_index) == (1, 40)
    calls.clear()
    train_config_or_recipe(path, ("optim.threads=2",), log=lambda _m: None)   # threads may change
    assert calls == [("b", "resume", os.path.join(stage_b.out_dir, "latest.pt"))]

    # a stage whose settings changed trains afresh, and so does every stage after a fresh one
    calls.clear()
    train_config_or_recipe(_two_stage_recipe(tmp_path, lr_b="2e-5"), (), log=lambda _m: None)
    assert [c[:2] for c in calls] == [("b", "init")]
    calls.clear()
    train_config_or_recipe(path, ("optim.batch_size=64",), log=lambda _m: None)
    assert [c[:2] for c in calls] == [("a", "init"), ("b", "init")]


def test_a_checkpoint_older_than_a_config_key_counts_it_at_its_default(tmp_path, monkeypatch):
    import torch

    from ronin_training import train as train_module
    from ronin_training.stages import stage_progress, train_config_or_recipe

    calls: list = []
    monkeypatch.setattr(train_module, "train", _fake_training(calls))
    path = _two_stage_recipe(tmp_path)
    train_config_or_recipe(path, (), log=lambda _m: None)
    recipe = load_recipe(path)
    assert recipe is not None
    stage_a = recipe.stages[0].config
    latest = os.path.join(stage_a.out_dir, "latest.pt")
    state = torch.load(latest, weights_only=False)
    del state["config"]["optim"]["stride_augment"]   # as a checkpoint written before the key existed
    torch.save(state, latest)
    assert stage_progress(stage_a) is not None and stage_progress(stage_a).done
    # ... but a value other than the default is a different stage
    changed = load_recipe(path, ("optim.stride_augment=1.3",))
    assert changed is not None and stage_progress(changed.stages[0].config) is None


def test_a_recipe_whose_later_stage_lacks_its_sparse_traces_is_refused_before_training(tmp_path):
    path = tmp_path / "sparse.toml"
    path.write_text(f'[run]\nout_dir = "{tmp_path / "r"}"\n[data]\nroot = "{tmp_path}"\ntrain_list = "t.txt"\n'
                    f'val_list = "v.txt"\nsparse_root = "{tmp_path / "ilc"}"\n'
                    f'sparse_train_list = "{tmp_path / "ilc" / "all.txt"}"\n[model]\narch = "resnet"\n'
                    f'[[stage]]\nname = "dense"\noptim = {{ epochs = 1 }}\n'
                    f'[[stage]]\nname = "waypoints"\noptim = {{ epochs = 1, sparse_weight = 0.3 }}\n')
    recipe = load_recipe(str(path))
    assert recipe is not None
    trained: list = []
    with pytest.raises(ConfigError, match="waypoints") as caught:
        run_recipe(recipe, lambda config, init: trained.append(config) or "x.pt", log=lambda _m: None)
    assert trained == [] and "ronin prepare indoor-location" in caught.value.hint
    (tmp_path / "ilc").mkdir()
    (tmp_path / "ilc" / "all.txt").write_text("site1_F1_" + "0" * 24 + ".txt\n")
    run_recipe(recipe, lambda config, init: trained.append(config) or "x.pt", log=lambda _m: None)
    assert len(trained) == 2
