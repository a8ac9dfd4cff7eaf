"""Fit a velocity model's covariance head (``ronin_export.covariance_head``) and measure it.

    python -m ronin_training.covariance --model models/ronin_resnet.onnx --config configs/resnet.toml \
        --list $OXIOD_DIR/splits/val.txt --out runs/cov/ronin_resnet.onnx

The velocity network stays as it is (so its mean, and every metric of it, is unchanged); a small
head on its last hidden layer learns the log-variance of each velocity component by the Gaussian
negative log-likelihood of the network's own residuals, ``0.5 (s + r^2 e^-s)`` per component
(TLIO's loss, here with the mean fixed). The residuals must be those of walks the network never
trained on: on its training walks it is right more often than on anything else, and a head fitted
there is overconfident. The shipped recipe fits it on the validation walks, and measures it by
leave-one-walk-out: each walk's coverage comes from a head fitted on the other walks. Coverage is the
fraction of true window velocities inside the predicted 1-sigma and 2-sigma ellipses (ideal for a
2-D Gaussian: 0.393 and 0.865).
"""

from __future__ import annotations

import argparse
import json
import math
import os
from dataclasses import dataclass

import numpy as np

IDEAL_COVERAGE = (1.0 - math.exp(-0.5), 1.0 - math.exp(-2.0))   # 2-D Gaussian: inside 1 and 2 sigma


@dataclass(frozen=True)
class WindowResiduals:
    """Per window: (N, D) hidden activations, (N, 2) network velocity and (N, 2) true velocity in
    the model's output frame (m/s), (N,) index of the walk it came from, and the walks' names."""

    hidden: np.ndarray
    velocity: np.ndarray
    truth: np.ndarray
    walk: np.ndarray
    names: list[str]


def window_residuals(model_path: str, config_path: str, names: list[str], stride: int = 10,
                     log=print) -> WindowResiduals:
    """The network's hidden activations, outputs and targets on every ``stride``-th window of the
    walks ``names`` (prepared as the recipe ``config_path`` prepares its data)."""
    import onnxruntime as ort

    from ronin_cli.inference.model import load_model
    from ronin_export.covariance_head import with_hidden_output
    from ronin_training.config import load_config
    from ronin_training.data import WindowBank, load_sequences

    config = load_config(config_path)
    info = load_model(model_path).info
    serialized, hidden_name = with_hidden_output(model_path)
    options = ort.SessionOptions()
    options.intra_op_num_threads = 1
    session = ort.InferenceSession(serialized, sess_options=options, providers=["CPUExecutionProvider"])
    input_name = session.get_inputs()[0].name
    hidden, velocity, truth, walk, kept = [], [], [], [], []
    for name in names:
        sequences = load_sequences([name], config.data, log=log)
        if not sequences:
            continue
        bank = WindowBank(sequences, info.window, info.frame, config.data.rate_hz)
        starts = bank.starts(stride)
        for begin in range(0, starts.shape[0], 512):
            x, y = bank.batch(starts[begin:begin + 512])
            out, h = session.run([info.output_name, hidden_name], {input_name: x})
            hidden.append(h.astype(np.float32))
            velocity.append(out.astype(np.float64))
            truth.append(y.astype(np.float64))
            walk.append(np.full(y.shape[0], len(kept)))
        kept.append(name)
        log(f"  {name}: {starts.shape[0]} windows")
    return WindowResiduals(np.concatenate(hidden), np.concatenate(velocity), np.concatenate(truth),
                           np.concatenate(walk), kept)


def fit_head(hidden: np.ndarray, residual: np.ndarray, units: int = 32, epochs: int = 300, lr: float = 3e-3,
             weight_decay: float = 1e-3, seed: int = 0):
    """A ``CovarianceHead`` fitted by the Gaussian NLL of (N, 2) ``residual`` on (N, D) ``hidden``
    (full batch, Adam; inputs standardised, the standardisation folded into the first layer)."""
    import torch

    from ronin_export.covariance_head import CovarianceHead

    torch.manual_seed(seed)
    mean = hidden.mean(axis=0)
    scale = hidden.std(axis=0) + 1e-3
    x = torch.from_numpy(((hidden - mean) / scale).astype(np.float32))
    r2 = torch.from_numpy((residual ** 2).astype(np.float32))
    first, second = torch.nn.Linear(x.shape[1], units), torch.nn.Linear(units, 2)
    with torch.no_grad():   # start at the residuals' own variance, everywhere
        second.weight.mul_(0.01)
        second.bias.copy_(torch.log(r2.mean(dim=0)))
    params = list(first.parameters()) + list(second.parameters())
    optimizer = torch.optim.Adam(params, lr=lr, weight_decay=weight_decay)
    for _ in range(epochs):
        optimizer.zero_grad()
        s = second(torch.relu(first(x)))
        loss = 0.5 * (s + r2 * torch.exp(-s)).mean()
        loss.backward()
        optimizer.step()
    w1 = first.weight.detach().numpy() / scale[None, :]
    b1 = first.bias.detach().numpy() - w1 @ mean
    return CovarianceHead(w1=w1, b1=b1, w2=second.weight.detach().numpy(), b2=second.bias.detach().numpy())


def head_log_var(head, hidden: np.ndarray) -> np.ndarray:
    """(N, 2) log-variances the head gives for (N, D) hidden activations (numpy, as the graph does)."""
    return np.maximum(hidden @ head.w1.T + head.b1, 0.0) @ head.w2.T + head.b2


def coverage(log_var: np.ndarray, residual: np.ndarray) -> tuple[float, float]:
    """Fractions of (N, 2) residuals inside the 1-sigma and 2-sigma ellipses of the (N, 2) diagonal
    log-variances."""
    d2 = np.sum(residual ** 2 * np.exp(-log_var), axis=1)
    return float(np.mean(d2 <= 1.0)), float(np.mean(d2 <= 4.0))


def leave_one_walk_out(data: WindowResiduals, **fit_args) -> dict:
    """Coverage of each walk by a head fitted on the others; and over all windows."""
    residual = data.truth - data.velocity
    log_var = np.empty_like(residual)
    rows = []
    for k, name in enumerate(data.names):
        held = data.walk == k
        head = fit_head(data.hidden[~held], residual[~held], **fit_args)
        log_var[held] = head_log_var(head, data.hidden[held])
        one, two = coverage(log_var[held], residual[held])
        rows.append({"walk": name, "windows": int(held.sum()), "inside_1_sigma": one, "inside_2_sigma": two,
                     "median_sigma_m_s": float(np.median(np.exp(0.5 * log_var[held])))})
    one, two = coverage(log_var, residual)
    return {"walks": rows, "inside_1_sigma": one, "inside_2_sigma": two, "ideal": list(IDEAL_COVERAGE),
            "nll": float(np.mean(0.5 * (log_var + residual ** 2 * np.exp(-log_var)) + 0.5 * math.log(2 * math.pi)))}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--model", required=True, help="velocity model (ONNX) to give a covariance head")
    ap.add_argument("--config", required=True, help="the recipe whose [data] prepares the walks")
    ap.add_argument("--list", required=True, help="walks the model never trained on (one name per line)")
    ap.add_argument("--out", required=True, help="the model with its head (ONNX); a .json report beside it")
    ap.add_argument("--stride", type=int, default=10, help="frames between windows")
    args = ap.parse_args()
    from ronin_export.covariance_head import graft_covariance_head
    from ronin_training.data import read_names

    data = window_residuals(args.model, args.config, read_names(args.list), args.stride)
    report = leave_one_walk_out(data)
    for row in report["walks"]:
        print(f"{row['walk']}: inside 1 sigma {row['inside_1_sigma']:.3f}, 2 sigma {row['inside_2_sigma']:.3f} "
              f"(median sigma {row['median_sigma_m_s']:.3f} m/s, {row['windows']} windows)")
    print(f"all (leave one walk out): inside 1 sigma {report['inside_1_sigma']:.3f}, 2 sigma "
          f"{report['inside_2_sigma']:.3f} (ideal {IDEAL_COVERAGE[0]:.3f}, {IDEAL_COVERAGE[1]:.3f})")
    head = fit_head(data.hidden, data.truth - data.velocity)
    os.makedirs(os.path.dirname(os.path.abspath(args.out)), exist_ok=True)
    note = (f"Gaussian NLL of the network's residuals on {len(data.names)} walks it never trained on "
            f"({os.path.basename(args.list)}); leave-one-walk-out coverage {report['inside_1_sigma']:.2f} / "
            f"{report['inside_2_sigma']:.2f} inside 1 / 2 sigma")
    graft_covariance_head(args.model, head, args.out, note=note)
    with open(os.path.splitext(args.out)[0] + "_covariance.json", "w", encoding="utf-8") as handle:
        json.dump(report, handle, indent=1)
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
