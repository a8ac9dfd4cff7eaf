"""Smooth random signals: the simulator's commands, wanders and lags (numpy, no per-sample loops)."""

from __future__ import annotations

import numpy as np


def smooth(values: np.ndarray, sigma_samples: float) -> np.ndarray:
    """(N,) ``values`` convolved with a unit-sum Gaussian of ``sigma_samples`` (ends held)."""
    radius = max(1, int(4 * sigma_samples))
    kernel = np.exp(-0.5 * (np.arange(-radius, radius + 1) / sigma_samples) ** 2)
    kernel /= kernel.sum()
    return np.convolve(np.pad(values, radius, mode="edge"), kernel, mode="valid")


def lag(values: np.ndarray, tau_s: float, rate_hz: float) -> np.ndarray:
    """First-order low-pass (a lagging follower), causal; (N,) or (N, C). A convolution with the
    filter's truncated exponential impulse response, so no per-sample loop."""
    length = int(8 * tau_s * rate_hz) + 1
    kernel = np.exp(-np.arange(length) / (tau_s * rate_hz))
    kernel /= kernel.sum()
    flat = values.reshape(values.shape[0], -1)
    padded = np.concatenate([np.repeat(flat[:1], length - 1, axis=0), flat], axis=0)
    out = np.stack([np.convolve(padded[:, c], kernel, mode="valid") for c in range(flat.shape[1])], 1)
    return out.reshape(values.shape)


def wander(rng: np.random.Generator, n: int, std_rad: float, timescale_s: float, rate_hz: float) -> np.ndarray:
    """(N,) slow zero-mean angle wander: white noise smoothed over ``timescale_s``, scaled to a
    standard deviation of about ``std_rad`` (a hand's or a bag's slow turning)."""
    sigma = timescale_s * rate_hz
    x = smooth(rng.normal(size=n), sigma)
    return x * (std_rad * np.sqrt(2 * np.sqrt(np.pi) * sigma))


def smoothstep(x: np.ndarray) -> np.ndarray:
    x = np.clip(x, 0.0, 1.0)
    return x * x * (3 - 2 * x)
