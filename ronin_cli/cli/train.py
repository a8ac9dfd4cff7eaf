"""`ronin train`."""

from __future__ import annotations

import click

from ronin_cli.cli.options import require_torch
from ronin_cli.errors import RoninError
from ronin_training.registry import ARCHITECTURES  # a plain table: no torch, no numpy


def _train_command(config_path, arch, overrides, resume, init_path) -> str:
    """The `ronin train` command line of these options (recorded in the run's train_command.txt)."""
    import shlex

    words = ["ronin", "train"]
    for flag, value in (("--config", config_path), ("--arch", arch)):
        if value:
            words += [flag, value]
    for item in overrides:
        words += ["--set", item]
    for flag, value in (("--resume", resume), ("--init", init_path)):
        if value:
            words += [flag, value]
    return shlex.join(words)


@click.command()
@click.option("--config", "config_path", type=click.Path(exists=True, dir_okay=False), default=None,
              help="A TOML file with [run], [data], [model], [optim] tables; with [[stage]] tables, "
                   "a staged recipe trained stage after stage (configs/, docs/training.md).")
@click.option("--arch", type=click.Choice(list(ARCHITECTURES)), default=None,
              help="Architecture (overrides the config's model.arch; sets the paper's defaults).")
@click.option("--set", "overrides", multiple=True, metavar="SECTION.KEY=VALUE",
              help="Override one config value, e.g. --set optim.lr=3e-4 --set run.out_dir=runs/x.")
@click.option("--resume", type=click.Path(exists=True, dir_okay=False), default=None,
              help="Continue from a checkpoint (its saved config, with any --set optim.KEY=VALUE "
                   "applied: e.g. a new optim.max_minutes, counted from this start).")
@click.option("--init", "init_path", type=click.Path(exists=True, dir_okay=False), default=None,
              help="Start a new run from the weights of this checkpoint (fine-tuning).")
@click.option("--from-stage", default=None, metavar="NAME",
              help="A staged recipe: begin at this stage (from --init, or the earlier stage's checkpoint).")
@click.option("--folds", type=click.IntRange(min=2, max=20), default=None,
              help="Cross-validate instead: K grouped folds of the config's train + val lists, one model "
                   "per fold, scored on its held-out fold (docs/training.md).")
@click.option("--fold", "only_folds", type=click.IntRange(min=0), multiple=True,
              help="With --folds: run only this fold (repeatable; done folds are kept). With --init "
                   "or --from-stage (without --reuse-folds), only the sparse-position traces are folded.")
@click.option("--baseline", type=click.Path(exists=True, dir_okay=False), default=None,
              help="With --folds: also score this ONNX model on each held-out fold (one that never "
                   "trained on them, e.g. the current default).")
@click.option("--score-stage", "score_stages", multiple=True, metavar="NAME",
              help="With --folds and a staged recipe: also score the weights this stage handed on, "
                   "on each held-out fold (method stage:NAME: the recipe without its later stages; "
                   "repeatable; folds already done gain the rows).")
@click.option("--reuse-folds", "reuse_dir", type=click.Path(exists=True, file_okay=False), default=None,
              metavar="RUN_DIR",
              help="With --folds and --from-stage NAME: start each fold from the stage before NAME in "
                   "that earlier cross-validation of the same folds (its run.out_dir), so the dense walks "
                   "stay folded: a recipe's tail compared at the cost of the tail alone.")
def train(config_path, arch, overrides, resume, init_path, from_stage, folds, only_folds, baseline, score_stages,
          reuse_dir):
    """Train a RoNIN network (PyTorch). Checkpoints, config.toml and log.csv go to run.out_dir.

    Runs unchanged under `torchrun --nproc_per_node N -m ronin_cli.cli train ...`
    (DistributedDataParallel; gloo on CPU, nccl on GPU).
    """
    from ronin_training.config import load_config
    from ronin_training.registry import architecture
    from ronin_training.stages import load_recipe

    if folds:
        if resume:
            raise RoninError("--folds trains each fold afresh: --resume does not apply")
        _crossval(config_path, arch, overrides, folds, only_folds, init_path, from_stage, baseline,
                  tuple(score_stages), reuse_dir)
        return
    if only_folds or baseline or score_stages or reuse_dir:
        raise RoninError("--fold, --baseline, --score-stage and --reuse-folds need --folds K")
    recipe = load_recipe(config_path, tuple(overrides), arch) if config_path else None
    if recipe is not None:
        if resume:
            raise RoninError("a staged recipe starts its stages itself: resume one stage with --resume "
                             "RUN/latest.pt and no --config")
        _train_recipe(recipe, config_path, arch, overrides, init_path, from_stage)
        return
    if from_stage:
        raise RoninError("--from-stage needs a staged recipe ([[stage]] tables)", path=config_path)
    config = load_config(config_path, tuple(overrides), arch)
    if architecture(config.model.arch).trainer == "sklearn":  # RIDI: scikit-learn, no torch
        if resume or init_path:
            raise RoninError("RIDI trains in one pass: --resume / --init do not apply")
        from ronin_training.ridi import train_ridi

        click.echo(train_ridi(config, log=lambda msg: click.echo(msg, err=True)))
        return
    require_torch("train")
    from ronin_training.train import train as run_train

    if resume and any(not item.startswith("optim.") for item in overrides):
        raise RoninError("a resumed run takes only --set optim.KEY=VALUE (its data and model are "
                         "fixed)", path=resume)
    result = run_train(config, resume=resume, log=lambda msg: click.echo(msg, err=True), init=init_path,
                       resume_overrides=tuple(overrides) if resume else (),
                       command=_train_command(config_path, arch, overrides, resume, init_path))
    click.echo(result.best_checkpoint)



def _train_recipe(recipe, config_path, arch, overrides, init_path, from_stage) -> None:
    from ronin_training.stages import train_config_or_recipe

    if any(architecture_trainer(s.config.model.arch) == "sklearn" for s in recipe.stages):
        raise RoninError("RIDI trains in one pass: it has no stages", path=config_path)
    require_torch("train")
    command = _train_command(config_path, arch, overrides, None, init_path)
    click.echo(train_config_or_recipe(config_path, tuple(overrides), lambda msg: click.echo(msg, err=True),
                                      init=init_path, command=command, from_stage=from_stage))


def architecture_trainer(arch: str) -> str:
    from ronin_training.registry import architecture

    return architecture(arch).trainer


def _crossval(config_path, arch, overrides, folds, only_folds, init_path, from_stage, baseline,
              score_stages: tuple[str, ...] = (), reuse_dir: str | None = None) -> None:
    if not config_path or arch:
        raise RoninError("--folds cross-validates a config: give --config (and no --arch)")
    require_torch("train")
    from functools import partial

    from ronin_training.crossval import (
        evaluation_rows,
        reused_start,
        run_crossval,
        stage_method,
        stage_scorer,
        table,
        train_and_export,
    )

    def say(msg: str) -> None:
        click.echo(msg, err=True)

    if reuse_dir and (init_path or not from_stage):
        raise RoninError("--reuse-folds starts each fold from its own earlier stage: give --from-stage NAME "
                         "and no --init")

    def train_fold(fold_dir: str, fold_overrides: tuple[str, ...]) -> str:
        init = reused_start(config_path, tuple(overrides), reuse_dir, from_stage, fold_dir) if reuse_dir else init_path
        return train_and_export(config_path, fold_dir, fold_overrides, say, init=init, from_stage=from_stage)

    # weights to start from have trained on the dense walks already: only the sparse traces can be held
    # out (unless each fold starts from its own fold's weights)
    dense = bool(reuse_dir) or not (init_path or from_stage)
    scorer = stage_scorer(config_path, score_stages, say) if score_stages else None
    results = run_crossval(config_path, tuple(overrides), folds, train_fold,
                           partial(evaluation_rows, threads=None, baseline=baseline), say, tuple(only_folds),
                           dense=dense, extra_methods=tuple(stage_method(s) for s in score_stages),
                           score_extra=scorer)
    click.echo(table(results))
