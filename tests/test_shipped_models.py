"""The ONNX models in models/ load in the runtime and describe themselves (skipped if none)."""

import numpy as np
import pytest

from ronin_cli.inference.model import load_model
from ronin_cli.inference.runner import predict_per_frame
from ronin_cli.shipped import available_models, shipped_model_path

SHIPPED = available_models()


@pytest.mark.skipif(not SHIPPED, reason="no shipped models")
@pytest.mark.parametrize("name", SHIPPED)
def test_shipped_model_loads_and_runs(name):
    model = load_model(shipped_model_path(name))
    info = model.info
    assert info.task == {"heading": "heading", "ionet": "polar"}.get(name, "velocity")
    assert info.architecture == name.removesuffix("_int8")
    assert ("ronin.quantization" in info.metadata) == name.endswith("_int8")
    assert "train" in info.training_data.lower() and int(info.metadata["ronin.parameters"]) > 0
    n = info.window * 3
    rng = np.random.default_rng(0)
    features = rng.normal(0, 1, (n, 6)).astype(np.float32)
    features[:, 5] += 9.81
    quat = np.tile([np.cos(0.3), 0.0, 0.0, np.sin(0.3)], (n, 1))  # a device-heading model needs it
    out = predict_per_frame(model, np.arange(n) / info.sample_rate_hz, features, quat_wxyz=quat)
    assert out.shape == (n, 2) and np.all(np.isfinite(out))


@pytest.mark.skipif("heading" not in SHIPPED, reason="no heading model shipped")
def test_shipped_heading_is_on_by_default_and_off_when_asked(sim_files, tmp_path):
    """The body-heading network retrained on the fixed simulator passed its rule
    `ronin predict` writes its heading unless --no-heading."""
    import pandas as pd
    from click.testing import CliRunner

    from ronin_cli.cli import cli

    out = tmp_path / "traj.csv"
    result = CliRunner().invoke(cli, ["predict", sim_files["hdf5_dir"], "-o", str(out), "--method", "pdr", "-q",
                                      "--no-heading"])
    assert result.exit_code == 0, result.output
    assert "heading_rad" not in pd.read_csv(out).columns
    result = CliRunner().invoke(cli, ["predict", sim_files["hdf5_dir"], "-o", str(out), "--method", "pdr", "-q"])
    assert result.exit_code == 0, result.output
    heading = pd.read_csv(out)["heading_rad"].to_numpy()
    assert np.all(np.isfinite(heading)) and np.all(np.abs(heading) <= np.pi + 1e-9)
    tum = tmp_path / "traj.tum"
    assert CliRunner().invoke(cli, ["predict", sim_files["hdf5_dir"], "-o", str(tum), "--method", "pdr",
                                    "-q", "--heading"]).exit_code == 0
    quat = np.loadtxt(tum)[:, 4:8]  # qx qy qz qw: a yaw about z
    assert np.allclose(quat[:, :2], 0.0) and np.allclose(np.linalg.norm(quat, axis=1), 1.0)


def test_benchmark_labels_keep_two_models_of_one_file_name_apart():
    from ronin_cli.shipped import model_labels

    assert model_labels(["runs/a/ronin_resnet.onnx", "models/ronin_resnet.onnx", "m/light.onnx"]) == [
        "runs/a/ronin_resnet.onnx", "models/ronin_resnet.onnx", "light.onnx"]
