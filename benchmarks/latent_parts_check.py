"""Are a sequence model's per-frame vectors velocities, or only their sum? Per-part error on val.

    python benchmarks/latent_parts_check.py runs/lstm_oxiod_dh_drop25/best.pt [--parts 4] [--stride 100]

The latent velocity loss (the paper's) asks only that a window's per-frame vectors sum to its
displacement. For a PyTorch checkpoint of the LSTM or TCN this prints, over the validation
windows of its own config (every ``--stride`` frames, no augmentation), the mean squared error per
component of the whole window's mean vector against the true mean velocity, and of each of
``--parts`` equal pieces' mean vectors against those pieces' true mean velocities. A runtime that
integrates a window's last frames (a per-frame reading) gets the last piece's error.
"""

from __future__ import annotations

import argparse

import numpy as np
import torch

from ronin_training.config import config_from_dict
from ronin_training.data import WindowBank, load_sequences, part_edges, read_names
from ronin_training.models import build_model
from ronin_training.train import load_checkpoint


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("checkpoint")
    ap.add_argument("--parts", type=int, default=4)
    ap.add_argument("--stride", type=int, default=100)
    args = ap.parse_args()
    torch.set_num_threads(1)
    state = load_checkpoint(args.checkpoint)
    config = config_from_dict(state["config"])
    sequences = load_sequences(read_names(config.data.val_list), config.data, lambda *_: None)
    bank = WindowBank(sequences, config.model.window, config.model.frame, config.data.rate_hz)
    model = build_model(config.model)
    model.load_state_dict(state["model"])
    model.eval()
    starts = bank.starts(args.stride)
    edges = part_edges(bank.window, args.parts)
    whole, pieces = 0.0, np.zeros(args.parts)
    with torch.no_grad():
        for begin in range(0, starts.shape[0], 256):
            chunk = starts[begin:begin + 256]
            x, y = bank.batch(chunk)
            out = model(torch.from_numpy(x)).numpy()          # (B, window, 2)
            if out.ndim != 3:
                raise SystemExit(f"{args.checkpoint}: not a per-frame sequence model")
            whole += float(((out.mean(axis=1) - y) ** 2).sum())
            truth = bank.part_velocities(chunk, args.parts)    # (B, parts, 2)
            for k, (a, b) in enumerate(zip(edges[:-1], edges[1:])):
                pieces[k] += float(((out[:, a:b].mean(axis=1) - truth[:, k]) ** 2).sum())
    n = 2 * starts.shape[0]
    print(f"{args.checkpoint}: {starts.shape[0]} windows; MSE of the whole window's mean {whole / n:.4f}; "
          f"of each of {args.parts} parts: {' / '.join(f'{v / n:.4f}' for v in pieces)}")


if __name__ == "__main__":
    main()
