import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from ronin_cli.imulog import GRAVITY_M_S2
from ronin_cli.io import read_log
from ronin_cli.simulate import SimConfig, simulate_walk


def test_true_acceleration_integrates_to_positions(sim_sequence):
    t = sim_sequence.time_s
    v = np.gradient(sim_sequence.phone_pos_m, t, axis=0)
    dt = np.diff(t)[:, None]
    acc = sim_sequence.true_acc_world_m_s2
    v_int = v[0] + np.concatenate([np.zeros((1, 3)), np.cumsum(0.5 * (acc[1:] + acc[:-1]) * dt, 0)])
    pos = sim_sequence.phone_pos_m[0] + np.concatenate(
        [np.zeros((1, 3)), np.cumsum(0.5 * (v_int[1:] + v_int[:-1]) * dt, 0)])
    assert np.max(np.abs(pos - sim_sequence.phone_pos_m)) < 0.05  # 40 s of double integration


def test_true_gyro_integrates_to_orientations(sim_sequence):
    t = sim_sequence.time_s
    rot = Rotation.from_quat(sim_sequence.device_quat_wxyz[0], scalar_first=True)
    w = sim_sequence.true_gyro_rad_s
    for i in range(1, t.shape[0]):
        rot = rot * Rotation.from_rotvec(0.5 * (w[i - 1] + w[i]) * (t[i] - t[i - 1]))
    final = Rotation.from_quat(sim_sequence.device_quat_wxyz[-1], scalar_first=True)
    assert np.degrees((final.inv() * rot).magnitude()) < 1.0


def test_accelerometer_reads_gravity_at_rest():
    seq = simulate_walk(SimConfig(duration_s=10.0, rate_hz=100.0, seed=5, acc_noise_m_s2=0.0,
                                  acc_bias_m_s2=0.0, scale_error=0.0))
    still = slice(0, 50)  # the walk starts with 3 s standing (smoothing reaches 2 s back)
    np.testing.assert_allclose(np.linalg.norm(seq.acc_m_s2[still], axis=1), GRAVITY_M_S2, atol=1e-3)


def test_written_files_pass_the_readers(sim_files, sim_sequence):
    import json
    import os

    log = read_log(sim_files["hdf5_dir"])
    assert log.format == "ronin-hdf5" and log.ground_truth is not None
    with open(os.path.join(sim_files["hdf5_dir"], "info.json")) as handle:
        info = json.load(handle)
    # info.json's calibration (measured, so slightly off the truth) is applied by the reader.
    np.testing.assert_allclose(log.gyro_rad_s, sim_sequence.gyro_rad_s - np.array(info["imu_init_gyro_bias"]),
                               atol=1e-12)
    np.testing.assert_allclose(info["imu_init_gyro_bias"], sim_sequence.gyro_bias_rad_s, atol=0.003)
    assert log.ground_truth.heading_rad is not None
    assert [p["placement"] for p in info["placements"]]


def test_walk_is_plausible(sim_sequence):
    speed = np.linalg.norm(np.diff(sim_sequence.body_pos_m[:, :2], axis=0), axis=1) * 100.0
    assert speed.max() < 3.5  # running tops out at 3 m/s
    assert np.percentile(np.linalg.norm(sim_sequence.acc_m_s2, axis=1), 50) == pytest.approx(9.8, abs=0.5)


def test_output_for_a_seed_is_pinned():
    """Refactors of the simulator must not change what a seed produces (values computed before
    the writer moved into io/, and again after the surge fix of 0.1.0; compared with a relative
    tolerance, since the last bits of vectorised trigonometry differ between CPUs)."""
    from ronin_cli.simulate import SimConfig, simulate_walk

    seq = simulate_walk(SimConfig(duration_s=30.0, rate_hz=100.0, seed=0))
    # (re-pinned once, for the intended change of the body's surge: acc and body_pos only)
    pinned = {"gyro_rad_s": (288.166069468112, 5788.848894517167), "acc_m_s2": (30357.610803704305, 32416.856725341808),
              "game_rv_wxyz": (1297.2561724006273, 5514.5624905071545),
              "body_pos_m": (38961.55408742894, 49211.06601489408),
              "body_heading_rad": (1820.7213304678214, 3441.90357053387)}
    for key, (total, magnitude) in pinned.items():
        values = getattr(seq, key)
        assert float(np.sum(values)) == pytest.approx(total, rel=1e-7), key
        assert float(np.sum(np.abs(values))) == pytest.approx(magnitude, rel=1e-7), key


@pytest.mark.parametrize("seed", [1, 3, 13])   # walks that had 94-102 rad/s spikes before the fix
def test_placement_changes_do_not_jump(seed):
    """A placement change blends two orientation tracks; choosing the hemisphere per sample made
    the orientation jump wherever they passed 90 degrees apart (25 of 40 4-minute walks)."""
    from ronin_cli.simulate import SimConfig, simulate_walk

    seq = simulate_walk(SimConfig(duration_s=240.0, rate_hz=100.0, seed=seed))
    assert len(seq.placement_schedule) > 1
    assert np.linalg.norm(seq.true_gyro_rad_s, axis=1).max() < 20.0


def _surge_lead_s(seq) -> float:
    """Time (s) by which the forward acceleration leads the vertical one (their strongest positive
    cross-correlation, within half a step), over the frames walking faster than 0.5 m/s."""
    t = seq.time_s
    rate = 1.0 / (t[1] - t[0])
    v = np.gradient(seq.body_pos_m[:, :2], t, axis=0)
    k = int(2 * rate)
    smooth = np.stack([np.convolve(v[:, i], np.ones(k) / k, mode="same") for i in range(2)], 1)
    direction = smooth / np.maximum(np.linalg.norm(smooth, axis=1, keepdims=True), 1e-9)
    acc = seq.true_acc_world_m_s2
    forward = np.sum(acc[:, :2] * direction, axis=1)
    vertical = acc[:, 2]
    moving = np.linalg.norm(smooth, axis=1) > 0.5
    lags = np.arange(-int(0.25 * rate), int(0.25 * rate) + 1)
    inner = slice(int(0.3 * rate), -int(0.3 * rate))
    corr = [np.corrcoef(vertical[moving][inner], np.roll(forward, lag)[moving][inner])[0, 1] for lag in lags]
    return float(lags[int(np.argmax(corr))] / rate)


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_the_body_surges_like_an_inverted_pendulum(seed):
    """Walking, the body is slowest at the top of its bounce, so its forward acceleration leads its
    vertical acceleration by about a quarter step; on OxIOD's real walks it leads by 0.06-0.22 s
    (``benchmarks/gait_phase.py``: 40 of the 50 training walks, 6 of the 8 validation walks).
    With the surge reversed (the vertical leading by ~0.1 s), networks trained on real walks read
    the simulator's walks as backwards."""
    from ronin_cli.simulate import SimConfig, simulate_walk

    seq = simulate_walk(SimConfig(duration_s=90.0, rate_hz=100.0, seed=seed, placements=("body",)))
    assert 0.04 < _surge_lead_s(seq) < 0.2


def test_every_list_a_small_dataset_writes_is_filled_or_explained(tmp_path):
    from ronin_cli.simulate import simulate_dataset

    split = simulate_dataset(str(tmp_path / "d"), subjects=5, minutes=3.0, seed=1, rate_hz=50.0)
    for name in ("train", "val", "test_seen", "test_unseen"):
        listed = (tmp_path / "d" / f"{name}.txt").read_text().split()
        assert listed == sorted(getattr(split, name)) and listed, name
    assert any("only sequence of its subject" in n for n in split.notes)
    tiny = simulate_dataset(str(tmp_path / "t"), subjects=1, minutes=0.6, seed=1, rate_hz=50.0)
    assert tiny.train and not tiny.val
    assert any(n.startswith("val.txt is empty") for n in tiny.notes)


def test_train_on_an_empty_validation_list_says_which_list(tmp_path):
    pytest.importorskip("torch")
    from click.testing import CliRunner

    from ronin_cli.cli import cli

    (tmp_path / "train.txt").write_text("s00_00\n")
    (tmp_path / "val.txt").write_text("\n")
    config = tmp_path / "c.toml"
    config.write_text(f'[run]\nout_dir = "{tmp_path / "run"}"\n[data]\nroot = "{tmp_path}"\n'
                      f'train_list = "{tmp_path / "train.txt"}"\nval_list = "{tmp_path / "val.txt"}"\n')
    result = CliRunner().invoke(cli, ["train", "--config", str(config)])
    assert result.exit_code == 1
    assert result.output.strip() == f"Error: {tmp_path / 'val.txt'}: the list names no sequences."


def test_each_placement_pose_is_computed_only_where_it_is_seen(monkeypatch):
    """Linear cost: a placement occurrence's pose covers its own dwell (plus warm-up and the next
    blend), never the whole walk, so a walk twice as long costs twice as much."""
    import ronin_cli.simulate.sequence as sequence
    from ronin_cli.simulate import SimConfig, simulate_walk

    lengths = []
    original = sequence.placement_pose

    def recording(name, rng, body_xy, *rest):
        lengths.append(body_xy.shape[0])
        return original(name, rng, body_xy, *rest)

    monkeypatch.setattr(sequence, "placement_pose", recording)
    config = SimConfig(duration_s=600.0, rate_hz=50.0, seed=5)
    seq = simulate_walk(config)
    longest = (config.placement_dwell_s[1] + sequence.POSE_WARMUP_S + sequence.BLEND_S) * config.rate_hz + 2
    assert len(lengths) == len(seq.placement_schedule) >= 5
    assert max(lengths) <= longest < seq.time_s.shape[0] / 4
    assert sum(lengths) < 1.3 * seq.time_s.shape[0]
    step = np.linalg.norm(np.diff(seq.phone_pos_m, axis=0), axis=1).max()
    assert step < 0.2    # the pieces join: no jump in position between placements (m per 20 ms)


def test_speed_range_sets_the_walking_speeds(tmp_path):
    from click.testing import CliRunner

    from ronin_cli.cli import cli
    from ronin_cli.simulate import SimConfig, simulate_walk

    fast = simulate_walk(SimConfig(duration_s=240.0, rate_hz=50.0, seed=4, speed_range_m_s=(1.5, 1.9)))
    slow = simulate_walk(SimConfig(duration_s=240.0, rate_hz=50.0, seed=4, speed_range_m_s=(0.5, 0.7)))

    def median_speed(seq):   # 1-second displacement of the body, while it moves
        step = np.linalg.norm(seq.body_pos_m[50:, :2] - seq.body_pos_m[:-50, :2], axis=1)
        return float(np.median(step[step > 0.3]))

    assert median_speed(fast) > 1.3 > 0.8 > median_speed(slow)
    result = CliRunner().invoke(cli, ["simulate", "-o", str(tmp_path / "w"), "--minutes", "1",
                                      "--speed-range", "2", "1"])
    assert result.exit_code == 2 and "--speed-range" in result.output


def test_a_long_walk_is_made_in_segments_that_join(monkeypatch, tmp_path):
    # segments of 60 s here (10 minutes in use): the pieces share one clock, the walker stands
    # still at each join, the motion joins without a jump, and the walk written piece by piece is
    # the walk joined whole
    import ronin_cli.simulate.sequence as sequence
    from ronin_cli.simulate import simulate_segments, write_sequence, write_walk

    monkeypatch.setattr(sequence, "SEGMENT_S", 60.0)
    config = SimConfig(duration_s=150.0, rate_hz=100.0, seed=5)
    pieces = list(simulate_segments(config))
    assert len(pieces) == 3
    whole = simulate_walk(config)
    assert whole.time_s.shape == (15001,) and np.allclose(np.diff(whole.time_s), 0.01)
    starts = np.cumsum([p.time_s.shape[0] for p in pieces])[:-1]
    speed = np.linalg.norm(np.gradient(whole.body_pos_m[:, :2], whole.time_s, axis=0), axis=1)
    for j in starts:
        assert speed[j - 100:j + 100].max() < 0.05                         # standing at the join
        assert np.abs(whole.body_pos_m[j] - whole.body_pos_m[j - 1]).max() < 1e-3
        assert np.abs(whole.phone_pos_m[j] - whole.phone_pos_m[j - 1]).max() < 1e-3
        turn = Rotation.from_quat(whole.device_quat_wxyz[j], scalar_first=True).inv() * \
            Rotation.from_quat(whole.device_quat_wxyz[j - 1], scalar_first=True)
        assert np.degrees(turn.magnitude()) < 1.0
        assert abs(np.angle(np.exp(1j * (whole.body_heading_rad[j] - whole.body_heading_rad[j - 1])))) < 1e-3
    assert speed.max() > 0.5                                                # and walking between
    assert np.linalg.norm(whole.true_gyro_rad_s, axis=1).max() < 20.0
    write_walk(simulate_segments(config), str(tmp_path / "pieces"), "walk")
    write_sequence(whole, str(tmp_path / "whole"), "walk")
    for name in ("walk.csv", "walk_gt.csv", "walk/info.json"):
        assert (tmp_path / "pieces" / name).read_text() == (tmp_path / "whole" / name).read_text(), name
    log = read_log(str(tmp_path / "pieces" / "walk.csv"))
    assert log.time_s.shape == (15001,)


def test_walks_up_to_a_segment_are_one_piece():
    from ronin_cli.simulate import SEGMENT_S, simulate_segments

    assert len(list(simulate_segments(SimConfig(duration_s=SEGMENT_S, rate_hz=20.0, seed=1)))) == 1
    assert len(list(simulate_segments(SimConfig(duration_s=SEGMENT_S + 1, rate_hz=20.0, seed=1)))) == 2
