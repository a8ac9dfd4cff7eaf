"""RIDI (Yan, Shan, Furukawa, ECCV 2018) as the RoNIN paper evaluates it: a placement classifier and
one velocity regressor per placement, on features of gravity-aligned IMU windows (scikit-learn).

RIDI's "stabilized IMU frame" is the device frame turned so that one axis is vertical; its
heading follows the phone. That is this project's ``device_heading`` frame (gravity-aligned, x
along the device's own heading), so the RIDI model is a ``velocity`` model in that frame: the
runtime turns each window in and the predicted velocity back, as for the device-heading ResNet.

Per window (B, 6, W) in that frame:

1. acceleration less gravity on z;
2. features: the window subsampled every ``ridi_subsample`` frames (channel-major), the
   channel means, and the upper triangle of the 6 x 6 channel covariance (the gait's
   forward/vertical coupling carries its direction, which a linear map of raw samples does not);
3. standardised (training mean / std);
4. placement: a linear SVM (one-vs-rest, balanced classes) on the standardised features;
5. velocity: for the predicted placement, a linear SVR (L2 epsilon-insensitive loss) per
   velocity axis on random Fourier features of the standardised features (an RBF-kernel SVR,
   approximated so that 90k windows fit; Rahimi & Recht 2007).

The C of the regressors is chosen on the validation windows from a fixed grid (the paper: "a
simple grid search on the validation set"). Placements come from the sequence names
(:func:`placement_of`). Everything fitted is plain arrays (``RidiParameters``), saved as one
``.npz``; ``ronin_export.ridi_onnx`` writes the same computation as an ONNX graph.
"""

from __future__ import annotations

import json
import os
import time
from dataclasses import dataclass

import numpy as np

from ronin_cli.imulog import GRAVITY_M_S2
from ronin_training.config import TrainConfig, config_from_dict, config_to_dict
from ronin_training.data import WindowBank, load_sequences, read_names

# OxIOD's folders name the placement (README); substrings checked in order, the last is the default.
PLACEMENT_RULES = (("handbag", "handbag"), ("pocket", "pocket"), ("trolley", "trolley"),
                   ("running", "running"), ("", "handheld"))
C_GRID = (0.01, 0.1, 1.0, 10.0)
FORMAT = "ridi-1"


def placement_of(name: str) -> str:
    """The placement a sequence name implies (OxIOD: handheld, pocket, handbag, trolley, running;
    ``large_scale_*``, ``multi_devices_*`` and ``multi_users_*`` are hand-held walks)."""
    for substring, placement in PLACEMENT_RULES:
        if substring in name:
            return placement
    return PLACEMENT_RULES[-1][1]


def upper_triangle_index(channels: int = 6) -> np.ndarray:
    """Flat indices (into a row-major channels x channels matrix) of its upper triangle, i <= j."""
    rows, cols = np.triu_indices(channels)
    return (rows * channels + cols).astype(np.int64)


def window_features(windows: np.ndarray, subsample: int) -> np.ndarray:
    """(B, F) float64 RIDI features of (B, 6, W) windows in the device-heading frame (module doc)."""
    x = np.asarray(windows, dtype=np.float64).copy()
    x[:, 5] -= GRAVITY_M_S2
    batch, channels, width = x.shape
    sampled = x[:, :, ::subsample].reshape(batch, -1)
    mean = x.mean(axis=2)
    centred = x - mean[:, :, None]
    cov = np.einsum("bit,bjt->bij", centred, centred) / width
    return np.concatenate([sampled, mean, cov.reshape(batch, -1)[:, upper_triangle_index(channels)]], axis=1)


@dataclass
class RidiParameters:
    """Everything the RIDI model computes with, as arrays (shapes with F features, D random
    features, P placements)."""

    placements: tuple[str, ...]
    subsample: int
    window: int
    feature_mean: np.ndarray     # (F,)
    feature_std: np.ndarray      # (F,)
    rff_weight: np.ndarray       # (F, D)
    rff_bias: np.ndarray         # (D,)
    class_weight: np.ndarray     # (F, P)
    class_bias: np.ndarray       # (P,)
    reg_weight: np.ndarray       # (D, P * 2): placement p's vx, vy in columns 2p, 2p + 1
    reg_bias: np.ndarray         # (P * 2,)
    config: dict                 # the TrainConfig (as a dict) it was trained with
    report: dict                 # grid search and per-placement scores

    def standardise(self, features: np.ndarray) -> np.ndarray:
        return (features - self.feature_mean) / self.feature_std

    def random_features(self, z: np.ndarray) -> np.ndarray:
        d = self.rff_bias.shape[0]
        return np.sqrt(2.0 / d) * np.cos(z @ self.rff_weight + self.rff_bias)

    def predict(self, windows: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(B, 2) velocity (m/s, device-heading frame) and (B,) placement index of (B, 6, W) windows."""
        z = self.standardise(window_features(windows, self.subsample))
        placement = np.argmax(z @ self.class_weight + self.class_bias, axis=1)
        out = (self.random_features(z) @ self.reg_weight + self.reg_bias).reshape(-1, len(self.placements), 2)
        return out[np.arange(out.shape[0]), placement], placement

    def save(self, path: str) -> None:
        arrays = {k: getattr(self, k) for k in ("feature_mean", "feature_std", "rff_weight", "rff_bias",
                                                "class_weight", "class_bias", "reg_weight", "reg_bias")}
        meta = {"format": FORMAT, "placements": list(self.placements), "subsample": self.subsample,
                "window": self.window, "config": self.config, "report": self.report}
        tmp = path + ".tmp.npz"
        np.savez(tmp, meta=np.array(json.dumps(meta)), **arrays)
        os.replace(tmp, path)

    @classmethod
    def load(cls, path: str) -> RidiParameters:
        with np.load(path, allow_pickle=False) as z:
            meta = json.loads(str(z["meta"]))
            if meta.get("format") != FORMAT:
                raise ValueError(f"{path} is not a RIDI model ({meta.get('format')!r})")
            arrays = {k: z[k] for k in z.files if k != "meta"}
        return cls(placements=tuple(meta["placements"]), subsample=int(meta["subsample"]),
                   window=int(meta["window"]), config=meta["config"], report=meta["report"], **arrays)

    @property
    def train_config(self) -> TrainConfig:
        return config_from_dict(self.config)


def _windows(bank: WindowBank, names: list[str], stride: int, classes: tuple[str, ...]):
    starts = bank.starts(stride)
    x, y = bank.batch(starts)
    bounds = np.array([b for b, _ in bank.sequence_bounds])
    seq = np.searchsorted(bounds, starts, side="right") - 1
    labels = np.array([classes.index(placement_of(names[i])) for i in seq])
    return x, y.astype(np.float64), labels


def train_ridi(config: TrainConfig, log=print) -> str:
    """Fit RIDI on ``config``'s data (device-heading windows, ``data.train_stride``), choose C on
    the validation windows, save ``out_dir/ridi.npz``; returns its path."""
    from sklearn.svm import LinearSVC, LinearSVR

    began = time.time()
    model = config.model
    rng = np.random.default_rng(config.optim.seed)
    train_names = read_names(config.data.train_list)
    val_names = read_names(config.data.val_list)
    log(f"loading training sequences from {config.data.root}")
    train_seqs = load_sequences(train_names, config.data, log)
    val_seqs = load_sequences(val_names, config.data, log)
    kept_train = [s.name for s in train_seqs]
    kept_val = [s.name for s in val_seqs]
    classes = tuple(sorted({placement_of(n) for n in kept_train}))
    rate = config.data.rate_hz
    train_bank = WindowBank(train_seqs, model.window, "device_heading", rate)
    val_bank = WindowBank(val_seqs, model.window, "device_heading", rate)
    x_train, y_train, c_train = _windows(train_bank, kept_train, config.data.train_stride, classes)
    x_val, y_val, _ = _windows(val_bank, kept_val, config.data.val_stride, classes)
    f_train = window_features(x_train, model.ridi_subsample)
    mean, std = f_train.mean(axis=0), f_train.std(axis=0) + 1e-9
    z_train = (f_train - mean) / std
    counts = {c: int((c_train == i).sum()) for i, c in enumerate(classes)}
    log(f"ridi: {z_train.shape[0]:,} train windows, {z_train.shape[1]} features, placements {counts}")

    if len(classes) == 1:  # one placement: nothing to classify
        class_weight, class_bias = np.zeros((z_train.shape[1], 1)), np.zeros(1)
    else:
        classifier = LinearSVC(C=1.0, class_weight="balanced", max_iter=5000, random_state=config.optim.seed)
        classifier.fit(z_train, c_train)
        if len(classes) > 2:
            class_weight, class_bias = classifier.coef_.T, classifier.intercept_
        else:  # one decision function: placement 1 where it is positive
            class_weight = np.stack([-classifier.coef_[0], classifier.coef_[0]], 1)
            class_bias = np.array([-classifier.intercept_[0], classifier.intercept_[0]])
    train_accuracy = float((np.argmax(z_train @ class_weight + class_bias, 1) == c_train).mean())
    log(f"placement classifier: train accuracy {train_accuracy:.3f}")

    d = model.ridi_rff
    gamma = 1.0 / z_train.shape[1]
    rff_weight = rng.normal(0.0, np.sqrt(2 * gamma), (z_train.shape[1], d))
    rff_bias = rng.uniform(0.0, 2 * np.pi, d)
    phi_train = np.sqrt(2.0 / d) * np.cos(z_train @ rff_weight + rff_bias)
    params = RidiParameters(classes, model.ridi_subsample, model.window, mean, std, rff_weight, rff_bias,
                            class_weight, class_bias, np.zeros((d, 2 * len(classes))),
                            np.zeros(2 * len(classes)), config_to_dict(config), {})
    grid = {}
    best = None
    for c_value in C_GRID:
        weight, bias = np.zeros((d, 2 * len(classes))), np.zeros(2 * len(classes))
        for p in range(len(classes)):
            mask = c_train == p
            for axis in range(2):
                svr = LinearSVR(C=c_value, epsilon=0.0, loss="squared_epsilon_insensitive", dual=False,
                                max_iter=5000, random_state=config.optim.seed)
                svr.fit(phi_train[mask], y_train[mask, axis])
                weight[:, 2 * p + axis], bias[2 * p + axis] = svr.coef_, svr.intercept_[0]
        params.reg_weight, params.reg_bias = weight, bias
        v_val, _ = params.predict(x_val)
        grid[str(c_value)] = float(np.mean((v_val - y_val) ** 2))
        log(f"  C={c_value:g}: validation MSE {grid[str(c_value)]:.4f} (m/s)^2")
        if best is None or grid[str(c_value)] < grid[str(best[0])]:
            best = (c_value, weight, bias)
    assert best is not None
    params.reg_weight, params.reg_bias = best[1], best[2]
    params.report = {"validation_mse_by_C": grid, "chosen_C": best[0], "train_windows": counts,
                     "placement_train_accuracy": train_accuracy, "train_sequences": kept_train,
                     "seconds": round(time.time() - began, 1)}
    os.makedirs(config.out_dir, exist_ok=True)
    path = os.path.join(config.out_dir, "ridi.npz")
    params.save(path)
    log(f"chose C={best[0]:g}; wrote {path} ({params.report['seconds']:.0f} s)")
    return path
