import json
import os

import h5py
import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from ronin_cli.core.input_frames import to_world
from ronin_cli.core.resample import resample_log
from ronin_cli.imulog import GRAVITY_M_S2
from ronin_cli.io import detect_format, read_ground_truth, read_log
from tests.conftest import still_log, write_ronin_csv


def test_ronin_csv_roundtrip(sim_files, sim_sequence):
    log = read_log(sim_files["csv"])
    assert log.format == "ronin-csv" and detect_format(sim_files["csv"]) == "ronin-csv"
    np.testing.assert_allclose(log.gyro_rad_s, sim_sequence.gyro_rad_s, atol=1e-6)
    np.testing.assert_allclose(log.acc_m_s2, sim_sequence.acc_m_s2, atol=1e-6)
    assert log.quat_wxyz.shape == (sim_sequence.time_s.shape[0], 4)


def test_ronin_csv_header_quoted_or_upper_case_reads_the_same(sim_files, tmp_path):
    """Spreadsheets quote header cells and some loggers write them in capitals: the same columns."""
    import pandas as pd

    from ronin_cli.io import read_trajectory

    lines = open(sim_files["csv"]).read().splitlines()
    header = lines[0].split(",")
    quoted = tmp_path / "quoted.csv"
    quoted.write_text("\n".join([",".join(f'"{c}"' for c in header)]
                                + [",".join(f'"{v}"' for v in row.split(",")) for row in lines[1:]]) + "\n")
    upper = tmp_path / "upper.csv"
    upper.write_text("\n".join([" , ".join(c.upper() for c in header)] + lines[1:]) + "\n")
    plain = read_log(sim_files["csv"])
    for path in (quoted, upper):
        assert detect_format(str(path)) == "ronin-csv"
        log = read_log(str(path))
        np.testing.assert_array_equal(log.gyro_rad_s, plain.gyro_rad_s)
        np.testing.assert_array_equal(log.quat_wxyz, plain.quat_wxyz)
    gt = pd.read_csv(sim_files["gt"])
    gt.columns = [f"{c.upper()}" for c in gt.columns]
    gt_upper = tmp_path / "gt.csv"
    gt.to_csv(gt_upper, index=False, quoting=1)       # every cell quoted, header in capitals
    t0, truth = read_ground_truth(str(gt_upper))
    assert truth.pos_m.shape[0] == gt.shape[0]
    traj = tmp_path / "traj.csv"
    pd.DataFrame({"TIME_S": gt.TIME_S, "X_M": gt.X_M, "Y_M": gt.Y_M}).to_csv(traj, index=False)
    assert read_trajectory(str(traj)) is not None
    # ronin stream parses lines itself: quoted values too
    from click.testing import CliRunner

    from ronin_cli.cli import cli
    from tests.conftest import make_onnx_model

    model = make_onnx_model(tmp_path / "m.onnx")
    streamed = [CliRunner().invoke(cli, ["stream", str(path), "--model", str(model), "--orientation", "device"])
                for path in (sim_files["csv"], quoted)]
    assert all(r.exit_code == 0 for r in streamed), streamed[1].output
    assert streamed[0].stdout == streamed[1].stdout and streamed[0].stdout.count("\n") > 10


def test_ronin_csv_without_orientation(tmp_path):
    t, gyro, acc, _ = still_log()
    log = read_log(write_ronin_csv(tmp_path / "a.csv", t + 1000.0, gyro, acc))
    assert log.quat_wxyz is None
    assert log.t0_s == pytest.approx(1000.0) and log.time_s[0] == 0.0


def test_ronin_hdf5_applies_calibration(tmp_path):
    n = 500
    folder = tmp_path / "seq"
    folder.mkdir()
    t, gyro, acc, quat = still_log(n)
    with h5py.File(folder / "data.hdf5", "w") as f:
        f["synced/time"] = t + 50.0
        f["synced/gyro_uncalib"] = gyro + 0.02
        f["synced/acce"] = acc * 1.1 + 0.3
        f["synced/game_rv"] = quat
        f["pose/tango_pos"] = np.zeros((n, 3))
    with open(folder / "info.json", "w") as handle:
        json.dump({"imu_init_gyro_bias": [0.02] * 3, "imu_acce_bias": [0.3] * 3,
                   "imu_acce_scale": [1 / 1.1] * 3}, handle)
    log = read_log(str(folder))
    np.testing.assert_allclose(log.gyro_rad_s, gyro, atol=1e-12)
    np.testing.assert_allclose(log.acc_m_s2, acc, atol=1e-12)
    assert log.ground_truth is not None and log.t0_s == pytest.approx(50.0)


def test_ronin_hdf5_without_pose_is_valid(sim_files, tmp_path):
    src = os.path.join(sim_files["hdf5_dir"], "data.hdf5")
    dst = tmp_path / "data.hdf5"
    with h5py.File(src, "r") as fin, h5py.File(dst, "w") as fout:
        fin.copy("synced", fout)
    log = read_log(str(dst))
    assert log.ground_truth is None and log.quat_wxyz is not None


def _write_oxiod_iphone(folder, seq, vicon_time=True, extra_gt_rows=0):
    """The simulator's walk as OxIOD iPhone files: iOS signs, Euler attitude, Vicon ground truth."""
    os.makedirs(folder, exist_ok=True)
    rot = Rotation.from_quat(seq.game_rv_wxyz, scalar_first=True)
    yaw, pitch, roll = rot.as_euler("ZXY").T
    gravity_g = -rot.inv().apply([0.0, 0.0, 1.0])
    total_g = -seq.acc_m_s2 / GRAVITY_M_S2
    user_g = total_g - gravity_g
    n = seq.time_s.shape[0]
    time_col = np.full(n, 1.4955e11) if vicon_time else 1.5e9 + seq.time_s
    mag = np.tile([20.0, 0.0, -40.0], (n, 1))
    imu = np.column_stack([time_col, roll, pitch, yaw, seq.gyro_rad_s, gravity_g, user_g, mag])
    np.savetxt(os.path.join(folder, "imu1.csv"), imu, delimiter=",", fmt="%.12g")
    q_xyzw = Rotation.from_quat(seq.body_quat_wxyz, scalar_first=True).as_quat()
    m = n + extra_gt_rows
    pos = np.concatenate([seq.body_pos_m, np.repeat(seq.body_pos_m[-1:], extra_gt_rows, 0)])
    q_xyzw = np.concatenate([q_xyzw, np.repeat(q_xyzw[-1:], extra_gt_rows, 0)])
    gt = np.column_stack([np.full(m, 1.4955e11), np.arange(m), pos, q_xyzw])
    name = "vi1.csv" if extra_gt_rows == 0 else "tango1.csv"
    np.savetxt(os.path.join(folder, name), gt, delimiter=",", fmt="%.9g")
    return folder


def test_oxiod_iphone_signs_attitude_and_vicon_time(tmp_path, sim_sequence):
    folder = _write_oxiod_iphone(str(tmp_path / "handheld_seq1"), sim_sequence)
    assert detect_format(folder) == "oxiod"
    log = read_log(folder)
    np.testing.assert_allclose(log.acc_m_s2, sim_sequence.acc_m_s2, atol=1e-5)
    # The attitude conversion must put the file's own gravity vector on the world's -z.
    rot = Rotation.from_quat(log.quat_wxyz, scalar_first=True)
    gravity_world = rot.apply(-log.acc_m_s2 / GRAVITY_M_S2 + 0 * log.acc_m_s2)
    assert np.median(gravity_world[:, 2]) < -0.9
    np.testing.assert_allclose(log.time_s, np.arange(log.n_frames) / 100.0)
    assert any("time = row / 100" in n for n in log.notes)
    np.testing.assert_allclose(log.ground_truth.pos_m, sim_sequence.body_pos_m, atol=1e-6)


def test_oxiod_tango_is_truncated_and_unix_time_kept(tmp_path, sim_sequence):
    folder = _write_oxiod_iphone(str(tmp_path / "large_scale_seq1"), sim_sequence,
                                 vicon_time=False, extra_gt_rows=12)
    log = read_log(os.path.join(folder, "imu1.csv"))
    assert log.ground_truth.pos_m.shape[0] == log.n_frames
    assert log.t0_s == pytest.approx(1.5e9)


def test_oxiod_nexus_drops_warmup_and_has_no_orientation(tmp_path, sim_sequence):
    folder = tmp_path / "nexus"
    folder.mkdir()
    n = sim_sequence.time_s.shape[0]
    gyro = sim_sequence.gyro_rad_s.copy()
    mag = np.tile([20.0, 0.0, -40.0], (n, 1))
    gyro[:7] = 0.0
    mag[:7] = 0.0
    imu = np.column_stack([np.full(n, 1.5145e11), sim_sequence.acc_m_s2, gyro, mag])
    np.savetxt(folder / "imu3.csv", imu, delimiter=",", fmt="%.9g")
    log = read_log(str(folder))
    assert log.quat_wxyz is None and log.n_frames == n - 7
    assert any("warm-up" in note for note in log.notes)


def test_ground_truth_csv_and_resampling(sim_files):
    t0, gt = read_ground_truth(sim_files["gt"])
    assert gt.pos_m.shape[1] == 3 and t0 == 0.0
    log = read_log(sim_files["csv"])
    half = resample_log(log, 50.0)
    assert half.n_frames == (log.n_frames - 1) // 2 + 1
    np.testing.assert_allclose(np.linalg.norm(half.quat_wxyz, axis=1), 1.0, atol=1e-12)


def test_world_frame_features_put_gravity_on_z(sim_files):
    log = read_log(sim_files["csv"])
    acc_world = to_world(log.acc_m_s2, log.quat_wxyz)
    assert np.mean(acc_world[:, 2]) == pytest.approx(GRAVITY_M_S2, abs=0.1)
    assert abs(np.mean(acc_world[:, 0])) < 0.1
