"""Does a model's speed hold on another phone's sensors? Real walks replayed as other phones record them.

    python benchmarks/phone_sweep.py --model resnet [--model runs/x.onnx] [--pdr] \
        [--root $OXIOD_DIR --list $OXIOD_DIR/splits/val.txt] [--phones recorded,lowpass_8hz,...] \
        [--out runs/phone_sweep.json]

Each walk of the list is read once and replayed through one change at a time, each a way a
phone's inertial sensors differ from the recording phone's (the motion, the phone's own attitude
and the ground truth stay as recorded):

- ``rate_50hz`` / ``rate_200hz``: sampled at 50 Hz (zero-phase anti-alias decimation) or at
  200 Hz (interpolated);
- ``jitter_4ms``: each sample stamped up to 4 ms late (uniform), as an app reading a sensor queue
  stamps it, the values unchanged;
- ``lowpass_15hz`` / ``_8hz`` / ``_4hz``: accelerometer and gyroscope behind a causal
  second-order Butterworth low-pass at that corner (a sensor's digital filter: it lags and
  flattens the step impacts);
- ``acc_scale_0.97`` / ``_1.03``: every accelerometer axis 3 % low or high (gravity included, as a
  scale error does);
- ``acc_noise_0.1``: white noise of 0.1 m/s^2 per axis and sample added to the accelerometer;
- ``gyro_bias_0.02``: a constant 0.02 rad/s on every gyroscope axis (the attitude, from the
  phone's own fusion, keeps the recorded one);
- ``no_attitude``: the phone's own attitude dropped (an app that logs only the raw sensors, such
  as phyphox: the AHRS estimates it); ``no_attitude_gyro_bias_0.01``: the same from a gyroscope
  0.01 rad/s (0.6 deg/s) off on every axis, as an uncalibrated one is.

Every method runs through ``ronin evaluate``'s library path (first5m alignment, heading off).
Printed per change and method: mean ATE / RTE (m) and the median ratio of predicted to true path
length (1.00 = right; under 0.95 = short). The recorded phone is the first row, so a row reads as
that change's effect.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
from collections.abc import Callable
from dataclasses import replace

import numpy as np
from scipy.signal import butter, decimate, sosfilt

sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))

from ronin_cli.core.resample import resample_log  # noqa: E402
from ronin_cli.evaluate import evaluate_log  # noqa: E402
from ronin_cli.imulog import ImuLog  # noqa: E402
from ronin_cli.io import read_log  # noqa: E402
from ronin_cli.io.sequence_list import read_list  # noqa: E402
from ronin_cli.predict import PredictConfig  # noqa: E402
from ronin_cli.shipped import model_labels  # noqa: E402


def resampled(log: ImuLog, rate_hz: float) -> ImuLog:
    """``log`` sampled at ``rate_hz``: an integer decimation behind a zero-phase anti-alias filter
    (as a phone's own filter would precede its slower rate), or the runtime's resampling onto a
    finer clock; the attitude and the magnetometer follow."""
    q = int(round(log.rate_hz / rate_hz))
    if q <= 1:
        return resample_log(log, rate_hz)
    acc, gyro = (decimate(x, q, axis=0, zero_phase=True) for x in (log.acc_m_s2, log.gyro_rad_s))
    n = min(len(log.time_s[::q]), len(acc))
    return replace(log, time_s=log.time_s[::q][:n], acc_m_s2=acc[:n], gyro_rad_s=gyro[:n],
                   quat_wxyz=None if log.quat_wxyz is None else log.quat_wxyz[::q][:n],
                   mag_uT=None if log.mag_uT is None else log.mag_uT[::q][:n])


def jittered(log: ImuLog, late_s: float, seed: int = 0) -> ImuLog:
    """Each sample stamped up to ``late_s`` late (uniform), kept strictly increasing."""
    rng = np.random.default_rng(seed)
    t = log.time_s + rng.uniform(0.0, late_s, log.time_s.shape)
    t = np.maximum.accumulate(t) + np.arange(len(t)) * 1e-9
    return replace(log, time_s=t)


def lowpassed(log: ImuLog, corner_hz: float) -> ImuLog:
    """Accelerometer and gyroscope behind a causal second-order Butterworth at ``corner_hz``."""
    sos = butter(2, corner_hz, fs=log.rate_hz, output="sos")

    def run(x: np.ndarray) -> np.ndarray:
        # Started settled on the first sample: a phone's filter has run long before the log begins.
        return sosfilt(sos, x - x[0], axis=0) + x[0]

    return replace(log, acc_m_s2=run(log.acc_m_s2), gyro_rad_s=run(log.gyro_rad_s))


def noisy(log: ImuLog, sigma_m_s2: float, seed: int = 0) -> ImuLog:
    rng = np.random.default_rng(seed)
    return replace(log, acc_m_s2=log.acc_m_s2 + rng.normal(0.0, sigma_m_s2, log.acc_m_s2.shape))


PHONES: dict[str, Callable[[ImuLog], ImuLog]] = {
    "recorded": lambda log: log,
    "rate_50hz": lambda log: resampled(log, 50.0),
    "rate_200hz": lambda log: resampled(log, 200.0),
    "jitter_4ms": lambda log: jittered(log, 0.004),
    "lowpass_15hz": lambda log: lowpassed(log, 15.0),
    "lowpass_8hz": lambda log: lowpassed(log, 8.0),
    "lowpass_4hz": lambda log: lowpassed(log, 4.0),
    "acc_scale_0.97": lambda log: replace(log, acc_m_s2=0.97 * log.acc_m_s2),
    "acc_scale_1.03": lambda log: replace(log, acc_m_s2=1.03 * log.acc_m_s2),
    "acc_noise_0.1": lambda log: noisy(log, 0.1),
    "gyro_bias_0.02": lambda log: replace(log, gyro_rad_s=log.gyro_rad_s + 0.02),
    "no_attitude": lambda log: replace(log, quat_wxyz=None),
    "no_attitude_gyro_bias_0.01": lambda log: replace(log, quat_wxyz=None, gyro_rad_s=log.gyro_rad_s + 0.01),
}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--model", action="append", default=[], help="a shipped name or .onnx (repeatable)")
    ap.add_argument("--pdr", action="store_true", help="also the step-counting baseline")
    ap.add_argument("--root", default="$OXIOD_DIR", help="the dataset's folder")
    ap.add_argument("--list", default="$OXIOD_DIR/splits/val.txt", help="the walks, one name per line")
    ap.add_argument("--phones", default=",".join(PHONES), help="the changes, comma-separated: " + ", ".join(PHONES))
    ap.add_argument("--threads", type=int, default=1, help="onnxruntime threads")
    ap.add_argument("--out", default="runs/phone_sweep.json")
    args = ap.parse_args()
    phones = args.phones.split(",")
    unknown = [p for p in phones if p not in PHONES]
    if unknown:
        ap.error(f"unknown --phones {', '.join(unknown)}; known: {', '.join(PHONES)}")
    models = args.model or ["resnet"]
    methods = [(label, PredictConfig(method="model", model=m, heading="off", threads=args.threads))
               for label, m in zip(model_labels(models), models)]
    if args.pdr:
        methods.insert(0, ("pdr", PredictConfig(method="pdr", heading="off")))
    root, list_path = os.path.expandvars(args.root), os.path.expandvars(args.list)
    logs = {name: read_log(os.path.join(root, name)) for name in read_list(list_path)}
    table: dict[str, dict[str, dict]] = {}
    for phone in phones:
        changed = {name: PHONES[phone](log) for name, log in logs.items()}
        for label, config in methods:
            results = [evaluate_log(log, name, config, "first5m")[0] for name, log in changed.items()]
            ratios = [r.length_ratio for r in results if r.length_ratio is not None]
            cell = {"ate_m": float(np.mean([r.metrics.ate_m for r in results])),
                    "rte_m": float(np.mean([r.metrics.rte_m for r in results])),
                    "length_ratio_median": float(np.median(ratios)) if ratios else None,
                    "per_sequence_length_ratio": [r.length_ratio for r in results]}
            table.setdefault(phone, {})[label] = cell
            print(f"{phone:16s} {label:30s} ATE {cell['ate_m']:5.2f}  RTE {cell['rte_m']:5.2f} m  "
                  f"length x{cell['length_ratio_median']:.3f}", flush=True)
    labels = [label for label, _ in methods]
    print("\n| phone | " + " | ".join(labels) + " |")
    print("| --- |" + " ---: |" * len(labels))
    for phone, row in table.items():
        print(f"| {phone} | " + " | ".join(f"{row[lb]['ate_m']:.2f} / {row[lb]['rte_m']:.2f}, "
                                          f"x{row[lb]['length_ratio_median']:.2f}" for lb in labels) + " |")
    os.makedirs(os.path.dirname(os.path.abspath(args.out)), exist_ok=True)
    with open(args.out, "w", encoding="utf-8") as handle:
        json.dump({"sequences": list(logs), "table": table}, handle, indent=1)
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
