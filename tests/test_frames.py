"""The training-side frame fits (numpy only)."""

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from ronin_cli.core.input_frames import rotate_about_z
from ronin_training.label_alignment import fit_yaw_offset, valid_velocity_mask, yaw_correction_from_acceleration


def test_hand_eye_recovers_marker_rotation_and_yaw_offset():
    n, rate = 3000, 100.0
    t = np.arange(n) / rate
    # A phone waved about all axes, a marker fixed on it, a drifting yaw between the two worlds.
    angles = np.stack([0.8 * np.sin(0.7 * t), 0.6 * np.sin(1.1 * t + 1), 2.0 * np.sin(0.3 * t)], 1)
    phone = Rotation.from_euler("xyz", angles)
    x = Rotation.from_euler("xyz", [0.4, -1.2, 2.0])
    theta = 0.5 + 0.002 * t
    gt = Rotation.from_euler("z", theta[:, None]) * phone * x
    fit = fit_yaw_offset(gt.as_quat(scalar_first=True), phone.as_quat(scalar_first=True), rate)
    assert fit.tilt_residual_deg < 0.5
    assert np.degrees((fit.marker_to_phone.inv() * x).magnitude()) < 0.5
    np.testing.assert_allclose(fit.yaw_offset_rad[200:-200], theta[200:-200], atol=np.radians(0.5))


def test_yaw_correction_from_acceleration(sim_sequence):
    t = sim_sequence.time_s
    rate = 1.0 / (t[1] - t[0])
    v_phone = np.gradient(sim_sequence.phone_pos_m[:, :2], t, axis=0)
    acc = sim_sequence.true_acc_world_m_s2[:, :2]
    labels = rotate_about_z(v_phone, -0.7)   # labels rotated by a constant the fit must find
    valid = np.ones(t.shape[0], dtype=bool)
    phi, coherence = yaw_correction_from_acceleration(acc, labels, valid, rate)
    assert phi == pytest.approx(0.7, abs=np.radians(1.0))
    assert coherence > 0.9     # 0.93 on this walk (placement changes and swings), 0.96-1.0 on others


def test_ground_truth_jumps_are_masked():
    v = np.zeros((1000, 2))
    v[500] = [300.0, 0.0]   # a relocalisation jump
    valid = valid_velocity_mask(v, 100.0)
    assert not valid[450:551].any() and valid[:440].all() and valid[560:].all()
