"""StreamingPredictor / ronin stream: the same trajectory as ronin predict, in constant memory."""

import threading
import time

import numpy as np
import pytest
from click.testing import CliRunner

from ronin_cli.cli import cli
from ronin_cli.errors import RoninError
from ronin_cli.imulog import ImuLog
from ronin_cli.io.ronin_csv import write_imu_csv
from ronin_cli.predict import PredictConfig, predict
from ronin_cli.simulate import SimConfig, simulate_walk
from ronin_cli.streaming import StreamingPredictor


@pytest.fixture(scope="module")
def walk():
    seq = simulate_walk(SimConfig(duration_s=30.0, rate_hz=150.0, seed=3))
    t = seq.time_s + 5000.0   # an absolute clock, as a phone gives
    log = ImuLog(source="walk", format="ronin-csv", t0_s=5000.0, time_s=seq.time_s, gyro_rad_s=seq.gyro_rad_s,
                 acc_m_s2=seq.acc_m_s2, quat_wxyz=seq.game_rv_wxyz)
    return t, seq, log


def _stream(predictor, t, seq, quats=True, seed=0):
    rng = np.random.default_rng(seed)
    parts, i = [], 0
    while i < t.shape[0]:
        k = int(rng.integers(1, 40))
        s = slice(i, i + k)
        parts.append(predictor.push(t[s], seq.gyro_rad_s[s], seq.acc_m_s2[s], seq.game_rv_wxyz[s] if quats else None))
        i += k
    parts.append(predictor.finish())
    return (np.concatenate([p.time_s for p in parts]), np.concatenate([p.xy_m for p in parts]),
            np.concatenate([p.window_last for p in parts]))


@pytest.mark.parametrize("model", ["resnet", "tcn"])   # window-mean in the device-heading frame; per-frame
def test_stream_fed_a_whole_log_matches_predict(walk, model):
    t, seq, log = walk
    traj = predict(log, PredictConfig(method="model", model=model, orientation="device", heading="off", threads=1))
    times, xy, last = _stream(StreamingPredictor(model, orientation="device"), t, seq)
    assert times.shape == traj.time_s.shape
    np.testing.assert_allclose(times, traj.time_s, atol=1e-9, rtol=0)
    assert np.abs(xy - traj.xy_m).max() < 1e-6
    assert 0 < last.sum() <= traj.time_s.shape[0] // 10 + 2     # about one row per window


@pytest.mark.parametrize("span_s", [0.0, 3.0])
def test_stream_fuses_the_direction_as_predict_does(walk, span_s):
    # the offset averaged over the span, frames held back half a span: the same trajectory
    t, seq, log = walk
    traj = predict(log, PredictConfig(method="model", model="resnet", orientation="device", heading="off",
                                      threads=1, direction_span_s=span_s))
    times, xy, _ = _stream(StreamingPredictor("resnet", orientation="device", direction_span_s=span_s), t, seq)
    np.testing.assert_allclose(times, traj.time_s, atol=1e-9, rtol=0)
    assert np.abs(xy - traj.xy_m).max() < 1e-6
    own = predict(log, PredictConfig(method="model", model="resnet", orientation="device", heading="off",
                                     threads=1, direction_span_s=0.0 if span_s else 3.0))
    assert np.abs(own.xy_m - traj.xy_m).max() > 1e-3     # the span changes the path: the check has teeth


def test_stream_with_an_incremental_ahrs_matches_predict_with_the_ahrs(walk):
    t, seq, log = walk
    traj = predict(log, PredictConfig(method="model", model="resnet", orientation="ahrs", heading="off", threads=1))
    _, xy, _ = _stream(StreamingPredictor("resnet", orientation="ahrs"), t, seq, quats=False)
    assert np.abs(xy - traj.xy_m).max() < 1e-6


def test_the_same_bits_however_the_stream_is_cut(walk):
    t, seq, _ = walk
    n = 1500   # 10 s; quaternions off unit length, as a CSV's 6 decimals leave them
    quat = np.round(seq.game_rv_wxyz[:n] * 1.0003, 6)
    outputs = []
    for sizes in ([1] * n, [n], [37, 1, 1, 500, 2, 959]):
        predictor = StreamingPredictor("resnet_light", orientation="device")
        parts, i = [], 0
        for k in sizes:
            s = slice(i, i + k)
            if k == 1:   # one sample as scalars and flat arrays: the cheap path
                parts.append(predictor.push(float(t[i]), seq.gyro_rad_s[i], seq.acc_m_s2[i], quat[i]))
            else:
                parts.append(predictor.push(t[s], seq.gyro_rad_s[s], seq.acc_m_s2[s], quat[s]))
            i += k
        parts.append(predictor.finish())
        outputs.append(np.concatenate([p.xy_m for p in parts] + [p.v_m_s for p in parts]))
    assert outputs[0].shape == outputs[1].shape == outputs[2].shape
    assert np.array_equal(outputs[0], outputs[1]) and np.array_equal(outputs[0], outputs[2])


def test_windows_released_together_give_the_same_bits(walk):
    # the direction fusion holds rows for seconds anyway: by default five windows' rows are made
    # final together (cheaper per velocity), with the bits of releasing each window alone
    t, seq, _ = walk
    n = 1500
    outputs, nonempty = [], []
    for release in (1, None, 3):
        predictor = StreamingPredictor("resnet_light", orientation="device", release_windows=release)
        parts = [predictor.push(float(t[i]), seq.gyro_rad_s[i], seq.acc_m_s2[i], seq.game_rv_wxyz[i]) for i in range(n)]
        nonempty.append(sum(len(p) > 0 for p in parts))
        parts.append(predictor.finish())
        outputs.append(np.concatenate([p.xy_m for p in parts] + [p.v_m_s for p in parts]))
    assert StreamingPredictor("resnet_light", orientation="device").release_windows == 5
    assert StreamingPredictor("resnet_light", orientation="device", direction_span_s=0).release_windows == 1
    assert np.array_equal(outputs[0], outputs[1]) and np.array_equal(outputs[0], outputs[2])
    assert nonempty[0] > 4 * nonempty[1] and nonempty[1] > 0 and nonempty[2] > nonempty[1]
    with pytest.raises(RoninError, match="release_windows"):
        StreamingPredictor("resnet_light", release_windows=0)


def _jumping(quat_wxyz):
    """The orientation with its yaw jumping 30 deg at three moments (an iPhone attitude at turns)."""
    from scipy.spatial.transform import Rotation

    n = quat_wxyz.shape[0]
    yaw = np.radians(30.0) * np.searchsorted([n // 4, n // 2, 3 * n // 4], np.arange(n), side="right")
    turned = Rotation.from_euler("z", yaw[:, None]) * Rotation.from_quat(quat_wxyz, scalar_first=True)
    return turned.as_quat(scalar_first=True)


@pytest.mark.parametrize("jumps", [False, True])
def test_auto_orientation_makes_predicts_choice(walk, jumps):
    t, seq, log = walk
    quat = _jumping(seq.game_rv_wxyz) if jumps else seq.game_rv_wxyz
    log = ImuLog(source="walk", format="ronin-csv", t0_s=log.t0_s, time_s=log.time_s, gyro_rad_s=log.gyro_rad_s,
                 acc_m_s2=log.acc_m_s2, quat_wxyz=quat)
    traj = predict(log, PredictConfig(method="model", model="resnet", orientation="auto", heading="off", threads=1))
    predictor = StreamingPredictor("resnet", orientation="auto")
    first = predictor.push(t[:1000], seq.gyro_rad_s[:1000], seq.acc_m_s2[:1000], quat[:1000])
    assert len(first) == 0 and not predictor.orientation_chosen     # 6.7 s: still gathering evidence
    rest = predictor.push(t[1000:], seq.gyro_rad_s[1000:], seq.acc_m_s2[1000:], quat[1000:])
    tail = predictor.finish()      # a 30 s walk: judged, like predict, on all of it
    assert predictor.orientation == ("ahrs" if jumps else "device")
    assert ("departs" in predictor.orientation_note) == jumps
    xy = np.concatenate([rest.xy_m, tail.xy_m])
    assert xy.shape == traj.xy_m.shape and np.abs(xy - traj.xy_m).max() < 1e-6


def test_auto_without_a_quaternion_is_the_ahrs(walk):
    t, seq, _ = walk
    predictor = StreamingPredictor("resnet", orientation="auto")
    predictor.push(t[:10], seq.gyro_rad_s[:10], seq.acc_m_s2[:10])
    assert predictor.orientation == "ahrs" and predictor.orientation_chosen


def test_memory_is_constant(walk):
    t, seq, _ = walk
    predictor = StreamingPredictor("resnet", orientation="device")
    buffers = None
    for repeat in range(4):  # the same 30 s walk four times over: 2 minutes of stream
        shift = repeat * (t[-1] - t[0] + 0.01)
        for i in range(0, t.shape[0], 97):
            s = slice(i, i + 97)
            predictor.push(t[s] + shift, seq.gyro_rad_s[s], seq.acc_m_s2[s], seq.game_rv_wxyz[s])
        if buffers is None:   # after the first 30 s, no buffer is ever reallocated
            buffers = (predictor._features.data, predictor._phasors.data, predictor._raw.data)
    assert all(a is b for a, b in zip(buffers, (predictor._features.data, predictor._phasors.data,
                                                predictor._raw.data)))
    # raw samples wait for the first window at most: 2 s at 150 Hz, plus one push, doubled
    assert predictor._features.length <= 4 * predictor.window and predictor._raw.data.shape[0] <= 2 * (300 + 97)


def test_bad_samples_are_refused(walk):
    t, seq, _ = walk
    predictor = StreamingPredictor("resnet", orientation="device")
    predictor.push(t[:10], seq.gyro_rad_s[:10], seq.acc_m_s2[:10], seq.game_rv_wxyz[:10])
    with pytest.raises(RoninError, match="increase"):
        predictor.push(t[5:8], seq.gyro_rad_s[5:8], seq.acc_m_s2[5:8], seq.game_rv_wxyz[5:8])
    with pytest.raises(RoninError, match="quat_wxyz"):
        predictor.push(t[10:12], seq.gyro_rad_s[10:12], seq.acc_m_s2[10:12])
    with pytest.raises(RoninError, match="auto"):
        StreamingPredictor("resnet", orientation="ahrs-mag")


def test_cli_stream_of_a_file_and_of_a_growing_file(walk, tmp_path):
    t, seq, log = walk
    path = tmp_path / "log.csv"
    write_imu_csv(str(path), t, seq.gyro_rad_s, seq.acc_m_s2, seq.game_rv_wxyz)
    result = CliRunner().invoke(cli, ["stream", str(path)])
    assert result.exit_code == 0, result.output
    rows = np.loadtxt(result.stdout.splitlines()[1:], delimiter=",")
    traj = predict(log, PredictConfig(method="model", orientation="device", heading="off", threads=1))
    at = np.searchsorted(traj.time_s, rows[:, 0] - 1e-7)
    assert np.abs(rows[:, 1:3] - traj.xy_m[at]).max() < 1e-5       # 6 decimals written
    # a log still being written: lines appended by another thread, --follow reads them as they come
    growing = tmp_path / "growing.csv"
    lines = path.read_text().splitlines(keepends=True)
    growing.write_text("".join(lines[:200]))

    def append():
        with open(growing, "a") as handle:
            for k in range(200, len(lines), 500):
                time.sleep(0.05)
                handle.write("".join(lines[k:k + 500]))
                handle.flush()

    writer = threading.Thread(target=append)
    writer.start()
    followed = CliRunner().invoke(cli, ["stream", str(growing), "--follow", "--idle-timeout", "1.5"])
    writer.join()
    assert followed.exit_code == 0, followed.output
    assert followed.stdout == result.stdout and "orientation: the device" in followed.stderr


def test_predict_chunked_writes_the_same_trajectory(walk, tmp_path):
    t, seq, _ = walk
    path = tmp_path / "log.csv"
    write_imu_csv(str(path), t, seq.gyro_rad_s, seq.acc_m_s2, seq.game_rv_wxyz)
    whole, chunked = tmp_path / "whole.csv", tmp_path / "chunked.csv"
    a = CliRunner().invoke(cli, ["predict", str(path), "-o", str(whole), "--orientation", "device",
                                 "--no-heading", "-q"])
    b = CliRunner().invoke(cli, ["predict", str(path), "-o", str(chunked), "--orientation", "device", "--chunked",
                                 "--no-heading"])
    assert a.exit_code == 0 and b.exit_code == 0, a.output + b.output
    x, y = np.loadtxt(whole, delimiter=",", skiprows=1), np.loadtxt(chunked, delimiter=",", skiprows=1)
    assert x.shape == y.shape and np.abs(x - y).max() <= 2e-6     # 6 decimals, rounding only
    import ronin_cli.chunked as chunked_module

    small = tmp_path / "small_blocks.csv"
    chunked_module.predict_csv_chunked(str(path), str(small), None, "device", chunk_rows=777)
    assert np.abs(np.loadtxt(small, delimiter=",", skiprows=1) - y).max() <= 2e-6
    bad = CliRunner().invoke(cli, ["predict", str(path), "-o", str(tmp_path / "p.csv"), "--chunked", "--method", "pdr"])
    assert bad.exit_code != 0 and "--chunked" in bad.output


@pytest.mark.parametrize("orientation, seconds", [("device", 30.0), ("ahrs", 30.0), ("device", 12.0)])
def test_predict_chunked_writes_the_body_heading_as_predict_does(walk, tmp_path, orientation, seconds):
    # the heading network on the trajectory's own frames, block by block, joined onto its rows
    # (12 s: shorter than the heading window, run as one window of the log's length as predict does)
    t, seq, _ = walk
    n = int(seconds * 150)
    path = tmp_path / "log.csv"
    write_imu_csv(str(path), t[:n], seq.gyro_rad_s[:n], seq.acc_m_s2[:n], seq.game_rv_wxyz[:n])
    whole, chunked = tmp_path / "whole.csv", tmp_path / "chunked.csv"
    a = CliRunner().invoke(cli, ["predict", str(path), "-o", str(whole), "--orientation", orientation, "-q"])
    b = CliRunner().invoke(cli, ["predict", str(path), "-o", str(chunked), "--orientation", orientation, "--chunked",
                                 "-q"])
    assert a.exit_code == 0 and b.exit_code == 0, a.output + b.output
    assert whole.read_text().splitlines()[0] == chunked.read_text().splitlines()[0].strip()
    header = chunked.read_text().splitlines()[0].strip().split(",")
    assert header[5] == "heading_rad"
    x, y = np.loadtxt(whole, delimiter=",", skiprows=1), np.loadtxt(chunked, delimiter=",", skiprows=1)
    assert x.shape == y.shape
    others = [k for k in range(len(header)) if k != 5]     # positions, velocities (and sigmas)
    assert np.abs(x[:, others] - y[:, others]).max() <= 2e-6
    turn = np.angle(np.exp(1j * (x[:, 5] - y[:, 5])))
    assert np.abs(turn).max() <= 2e-6
    assert np.ptp(np.unwrap(x[:, 5])) > 0.1      # a heading that moves: the comparison has teeth
    import ronin_cli.chunked as chunked_module
    from ronin_cli.shipped import HEADING_MODEL, shipped_model_path

    small = tmp_path / "small_blocks.csv"
    chunked_module.predict_csv_chunked(str(path), str(small), None, orientation, chunk_rows=333,
                                       heading_model=shipped_model_path(HEADING_MODEL))
    z = np.loadtxt(small, delimiter=",", skiprows=1)
    assert z.shape == y.shape and np.abs(np.angle(np.exp(1j * (z[:, 5] - y[:, 5])))).max() <= 2e-6
