"""Writing simulated sequences in the RoNIN dataset layout, and whole split datasets."""

from __future__ import annotations

import contextlib
import json
import os
from collections.abc import Callable, Iterable
from dataclasses import asdict, dataclass, field, replace

import numpy as np

from ronin_cli.simulate.config import PLACEMENTS, SimConfig, SimSequence, Subject
from ronin_cli.simulate.sequence import simulate_walk


def write_sequence(seq: SimSequence, out_dir: str, name: str = "walk", *, csv: bool = True) -> list[str]:
    """Write ``NAME/data.hdf5`` + ``NAME/info.json`` (RoNIN layout) and, with ``csv``,
    ``NAME.csv`` (ronin CSV) and ``NAME_gt.csv``. Returns the paths written."""
    return write_walk([seq], out_dir, name, csv=csv)


def write_walk(pieces: Iterable[SimSequence], out_dir: str, name: str = "walk", *, csv: bool = True,
               on_piece: Callable[[SimSequence], None] | None = None) -> list[str]:
    """``write_sequence`` of a walk given as consecutive pieces (``simulate_segments``), each
    written as it comes, so that memory is one piece's however long the walk. ``on_piece`` is
    called after each. Every file goes through a temp file renamed into place: Ctrl-C leaves no
    short walk."""
    from ronin_cli.io.ronin_csv import GROUND_TRUTH_COLUMNS, IMU_COLUMNS, QUAT_COLUMNS
    from ronin_cli.io.ronin_hdf5 import RoninHdf5Writer
    from ronin_cli.io.writers import atomic_output

    os.makedirs(out_dir, exist_ok=True)
    folder = os.path.join(out_dir, name)
    os.makedirs(folder, exist_ok=True)
    imu_path, gt_path = os.path.join(out_dir, f"{name}.csv"), os.path.join(out_dir, f"{name}_gt.csv")
    h5_path = os.path.join(folder, "data.hdf5")
    info: dict | None = None           # from the first piece (no piece is held past its turn)
    placements: list[tuple[float, str]] = []
    with contextlib.ExitStack() as stack:
        if csv:
            imu = stack.enter_context(atomic_output(imu_path))
            gt = stack.enter_context(atomic_output(gt_path))
            imu.write(",".join(IMU_COLUMNS + QUAT_COLUMNS) + "\n")
            gt.write(",".join(GROUND_TRUTH_COLUMNS) + "\n")
        h5 = stack.enter_context(RoninHdf5Writer(h5_path))
        for seq in pieces:
            if info is None:
                calibration = _measured_calibration(seq)
                info = {
                    "synthetic": True, "simulator": "ronin_cli.simulate", "subject": asdict(seq.subject),
                    "config": {k: v for k, v in asdict(seq.config).items() if k != "subject"},
                    "imu_init_gyro_bias": calibration[0].tolist(),
                    "imu_acce_bias": calibration[1].tolist(), "imu_acce_scale": calibration[2].tolist(),
                    "yaw_offset_rad": seq.yaw_offset_rad,
                    "tango_to_body_yaw_rad": -seq.tracker_yaw_rad,
                }
            if csv:
                rows = np.concatenate([seq.time_s[:, None], seq.gyro_rad_s, seq.acc_m_s2, seq.game_rv_wxyz], 1)
                np.savetxt(imu, rows, fmt=["%.4f"] + ["%.6f"] * 6 + ["%.7f"] * 4, delimiter=",")
                np.savetxt(gt, np.concatenate([seq.time_s[:, None], seq.body_pos_m], 1), fmt="%.4f", delimiter=",")
            h5.append(seq.time_s, seq.gyro_rad_s, seq.acc_m_s2, seq.game_rv_wxyz,
                      gyro_rad_s=seq.gyro_rad_s - calibration[0], tango_pos_m=seq.body_pos_m,
                      tango_ori_wxyz=seq.body_quat_wxyz, body_heading_rad=seq.body_heading_rad)
            placements += seq.placement_schedule
            if on_piece is not None:
                on_piece(seq)
            del seq   # before the next piece is made
        if info is None:
            raise ValueError("a walk of no pieces")
    info["placements"] = [{"start_s": s, "placement": p} for s, p in placements]
    info_path = os.path.join(folder, "info.json")
    with atomic_output(info_path) as handle:
        json.dump(info, handle, indent=2)
    return ([imu_path, gt_path] if csv else []) + [h5_path, info_path]


def _measured_calibration(seq: SimSequence) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(gyro bias, accelerometer bias, accelerometer scale) as a calibration would have measured
    them: the true ones with small errors (``SimConfig.calibration_error``)."""
    rng = np.random.default_rng(seq.config.seed + 7919)
    err = seq.config.calibration_error
    gyro_bias = seq.gyro_bias_rad_s + rng.normal(0, err * seq.config.gyro_bias_rad_s, 3)
    acc_bias = seq.acc_bias_m_s2 + rng.normal(0, err * seq.config.acc_bias_m_s2, 3)
    acc_scale = 1.0 / seq.acc_scale + rng.normal(0, err * seq.config.scale_error, 3)
    return gyro_bias, acc_bias, acc_scale


@dataclass(frozen=True)
class DatasetSplit:
    train: list[str]
    val: list[str]
    test_seen: list[str]
    test_unseen: list[str]
    notes: list[str] = field(default_factory=list)   # how a list was filled, or why it is empty


def simulate_dataset(out_dir: str, subjects: int, minutes: float, seed: int = 0, rate_hz: float = 200.0,
                     sequence_minutes: tuple[float, float] = (3.0, 8.0), unseen_fraction: float = 0.2,
                     on_progress=None, placements: tuple[str, ...] = PLACEMENTS,
                     speed_range_m_s: tuple[float, float] | None = None) -> DatasetSplit:
    """Write a RoNIN-layout dataset: ``minutes`` of walking spread over ``subjects`` people.

    Each sequence is ``out_dir/<subject>_<k>/data.hdf5`` + ``info.json``. Split by subject as the
    paper does: about ``unseen_fraction`` of the subjects appear only in ``test_unseen.txt``; the
    sequences of the others go to ``train.txt`` / ``val.txt`` / ``test_seen.txt`` (~70/10/20).
    ``placements``: the phone placements the sequences choose among (``config.PLACEMENTS``);
    ``speed_range_m_s``: the walking speeds drawn per straight segment (None: ``SimConfig``'s).
    """
    if subjects < 1:
        raise ValueError("subjects must be >= 1")
    rng = np.random.default_rng(seed)
    people = [Subject.draw(rng, f"s{i:02d}") for i in range(subjects)]
    n_unseen = int(round(subjects * unseen_fraction)) if subjects >= 3 else 0
    unseen = {p.name for p in people[subjects - n_unseen:]}
    split = DatasetSplit([], [], [], [])
    per_subject_s = minutes * 60.0 / subjects
    pool: list[str] = []
    for person in people:
        remaining, k, names = per_subject_s, 0, []
        while remaining > 30.0:
            length = min(remaining, float(rng.uniform(*sequence_minutes)) * 60.0)
            name = f"{person.name}_{k:02d}"
            config = SimConfig(duration_s=length, rate_hz=rate_hz, seed=int(rng.integers(0, 2**31 - 1)),
                               subject=person, placements=placements)
            if speed_range_m_s is not None:
                config = replace(config, speed_range_m_s=(float(speed_range_m_s[0]), float(speed_range_m_s[1])))
            write_sequence(simulate_walk(config), out_dir, name, csv=False)
            names.append(name)
            remaining -= length
            k += 1
            if on_progress is not None:
                on_progress(name, length)
        if person.name in unseen:
            split.test_unseen.extend(names)
            continue
        first = int(rng.integers(0, len(names)))
        split.train.append(names[first])  # every seen subject is in the training set
        pool.extend(n for i, n in enumerate(names) if i != first)
    order = [pool[i] for i in rng.permutation(len(pool))]
    seen_total = len(order) + len(split.train)
    n_test = min(len(order), max(1, round(0.2 * seen_total)))
    n_val = min(len(order) - n_test, max(1, round(0.1 * seen_total)))
    split.test_seen.extend(order[:n_test])
    split.val.extend(order[n_test:n_test + n_val])
    split.train.extend(order[n_test + n_val:])
    # One sequence per seen subject leaves no second sequence for val / test_seen: give them a
    # training subject's only sequence (that subject is then seen in training no more).
    for target, label in ((split.val, "val"), (split.test_seen, "test_seen")):
        if not target and len(split.train) >= 3:
            target.append(split.train.pop())
            split.notes.append(f"{label}.txt holds {target[0]}, the only sequence of its subject (too few "
                               "minutes per subject for a second): that subject is not in train.txt")
        elif not target:
            split.notes.append(f"{label}.txt is empty: {len(split.train)} training sequence(s) leave none for it "
                               "(more --subjects or --minutes)")
    from ronin_cli.io.writers import atomic_output

    for list_name in ("train", "val", "test_seen", "test_unseen"):
        with atomic_output(os.path.join(out_dir, f"{list_name}.txt")) as handle:
            handle.write("\n".join(sorted(getattr(split, list_name))) + "\n")
    return split
