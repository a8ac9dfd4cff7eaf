"""Average the weights of several checkpoints of one run (stochastic weight averaging).

    python -m ronin_training.average runs/resnet_oxiod_ft/epoch_00{4,5,6,7,8,9}.pt -o runs/resnet_oxiod_ft/swa.pt

Weights are averaged element-wise; batch-norm statistics of averaged weights are not the average
of the statistics, so they are re-estimated with forward passes over training windows (no
gradients). The result is a checkpoint like any other (config, model, epoch, val loss), which
`ronin export` takes.
"""

from __future__ import annotations

import argparse

import numpy as np
import torch
from torch import nn

from ronin_training.config import config_from_dict
from ronin_training.data import WindowBank, load_sequences, read_names
from ronin_training.models import build_model
from ronin_training.train import CHECKPOINT_FORMAT, _usable, _validate, load_checkpoint, target_span


def average_checkpoints(paths: list[str], bn_batches: int = 200, log=print) -> dict:
    states = [load_checkpoint(p) for p in paths]
    config = config_from_dict(states[0]["config"])
    model = build_model(config.model)
    averaged = {}
    for key, value in states[0]["model"].items():
        if value.is_floating_point():
            averaged[key] = torch.stack([s["model"][key] for s in states]).mean(dim=0)
        else:
            averaged[key] = value.clone()
    model.load_state_dict(averaged)
    train_bank = WindowBank(load_sequences(read_names(config.data.train_list), config.data, lambda *_: None),
                            config.model.window, config.model.frame)
    val_bank = WindowBank(load_sequences(read_names(config.data.val_list), config.data, lambda *_: None),
                          config.model.window, config.model.frame)
    span = target_span(config, model)
    bn_layers = [m for m in model.modules() if isinstance(m, nn.modules.batchnorm._BatchNorm)]
    if bn_layers:
        for layer in bn_layers:
            layer.reset_running_stats()
            layer.momentum = None  # cumulative average over the passes below
        rng = np.random.default_rng(0)
        starts = _usable(train_bank, train_bank.starts(config.data.train_stride), config)
        model.train()
        with torch.no_grad():
            for _ in range(bn_batches):
                chunk = starts[rng.integers(0, starts.shape[0], config.optim.batch_size)]
                x, _ = train_bank.batch(chunk, span)
                model(torch.from_numpy(x))
    val_loss = _validate(model, val_bank, _usable(val_bank, val_bank.starts(config.data.val_stride), config),
                         512, span, config)
    log(f"averaged {len(paths)} checkpoints (epochs {[s['epoch'] for s in states]}): val loss {val_loss:.4f}")
    return {"format": CHECKPOINT_FORMAT, "config": states[0]["config"], "model": model.state_dict(),
            "epoch": max(s["epoch"] for s in states), "val_loss": val_loss, "averaged_from": list(paths)}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("checkpoints", nargs="+")
    parser.add_argument("-o", "--output", required=True)
    parser.add_argument("--bn-batches", type=int, default=200)
    args = parser.parse_args()
    torch.save(average_checkpoints(args.checkpoints, args.bn_batches), args.output)
    print(args.output)


if __name__ == "__main__":
    main()
