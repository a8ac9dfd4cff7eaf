"""Optional checks on the real OxIOD files, found through $OXIOD_DIR; skipped cleanly without it."""

import os

import numpy as np
import pytest

from ronin_cli.core.input_frames import to_world
from ronin_cli.io import read_log

OXIOD = os.environ.get("OXIOD_DIR", "")
pytestmark = pytest.mark.skipif(not os.path.isdir(OXIOD), reason="OXIOD_DIR is not set to a copy of OxIOD")


@pytest.mark.parametrize("sequence", ["handheld_data1_seq2", "large_scale_floor1_seq1"])
def test_iphone_gravity_comes_out_vertical(sequence):
    log = read_log(os.path.join(OXIOD, sequence))
    acc_world = to_world(log.acc_m_s2, log.quat_wxyz)
    assert np.mean(acc_world[:, 2]) == pytest.approx(9.81, abs=0.15)
    assert np.all(np.abs(np.mean(acc_world[:, :2], axis=0)) < 0.2)
    assert log.ground_truth.pos_m.shape[0] == log.n_frames


def test_nexus_reads_without_orientation():
    log = read_log(os.path.join(OXIOD, "multi_devices_nexus_5_seq7"))
    assert log.quat_wxyz is None and log.mag_uT is not None
