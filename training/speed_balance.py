"""Loss weights that balance the training labels' speeds.

A network trained by mean squared error predicts the mean of the speeds its inputs could mean, so
where the inputs say little it pulls every walk towards the pace it has seen most: slow walkers
come out long and brisk ones short. OxIOD's walks are mostly 0.7-1.0 m/s and the mall's walkers
1.0-1.4 m/s. Weighting each label by its speed's inverse density, smoothed by a Gaussian kernel
(label-distribution smoothing: Yang et al., "Delving into Deep Imbalanced Regression", ICML 2021),
gives each pace a more even say. ``alpha`` is the power of the inverse density (0: off, 0.5: the
square root, 1: the inverse); weights are normalised to a mean of 1 over the labels and capped.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

BIN_M_S = 0.05          # histogram bin
KERNEL_SD_M_S = 0.1     # the smoothing kernel's standard deviation
MAX_SPEED_M_S = 4.0     # faster labels share the last bin
MAX_WEIGHT = 5.0        # no label counts more than this (in units of the mean weight)


@dataclass(frozen=True)
class SpeedBalance:
    """Per-bin weights over speed: ``weights(speed_m_s)`` looks them up, (N,) -> (N,) float32."""
    bin_weight: np.ndarray   # (bins,)

    def weights(self, speed_m_s: np.ndarray) -> np.ndarray:
        index = np.clip((np.asarray(speed_m_s, dtype=np.float64) / BIN_M_S).astype(np.int64),
                        0, self.bin_weight.shape[0] - 1)
        return self.bin_weight[index].astype(np.float32)


def fit_speed_balance(speed_m_s: np.ndarray, alpha: float) -> SpeedBalance:
    """The :class:`SpeedBalance` of the labels' speeds ``speed_m_s`` (N,) m/s: weight
    proportional to the smoothed density to the power ``-alpha``, mean 1 over these labels, capped
    at ``MAX_WEIGHT``."""
    speed = np.asarray(speed_m_s, dtype=np.float64)
    if speed.ndim != 1 or speed.shape[0] == 0 or not np.all(np.isfinite(speed)):
        raise ValueError("speed_m_s must be a non-empty 1-D array of finite speeds")
    if alpha < 0:
        raise ValueError("alpha must be >= 0")
    bins = int(np.ceil(MAX_SPEED_M_S / BIN_M_S))
    counts = np.bincount(np.clip((speed / BIN_M_S).astype(np.int64), 0, bins - 1), minlength=bins)
    centre = np.arange(bins)
    kernel = np.exp(-0.5 * (np.subtract.outer(centre, centre) * BIN_M_S / KERNEL_SD_M_S) ** 2)
    density = kernel @ counts.astype(np.float64)
    density = np.maximum(density, density.max() * 1e-6)
    raw = density ** -alpha
    for _ in range(20):   # normalise to mean 1 over the labels, then cap; repeat until the cap holds
        raw = raw / np.sum(counts * raw) * counts.sum()
        if raw.max() <= MAX_WEIGHT * (1 + 1e-9):
            break
        raw = np.minimum(raw, MAX_WEIGHT)
    return SpeedBalance(bin_weight=raw)
