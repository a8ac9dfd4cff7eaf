"""`ronin info LOG`: what the readers make of a log, in one command."""

import os

from click.testing import CliRunner

from ronin_cli.cli import cli

REPO = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
EXAMPLES = os.path.join(REPO, "examples")


def _info(*args):
    result = CliRunner().invoke(cli, ["info", *args])
    return result.exit_code, result.output


def test_an_app_recording_is_described(tmp_path):
    code, out = _info(os.path.join(EXAMPLES, "sensor_logger_ios.zip"))
    assert code == 0, out
    assert "format: sensor-logger" in out and "start: 2023-11-14T22:13:20.000+00:00" in out
    assert "6,001 samples, median rate 100.0 Hz" in out
    assert "--orientation auto would use it" in out
    assert "ground truth: GPS, 61 fixes" in out                      # its Location.csv
    assert "note: platform ios (Metadata.csv)" in out


def test_a_log_without_orientation_or_clock(sim_files, tmp_path):
    import pandas as pd

    frame = pd.read_csv(sim_files["csv"]).drop(columns=["qw", "qx", "qy", "qz"])
    path = tmp_path / "bare.csv"
    frame.to_csv(path, index=False)
    code, out = _info(str(path))
    assert code == 0, out
    assert "no absolute time" in out and "runs the AHRS" in out and "ground truth: none" in out


def test_a_model_is_still_described_and_a_bad_log_is_one_line(tmp_path):
    code, out = _info("resnet")
    assert code == 0 and "ronin.architecture: resnet" in out
    bad = tmp_path / "x.csv"
    bad.write_text("a,b\n1,2\n")
    code, out = _info(str(bad))
    assert code != 0 and len(out.strip().splitlines()) == 1 and "--columns" in out


def test_the_pose_says_when_the_phone_lies_face_down(sim_files, tmp_path):
    import pandas as pd
    from scipy.spatial.transform import Rotation

    frame = pd.read_csv(sim_files["csv"])
    code, out = _info(sim_files["csv"])
    assert code == 0 and "face up 100%" in out, out
    quat = Rotation.from_quat(frame[["qw", "qx", "qy", "qz"]].to_numpy(), scalar_first=True)
    turned = quat * Rotation.from_euler("x", 180, degrees=True)       # the same walk, screen to the floor
    frame[["qw", "qx", "qy", "qz"]] = turned.as_quat(scalar_first=True)
    frame[["gyro_y", "gyro_z"]] *= -1
    frame[["acc_y", "acc_z"]] *= -1
    path = tmp_path / "face_down.csv"
    frame.to_csv(path, index=False)
    code, out = _info(str(path))
    assert code == 0 and "face down 100%" in out, out


def test_info_says_whether_auto_would_take_a_yaw_drift_out(tmp_path):
    import numpy as np
    import pandas as pd
    from scipy.spatial.transform import Rotation

    from ronin_cli.simulate import SimConfig, simulate_walk

    walk = simulate_walk(SimConfig(duration_s=150.0, seed=5, rate_hz=100.0, placements=("reading",)))
    t = walk.time_s
    true = Rotation.from_quat(walk.device_quat_wxyz, scalar_first=True)
    incl = np.radians(-60.0)
    world = 40.0 * np.array([np.cos(incl), 0.0, np.sin(incl)])
    frame = pd.DataFrame({"time_s": t})
    for i, axis in enumerate("xyz"):
        frame[f"gyro_{axis}"] = walk.gyro_rad_s[:, i]
        frame[f"acc_{axis}"] = walk.acc_m_s2[:, i]
    for rate_deg_s, name in ((1.2, "drifting"), (0.0, "steady")):
        logged = Rotation.from_euler("z", np.radians(rate_deg_s) * t[:, None]) * true   # the attitude drifts
        quat = logged.as_quat(scalar_first=True)
        mag = true.inv().apply(np.tile(world, (t.shape[0], 1)))
        out = frame.assign(qw=quat[:, 0], qx=quat[:, 1], qy=quat[:, 2], qz=quat[:, 3],
                           mag_x=mag[:, 0], mag_y=mag[:, 1], mag_z=mag[:, 2])
        path = tmp_path / f"{name}.csv"
        out.to_csv(path, index=False)
        code, text = _info(str(path))
        assert code == 0, text
        line = next(x for x in text.splitlines() if "yaw drift against the magnetometer" in x)
        if rate_deg_s:
            assert "a yaw drift of +1.20 deg/s taken out" in line, line
        else:
            assert "no steady drift" in line and "left as it is" in line, line
