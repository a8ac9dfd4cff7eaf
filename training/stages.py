"""Staged recipes: one config file that trains a network in several stages, each starting from the
weights the stage before it ended with (``ronin train --config configs/resnet.toml``).

A recipe is a config with ``[[stage]]`` tables. The file's own ``[data]``, ``[model]``, ``[optim]``
and ``[run]`` tables are shared; each stage names itself (``name``), says which of its checkpoints
the next stage starts from (``take``: ``best``, the lowest validation loss, or ``last``) and
overrides any keys in its own ``data`` / ``model`` / ``optim`` sub-tables. Stage ``k`` trains in
``run.out_dir/<name>``. ``[run] init`` names weights the first stage starts from. A ``[simulate]``
table (``out_dir``, ``subjects``, ``minutes``, ``seed``, ``rate_hz``, optional ``placements``)
describes simulated walks a stage mixes in: they are written first where that folder has no
``train.txt`` yet. An ``[export]`` table (``stride``, ``direction_span_s``, ``frame``) says how the
trained network is exported (``export_settings``; cross-validation exports each fold's model so).
"""

from __future__ import annotations

import os
from collections.abc import Callable, Sequence
from dataclasses import dataclass

from ronin_cli.errors import ConfigError
from ronin_training.config import TrainConfig, load_config, read_tables

TAKES = ("best", "last")
SIMULATE_KEYS = ("out_dir", "subjects", "minutes", "seed", "rate_hz", "placements", "speed_range_m_s")
EXPORT_KEYS = ("stride", "direction_span_s", "frame")


@dataclass(frozen=True)
class Stage:
    name: str
    take: str                 # which checkpoint the next stage starts from: best | last
    config: TrainConfig


@dataclass(frozen=True)
class Recipe:
    path: str
    stages: tuple[Stage, ...]
    init: str | None          # weights the first stage starts from
    simulate: dict | None     # simulated walks to write before training


def load_recipe(path: str, overrides: tuple[str, ...] = (), arch: str | None = None) -> Recipe | None:
    """The staged recipe in ``path``, or None for a plain (one-stage) config. ``overrides``
    (``section.key=value``) apply to every stage."""
    tables = read_tables(path)
    raw_stages = tables.get("stage")
    if not raw_stages:
        return None
    if not isinstance(raw_stages, list):
        raise ConfigError("stage must be an array of tables ([[stage]])", path=path)
    names = [s.get("name") for s in raw_stages]
    if any(not isinstance(n, str) or not n for n in names) or len(set(names)) != len(names):
        raise ConfigError(f"every [[stage]] needs its own name (got {names})", path=path)
    stages = []
    for raw in raw_stages:
        take = raw.get("take", "best")
        if take not in TAKES:
            raise ConfigError(f"stage {raw['name']!r}: take must be one of {', '.join(TAKES)}, got {take!r}",
                              path=path)
        stages.append(Stage(raw["name"], take, load_config(path, overrides, arch, stage=raw["name"])))
    simulate = tables.get("simulate")
    if simulate is not None:
        unknown = sorted(set(simulate) - set(SIMULATE_KEYS))
        if unknown or "out_dir" not in simulate:
            raise ConfigError(f"[simulate] needs out_dir; known keys {', '.join(SIMULATE_KEYS)} (unknown: {unknown})",
                              path=path)
    init = tables.get("run", {}).get("init")
    return Recipe(path, tuple(stages), init, simulate)


def write_simulated(simulate: dict, log: Callable[[str], None]) -> None:
    """Write the recipe's simulated walks unless their folder already has a ``train.txt``."""
    out_dir = simulate["out_dir"]
    if os.path.exists(os.path.join(out_dir, "train.txt")):
        return
    from ronin_cli.choices import PLACEMENTS
    from ronin_cli.simulate import simulate_dataset

    log(f"writing simulated walks to {out_dir}")
    simulate_dataset(out_dir, int(simulate.get("subjects", 10)), float(simulate.get("minutes", 30.0)),
                     int(simulate.get("seed", 0)), float(simulate.get("rate_hz", 100.0)),
                     placements=tuple(simulate.get("placements", PLACEMENTS)),
                     speed_range_m_s=simulate.get("speed_range_m_s"))


def run_recipe(recipe: Recipe, train_stage: Callable[[TrainConfig, str | None], str],
               log: Callable[[str], None], from_stage: str | None = None, init: str | None = None) -> str:
    """Train the stages of ``recipe`` one after another; ``train_stage(config, init)`` trains one
    and returns its best checkpoint. ``from_stage`` skips the stages before it (they start from
    ``init``, or from the skipped stage's checkpoint in its folder). Returns the checkpoint the
    last stage hands on."""
    names = [s.name for s in recipe.stages]
    start = 0
    if from_stage is not None:
        if from_stage not in names:
            raise ConfigError(f"no stage named {from_stage!r} (stages: {', '.join(names)})", path=recipe.path)
        start = names.index(from_stage)
    weights = init or (recipe.init if start == 0 else None)
    if start > 0 and weights is None:
        weights = handed_on(recipe.stages[start - 1], None)
        if not os.path.exists(weights):
            raise ConfigError(f"stage {names[start - 1]!r} has no checkpoint to start {from_stage!r} from",
                              path=weights, hint="Pass --init WEIGHTS, or train the earlier stages first")
    check_sparse_lists(recipe.stages[start:], recipe.path)
    if recipe.simulate is not None:
        write_simulated(recipe.simulate, log)
    for stage in recipe.stages[start:]:
        log(f"stage {stage.name}: {stage.config.optim.epochs} epochs at lr {stage.config.optim.lr:g}"
            + (f", from {weights}" if weights else ""))
        best = train_stage(stage.config, weights)
        weights = handed_on(stage, best)
    assert weights is not None
    return weights


def check_sparse_lists(stages: Sequence[Stage], path: str) -> None:
    """Refuse, before the first stage trains, a recipe whose later stage needs sparse-position
    traces that are not there (hours of earlier stages would otherwise end in that error)."""
    for stage in stages:
        data = stage.config.data
        if stage.config.optim.sparse_weight <= 0:
            continue
        for listed in (data.sparse_train_list, data.sparse_val_list):
            if listed and not os.path.exists(listed):
                raise ConfigError(f"stage {stage.name!r} trains on the sparse positions listed in {listed}, "
                                  "which does not exist", path=path,
                                  hint="Prepare them first: ronin prepare indoor-location REPO -o runs/ilc "
                                       "(docs/training.md, 'Sparse positions')")


def handed_on(stage: Stage, best: str | None) -> str:
    """The checkpoint of ``stage`` the next stage starts from."""
    if stage.take == "best":
        return best or os.path.join(stage.config.out_dir, "best.pt")
    return os.path.join(stage.config.out_dir, "latest.pt")


@dataclass(frozen=True)
class ExportSettings:
    stride: int | None = None              # frames between windows stored in the model
    direction_span_s: float | None = None  # ronin.direction_span_s
    frame: str | None = None               # ronin.frame set after export (device_heading_flip)


def export_settings(path: str) -> ExportSettings:
    """The ``[export]`` table of the config at ``path`` (defaults where it has none)."""
    table = read_tables(path).get("export", {})
    unknown = sorted(set(table) - set(EXPORT_KEYS))
    if unknown:
        raise ConfigError(f"[export]: unknown key(s) {unknown} (known: {', '.join(EXPORT_KEYS)})", path=path)
    return ExportSettings(stride=table.get("stride"), direction_span_s=table.get("direction_span_s"),
                          frame=table.get("frame"))


def train_config_or_recipe(config_path: str, overrides: tuple[str, ...], log: Callable[[str], None],
                           init: str | None = None, command: str | None = None,
                           from_stage: str | None = None) -> str:
    """Train what ``config_path`` describes (a staged recipe from ``from_stage`` on, a one-run
    config, or RIDI) with ``overrides``; returns the checkpoint its last stage hands on (RIDI: its
    ``ridi.npz``)."""
    from ronin_training.registry import architecture

    recipe = load_recipe(config_path, overrides)
    if recipe is None:
        config = load_config(config_path, overrides)
        if architecture(config.model.arch).trainer == "sklearn":
            from ronin_training.ridi import train_ridi

            return train_ridi(config, log=log)
        from ronin_training.train import train

        return train(config, log=log, init=init, command=command).best_checkpoint
    from ronin_training.train import train

    trained_afresh = False   # once a stage trains from the start, the stages after it cannot be kept

    def one_stage(config: TrainConfig, weights: str | None) -> str:
        nonlocal trained_afresh
        progress = None if trained_afresh else stage_progress(config)
        if progress is not None and progress.done:
            log(f"  kept: {config.out_dir} already holds its {progress.epoch} epochs (delete it to retrain)")
            return os.path.join(config.out_dir, "best.pt")
        if progress is not None:
            log(f"  resuming {progress.path} at epoch {progress.epoch} batch {progress.batch_index}")
            restart = tuple(f"optim.{key}={getattr(config.optim, key)}" for key in _RESTART_FREE)
            return train(config, resume=progress.path, log=log, resume_overrides=restart,
                         command=command).best_checkpoint
        trained_afresh = True
        return train(config, log=log, init=weights, command=command).best_checkpoint

    return run_recipe(recipe, one_stage, log, from_stage=from_stage, init=init)


@dataclass(frozen=True)
class StageProgress:
    path: str          # the stage's latest.pt
    epoch: int         # epochs finished (the checkpoint's epoch)
    batch_index: int   # batches into the next epoch
    done: bool         # every epoch of the stage is finished


# keys that may change between an interrupted run and its restart without changing what it trains
_RESTART_FREE = ("max_minutes", "threads", "checkpoint_minutes")


def stage_progress(config: TrainConfig) -> StageProgress | None:
    """How far an earlier run of this very stage got: its ``latest.pt`` when that checkpoint was
    written with the same config (data, model and optimiser settings; the time limit and thread
    count may differ; keys the checkpoint predates count at their defaults), else None (the stage
    trains from the start)."""
    from ronin_training.config import config_to_dict
    from ronin_training.train import load_checkpoint

    path = os.path.join(config.out_dir, "latest.pt")
    if not os.path.exists(path):
        return None
    try:
        state = load_checkpoint(path)
    except Exception:   # a torn or foreign file: train afresh rather than fail
        return None
    saved, wanted = state.get("config"), config_to_dict(config)
    if not isinstance(saved, dict):
        return None
    # a key added to the config after the checkpoint was written trained at its default value
    defaults = config_to_dict(load_config(None, (), config.model.arch))
    for section, values in defaults.items():
        if isinstance(values, dict) and isinstance(saved.get(section), dict):
            saved[section] = {**{k: v for k, v in values.items() if k not in saved[section]}, **saved[section]}
    for values in (saved, wanted):
        for key in _RESTART_FREE:
            values.get("optim", {}).pop(key, None)
    if saved != wanted:
        return None
    epoch, batch_index = int(state["epoch"]), int(state["batch_index"])
    return StageProgress(path, epoch, batch_index, done=epoch >= config.optim.epochs and batch_index == 0)
