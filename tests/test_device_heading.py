"""The device-heading frame: its yaw, the runtime's rotations, and training's windows in it."""

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from ronin_cli.core.input_frames import phasor_cumsum, rotate_about_z, window_yaw_rad, world_frame_features, yaw_phasor
from ronin_cli.errors import RoninError
from ronin_cli.inference.model import load_model
from ronin_cli.inference.runner import predict_per_frame, run_windows, window_starts
from tests.conftest import make_onnx_model


def _random_orientations(n, seed=0, tilt_deg=40.0):
    rng = np.random.default_rng(seed)
    yaw = np.cumsum(rng.normal(0, 0.02, n)) + 1.0
    tilt = rng.normal(0, np.radians(tilt_deg) / 2, (n, 2))
    rot = Rotation.from_euler("zyx", np.column_stack([yaw, tilt]))
    return rot.as_quat(scalar_first=True)


def test_phasor_angle_is_the_nearest_yaw():
    quat = _random_orientations(500)
    matrix = Rotation.from_quat(quat, scalar_first=True).as_matrix()
    nearest = np.arctan2(matrix[:, 1, 0] - matrix[:, 0, 1], matrix[:, 0, 0] + matrix[:, 1, 1])
    np.testing.assert_allclose(np.angle(yaw_phasor(quat)), nearest, atol=1e-9)
    # a pure yaw is its own heading, whatever the quaternion's sign
    pure = Rotation.from_euler("z", np.asarray([0.3, -2.0, 3.0])[:, None]).as_quat(scalar_first=True)
    np.testing.assert_allclose(np.angle(yaw_phasor(pure)), [0.3, -2.0, 3.0], atol=1e-9)
    np.testing.assert_allclose(np.angle(yaw_phasor(-pure)), [0.3, -2.0, 3.0], atol=1e-9)


def test_window_yaw_turns_with_the_world():
    quat = _random_orientations(400, seed=1)
    starts = np.arange(0, 200, 10)
    base = window_yaw_rad(phasor_cumsum(quat), starts, 100)
    turned = (Rotation.from_euler("z", 0.7) * Rotation.from_quat(quat, scalar_first=True)).as_quat(scalar_first=True)
    moved = window_yaw_rad(phasor_cumsum(turned), starts, 100)
    np.testing.assert_allclose(np.angle(np.exp(1j * (moved - base))), 0.7, atol=1e-9)


def test_runtime_rotates_outputs_back_by_the_window_heading(tmp_path):
    # A model that answers (1, 0) in its own frame: in the world that is the device heading.
    meta = {"frame": "device_heading"}
    model = load_model(make_onnx_model(tmp_path / "c.onnx", kind="constant_x", window=50,
                                       meta_overrides=meta))
    n = 300
    yaw = np.linspace(0.0, 2.0, n)
    quat = Rotation.from_euler("z", np.asarray(yaw)[:, None]).as_quat(scalar_first=True)
    feats = np.random.default_rng(0).normal(size=(n, 6)).astype(np.float32)
    starts = window_starts(n, 50, 10)
    out = run_windows(model, feats, starts, batch_size=4, quat_wxyz=quat)
    heading = window_yaw_rad(phasor_cumsum(quat), starts, 50)
    np.testing.assert_allclose(out, np.column_stack([np.cos(heading), np.sin(heading)]), atol=1e-6)
    # mean heading of a window of a steady turn is its middle yaw
    np.testing.assert_allclose(heading, yaw[starts + 25] - 0.5 * (yaw[1] - yaw[0]), atol=1e-3)
    # a linear model is equivariant: the same answer as in the world frame
    linear = load_model(make_onnx_model(tmp_path / "l.onnx", kind="mean_acc", window=50, meta_overrides=meta))
    world = load_model(make_onnx_model(tmp_path / "w.onnx", kind="mean_acc", window=50))
    np.testing.assert_allclose(run_windows(linear, feats, starts, quat_wxyz=quat),
                               run_windows(world, feats, starts), atol=1e-5)
    with pytest.raises(RoninError, match="orientation"):
        run_windows(linear, feats, starts)
    t = np.arange(n) / 100.0
    v = predict_per_frame(model, t, feats, stride=10, quat_wxyz=quat)
    assert v.shape == (n, 2)
    np.testing.assert_allclose(np.linalg.norm(v[25:-25], axis=1), 1.0, atol=1e-3)


def test_device_heading_is_refused_for_heading_models(tmp_path):
    path = make_onnx_model(tmp_path / "h.onnx", meta_overrides={"frame": "device_heading", "task": "heading"})
    with pytest.raises(RoninError, match="velocity models only"):
        load_model(path)
    with pytest.raises(RoninError, match="frame 'upside'"):
        load_model(make_onnx_model(tmp_path / "u.onnx", meta_overrides={"frame": "upside"}))


def test_training_windows_do_not_depend_on_the_world_yaw():
    pytest.importorskip("torch")
    from ronin_training.data import PreparedSequence, WindowBank

    n = 600
    rng = np.random.default_rng(2)
    quat = _random_orientations(n, seed=3)
    gyro, acc = rng.normal(size=(n, 3)), rng.normal(size=(n, 3)) + [0, 0, 9.8]
    velocity = rng.normal(size=(n, 2))

    def bank(world_yaw):
        turn = Rotation.from_euler("z", world_yaw)
        q = (turn * Rotation.from_quat(quat, scalar_first=True)).as_quat(scalar_first=True)
        seq = PreparedSequence("s", world_frame_features(gyro, acc, q), rotate_about_z(velocity, world_yaw)
                               .astype(np.float32), ("",), np.ones(n, bool), None, q.astype(np.float32))
        return WindowBank([seq], 100, "device_heading")

    starts = np.arange(0, 500, 25)
    x0, y0 = bank(0.0).batch(starts)
    x1, y1 = bank(2.1).batch(starts)
    np.testing.assert_allclose(x0, x1, atol=1e-4)
    np.testing.assert_allclose(y0, y1, atol=1e-5)
    # and the HACF bank does depend on it (the paper's frame keeps the world's yaw)
    plain0 = WindowBank([PreparedSequence("s", world_frame_features(gyro, acc, quat), velocity.astype(np.float32),
                                          ("",), np.ones(n, bool))], 100)
    assert not np.allclose(plain0.batch(starts)[1], y1, atol=1e-2)


def test_flip_frame_is_well_conditioned_face_down_and_unchanged_face_up():
    from scipy.spatial.transform import Rotation

    from ronin_cli.core.input_frames import span_yaw_rad

    rng = np.random.default_rng(4)
    n = 200
    # face up, wobbling: both definitions agree
    wobble = Rotation.from_rotvec(rng.normal(0, 0.05, (n, 3)))
    up = (Rotation.from_euler("z", 0.7) * wobble).as_quat(scalar_first=True)
    lo, hi = np.array([0]), np.array([n])
    cum = phasor_cumsum(up)
    assert span_yaw_rad(cum, lo, hi, "device_heading_flip")[0] == pytest.approx(span_yaw_rad(cum, lo, hi)[0])
    # face down (screen to the floor), wobbling by 3 degrees: the plain phasor is noise there, the
    # flipped one turns exactly with the phone's yaw
    flips, plains = [], []
    for yaw in (0.0, 1.0, 2.5):
        down = (Rotation.from_euler("z", yaw) * Rotation.from_euler("x", np.pi - 0.02)
                * Rotation.from_rotvec(rng.normal(0, 0.05, (n, 3)))).as_quat(scalar_first=True)
        cum = phasor_cumsum(down)
        flips.append(span_yaw_rad(cum, lo, hi, "device_heading_flip")[0])
        plains.append(span_yaw_rad(cum, lo, hi)[0])
    steps = np.angle(np.exp(1j * np.diff(flips)))
    np.testing.assert_allclose(steps, [1.0, 1.5], atol=0.05)
    plain_steps = np.angle(np.exp(1j * np.diff(plains)))
    assert np.abs(plain_steps - [1.0, 1.5]).max() > 0.2   # why the flip exists


def test_flip_frame_keeps_the_plain_heading_for_an_upright_rolled_phone():
    """A phone held upright (tilt 100 deg) and rolled 30 deg is well conditioned for the plain
    heading, and the flipped one differs there: the flip frame must not switch (at 0.5 it did)."""
    from scipy.spatial.transform import Rotation

    from ronin_cli.core.input_frames import FACE_DOWN_ABOVE, span_yaw_rad

    n = 200
    lo, hi = np.array([0]), np.array([n])
    pose = Rotation.from_euler("z", 0.4) * Rotation.from_euler("x", np.radians(100)) * Rotation.from_euler("y", 0.5)
    upright = np.repeat(pose.as_quat(scalar_first=True)[None], n, axis=0)
    cum = phasor_cumsum(upright)
    assert 0.5 < cum[-1, 2].real / n < FACE_DOWN_ABOVE
    plain, flip = span_yaw_rad(cum, lo, hi)[0], span_yaw_rad(cum, lo, hi, "device_heading_flip")[0]
    assert flip == pytest.approx(plain)
    flipped_heading = np.angle(cum[-1, 1])
    assert abs(np.angle(np.exp(1j * (flipped_heading - plain)))) > 0.1   # they differ (10 deg): a switch jumps


def test_a_model_moves_between_the_heading_frames_and_others_are_refused(tmp_path):
    import shutil

    from ronin_cli.errors import ExportError
    from ronin_cli.inference.model import load_model
    from ronin_cli.shipped import resolve_model
    from ronin_export.heading_frame import set_heading_frame

    path, ionet = str(tmp_path / "m.onnx"), str(tmp_path / "i.onnx")
    shutil.copy(resolve_model("resnet"), path)
    shutil.copy(resolve_model("ionet"), ionet)
    for frame in ("device_heading", "device_heading_flip", "device_heading"):
        set_heading_frame(path, frame)
        assert load_model(path).info.frame == frame
    with pytest.raises(ExportError, match="only a device-heading model"):
        set_heading_frame(ionet, "device_heading")
    with pytest.raises(ExportError, match="frame must be one of"):
        set_heading_frame(path, "hacf")
