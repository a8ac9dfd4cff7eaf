"""Every kind of bad input: one line naming the file and the fix, non-zero exit, no output file."""

import os

import h5py
import numpy as np
import pytest
from click.testing import CliRunner

from ronin_cli.cli import cli
from tests.conftest import make_onnx_model, still_log, write_ronin_csv

HEADER = "time_s,gyro_x,gyro_y,gyro_z,acc_x,acc_y,acc_z\n"


def _run_predict(path, tmp_path, *extra):
    out = tmp_path / "traj.csv"
    result = CliRunner().invoke(cli, ["predict", str(path), "-o", str(out), "--method", "pdr", "--no-heading", *extra])
    return result, out


def _assert_user_error(result, out, *fragments):
    assert result.exit_code != 0, result.output
    assert result.exception is None or isinstance(result.exception, SystemExit), repr(result.exception)
    message = result.output.strip()
    assert "Traceback" not in message
    assert len(message.splitlines()) == 1, message
    for fragment in fragments:
        assert fragment in message, message
    assert not out.exists()
    assert not [p for p in os.listdir(out.parent) if p.startswith(".ronin-")]


def _text(tmp_path, name, text):
    path = tmp_path / name
    path.write_text(text)
    return path


def _walk_rows(n=2000, rate=100.0):
    t, gyro, acc, quat = still_log(n, rate)
    acc = acc + np.random.default_rng(0).normal(0, 0.3, acc.shape)
    return t, gyro, acc, quat


def test_missing_file(tmp_path):
    _assert_user_error(*_run_predict(tmp_path / "nope.csv", tmp_path), "nope.csv", "file not found")


def test_empty_file(tmp_path):
    _assert_user_error(*_run_predict(_text(tmp_path, "e.csv", ""), tmp_path), "e.csv", "empty")


def test_header_only(tmp_path):
    _assert_user_error(*_run_predict(_text(tmp_path, "h.csv", HEADER), tmp_path), "h.csv", "no data rows")


def test_unknown_format(tmp_path):
    _assert_user_error(*_run_predict(_text(tmp_path, "u.csv", "1,2,3\n4,5,6\n"), tmp_path), "unknown format")


def test_missing_columns_lists_expected(tmp_path):
    path = _text(tmp_path, "m.csv", "time_s,gyro_x,gyro_y,gyro_z,acc_x,acc_y\n0,0,0,0,0,0\n1,0,0,0,0,0\n")
    _assert_user_error(*_run_predict(path, tmp_path), "missing column(s) acc_z",
                       "time_s,gyro_x,gyro_y,gyro_z,acc_x,acc_y,acc_z")


def test_non_numeric_value(tmp_path):
    path = _text(tmp_path, "n.csv", HEADER + "0,0,0,0,0,0,9.8\n0.01,0,0,zero,0,0,9.8\n0.02,0,0,0,0,0,9.8\n")
    _assert_user_error(*_run_predict(path, tmp_path), "non-numeric value 'zero'", "gyro_z", "row 2")


def test_nan_says_where(tmp_path):
    t, gyro, acc, _ = _walk_rows()
    acc[123, 1] = np.nan
    path = write_ronin_csv(tmp_path / "nan.csv", t, gyro, acc)
    _assert_user_error(*_run_predict(path, tmp_path), "NaN/inf", "row 124", "acc_y")


def test_timestamps_backwards(tmp_path):
    t, gyro, acc, _ = _walk_rows()
    t[500], t[501] = t[501], t[500]
    path = write_ronin_csv(tmp_path / "b.csv", t, gyro, acc)
    _assert_user_error(*_run_predict(path, tmp_path), "timestamps go backwards", "row 502")


def test_duplicated_timestamps(tmp_path):
    t, gyro, acc, _ = _walk_rows()
    t[800] = t[799]
    path = write_ronin_csv(tmp_path / "d.csv", t, gyro, acc)
    _assert_user_error(*_run_predict(path, tmp_path), "duplicated timestamp")


def test_long_gap_is_reported(tmp_path):
    t, gyro, acc, _ = _walk_rows()
    t[1000:] += 2.5
    path = write_ronin_csv(tmp_path / "g.csv", t, gyro, acc)
    _assert_user_error(*_run_predict(path, tmp_path), "gap(s) longer than 1 s", "2.51 s at t=9.99 s",
                       "--max-gap")


def test_short_gap_is_interpolated(tmp_path):
    t, gyro, acc, _ = _walk_rows()
    keep = np.ones(t.shape[0], dtype=bool)
    keep[1000:1020] = False  # a 0.2 s hole
    path = write_ronin_csv(tmp_path / "s.csv", t[keep], gyro[keep], acc[keep])
    result, out = _run_predict(path, tmp_path)
    assert result.exit_code == 0, result.output
    assert "short gap" in result.output
    assert len(out.read_text().splitlines()) == 1 + 2000


def test_log_shorter_than_one_window(tmp_path):
    t, gyro, acc, quat = _walk_rows(n=30)
    path = write_ronin_csv(tmp_path / "short.csv", t, gyro, acc, quat)
    model = make_onnx_model(tmp_path / "m.onnx", window=50)
    out = tmp_path / "traj.csv"
    result = CliRunner().invoke(cli, ["predict", path, "-o", str(out), "--model", model])
    _assert_user_error(result, out, "shorter than one model window")


def test_gyro_in_deg_s(tmp_path):
    t, gyro, acc, _ = _walk_rows()
    gyro = np.degrees(np.random.default_rng(1).normal(0, 2.0, gyro.shape))
    path = write_ronin_csv(tmp_path / "deg.csv", t, gyro, acc)
    _assert_user_error(*_run_predict(path, tmp_path), "looks like deg/s", "pi/180")


def test_gyro_in_deg_s_caught_by_orientation(tmp_path):
    from scipy.spatial.transform import Rotation

    n = 2000
    t = np.arange(n) / 100.0
    rate = 0.4 * np.sin(t)[:, None] * np.array([0.0, 0.0, 1.0])  # slow turns: small even in deg/s
    yaw = -0.4 * np.cos(t)
    quat = Rotation.from_euler("z", yaw[:, None]).as_quat(scalar_first=True)
    acc = np.tile([0.0, 0.0, 9.81], (n, 1))
    path = write_ronin_csv(tmp_path / "deg2.csv", t, np.degrees(rate), acc, quat)
    _assert_user_error(*_run_predict(path, tmp_path), "faster than the log's orientations")


def test_acceleration_in_g(tmp_path):
    t, gyro, acc, _ = _walk_rows()
    path = write_ronin_csv(tmp_path / "g.csv", t, gyro, acc / 9.81)
    _assert_user_error(*_run_predict(path, tmp_path), "looks like units of g", "9.80665")


def test_quaternions_not_normalised(tmp_path):
    t, gyro, acc, quat = _walk_rows()
    quat = quat.copy()
    quat[10] *= 1.5
    path = write_ronin_csv(tmp_path / "q.csv", t, gyro, acc, quat)
    _assert_user_error(*_run_predict(path, tmp_path), "not normalised", "row 11")


def test_hdf5_without_expected_groups(tmp_path):
    path = tmp_path / "data.hdf5"
    with h5py.File(path, "w") as f:
        f["imu/acc"] = np.zeros((10, 3))
    _assert_user_error(*_run_predict(path, tmp_path), "no 'synced' group", "synced/time")


def test_hdf5_missing_dataset(tmp_path):
    path = tmp_path / "data.hdf5"
    with h5py.File(path, "w") as f:
        f["synced/time"] = np.arange(10.0)
        f["synced/acce"] = np.zeros((10, 3))
    _assert_user_error(*_run_predict(path, tmp_path), "lacks synced/gyro")


def test_onnx_that_is_not_a_ronin_model(tmp_path, sim_files):
    model = make_onnx_model(tmp_path / "plain.onnx", drop_keys=("task", "window"))
    out = tmp_path / "traj.csv"
    result = CliRunner().invoke(cli, ["predict", sim_files["csv"], "-o", str(out), "--model", model])
    _assert_user_error(result, out, "not a ronin model", "ronin.task")


def test_info_on_a_non_model(tmp_path):
    path = _text(tmp_path, "x.onnx", "hello")
    result = CliRunner().invoke(cli, ["info", str(path)])
    assert result.exit_code != 0 and "not a ronin model" in result.output


def test_unknown_shipped_model_name(tmp_path, sim_files):
    out = tmp_path / "traj.csv"
    result = CliRunner().invoke(cli, ["predict", sim_files["csv"], "-o", str(out), "--model", "gru"])
    _assert_user_error(result, out, "unknown model 'gru'")


@pytest.mark.parametrize("bad", ["1,2,3", "x,y"])
def test_bad_start_option(tmp_path, sim_files, bad):
    result = CliRunner().invoke(cli, ["predict", sim_files["csv"], "-o", str(tmp_path / "t.csv"),
                                      "--start", bad, "--method", "pdr"])
    assert result.exit_code != 0 and "X,Y" in result.output


@pytest.mark.parametrize("scale,unit", [(1e3, "milliseconds"), (1e6, "microseconds"), (1e9, "nanoseconds")])
def test_time_in_another_unit(tmp_path, scale, unit):
    t, gyro, acc, quat = _walk_rows()
    path = write_ronin_csv(tmp_path / "ms.csv", t * scale, gyro, acc, quat)
    _assert_user_error(*_run_predict(path, tmp_path), unit, f"Divide the time column by {scale:g}")


def test_a_1khz_log_stamped_in_ms(tmp_path):
    n = 5000
    t = np.arange(n) * 1.0          # 1 kHz in ms: a step of 1, the old gap limit
    gyro = np.random.default_rng(0).normal(0, 0.3, (n, 3))
    acc = np.tile([0.0, 0.0, 9.81], (n, 1))
    path = write_ronin_csv(tmp_path / "khz.csv", t, gyro, acc)
    _assert_user_error(*_run_predict(path, tmp_path), "milliseconds at 1000 Hz")


def test_rate_too_low_and_low(tmp_path):
    t, gyro, acc, quat = _walk_rows()
    slow = write_ronin_csv(tmp_path / "5hz.csv", t[::20], gyro[::20], acc[::20], quat[::20])
    _assert_user_error(*_run_predict(slow, tmp_path), "5.0 Hz", "at least 20 Hz")
    from ronin_cli.io import read_log

    log = read_log(write_ronin_csv(tmp_path / "25hz.csv", t[::4], gyro[::4], acc[::4], quat[::4]))
    assert any("warning: sampled at 25 Hz" in n for n in log.notes)


def test_linear_acceleration_is_named(tmp_path):
    t, gyro, acc, quat = _walk_rows()
    from scipy.spatial.transform import Rotation

    gravity = Rotation.from_quat(quat, scalar_first=True).inv().apply([0.0, 0.0, 9.81])
    path = write_ronin_csv(tmp_path / "lin.csv", t, gyro, acc - gravity, quat)
    _assert_user_error(*_run_predict(path, tmp_path), "linear acceleration", "total acceleration")


def test_world_upside_down(tmp_path):
    t, gyro, acc, quat = _walk_rows()
    from scipy.spatial.transform import Rotation

    flipped = (Rotation.from_euler("x", 180, degrees=True) * Rotation.from_quat(quat, scalar_first=True))
    path = write_ronin_csv(tmp_path / "flip.csv", t, gyro, acc, flipped.as_quat(scalar_first=True))
    _assert_user_error(*_run_predict(path, tmp_path), "not gravity-aligned")
    # a phone held at 40 deg whose quaternion is written the other way round (world -> device)
    held = Rotation.from_euler("x", np.full((t.shape[0], 1), 40.0), degrees=True)
    acc_held = held.inv().apply([0.0, 0.0, 9.81]) + np.random.default_rng(2).normal(0, 0.3, acc.shape)
    inverse = write_ronin_csv(tmp_path / "inv.csv", t, gyro, acc_held, held.inv().as_quat(scalar_first=True))
    _assert_user_error(*_run_predict(inverse, tmp_path), "not gravity-aligned", "80 deg from up")


def test_partial_quaternion_and_duplicated_columns(tmp_path):
    t, gyro, acc, quat = _walk_rows()
    path = tmp_path / "partial.csv"
    np.savetxt(path, np.column_stack([t, gyro, acc, quat[:, :3]]), delimiter=",", comments="",
               header="time_s,gyro_x,gyro_y,gyro_z,acc_x,acc_y,acc_z,qw,qx,qy")
    _assert_user_error(*_run_predict(path, tmp_path), "partly given quaternion", "qz")
    for header in ("time_s,gyro_x,gyro_y,gyro_z,acc_x,acc_y,acc_z,gyro_x",
                   "time_s,gyro_x,gyro_y,gyro_z,acc_x,acc_y,acc_z,gyro_x "):
        dup = tmp_path / "dup.csv"
        np.savetxt(dup, np.column_stack([t, gyro, acc, gyro[:, 0]]), delimiter=",", comments="", header=header)
        _assert_user_error(*_run_predict(dup, tmp_path), "gyro_x", "more than once")


def test_trailing_empty_row_is_dropped_with_a_note(tmp_path):
    from ronin_cli.io import read_log

    t, gyro, acc, quat = _walk_rows()
    path = write_ronin_csv(tmp_path / "trail.csv", t, gyro, acc, quat)
    with open(path, "a") as handle:
        handle.write(",,,,,,,,,,\n")
    log = read_log(path)
    assert log.n_frames == t.shape[0]
    assert any("empty row" in n for n in log.notes)


def test_last_row_cut_short_is_dropped_with_a_note(tmp_path):
    """A logger stopped mid-write leaves a last line with fewer cells: dropped, not a NaN error."""
    from ronin_cli.io import read_log

    t, gyro, acc, quat = _walk_rows()
    path = write_ronin_csv(tmp_path / "cut.csv", t, gyro, acc, quat)
    with open(path, "a") as handle:
        handle.write("20.00,0.01,-0.0")           # no newline: the write stopped here
    log = read_log(path)
    assert log.n_frames == t.shape[0]
    assert any("cut short (3 of 11 cells)" in n for n in log.notes)
    # A row with every cell present but one empty is a dropout, still an error naming the cell.
    full = write_ronin_csv(tmp_path / "hole.csv", t, gyro, acc, quat)
    with open(full, "a") as handle:
        handle.write("20.00,0.01,,0.0,0.1,0.2,9.8,1,0,0,0\n")
    _assert_user_error(*_run_predict(full, tmp_path), "NaN/inf", "gyro_y")


def test_chunked_and_stream_drop_a_cut_short_last_row_as_predict_does(tmp_path):
    """``--chunked`` and ``ronin stream`` read a log a block or a line at a time; a last line cut
    short is dropped by both (with a note), a short line with rows after it is still an error."""
    model = make_onnx_model(tmp_path / "m.onnx")
    t, gyro, acc, quat = _walk_rows()
    whole = write_ronin_csv(tmp_path / "whole.csv", t, gyro, acc, quat)
    cut = tmp_path / "cut.csv"
    cut.write_text(open(whole).read() + "20.00,0.01,-0.0")
    runner = CliRunner()
    common = ["--model", str(model), "--orientation", "device"]
    outputs = {}
    for name, path in (("whole", whole), ("cut", cut)):
        for chunk in (None, "halves"):
            out = tmp_path / f"{name}_{chunk}.csv"
            if chunk is None:
                result = runner.invoke(cli, ["predict", str(path), "-o", str(out), "--chunked", "--no-heading",
                                             *common])
            else:   # blocks that end one row before the cut row: the held-back row crosses blocks
                import ronin_cli.chunked as chunked_module
                done = chunked_module.predict_csv_chunked(str(path), str(out), str(model), "device",
                                                          chunk_rows=len(t) // 2 + 1)
                assert done["rows_in"] == len(t) and bool(done["notes"]) == (name == "cut")
                result = None
            if result is not None:
                assert result.exit_code == 0, result.output
                assert ("cut short (3 of 11 cells)" in result.output) == (name == "cut"), result.output
            outputs[(name, chunk)] = np.loadtxt(out, delimiter=",", skiprows=1)
        streamed = runner.invoke(cli, ["stream", str(path), *common])
        assert streamed.exit_code == 0, streamed.output
        assert ("dropped line 2002: cut short (3 of 11 cells)" in streamed.stderr) == (name == "cut")
        outputs[(name, "stream")] = streamed.stdout
    assert np.array_equal(outputs[("whole", None)], outputs[("cut", None)])
    assert np.array_equal(outputs[("whole", "halves")], outputs[("cut", "halves")])
    assert np.array_equal(outputs[("whole", None)], outputs[("whole", "halves")])
    assert outputs[("whole", "stream")] == outputs[("cut", "stream")]
    # a short line in the middle is not a logger stopping: still refused, by line
    middle = tmp_path / "middle.csv"
    lines = open(whole).read().splitlines(keepends=True)
    middle.write_text("".join(lines[:500] + ["5.0,0.01\n"] + lines[500:]))
    streamed = runner.invoke(cli, ["stream", str(middle), *common])
    assert streamed.exit_code != 0 and "line 501 is not a row of numbers" in streamed.output
    chunked = runner.invoke(cli, ["predict", str(middle), "-o", str(tmp_path / "m.csv"), "--chunked", *common])
    assert chunked.exit_code != 0 and "NaN" in chunked.output and "Traceback" not in chunked.output


def test_a_broken_oxiod_ground_truth_leaves_the_imu_to_predict(tmp_path):
    """A viN.csv cut short blocks evaluate (saying why) but not predict, which needs only the IMU."""
    folder = tmp_path / "seq"
    folder.mkdir()
    n = 3000
    t = np.arange(n) / 100.0
    rng = np.random.default_rng(0)
    imu = np.zeros((n, 16))
    imu[:, 0] = t
    imu[:, 4:7] = rng.normal(0, 0.01, (n, 3))
    imu[:, 9] = -1.0                                   # gravity -z (g), the iOS sign
    imu[:, 10:13] = rng.normal(0, 0.05, (n, 3))
    np.savetxt(folder / "imu1.csv", imu, delimiter=",")
    gt = np.zeros((n // 2, 9))
    gt[:, 8] = 1.0
    np.savetxt(folder / "vi1.csv", gt, delimiter=",")
    out = tmp_path / "t.csv"
    predicted = CliRunner().invoke(cli, ["predict", str(folder), "-o", str(out), "--method", "pdr", "--no-heading"])
    assert predicted.exit_code == 0, predicted.output
    assert "ground truth unusable: vi1.csv has 1500 rows but the IMU file has 3000" in predicted.output
    evaluated = CliRunner().invoke(cli, ["evaluate", "--gt", str(folder), "--method", "pdr", "--no-heading"])
    assert evaluated.exit_code != 0 and "its ground truth is unusable: vi1.csv has 1500 rows" in evaluated.output
    assert "Traceback" not in evaluated.output


@pytest.mark.parametrize("damage", ["crc", "header"])
def test_damaged_entry_inside_a_zip_is_one_line(tmp_path, damage):
    import zipfile

    whole = tmp_path / "whole.zip"
    with zipfile.ZipFile(whole, "w", zipfile.ZIP_DEFLATED) as archive:
        archive.writestr("Gyroscope.csv", "time,seconds_elapsed,z,y,x\n" + "".join(
            f"{1_700_000_000_000_000_000 + 10_000_000 * i},{i / 100},0.01,0.02,{i % 7 / 100}\n" for i in range(3000)))
        archive.writestr("TotalAcceleration.csv", "time,seconds_elapsed,z,y,x\n1,0,9.8,0,0\n2,0.01,9.8,0,0\n")
    data = bytearray(whole.read_bytes())
    info = zipfile.ZipFile(whole).getinfo("Gyroscope.csv")
    start = info.header_offset + 30 + len(info.filename)       # the entry's compressed bytes
    if damage == "crc":
        for i in range(start + 200, start + 210):
            data[i] ^= 0xFF
    else:                                                       # its local header's size fields
        data[info.header_offset + 26:info.header_offset + 28] = b"\xff\xff"
    damaged = tmp_path / "damaged.zip"
    damaged.write_bytes(bytes(data))
    _assert_user_error(*_run_predict(damaged, tmp_path), "Gyroscope.csv is damaged", "again")


@pytest.mark.parametrize("content,fragments", [
    (b'[{"sensor": "Gyroscope", "time": 1, "x": 0}]', ("no accelerometer records", "export again")),
    (b'  {"gyro": []}', ("JSON file whose records name no sensor", '"sensor": "Gyroscope"')),
    (b"SQLite format 3\x00" + bytes(100), ("damaged SQLite database", "again"))])
def test_json_and_sqlite_files_that_are_no_usable_export_say_why(tmp_path, content, fragments):
    path = tmp_path / "export.json"
    path.write_bytes(content)
    _assert_user_error(*_run_predict(path, tmp_path), *fragments)


def test_chunked_and_stream_name_the_bad_row_and_survive_undecodable_bytes(tmp_path):
    model = make_onnx_model(tmp_path / "m.onnx")
    t, gyro, acc, quat = _walk_rows()
    whole = write_ronin_csv(tmp_path / "whole.csv", t, gyro, acc, quat)
    lines = open(whole).read().splitlines(keepends=True)
    runner = CliRunner()

    def both(path):
        chunked = runner.invoke(cli, ["predict", str(path), "-o", str(tmp_path / "c.csv"), "--chunked", "--model",
                                      str(model), "--orientation", "device"])
        streamed = runner.invoke(cli, ["stream", str(path), "--model", str(model), "--orientation", "device"])
        for result in (chunked, streamed):
            assert result.exit_code != 0
            assert result.exception is None or isinstance(result.exception, SystemExit), repr(result.exception)
            assert "Traceback" not in result.output
        return chunked.output, streamed.output

    text = tmp_path / "text.csv"                  # data row 700 (line 701): a cell that is not a number
    cells = lines[700].split(",")
    cells[5] = "5.41.7"
    text.write_text("".join(lines[:700] + [",".join(cells)] + lines[701:]))
    chunked, streamed = both(text)
    assert "non-numeric value '5.41.7' in column 'acc_y' at data row 700" in chunked
    assert "line 701 is not a row of numbers" in streamed
    empty = tmp_path / "empty.csv"                # data row 900: an empty cell
    cells = lines[900].split(",")
    cells[2] = ""
    empty.write_text("".join(lines[:900] + [",".join(cells)] + lines[901:]))
    chunked, streamed = both(empty)
    assert "in column 'gyro_y' at data row 900" in chunked and "line 901" in streamed
    binary = tmp_path / "binary.csv"              # a byte that is not UTF-8
    raw = bytearray(open(whole, "rb").read())
    raw[len(lines[0]) + 3] = 0xFD
    binary.write_bytes(bytes(raw))
    chunked, streamed = both(binary)
    assert "cannot parse as CSV" in chunked and "line 2 is not a row of numbers" in streamed


def test_damaged_zip_says_so(tmp_path):
    import zipfile

    whole = tmp_path / "whole.zip"
    with zipfile.ZipFile(whole, "w") as archive:
        archive.writestr("Gyroscope.csv", "time,seconds_elapsed,z,y,x\n" + "1,0,0,0,0\n" * 2000)
    damaged = tmp_path / "damaged.zip"
    damaged.write_bytes(whole.read_bytes()[:1000])
    _assert_user_error(*_run_predict(damaged, tmp_path), "damaged zip", "again")


def test_comment_above_the_header_says_so(tmp_path):
    t, gyro, acc, quat = _walk_rows(n=300)
    plain = write_ronin_csv(tmp_path / "plain.csv", t, gyro, acc, quat)
    path = tmp_path / "commented.csv"
    path.write_text("# exported by my logger v2\n" + open(plain).read())
    _assert_user_error(*_run_predict(path, tmp_path), "is a comment", "Remove the comment lines")
    tum = tmp_path / "traj.tum"     # a TUM trajectory also starts with a comment: named for what it is
    tum.write_text("# timestamp tx ty tz qx qy qz qw\n" + "".join(f"{i * 0.1:.1f} {i * 0.1:.1f} 0 0 0 0 0 1\n"
                                                                   for i in range(50)))
    _assert_user_error(*_run_predict(tum, tmp_path), "TUM or EuRoC", "ronin evaluate")


@pytest.mark.parametrize("kind", ["gzip", "semicolons", "tabs"])
def test_compressed_or_other_separator_says_what_to_do(tmp_path, kind):
    import gzip

    t, gyro, acc, quat = _walk_rows(n=300)
    plain = write_ronin_csv(tmp_path / "plain.csv", t, gyro, acc, quat)
    text = open(plain).read()
    path = tmp_path / f"log_{kind}.csv"
    if kind == "gzip":
        with gzip.open(path, "wt") as handle:
            handle.write(text)
        expected = ("gzip-compressed", "gunzip")
    else:
        path.write_text(text.replace(",", ";" if kind == "semicolons" else "\t"))
        expected = (f"separated by {kind}", "commas")
    _assert_user_error(*_run_predict(path, tmp_path), *expected)


def test_magnetometer_columns_enable_ahrs_mag(tmp_path):
    from ronin_cli.io import read_log

    t, gyro, acc, quat = _walk_rows()
    path = tmp_path / "mag.csv"
    mag = np.tile([20.0, 0.0, -40.0], (t.shape[0], 1))
    np.savetxt(path, np.column_stack([t, gyro, acc, quat, mag]), delimiter=",", comments="",
               header="time_s,gyro_x,gyro_y,gyro_z,acc_x,acc_y,acc_z,qw,qx,qy,qz,mag_x,mag_y,mag_z")
    log = read_log(str(path))
    np.testing.assert_allclose(log.mag_uT, mag)
    result, out = _run_predict(path, tmp_path, "--orientation", "ahrs-mag")
    assert result.exit_code == 0, result.output


def test_chunked_predict_of_another_apps_log_names_its_header(tmp_path):
    """Row-by-row reading takes only ronin CSVs; the error quotes the header it found."""
    path = _text(tmp_path, "loc.csv", "time,seconds_elapsed,latitude,longitude\n1,0,51.7,-1.2\n")
    out = tmp_path / "traj.csv"
    result = CliRunner().invoke(cli, ["predict", str(path), "-o", str(out), "--chunked"])
    _assert_user_error(result, out, "the header lacks time_s",
                       "it reads 'time,seconds_elapsed,latitude,longitude'", "without --chunked")
