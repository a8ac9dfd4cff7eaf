"""The step-counting speed floor: where it acts, how much, and how a model records it."""

import numpy as np
import pytest
from click.testing import CliRunner

from ronin_cli.cli import cli
from ronin_cli.core.speed_floor import SpeedFloorConfig, apply_speed_floor, step_speed_floor
from ronin_cli.inference.metadata import ModelMetadata
from tests.conftest import make_onnx_model, write_ronin_csv

RATE = 100.0


def _bouncing(t, cadence_hz, walking):
    """Specific force of a phone that bounces at ``cadence_hz`` where ``walking`` (else still)."""
    acc = np.zeros((t.shape[0], 3))
    acc[:, 2] = 9.81 + np.where(walking, 2.5 * np.sin(2 * np.pi * cadence_hz * t), 0.0)
    return acc


def test_floor_is_the_step_speed_where_steps_are_steady_and_zero_elsewhere():
    t = np.arange(0, 30, 1 / RATE)
    walking = t < 20
    floor = step_speed_floor(t, _bouncing(t, 1.8, walking))
    middle = (t > 3) & (t < 17)
    np.testing.assert_allclose(floor[middle], 0.75 * 0.67 * 1.8, rtol=0.02)
    assert np.all(floor[t > 23] == 0)                            # standing: no floor
    # two bounces a second apart, then nothing: too few steps for a cadence
    sparse = step_speed_floor(t, _bouncing(t, 1.8, (t % 10) < 1.0))
    assert np.all(sparse == 0)
    # irregular: a 2 s pause between pairs of steps
    irregular = step_speed_floor(t, _bouncing(t, 2.0, (t % 3) < 1.0))
    assert np.all(irregular == 0)


def test_apply_raises_a_low_speed_keeps_direction_and_caps_the_scale():
    t = np.arange(0, 20, 1 / RATE)
    direction = np.stack([np.cos(0.3 * t), np.sin(0.3 * t)], axis=1)
    velocity = 0.5 * direction
    floor = np.where(t < 10, 1.0, 0.2)
    raised, fraction = apply_speed_floor(t, velocity, floor)
    inner = (t > 2.5) & (t < 7.5)
    np.testing.assert_allclose(np.linalg.norm(raised[inner], axis=1), 1.0, rtol=1e-6)
    np.testing.assert_allclose(raised[inner] / np.linalg.norm(raised[inner], axis=1)[:, None], direction[inner])
    np.testing.assert_array_equal(raised[t > 12.5], velocity[t > 12.5])   # above its floor: untouched
    assert 0.45 < fraction < 0.55
    tiny, _ = apply_speed_floor(t, 0.01 * direction, np.ones_like(t), SpeedFloorConfig(max_scale=3.0))
    np.testing.assert_allclose(np.linalg.norm(tiny, axis=1), 0.03, rtol=1e-6)  # a near-zero network stays low


@pytest.mark.parametrize("value,fragment", [("nan", "outside"), ("2", "outside"), ("x", "not a number")])
def test_metadata_rejects_a_bad_floor(value, fragment):
    props = {"ronin.task": "velocity", "ronin.architecture": "resnet", "ronin.sample_rate_hz": "100",
             "ronin.window": "200", "ronin.stride": "10", "ronin.frame": "hacf", "ronin.output_timing": "window_mean",
             "ronin.version": "1", "ronin.training_data": "x",
             "ronin.channels": "gyro_x,gyro_y,gyro_z,acc_x,acc_y,acc_z"}
    assert ModelMetadata.from_props(props).speed_floor is None
    assert ModelMetadata.from_props({**props, "ronin.speed_floor": "0.75"}).speed_floor == 0.75
    with pytest.raises(ValueError, match=fragment):
        ModelMetadata.from_props({**props, "ronin.speed_floor": value})


def test_a_model_records_its_floor_and_the_flag_overrides_it(tmp_path):
    pytest.importorskip("onnx")
    from ronin_export.speed_floor import set_speed_floor

    t = np.arange(0, 30, 1 / RATE)
    acc = _bouncing(t, 1.8, np.ones_like(t, dtype=bool))
    gyro = np.zeros_like(acc) + 0.001
    quat = np.tile([1.0, 0.0, 0.0, 0.0], (t.shape[0], 1))
    log = write_ronin_csv(tmp_path / "walk.csv", t, gyro, acc, quat)
    model = str(make_onnx_model(tmp_path / "m.onnx", kind="constant_x"))     # 1 m/s along x
    set_speed_floor(model, 1.2)                                             # floor 1.2 x 0.67 x 1.8 = 1.45 m/s
    runner = CliRunner()
    runs = {}
    for name, extra in (("recorded", []), ("off", ["--speed-floor", "0"])):
        out = tmp_path / f"{name}.csv"
        result = runner.invoke(cli, ["predict", log, "-o", str(out), "--model", model, "--orientation", "device",
                                     "--no-heading", *extra])
        assert result.exit_code == 0, result.output
        assert ("speed floor" in result.output) == (name == "recorded")
        runs[name] = np.loadtxt(out, delimiter=",", skiprows=1)
    speed = {k: np.median(np.hypot(v[:, 3], v[:, 4])) for k, v in runs.items()}
    assert speed["off"] == pytest.approx(1.0, abs=1e-3)
    assert speed["recorded"] == pytest.approx(1.2 * 0.67 * 1.8, rel=0.03)
    chunked = runner.invoke(cli, ["predict", log, "-o", str(tmp_path / "c.csv"), "--model", model, "--chunked",
                                  "--speed-floor", "0.5"])
    assert chunked.exit_code != 0 and "speed floor" in chunked.output
    for command in (["predict", log, "-o", str(tmp_path / "c.csv"), "--chunked"], ["stream", log]):
        result = runner.invoke(cli, [*command, "--model", model, "--orientation", "device"])
        assert result.exit_code == 0 and "does not apply it" in result.output, result.output
