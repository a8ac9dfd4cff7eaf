import json
import os
import subprocess
import sys

import numpy as np
import pandas as pd
import pytest
from click.testing import CliRunner

from ronin_cli.cli import cli
from tests.conftest import make_onnx_model


def _invoke(*args):
    return CliRunner().invoke(cli, [str(a) for a in args])


def test_predict_writes_one_row_per_frame(sim_files, tmp_path):
    out = tmp_path / "traj.csv"
    result = _invoke("predict", sim_files["csv"], "-o", out, "--method", "pdr", "--start", "1.5,-2", "--no-heading")
    assert result.exit_code == 0, result.output
    traj = pd.read_csv(out)
    assert list(traj.columns) == ["time_s", "x_m", "y_m", "vx_m_s", "vy_m_s"]
    assert len(traj) == 4001
    assert traj.x_m.iloc[0] == pytest.approx(1.5) and traj.y_m.iloc[0] == pytest.approx(-2.0)
    assert np.all(np.diff(traj.time_s) > 0)


def test_predict_with_a_model_and_tum_output(sim_files, tmp_path):
    model = make_onnx_model(tmp_path / "m.onnx", window=50)
    out = tmp_path / "traj.tum"
    result = _invoke("predict", sim_files["hdf5_dir"], "-o", out, "--model", model, "--stride", "10", "--no-heading")
    assert result.exit_code == 0, result.output
    rows = np.loadtxt(out)
    assert rows.shape == (4001, 8)
    np.testing.assert_allclose(np.linalg.norm(rows[:, 4:8], axis=1), 1.0, atol=1e-6)


def test_predict_to_stdout(sim_files):
    result = CliRunner().invoke(cli, ["predict", sim_files["csv"], "-o", "-", "--method", "ndi", "-q", "--no-heading"])
    assert result.exit_code == 0
    assert result.stdout.splitlines()[0] == "time_s,x_m,y_m,vx_m_s,vy_m_s"
    assert len(result.stdout.splitlines()) == 4002


def test_predict_plot(sim_files, tmp_path):
    pytest.importorskip("matplotlib")
    plot = tmp_path / "traj.png"
    result = _invoke("predict", sim_files["csv"], "-o", tmp_path / "t.csv", "--method", "pdr", "--plot", plot)
    assert result.exit_code == 0, result.output
    assert plot.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_predict_without_orientation_uses_ahrs(sim_files, tmp_path):
    df = pd.read_csv(sim_files["csv"]).drop(columns=["qw", "qx", "qy", "qz"])
    path = tmp_path / "noq.csv"
    df.to_csv(path, index=False)
    result = _invoke("predict", path, "-o", tmp_path / "t.csv", "--method", "pdr")
    assert result.exit_code == 0, result.output
    assert "estimated by AHRS" in result.output


def test_evaluate_one_sequence_with_json(sim_files, tmp_path):
    js = tmp_path / "m.json"
    result = _invoke("evaluate", "--gt", sim_files["hdf5_dir"], "--method", "pdr", "--method", "ndi",
                     "--json", js, "--no-heading")
    assert result.exit_code == 0, result.output
    assert "pdr" in result.output and "ndi" in result.output and "first5m" in result.output
    payload = json.loads(js.read_text())
    row = payload["sequences"][0]
    assert set(row) >= {"sequence", "ate_m", "rte_m", "ate_dist_m", "rte_dist_m", "duration_s",
                        "length_m", "method", "alignment"}
    # The simulated ground truth has a body heading: the device-heading baseline is reported.
    assert row["baseline_heading_mae_deg"] is not None and row["heading_mae_deg"] is None
    assert row["ate_dist_m"] == pytest.approx(row["ate_m"] * np.sqrt(2), rel=1e-9)
    assert set(payload["mean"]) >= {"ate_m", "rte_m"}


def test_evaluate_trajectory_file_against_gt_csv(sim_files, tmp_path):
    traj = tmp_path / "traj.csv"
    assert _invoke("predict", sim_files["csv"], "-o", traj, "--method", "pdr", "-q").exit_code == 0
    result = _invoke("evaluate", traj, "--gt", sim_files["gt"], "--align", "full")
    assert result.exit_code == 0, result.output
    direct = _invoke("evaluate", sim_files["csv"], "--gt", sim_files["gt"], "--align", "full", "--method", "pdr")
    # The trajectory file (6 decimals) and the in-memory prediction give the same numbers.
    ate_file = float(result.output.splitlines()[2].split()[2])
    ate_direct = float(direct.output.splitlines()[2].split()[2])
    assert ate_file == pytest.approx(ate_direct, abs=0.01)


def test_evaluate_ground_truth_itself_scores_zero(sim_files, tmp_path):
    gt = pd.read_csv(sim_files["gt"])
    traj = tmp_path / "perfect.csv"
    pd.DataFrame({"time_s": gt.time_s, "x_m": gt.x_m, "y_m": gt.y_m}).to_csv(traj, index=False)
    result = _invoke("evaluate", traj, "--gt", sim_files["gt"], "--align", "none")
    assert result.exit_code == 0, result.output
    fields = result.output.splitlines()[2].split()
    assert float(fields[2]) == 0.0 and float(fields[3]) == 0.0


def test_evaluate_warns_when_the_trajectory_covers_part_of_the_ground_truth(sim_files, tmp_path):
    gt = pd.read_csv(sim_files["gt"])
    whole, part = tmp_path / "whole.csv", tmp_path / "part.csv"
    frame = pd.DataFrame({"time_s": gt.time_s, "x_m": gt.x_m, "y_m": gt.y_m})
    frame.to_csv(whole, index=False)
    frame[frame.time_s <= gt.time_s.iloc[-1] / 3].to_csv(part, index=False)   # cut short: a third
    full = _invoke("evaluate", whole, "--gt", sim_files["gt"])
    cut = _invoke("evaluate", part, "--gt", sim_files["gt"])
    assert full.exit_code == 0 and cut.exit_code == 0, cut.output
    assert "both cover only" not in full.output
    assert "warning: scored on the" in cut.output and "both cover only" in cut.output


def test_dataset_mode_skips_bad_sequences_and_fails(sim_files, tmp_path):
    pytest.importorskip("matplotlib")
    root = sim_files["dir"]
    broken = os.path.join(root, "broken")
    os.makedirs(broken, exist_ok=True)
    with open(os.path.join(broken, "data.hdf5"), "w") as handle:
        handle.write("not hdf5")
    listing = tmp_path / "list.txt"
    listing.write_text("# comment\nwalk\nbroken\n")
    report = tmp_path / "report"
    js = tmp_path / "d.json"
    result = _invoke("evaluate", "--gt", root, "--list", listing, "--method", "pdr", "-q",
                     "--json", js, "--report", report)
    assert result.exit_code != 0
    assert "walk" in result.output and "FAILED broken" in result.output
    payload = json.loads(js.read_text())
    assert [r["sequence"] for r in payload["sequences"]] == ["walk"]
    assert payload["failed"][0]["sequence"] == "broken"
    assert (report / "walk_pdr.png").exists() and (report / "threshold_ratio.png").exists()


def test_info_shows_metadata(tmp_path):
    model = make_onnx_model(tmp_path / "m.onnx", window=50)
    result = _invoke("info", model)
    assert result.exit_code == 0
    assert "ronin.window: 50" in result.output and "input  imu" in result.output


def test_runtime_never_imports_torch(sim_files, tmp_path):
    model = make_onnx_model(tmp_path / "m.onnx", window=50)
    code = (
        "import sys\n"
        "from ronin_cli.cli import cli\n"
        "from click.testing import CliRunner\n"
        f"r = CliRunner().invoke(cli, ['predict', {sim_files['csv']!r}, '-o', {str(tmp_path / 'a.csv')!r},"
        f" '--model', {model!r}, '--no-heading'])\n"
        "assert r.exit_code == 0, r.output\n"
        f"r = CliRunner().invoke(cli, ['evaluate', '--gt', {sim_files['hdf5_dir']!r}, '--method', 'pdr'])\n"
        "assert r.exit_code == 0, r.output\n"
        "print('torch' in sys.modules)\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip().splitlines()[-1] == "False"


def test_help_explains_units():
    result = _invoke("predict", "--help")
    assert "rad/s" in result.output and "m/s^2" in result.output and "gravity-aligned" in result.output


def test_evaluate_warns_when_the_alignment_start_saw_no_motion(sim_files, tmp_path):
    """The ground truth walks off while the prediction stands still (PDR with no steps, GPS wander):
    the start alignment's rotation is noise, and the output says so."""
    gt = pd.read_csv(sim_files["gt"])
    moving = np.hypot(np.diff(gt.x_m), np.diff(gt.y_m)).cumsum()
    still_until = int(np.searchsorted(moving, 8.0))                # the prediction misses the first 8 m
    x, y = gt.x_m.to_numpy().copy(), gt.y_m.to_numpy().copy()
    x[:still_until], y[:still_until] = x[0], y[0]
    traj = tmp_path / "late.csv"
    pd.DataFrame({"time_s": gt.time_s, "x_m": x, "y_m": y}).to_csv(traj, index=False)
    result = _invoke("evaluate", traj, "--gt", sim_files["gt"])
    assert result.exit_code == 0, result.output
    assert "alignment was fitted on" in result.output and "try --align full" in result.output


def test_the_python_api_example_runs():
    import subprocess
    import sys

    root = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
    done = subprocess.run([sys.executable, os.path.join(root, "examples", "python_api.py")],
                          capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr
    assert "ATE" in done.stdout and "stream ends at" in done.stdout


def test_python_dash_m_runs_the_tool():
    import subprocess
    import sys

    done = subprocess.run([sys.executable, "-m", "ronin_cli", "--help"], capture_output=True, text=True, timeout=120)
    assert done.returncode == 0 and "predict" in done.stdout


def test_predict_reports_its_stages_for_a_progress_line(sim_files):
    from ronin_cli.io import read_log
    from ronin_cli.predict import PredictConfig, predict

    stages = []
    predict(read_log(sim_files["csv"]), PredictConfig(method="model", heading="auto"), on_stage=stages.append)
    assert [s.split()[0] for s in stages] == ["resampling", "running", "estimating"]
