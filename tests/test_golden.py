"""Golden vectors: every shipped model matches its own, and a port that differs is caught."""

import json

import pytest
from click.testing import CliRunner

from ronin_cli.cli import cli
from ronin_cli.golden import golden_path, verify
from ronin_cli.shipped import SHIPPED_NAMES, shipped_model_path

SHIPPED = [n for n in SHIPPED_NAMES if shipped_model_path(n)]


@pytest.mark.parametrize("name", SHIPPED)
def test_every_shipped_model_matches_its_vectors(name):
    result = CliRunner().invoke(cli, ["verify", name])
    assert result.exit_code == 0, result.output
    assert "matches its golden vectors" in result.output
    assert result.output.count(" ok") == 5


def test_a_wrong_stage_is_named(tmp_path):
    model = shipped_model_path("resnet")
    vectors = json.loads(open(golden_path(model), encoding="utf-8").read())
    assert set(vectors) >= {"contract", "raw", "uniform", "windows", "outputs", "trajectory", "metadata"}
    assert "channel order" in vectors["contract"]
    vectors["outputs"][0][0] += 0.01            # a port whose network differs by 1 cm/s
    bad = tmp_path / "bad.json"
    bad.write_text(json.dumps(vectors))
    failed = {c.stage for c in verify(model, str(bad)) if not c.ok}
    assert failed == {"outputs"}
    result = CliRunner().invoke(cli, ["verify", "resnet", "--vectors", str(bad)])
    assert result.exit_code != 0 and "outputs" in result.output


def test_writing_vectors_for_a_new_model(tmp_path):
    from ronin_cli.golden import write_golden

    path = write_golden(shipped_model_path("tcn"), str(tmp_path / "tcn.json"), max_windows=2)
    assert all(c.ok for c in verify(shipped_model_path("tcn"), path))
    assert len(json.loads(open(path).read())["windows"]["starts"]) == 2


def test_the_shipped_mobile_model_matches_its_onnx():
    import os

    import numpy as np
    import onnxruntime as ort

    path = shipped_model_path("resnet_int8")
    if path is None:
        pytest.skip("no int8 ResNet shipped")
    ort_path = os.path.splitext(path)[0] + ".ort"
    a = ort.InferenceSession(path, providers=["CPUExecutionProvider"])
    b = ort.InferenceSession(ort_path, providers=["CPUExecutionProvider"])
    # The golden vectors' windows: a walk's inputs, inside the calibrated ranges, where the two agree to
    # the bit. On random noise far outside them the converter's pre-optimised graph rounds differently.
    vectors = json.loads(open(golden_path(path), encoding="utf-8").read())
    x = np.asarray(vectors["windows"]["inputs"], dtype=np.float32)
    np.testing.assert_allclose(b.run(None, {"imu": x})[0], a.run(None, {"imu": x})[0], atol=1e-5)
    assert b.get_modelmeta().custom_metadata_map["ronin.architecture"] == "resnet"


def test_verify_names_a_file_that_is_no_model(tmp_path):
    bad = tmp_path / "x.onnx"
    bad.write_text("hello")
    result = CliRunner().invoke(cli, ["verify", str(bad)])
    assert result.exit_code != 0 and "not a ronin model" in result.output


@pytest.mark.parametrize("name", ["resnet_int8", "resnet_light_int8"])
def test_an_int8_model_is_held_to_the_tolerance_its_quantisation_step_gives(tmp_path, name):
    """The vectors carry the tolerance derived from the model's own output-layer step; a velocity
    off by twice it is caught, one off by half of it is not."""
    from ronin_cli.golden import quantized_tolerance

    model = shipped_model_path(name)
    if model is None:
        pytest.skip("no int8 model shipped")
    vectors = json.loads(open(golden_path(model), encoding="utf-8").read())
    duration = vectors["raw"]["time_s"][-1] - vectors["raw"]["time_s"][0]
    assert vectors["tolerance"] == quantized_tolerance(model, duration)
    tol = vectors["tolerance"]["velocity_m_s"]
    assert 1e-3 < tol < 0.1
    for shift, caught in ((2.0 * tol, {"velocity_m_s"}), (0.5 * tol, set())):
        changed = json.loads(json.dumps(vectors))
        changed["trajectory"]["velocity_m_s"][3][0] += shift
        bad = tmp_path / "bad.json"
        bad.write_text(json.dumps(changed))
        assert {c.stage for c in verify(model, str(bad)) if not c.ok} == caught


def test_verify_names_the_cpu_path():
    result = CliRunner().invoke(cli, ["verify", "resnet_light_int8"])
    assert result.exit_code == 0, result.output
    assert result.output.startswith("CPU: ")
