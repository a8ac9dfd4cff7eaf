"""Clock offsets between an IMU log and its ground truth (ronin_cli.core.sync)."""

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from ronin_cli.core.sync import estimate_clock_offset, yaw_rate_from_quats, yaw_rate_from_travel

RATE = 100.0


def _turning_walk(n=12000, seed=0):
    """(yaw rate rad/s, positions m) of a walk at 1.2 m/s with random turns."""
    rng = np.random.default_rng(seed)
    turns = np.zeros(n)
    for start in rng.integers(0, n - 300, 25):
        turns[start:start + 150] += rng.choice([-1, 1]) * np.pi / 2 / 1.5
    heading = np.cumsum(turns) / RATE
    pos = np.cumsum(1.2 * np.column_stack([np.cos(heading), np.sin(heading)]), axis=0) / RATE
    return turns, heading, pos


def _delay(values, seconds):
    k = int(round(seconds * RATE))
    index = np.clip(np.arange(values.shape[0]) - k, 0, values.shape[0] - 1)
    return values[index]


@pytest.mark.parametrize("lag_s", [0.0, 0.63, -1.2, 17.5])
def test_lag_from_orientation(lag_s):
    rate, heading, _ = _turning_walk()
    gt_quat = Rotation.from_euler("z", np.asarray(_delay(heading, lag_s) + 0.4)[:, None]).as_quat(scalar_first=True)
    noisy = rate + np.random.default_rng(1).normal(0, 0.05, rate.shape)
    off = estimate_clock_offset(noisy, yaw_rate_from_quats(gt_quat, RATE), RATE)
    assert off.lag_s == pytest.approx(lag_s, abs=0.02)
    assert off.reliable


def test_lag_from_travel_direction():
    rate, _, pos = _turning_walk(seed=4)
    off = estimate_clock_offset(rate, yaw_rate_from_travel(_delay(pos, 2.5), RATE), RATE,
                                source="travel direction")
    assert off.lag_s == pytest.approx(2.5, abs=0.05)


def test_unrelated_signals_are_not_reliable():
    a, _, _ = _turning_walk(seed=5)
    b, _, _ = _turning_walk(seed=6)
    assert not estimate_clock_offset(a, b, RATE).reliable
