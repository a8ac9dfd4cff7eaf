"""Average the weights of several checkpoints of one run (stochastic weight averaging) or of one
fine-tuning path (a network and the one it was fine-tuned from).

    python -m ronin_training.average runs/resnet/settle/epoch_00{4,5,6,7}.pt -o runs/resnet/settle/swa.pt

Weights are averaged element-wise; batch-norm statistics of averaged weights are not the average
of the statistics, so they are re-estimated with forward passes over training windows (no
gradients). ``--bn-inputs`` says which windows: ``plain`` (unaugmented), ``training`` (every
augmentation of the run's config, as its training batches were drawn) or ``training-no-replay``
(the same without the speed replay), or ``averaged``: no passes, the running statistics are
averaged with the weights (for checkpoints of one fine-tuning path, e.g. a network and the one it
was fine-tuned from, WiSE-FT style; the networks' own running statistics have scored better than
any re-estimate). One checkpoint alone re-estimates its statistics only. The result is a
checkpoint like any other (config, model, epoch, val loss), which `ronin export` takes.
"""

from __future__ import annotations

import argparse
import os

import numpy as np
import torch
from torch import nn

from ronin_cli.choices import Task
from ronin_training.config import config_from_dict
from ronin_training.data import WindowBank, load_sequences, read_names
from ronin_training.models import build_model
from ronin_training.registry import architecture
from ronin_training.train import CHECKPOINT_FORMAT, _usable, _validate, load_checkpoint, target_span, velocity_inputs

BN_INPUTS = ("plain", "training", "training-no-replay", "averaged")


def average_checkpoints(paths: list[str], bn_batches: int = 200, bn_inputs: str = "plain", log=print) -> dict:
    """The element-wise mean of ``paths``' weights, batch-norm statistics re-estimated on
    ``bn_batches`` batches of ``bn_inputs`` training windows (or, for ``"averaged"``, averaged too)."""
    if bn_inputs not in BN_INPUTS:
        raise ValueError(f"bn_inputs must be one of {BN_INPUTS}, not {bn_inputs!r}")
    states = [load_checkpoint(p) for p in paths]
    config = config_from_dict(states[0]["config"])
    if bn_inputs in ("training", "training-no-replay") and architecture(config.model.arch).task != Task.VELOCITY:
        raise ValueError(f"bn_inputs {bn_inputs!r} is implemented for velocity networks only")
    model = build_model(config.model)
    averaged = {}
    for key, value in states[0]["model"].items():
        if value.is_floating_point():
            averaged[key] = torch.stack([s["model"][key] for s in states]).mean(dim=0)
        else:
            averaged[key] = value.clone()
    model.load_state_dict(averaged)
    val_bank = WindowBank(load_sequences(read_names(config.data.val_list), config.data, lambda *_: None),
                          config.model.window, config.model.frame)
    span = target_span(config, model)
    bn_layers = [m for m in model.modules() if isinstance(m, nn.modules.batchnorm._BatchNorm)]
    if bn_layers and bn_inputs != "averaged":
        train_bank = WindowBank(load_sequences(read_names(config.data.train_list), config.data, lambda *_: None),
                                config.model.window, config.model.frame)
        for layer in bn_layers:
            layer.reset_running_stats()
            layer.momentum = None  # cumulative average over the passes below
        rng = np.random.default_rng(0)
        generator = torch.Generator().manual_seed(0)
        starts = _usable(train_bank, train_bank.starts(config.data.train_stride), config)
        model.train()
        with torch.no_grad():
            for _ in range(bn_batches):
                chunk = starts[rng.integers(0, starts.shape[0], config.optim.batch_size)]
                if bn_inputs == "plain":
                    x = torch.from_numpy(train_bank.batch(chunk, span)[0])
                else:
                    x, _ = velocity_inputs(train_bank, chunk, config, span, generator,
                                           speed_replay=bn_inputs == "training")
                model(x)
    val_loss = _validate(model, val_bank, _usable(val_bank, val_bank.starts(config.data.val_stride), config),
                         512, span, config)
    statistics = ("averaged with the weights" if bn_inputs == "averaged"
                  else f"from {bn_batches} batches of {bn_inputs} windows")
    log(f"averaged {len(paths)} checkpoints (epochs {[s['epoch'] for s in states]}), batch-norm statistics "
        f"{statistics}: val loss {val_loss:.4f}")
    return {"format": CHECKPOINT_FORMAT, "config": states[0]["config"], "model": model.state_dict(),
            "epoch": max(s["epoch"] for s in states), "val_loss": val_loss, "averaged_from": list(paths)}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("checkpoints", nargs="+")
    parser.add_argument("-o", "--output", required=True)
    parser.add_argument("--bn-batches", type=int, default=200)
    parser.add_argument("--bn-inputs", choices=BN_INPUTS, default="plain",
                        help="training windows the batch-norm statistics are re-estimated on, or averaged: the "
                             "checkpoints' running statistics averaged, no passes (default: plain)")
    args = parser.parse_args()
    missing = [p for p in args.checkpoints if not os.path.isfile(p)]
    if missing:
        parser.error(f"checkpoint not found: {', '.join(missing)}")
    try:
        averaged = average_checkpoints(args.checkpoints, args.bn_batches, args.bn_inputs)
    except ValueError as error:   # a wrong choice for this network: one line, not a traceback
        parser.error(str(error))
    torch.save(averaged, args.output)
    print(args.output)


if __name__ == "__main__":
    main()
