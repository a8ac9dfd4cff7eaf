"""How fast can a velocity model say a person walks? Its speed on validation windows replayed faster.

    python benchmarks/speed_response.py --model resnet [--model runs/x.onnx] \
        [--config configs/resnet.toml] [--speeds 0.75,1,1.25,1.5,1.75,2] [--out runs/speed.json]

Each OxIOD validation window (every 50 frames, the training's data pipeline, from the dataset
and window named in ``--config``, in the frame the model's metadata names) is replayed s times
faster exactly as training's speed augmentation does it (``WindowBank.stretched_batch``: angular
rate x s, acceleration less gravity x s^2, the true velocity x s) and fed to the ONNX model
(window-mean models: the ResNets, the LSTM). Printed
per replay: the mean true and predicted speed (m/s) over the windows that move (true speed > 0.3
m/s) and their ratio (1 = right; below 1 = the model says slower). A replay is not a real faster
gait (a faster walker also lengthens the stride), so this measures the range a model can express,
not its accuracy on brisk walks.
"""

from __future__ import annotations

import argparse
import json
import os
import sys

import numpy as np

sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))

from ronin_cli.inference.model import load_model  # noqa: E402
from ronin_cli.shipped import resolve_model  # noqa: E402
from ronin_training.config import load_config  # noqa: E402
from ronin_training.data import WindowBank, load_sequences, read_names  # noqa: E402


def speed_response(model_path: str, bank: WindowBank, speeds: list[float], stride: int = 50,
                   batch: int = 256) -> list[dict]:
    """Per replay factor: true and predicted mean speed (m/s) of the moving windows, and their ratio."""
    model = load_model(model_path, threads=1)
    if model.info.window != bank.window or model.info.frame != bank.frame:
        raise SystemExit(f"{model_path}: window {model.info.window} / frame {model.info.frame} differ from the "
                         f"bank's {bank.window} / {bank.frame} (use a --config with that window)")
    if model.info.output_timing != "window_mean":
        raise SystemExit(f"{model_path}: per-frame outputs (the TCN) are read from each window's last frames, "
                         f"which this replay does not score; window-mean models only")
    starts = bank.starts(stride)
    rows = []
    for s in speeds:
        predicted, true = [], []
        for begin in range(0, starts.shape[0], batch):
            chunk = starts[begin:begin + batch]
            x, y = bank.stretched_batch(chunk, np.full(chunk.shape[0], s))
            out = model.session.run([model.info.output_name], {model.info.input_name: x})[0]
            if out.ndim == 3:
                out = out.mean(axis=1)
            predicted.append(np.linalg.norm(out, axis=1))
            true.append(np.linalg.norm(y, axis=1))
        p, t = np.concatenate(predicted), np.concatenate(true)
        moving = t > 0.3
        rows.append({"replay": s, "true_m_s": float(t[moving].mean()), "predicted_m_s": float(p[moving].mean()),
                     "ratio": float(p[moving].sum() / t[moving].sum()), "windows": int(moving.sum())})
    return rows


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--model", action="append", required=True, help="shipped name or ONNX path (repeat)")
    ap.add_argument("--config", default="configs/resnet.toml",
                    help="a training config naming the dataset, its val list, window and frame")
    ap.add_argument("--speeds", default="0.75,1,1.25,1.5,1.75,2")
    ap.add_argument("--out", default=None, help="also write the rows as JSON")
    args = ap.parse_args()
    config = load_config(args.config)
    sequences = load_sequences(read_names(config.data.val_list), config.data, lambda *_: None)
    banks: dict[str, WindowBank] = {}   # one per frame: each model is fed its own (its metadata's)
    speeds = [float(v) for v in args.speeds.split(",")]
    result = {}
    for name in args.model:
        path = resolve_model(name)
        frame = load_model(path, threads=1).info.frame
        if frame not in banks:
            banks[frame] = WindowBank(sequences, config.model.window, frame, config.data.rate_hz)
        result[name] = speed_response(path, banks[frame], speeds)
        for row in result[name]:
            print(f"{os.path.basename(path):<28} replay x{row['replay']:4.2f}: true {row['true_m_s']:.2f} m/s, "
                  f"predicted {row['predicted_m_s']:.2f}, ratio {row['ratio']:.3f}", flush=True)
    if args.out:
        with open(args.out, "w", encoding="utf-8") as handle:
            json.dump(result, handle, indent=1)


if __name__ == "__main__":
    main()
