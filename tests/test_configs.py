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
    recipe = load_recipe(os.path.join(ROOT, "configs", "resnet.toml"), (f"run.out_dir={tmp_path / 'r'}",))
    assert recipe is not None
    recipe = Recipe(recipe.path, recipe.stages, init="start.pt", simulate=None)
    calls = []

    def fake_stage(config, weights):
        calls.append((os.path.basename(config.out_dir), weights, config.optim.lr, config.data.mix_root))
        return os.path.join(config.out_dir, "best.pt")

    final = run_recipe(recipe, fake_stage, log=lambda _m: None)
    names = [c[0] for c in calls]
    assert names == ["oxiod", "speed", "heading_dropout", "speed_range", "placements", "settle"]
    assert calls[0][1] == "start.pt"
    assert calls[1][1].endswith("oxiod/best.pt")          # take = best
    assert calls[5][1].endswith("placements/latest.pt")   # take = last
    assert final.endswith("settle/latest.pt")
    assert calls[5][2] == pytest.approx(3e-6) and calls[4][3] and not calls[0][3]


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
