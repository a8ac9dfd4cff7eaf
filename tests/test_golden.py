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
    x = np.random.default_rng(1).normal(0, 1, (4, 6, 200)).astype(np.float32)
    x[:, 5] += 9.8
    np.testing.assert_allclose(b.run(None, {"imu": x})[0], a.run(None, {"imu": x})[0], atol=1e-5)
    assert b.get_modelmeta().custom_metadata_map["ronin.architecture"] == "resnet"


def test_verify_names_a_file_that_is_no_model(tmp_path):
    bad = tmp_path / "x.onnx"
    bad.write_text("hello")
    result = CliRunner().invoke(cli, ["verify", str(bad)])
    assert result.exit_code != 0 and "not a ronin model" in result.output


def test_an_int8_model_is_held_to_its_cross_cpu_tolerance(tmp_path):
    """int8 kernels differ across CPUs (AVX2 vs VNNI) by under 1e-2 m/s; 2 cm/s is still caught."""
    model = shipped_model_path("resnet_int8")
    if model is None:
        pytest.skip("no int8 model shipped")
    vectors = json.loads(open(golden_path(model), encoding="utf-8").read())
    vectors["trajectory"]["velocity_m_s"][3][0] += 0.02
    bad = tmp_path / "bad.json"
    bad.write_text(json.dumps(vectors))
    failed = {c.stage for c in verify(model, str(bad)) if not c.ok}
    assert failed == {"velocity_m_s"}
