"""Nothing lost, nothing silently wrong: one regression test per class of bad input,
and property-based tests of the readers and the window runner."""

import json
import os
import stat

import h5py
import numpy as np
import pytest
from click.testing import CliRunner
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from ronin_cli.cli import cli
from ronin_cli.errors import RoninError
from ronin_cli.inference.model import load_model
from ronin_cli.inference.runner import predict_per_frame, window_starts
from ronin_cli.io import read_log
from tests.conftest import make_onnx_model, still_log, write_ronin_csv


def _log(tmp_path, name="log.csv", n=2000):
    t, gyro, acc, quat = still_log(n)
    acc = acc + np.random.default_rng(0).normal(0, 0.3, acc.shape)
    return write_ronin_csv(tmp_path / name, t, gyro, acc, quat)


def _invoke(*args):
    return CliRunner().invoke(cli, [str(a) for a in args])


def _one_line_error(result, *fragments):
    assert result.exit_code != 0, result.output
    assert result.exception is None or isinstance(result.exception, SystemExit), repr(result.exception)
    text = result.output.strip()
    assert "Traceback" not in text and len(text.splitlines()) == 1, text
    for fragment in fragments:
        assert fragment in text, text


# 1. data loss ---------------------------------------------------------------------------------

def test_output_onto_an_input_is_refused(tmp_path, sim_files):
    log = _log(tmp_path)
    before = open(log).read()
    _one_line_error(_invoke("predict", log, "-o", log, "--method", "pdr", "--no-heading"), "overwrite an input")
    link = tmp_path / "link.csv"
    link.symlink_to(log)
    _one_line_error(_invoke("predict", log, "-o", link, "--method", "pdr", "--no-heading"), "overwrite an input")
    assert open(log).read() == before
    gt = sim_files["gt"]
    gt_copy = tmp_path / "gt.csv"
    gt_copy.write_text(open(gt).read())
    _one_line_error(_invoke("evaluate", sim_files["csv"], "--gt", gt_copy, "--json", gt_copy, "--method", "pdr",
                            "--no-heading"), "overwrite an input")


def test_devices_symlinks_and_modes(tmp_path):
    log = _log(tmp_path)
    result = _invoke("predict", log, "-o", "/dev/null", "--method", "pdr", "--no-heading", "-q")
    assert result.exit_code == 0, result.output
    assert stat.S_ISCHR(os.stat("/dev/null").st_mode)
    target = tmp_path / "real.csv"
    target.write_text("old")
    link = tmp_path / "out.csv"
    link.symlink_to(target)
    assert _invoke("predict", log, "-o", link, "--method", "pdr", "--no-heading", "-q").exit_code == 0
    assert link.is_symlink() and target.read_text().startswith("time_s")     # written through the link
    old = os.umask(0o022)
    try:
        fresh = tmp_path / "fresh.csv"
        assert _invoke("predict", log, "-o", fresh, "--method", "pdr", "--no-heading", "-q").exit_code == 0
        assert stat.S_IMODE(os.stat(fresh).st_mode) == 0o644
        os.chmod(fresh, 0o640)
        assert _invoke("predict", log, "-o", fresh, "--method", "pdr", "--no-heading", "-q").exit_code == 0
        assert stat.S_IMODE(os.stat(fresh).st_mode) == 0o640
    finally:
        os.umask(old)
    assert not [p for p in os.listdir(tmp_path) if p.startswith(".ronin-")]


def test_simulate_keeps_existing_files(tmp_path):
    out = tmp_path / "sim"
    out.mkdir()
    (out / "keep.txt").write_text("mine")
    _one_line_error(_invoke("simulate", "-o", out, "--subjects", "2", "--minutes", "2"), "already holds",
                    "--overwrite")
    assert _invoke("simulate", "-o", out, "--minutes", "0.5", "--rate", "50").exit_code == 0
    _one_line_error(_invoke("simulate", "-o", out, "--minutes", "0.5", "--rate", "50"), "already holds")
    assert _invoke("simulate", "-o", out, "--minutes", "0.5", "--rate", "50", "--overwrite").exit_code == 0
    assert (out / "keep.txt").read_text() == "mine"


# 2. silently wrong results ------------------------------------------------------------------

@pytest.mark.parametrize("column,value,fragment", [(4, 1e39, "acceleration magnitude"), (1, 1e20, "gyro magnitude")])
def test_one_corrupt_cell_is_named(tmp_path, column, value, fragment):
    t, gyro, acc, quat = still_log(2000)
    acc = acc + np.random.default_rng(0).normal(0, 0.3, acc.shape)
    table = np.column_stack([t, gyro, acc, quat])
    table[700, column] = value
    path = tmp_path / "bad.csv"
    np.savetxt(path, table, delimiter=",", comments="",
               header="time_s,gyro_x,gyro_y,gyro_z,acc_x,acc_y,acc_z,qw,qx,qy,qz")
    _one_line_error(_invoke("predict", path, "-o", tmp_path / "o.csv", "--method", "pdr", "--no-heading"),
                    fragment, "row 701", "bad.csv")
    assert not (tmp_path / "o.csv").exists()


def test_a_model_that_outputs_nan_is_caught(tmp_path):
    import onnx
    from onnx import TensorProto, helper

    path = make_onnx_model(tmp_path / "m.onnx", window=50)
    model = onnx.load(str(path))
    graph = model.graph
    graph.initializer.append(helper.make_tensor("nan", TensorProto.FLOAT, [1], [float("nan")]))
    graph.node.append(helper.make_node("Mul", ["velocity", "nan"], ["velocity_nan"]))
    graph.output[0].name = "velocity_nan"
    onnx.save(model, str(path))
    log = _log(tmp_path)
    _one_line_error(_invoke("predict", log, "-o", tmp_path / "o.csv", "--model", path, "--no-heading"),
                    "NaN/inf", "m.onnx")


def test_evaluate_checks_the_ground_truth_clock(tmp_path, sim_files):
    import pandas as pd

    gt = pd.read_csv(sim_files["gt"])
    shuffled = tmp_path / "shuffled.csv"
    gt.sample(frac=1.0, random_state=0).to_csv(shuffled, index=False)
    _one_line_error(_invoke("evaluate", sim_files["csv"], "--gt", shuffled, "--method", "pdr", "--no-heading"),
                    "backwards")
    in_ms = tmp_path / "ms.csv"
    gt.assign(time_s=gt.time_s * 1000).to_csv(in_ms, index=False)
    _one_line_error(_invoke("evaluate", sim_files["csv"], "--gt", in_ms, "--method", "pdr", "--no-heading"),
                    "milliseconds", "ms.csv")      # names the ground-truth file, the one to fix


@pytest.mark.parametrize("args,fragment", [(("--start", "nan,inf"), "finite"), (("--max-gap", "nan"), "positive"),
                                           (("--stride", "99999999999999999999"), "stride"),
                                           (("--threads", "1000"), "threads")])
def test_bad_option_values(tmp_path, args, fragment):
    result = _invoke("predict", _log(tmp_path), "-o", tmp_path / "o.csv", "--method", "pdr", "--no-heading", *args)
    assert result.exit_code != 0 and fragment in result.output and "Traceback" not in result.output


def test_a_gyro_that_never_started(tmp_path):
    t, _, acc, quat = still_log(2000)
    acc = acc + np.random.default_rng(0).normal(0, 0.3, acc.shape)
    path = write_ronin_csv(tmp_path / "zero.csv", t, np.zeros((2000, 3)), acc, quat)
    _one_line_error(_invoke("predict", path, "-o", tmp_path / "o.csv", "--method", "pdr", "--no-heading"),
                    "exactly 0")


# 3. batch runs ---------------------------------------------------------------------------------

def test_one_broken_sequence_does_not_end_a_dataset_run(tmp_path, sim_files):
    import shutil

    root = tmp_path / "data"
    root.mkdir()
    shutil.copytree(sim_files["hdf5_dir"], root / "good")
    shutil.copytree(sim_files["hdf5_dir"], root / "bad")
    with h5py.File(root / "bad" / "data.hdf5", "r+") as f:
        quat = f["synced/game_rv"][()]
        quat[10] = np.nan
        f["synced/game_rv"][...] = quat
    (root / "list.txt").write_bytes("\ufeffgood\nbad\n".encode("utf-8"))
    out = tmp_path / "r.json"
    result = _invoke("evaluate", "--gt", root, "--list", root / "list.txt", "--method", "pdr", "--no-heading",
                     "-q", "--json", out)
    assert result.exit_code != 0 and "1 sequence(s) failed" in result.output
    payload = json.loads(out.read_text())
    assert [s["sequence"] for s in payload["sequences"]] == ["good"]
    assert payload["failed"][0]["sequence"] == "bad" and "NaN" in payload["failed"][0]["error"]
    (root / "list2.txt").write_bytes(b"bad\n")
    _invoke("evaluate", "--gt", root, "--list", root / "list2.txt", "--method", "pdr", "--no-heading", "-q",
            "--json", out)
    payload = json.loads(out.read_text())                        # strict JSON: no bare NaN
    assert payload["mean"]["ate_m"] is None
    _one_line_error(_invoke("evaluate", "--gt", root, "--list", root, "--method", "pdr"), "is a folder")
    (root / "latin.txt").write_bytes("good\n# caf\xe9\n".encode("latin-1"))
    assert _invoke("evaluate", "--gt", root, "--list", root / "latin.txt", "--method", "pdr", "--no-heading",
                   "-q").exit_code == 0


# 4. HDF5 and info.json -------------------------------------------------------------------------

def _h5(tmp_path, build):
    folder = tmp_path / "seq"
    folder.mkdir(exist_ok=True)
    with h5py.File(folder / "data.hdf5", "w") as f:
        build(f)
    return folder


def _good(f, n=500):
    t, gyro, acc, quat = still_log(n)
    f["synced/time"], f["synced/gyro"], f["synced/acce"], f["synced/game_rv"] = t, gyro, acc, quat


@pytest.mark.parametrize("case,fragment", [
    ("string_time", "expected numbers"), ("compound", "expected numbers"), ("empty", "empty"),
    ("synced_dataset", "no 'synced' group"), ("dangling", "cannot be opened"), ("huge", "GiB"),
    ("zero_quat", "zero quaternion"), ("huge_quat", "is no rotation"), ("info_strings", "imu_acce_bias"),
    ("info_bytes", "info.json"),
])
def test_broken_hdf5_and_info(tmp_path, case, fragment):
    def build(f):
        if case == "synced_dataset":
            f["synced"] = np.zeros(3)
            return
        _good(f)
        if case == "string_time":
            del f["synced/time"]
            f["synced/time"] = np.array([b"0.0"] * 500)
        elif case == "compound":
            del f["synced/acce"]
            f["synced/acce"] = np.zeros(500, dtype=[("a", "f8"), ("b", "f8")])
        elif case == "empty":
            del f["synced/gyro"]
            f["synced/gyro"] = np.zeros((0, 3))
        elif case == "dangling":
            del f["synced/time"]
            f["synced/time"] = h5py.SoftLink("/nowhere")
        elif case == "huge":
            del f["synced/acce"]
            f.create_dataset("synced/acce", shape=(20_000_000_000, 3), dtype="f8", chunks=(1024, 3))
        elif case in ("zero_quat", "huge_quat"):
            t = f["synced/time"][()]
            f["pose/tango_pos"] = np.zeros((t.shape[0], 3))
            ori = np.tile([1.0, 0, 0, 0], (t.shape[0], 1))
            ori[3] = 0.0 if case == "zero_quat" else 1e200     # 1e200 squares to inf (no warning may leak)
            f["pose/tango_ori"] = ori
    folder = _h5(tmp_path, build)
    if case == "info_strings":
        (folder / "info.json").write_text(json.dumps({"imu_acce_bias": ["a", "b", "c"]}))
    if case == "info_bytes":
        (folder / "info.json").write_bytes(b"\xff\xfe{not utf8")
    if case in ("zero_quat", "huge_quat"):
        # a broken pose/ leaves the IMU usable (predict), and is the error where it is needed
        from ronin_cli.io import read_ground_truth

        log = read_log(str(folder))
        assert log.ground_truth is None and fragment in (log.ground_truth_problem() or "")
        with pytest.raises(RoninError, match=f"ground truth is unusable: .*{fragment}"):
            read_ground_truth(str(folder))
        return
    with pytest.raises(RoninError, match=fragment):
        read_log(str(folder))


# 5. hostile or broken models ------------------------------------------------------------------

@pytest.mark.parametrize("meta,fragment", [({"sample_rate_hz": "0"}, "sample_rate_hz"),
                                           ({"sample_rate_hz": "nan"}, "sample_rate_hz"),
                                           ({"sample_rate_hz": "1e7"}, "sample_rate_hz"),
                                           ({"window": "-5"}, "window"), ({"window": "60"}, "differs"),
                                           ({"stride": "0"}, "stride")])
def test_hostile_metadata_is_refused_at_load(tmp_path, meta, fragment):
    with pytest.raises(RoninError, match=fragment):
        load_model(make_onnx_model(tmp_path / "m.onnx", window=50, meta_overrides=meta))


def test_fixed_batch_of_one_and_float64_input(tmp_path):
    import onnx
    from onnx import TensorProto

    path = make_onnx_model(tmp_path / "b1.onnx", window=50)
    model = onnx.load(str(path))
    model.graph.input[0].type.tensor_type.shape.dim[0].dim_value = 1
    onnx.save(model, str(path))
    loaded = load_model(str(path))
    feats = np.random.default_rng(0).normal(size=(300, 6)).astype(np.float32)
    out = predict_per_frame(loaded, np.arange(300) / 100.0, feats, stride=10)
    assert out.shape == (300, 2) and np.isfinite(out).all()
    model.graph.input[0].type.tensor_type.elem_type = TensorProto.DOUBLE
    onnx.save(model, str(tmp_path / "f64.onnx"))
    with pytest.raises(RoninError):
        load_model(str(tmp_path / "f64.onnx"))


# 6. argument values ----------------------------------------------------------------------------

def test_stride_larger_than_the_window(tmp_path):
    model = load_model(make_onnx_model(tmp_path / "p.onnx", kind="per_frame_acc", window=50))
    with pytest.raises(RoninError, match="stride must be between 1 and the model's window"):
        predict_per_frame(model, np.arange(300) / 100.0, np.zeros((300, 6), np.float32), stride=51)


@pytest.mark.parametrize("args,fragment", [(("--minutes", "0"), "minutes"), (("--minutes", "nan"), "minutes"),
                                           (("--minutes", "inf"), "minutes"), (("--rate", "0.001"), "Hz"),
                                           (("--rate", "-100"), "Hz"),
                                           (("--subjects", "50", "--minutes", "1"), "30 s")])
def test_simulate_refuses_bad_sizes(tmp_path, args, fragment):
    result = _invoke("simulate", "-o", tmp_path / "s", *args)
    assert result.exit_code != 0 and fragment in result.output and "Traceback" not in result.output


def test_output_and_plot_paths_checked_before_work(tmp_path):
    log = _log(tmp_path)
    _one_line_error(_invoke("predict", log, "-o", tmp_path / "missing" / "o.csv", "--method", "pdr"), "does not exist")
    _one_line_error(_invoke("predict", log, "-o", tmp_path, "--method", "pdr"), "is a folder")
    _one_line_error(_invoke("predict", log, "-o", tmp_path / "o.csv", "--plot", tmp_path / "p.xyz", "--method", "pdr"),
                    "unknown plot file type")
    assert not (tmp_path / "o.csv").exists()
    (tmp_path / "file").write_text("x")
    _one_line_error(_invoke("evaluate", log, "--gt", log, "--report", tmp_path / "file", "--method", "pdr"),
                    "existing file")


# property-based ------------------------------------------------------------------------------

@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(n=st.integers(60, 400), window=st.integers(2, 60), stride=st.integers(1, 60),
       timing=st.sampled_from(["mean_acc", "per_frame_acc"]))
def test_runner_covers_every_frame(tmp_path_factory, n, window, stride, timing):
    stride = min(stride, window)
    folder = tmp_path_factory.mktemp("runner")
    model = load_model(make_onnx_model(folder / "m.onnx", kind=timing, window=window, stride=1))
    feats = np.random.default_rng(n).normal(size=(n, 6)).astype(np.float32)
    out = predict_per_frame(model, np.arange(n) / 100.0, feats, stride=stride, batch_size=7)
    assert out.shape == (n, 2) and np.isfinite(out).all()
    if timing == "per_frame_acc":                 # a per-frame identity: every frame its own value
        np.testing.assert_allclose(out, feats[:, 3:5], atol=1e-6)
    starts = window_starts(n, window, stride)
    assert starts[0] == 0 and np.all(np.diff(starts) == stride) and starts[-1] + window <= n


@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(data=st.data())
def test_mutated_logs_give_a_result_or_a_ronin_error(tmp_path_factory, data):
    folder = tmp_path_factory.mktemp("mut")
    text = open(_log(folder, n=600)).read().splitlines()
    lines = list(text)
    for _ in range(data.draw(st.integers(1, 4))):
        kind = data.draw(st.sampled_from(["cell", "drop", "dup", "swap", "truncate", "header"]))
        i = data.draw(st.integers(1, len(lines) - 1))
        if kind == "cell":
            cells = lines[i].split(",")
            cells[data.draw(st.integers(0, len(cells) - 1))] = data.draw(
                st.sampled_from(["", "nan", "1e39", "-inf", "abc", "0", "1e-300", "  "]))
            lines[i] = ",".join(cells)
        elif kind == "drop":
            lines.pop(i)
        elif kind == "dup":
            lines.insert(i, lines[i])
        elif kind == "swap" and i + 1 < len(lines):
            lines[i], lines[i + 1] = lines[i + 1], lines[i]
        elif kind == "truncate":
            lines[i] = lines[i][: data.draw(st.integers(0, len(lines[i])))]
        elif kind == "header":
            lines[0] = lines[0].replace(data.draw(st.sampled_from(["gyro_x", "acc_z", "qw", "time_s"])), "junk", 1)
    path = folder / "m.csv"
    path.write_text("\n".join(lines) + "\n")
    try:
        log = read_log(str(path))
    except RoninError:
        return
    assert np.isfinite(log.gyro_rad_s).all() and np.isfinite(log.acc_m_s2).all()
    assert np.all(np.diff(log.time_s) > 0)


@settings(max_examples=25, deadline=None)
@given(n=st.integers(300, 800), seed=st.integers(0, 10_000))
def test_random_valid_logs_round_trip(tmp_path_factory, n, seed):
    rng = np.random.default_rng(seed)
    t = np.cumsum(rng.uniform(0.009, 0.011, n))
    gyro = rng.normal(0, 0.5, (n, 3))
    acc = rng.normal(0, 0.5, (n, 3)) + [0, 0, 9.81]
    path = write_ronin_csv(tmp_path_factory.mktemp("rt") / "r.csv", t, gyro, acc)
    log = read_log(path)
    np.testing.assert_allclose(log.time_s, t - t[0], atol=1e-6)
    np.testing.assert_allclose(log.gyro_rad_s, gyro, atol=1e-6)
    np.testing.assert_allclose(log.acc_m_s2, acc, atol=1e-6)


# 8. signals ------------------------------------------------------------------------------------

def test_sigterm_mid_write_leaves_no_temp_file(tmp_path):
    import signal
    import subprocess
    import sys
    import time

    # A writer that is killed while its temp file is open: the clean-up must still run.
    script = tmp_path / "slow.py"
    script.write_text(
        "import signal, time, sys\n"
        "from ronin_cli.entry import _terminate\n"
        "from ronin_cli.io.writers import atomic_output\n"
        "signal.signal(signal.SIGTERM, _terminate)\n"
        f"with atomic_output({str(tmp_path / 'out.csv')!r}) as h:\n"
        "    h.write('partial'); h.flush(); print('ready', flush=True); time.sleep(30)\n")
    proc = subprocess.Popen([sys.executable, str(script)], stdout=subprocess.PIPE, text=True,
                            cwd=os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
    assert proc.stdout.readline().strip() == "ready"
    assert [p for p in os.listdir(tmp_path) if p.startswith(".ronin-")]
    proc.send_signal(signal.SIGTERM)
    assert proc.wait(timeout=20) == 128 + signal.SIGTERM
    time.sleep(0.1)
    assert not [p for p in os.listdir(tmp_path) if p.startswith(".ronin-")]
    assert not (tmp_path / "out.csv").exists()


def test_a_corrupt_huge_row_is_named_without_an_overflow_warning(tmp_path):
    import warnings

    t, gyro, acc, quat = still_log(2000)
    gyro = gyro.copy()
    gyro[700] = 1e200                                  # squares to inf in the magnitude
    path = write_ronin_csv(tmp_path / "huge.csv", t, gyro, acc, quat)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        with pytest.raises(RoninError, match="gyro magnitude inf rad/s at data row 701 is beyond any phone"):
            read_log(path)


@pytest.mark.parametrize("quirk", ["trailing comma", "blank first line"])
def test_export_quirks_read_as_the_clean_log(tmp_path, quirk):
    clean = _log(tmp_path, "clean.csv")
    lines = open(clean, encoding="utf-8").read().splitlines()
    if quirk == "trailing comma":
        text = "\n".join([lines[0]] + [ln + "," for ln in lines[1:]]) + "\n"
    else:
        text = "\n\n" + "\n".join(lines) + "\n"
    odd = tmp_path / "odd.csv"
    odd.write_text(text)
    want, got = read_log(clean), read_log(str(odd))
    np.testing.assert_array_equal(got.quat_wxyz, want.quat_wxyz)
    np.testing.assert_array_equal(got.acc_m_s2, want.acc_m_s2)
    outs = {}
    for label, path in (("clean", clean), ("odd", odd)):
        for mode in ("whole", "chunked"):
            out = tmp_path / f"{label}_{mode}.csv"
            extra = ["--chunked"] if mode == "chunked" else ["--no-heading"]
            result = _invoke("predict", path, "-o", out, "--method", "model", "-q", *extra)
            assert result.exit_code == 0, result.output
            outs[label, mode] = out.read_text()
        result = _invoke("stream", path)
        assert result.exit_code == 0, result.output
        outs[label, "stream"] = result.output
    for mode in ("whole", "chunked", "stream"):
        assert outs["odd", mode] == outs["clean", mode], mode


def test_a_folder_the_system_refuses_is_one_line(tmp_path, monkeypatch):
    import ronin_cli.simulate as simulate

    def refuse(*_args, **_kwargs):
        raise PermissionError(13, "Permission denied", str(tmp_path / "ro" / "walk.csv"))

    monkeypatch.setattr(simulate, "write_walk", refuse)
    result = _invoke("simulate", "-o", tmp_path / "ro", "--minutes", "0.5")
    assert result.exit_code == 1
    assert result.output.strip().splitlines() == [f"Error: {tmp_path / 'ro' / 'walk.csv'}: Permission denied"]


def test_an_unknown_output_suffix_is_refused_before_any_work(tmp_path):
    log = _log(tmp_path)
    result = _invoke("predict", log, "-o", tmp_path / "traj.kml", "--method", "pdr")
    assert result.exit_code == 1 and "unknown output type '.kml'" in result.output
    assert ".csv (csv), .tum (tum)" in result.output and ".geojson (geojson), .gpx (gpx)" in result.output
    assert not (tmp_path / "traj.kml").exists()
    assert _invoke("predict", log, "-o", tmp_path / "traj.kml", "--method", "pdr", "-q",
                   "--output-format", "csv").exit_code == 0


def test_json_to_stdout_is_the_json_alone_and_a_lone_ground_truth_is_named(tmp_path, sim_files):
    traj = tmp_path / "t.csv"
    assert _invoke("predict", sim_files["csv"], "-o", traj, "--method", "pdr", "-q").exit_code == 0
    runner = CliRunner()
    result = runner.invoke(cli, ["evaluate", str(traj), "--gt", sim_files["gt"], "--json", "-"])
    assert result.exit_code == 0, result.output
    assert json.loads(result.stdout)["sequences"][0]["method"] == "trajectory"
    lone = _invoke("evaluate", "--gt", sim_files["gt"])
    assert lone.exit_code == 1 and "holds a ground truth but no IMU samples" in lone.output
    assert "ronin evaluate PRED --gt" in lone.output
