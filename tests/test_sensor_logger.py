"""Sensor Logger recordings: the same simulated walk in the app's layouts reads as the ronin CSV."""

import os
import zipfile
from dataclasses import replace

import numpy as np
import pandas as pd
import pytest
from scipy.spatial.transform import Rotation

from ronin_cli.core.input_frames import to_world
from ronin_cli.errors import RoninError
from ronin_cli.io import detect_format, read_log
from ronin_cli.io.sensor_logger import write_sensor_logger
from ronin_cli.predict import PredictConfig, predict


@pytest.fixture(scope="module")
def walk(sim_files):
    return read_log(sim_files["csv"])


def _pdr(log):
    return predict(log, PredictConfig(method="pdr", heading="off", orientation="device")).xy_m


@pytest.mark.parametrize("platform,zipped,inverse,total", [
    ("android", False, False, True), ("android", True, False, False), ("ios", False, False, False),
    ("ios", True, True, False), ("android", False, True, True)])
def test_layouts_read_as_the_same_walk(walk, tmp_path, platform, zipped, inverse, total):
    out = str(tmp_path / ("rec.zip" if zipped else "rec"))
    write_sensor_logger(walk, out, platform, total_acceleration=total, world_to_device=inverse)
    assert detect_format(out) == "sensor-logger"
    log = read_log(out)
    np.testing.assert_allclose(log.time_s, walk.time_s, atol=1e-6)
    np.testing.assert_allclose(log.gyro_rad_s, walk.gyro_rad_s, atol=1e-6)
    np.testing.assert_allclose(log.acc_m_s2, walk.acc_m_s2, atol=1e-5)
    # after rotation the specific force is +9.8 up on both platforms, whichever way the file's
    # quaternion turns
    world = to_world(log.acc_m_s2, log.quat_wxyz)
    assert np.mean(world[:, 2]) == pytest.approx(9.8, abs=0.3)
    assert ("inverted" in " ".join(log.notes)) == inverse
    np.testing.assert_allclose(_pdr(log), _pdr(walk), atol=1e-6)


def test_columns_are_taken_by_name(walk, tmp_path):
    out = tmp_path / "rec"
    write_sensor_logger(walk, str(out), "android")
    gyro = pd.read_csv(out / "Gyroscope.csv")
    assert list(gyro.columns) == ["time", "seconds_elapsed", "z", "y", "x"]
    gyro[["time", "x", "y", "z"]].to_csv(out / "Gyroscope.csv", index=False)  # no seconds_elapsed, x,y,z
    np.testing.assert_allclose(read_log(str(out)).gyro_rad_s, walk.gyro_rad_s, atol=1e-6)


def test_sensors_on_other_clocks_are_interpolated_by_time(walk, tmp_path):
    out = tmp_path / "rec"
    write_sensor_logger(walk, str(out), "android")
    gravity = pd.read_csv(out / "Gravity.csv")
    gravity = gravity.iloc[::2]            # 50 Hz, and starting later: trimmed to the overlap
    gravity.iloc[3:].to_csv(out / "Gravity.csv", index=False)
    os.remove(out / "TotalAcceleration.csv")
    log = read_log(str(out))
    assert log.time_s[0] == 0.0 and log.n_frames < walk.n_frames
    assert any("trimmed" in n for n in log.notes)
    world = to_world(log.acc_m_s2, log.quat_wxyz)
    assert np.median(world[:, 2]) == pytest.approx(9.8, abs=0.3)


def test_mistakes_real_exports_contain(walk, tmp_path):
    out = tmp_path / "rec"
    write_sensor_logger(walk, str(out), "ios")
    # linear acceleration only
    os.rename(out / "Gravity.csv", out / "Gravity.bak")
    with pytest.raises(RoninError, match="linear acceleration"):
        read_log(str(out))
    os.rename(out / "Gravity.bak", out / "Gravity.csv")
    # a partly given quaternion is an error, not a silent AHRS fallback
    orientation = pd.read_csv(out / "Orientation.csv")
    orientation.drop(columns=["qz"]).to_csv(out / "Orientation.csv", index=False)
    with pytest.raises(RoninError, match="partly given quaternion"):
        read_log(str(out))
    # an orientation whose world is upside down
    flipped = Rotation.from_euler("x", 180, degrees=True) * Rotation.from_quat(walk.quat_wxyz, scalar_first=True)
    write_sensor_logger(replace(walk, quat_wxyz=flipped.as_quat(scalar_first=True)), str(out), "android",
                        total_acceleration=False)
    with pytest.raises(RoninError, match="not gravity-aligned"):
        read_log(str(out))
    # iOS data labelled android: gravity comes out down
    write_sensor_logger(walk, str(out), "ios")
    meta = pd.read_csv(out / "Metadata.csv")
    meta["platform"] = "android"
    meta.to_csv(out / "Metadata.csv", index=False)
    with pytest.raises(RoninError, match="not gravity-aligned"):
        read_log(str(out))
    # an iOS export with standardised frames (Android's sign): the orientation says which is up
    write_sensor_logger(walk, str(out), "android", total_acceleration=False)
    meta = pd.read_csv(out / "Metadata.csv")
    meta["platform"] = "ios"
    meta.to_csv(out / "Metadata.csv", index=False)
    log = read_log(str(out))
    assert any("Standardise Units & Frames" in n for n in log.notes)
    np.testing.assert_allclose(log.acc_m_s2, walk.acc_m_s2, atol=1e-5)


@pytest.mark.parametrize("platform", ["ios", "android"])
def test_without_metadata_the_orientation_gives_the_sign(walk, tmp_path, platform):
    out = tmp_path / "rec"
    write_sensor_logger(walk, str(out), platform, total_acceleration=False)
    os.remove(out / "Metadata.csv")
    log = read_log(str(out))
    np.testing.assert_allclose(log.acc_m_s2, walk.acc_m_s2, atol=1e-5)
    expected = "iOS's (negated)" if platform == "ios" else "Android's"
    assert any(n.startswith(f"acceleration sign: {expected}") for n in log.notes), log.notes
    # without the orientation nothing says which sign it is: still an error
    os.remove(out / "Orientation.csv")
    with pytest.raises(RoninError, match="cannot tell iOS from Android"):
        read_log(str(out))


def test_sign_from_orientation_refuses_an_ambiguous_recording():
    """A phone held upright (pitched 90 deg) and never turned: Android's reading with the
    quaternion as given and iOS's with it inverted both point up, so neither is guessed."""
    from ronin_cli.io.sensor_logger import sign_from_orientation

    upright = Rotation.from_euler("x", np.full((500, 1), 90.0), degrees=True)
    specific_force = upright.inv().apply([0.0, 0.0, 9.81])
    with pytest.raises(RoninError, match="cannot tell the acceleration's sign"):
        sign_from_orientation(upright.as_quat(scalar_first=True), specific_force, "rec")
    turning = Rotation.from_euler("zx", np.column_stack([np.linspace(0, 720, 500), np.full(500, 90.0)]),
                                  degrees=True)
    sign, _ = sign_from_orientation(turning.as_quat(scalar_first=True),
                                    -turning.inv().apply([0.0, 0.0, 9.81]), "rec")
    assert sign == -1.0


def test_trailing_empty_row_is_dropped_with_a_note(walk, tmp_path):
    out = tmp_path / "rec.zip"
    write_sensor_logger(walk, str(out), "android")
    with zipfile.ZipFile(out) as z:
        files = {n: z.read(n).decode() for n in z.namelist()}
    files["Gyroscope.csv"] += ",,,,\n"
    with zipfile.ZipFile(out, "w") as z:
        for n, text in files.items():
            z.writestr(n, text)
    log = read_log(str(out))
    assert any("empty trailing row" in n for n in log.notes)


@pytest.mark.parametrize("app", ["sensor-logger", "phyphox"])
def test_a_sensor_file_cut_short_mid_write_loses_its_last_row_only(walk, tmp_path, app):
    from ronin_cli.io.phyphox import write_phyphox

    out = tmp_path / "rec"
    if app == "sensor-logger":
        write_sensor_logger(walk, str(out), "android")
    else:
        write_phyphox(walk, str(out))
    gyro = out / "Gyroscope.csv"
    whole = read_log(str(out))
    gyro.write_text(gyro.read_text() + gyro.read_text().splitlines()[-1][:12])   # stopped mid-number
    cut = read_log(str(out))
    assert any("Gyroscope.csv: dropped the last row: cut short" in n for n in cut.notes)
    np.testing.assert_array_equal(cut.gyro_rad_s, whole.gyro_rad_s)


@pytest.fixture(scope="module")
def gps_walk(sim_files):
    """The walk on a UNIX clock (as the app's are), with its ground truth."""
    from ronin_cli.io import read_ground_truth

    return replace(read_log(sim_files["csv"]), t0_s=1_700_000_000.0,
                   ground_truth=read_ground_truth(sim_files["gt"])[1])


def _location(walk):
    """1 Hz GPS fixes of the walk's ground truth, in Sensor Logger's Location columns."""
    from ronin_cli.io.gps import latlon_to_east_north_m

    lat0, lon0 = 51.7520, -1.2577
    gt = walk.ground_truth
    step = slice(None, None, 100)
    t = walk.t0_s + gt.time_s[step]
    per_m = latlon_to_east_north_m(np.array([lat0, lat0 + 1e-3]), np.array([lon0, lon0 + 1e-3]))[1]
    return pd.DataFrame({"time": np.round(t * 1e9).astype(np.int64), "seconds_elapsed": gt.time_s[step],
                         "latitude": lat0 + gt.pos_m[step, 1] / per_m[1] * 1e-3,
                         "longitude": lon0 + gt.pos_m[step, 0] / per_m[0] * 1e-3,
                         "altitude": 60.0, "horizontalAccuracy": 4.0})


@pytest.mark.parametrize("suffix,platform", [(".json", "android"), (".json", "ios"), (".sqlite", "android"),
                                             (".sqlite", "ios")])
def test_json_and_sqlite_exports_read_as_the_zip(gps_walk, tmp_path, suffix, platform):
    from ronin_cli.io import read_ground_truth

    zipped = read_log(write_sensor_logger(gps_walk, str(tmp_path / "rec.zip"), platform))
    out = write_sensor_logger(gps_walk, str(tmp_path / f"rec{suffix}"), platform, location=_location(gps_walk))
    if suffix == ".json":   # the app writes every value as a string, records grouped by sensor
        import json
        first = json.load(open(out))[0]
        assert first["sensor"] == "Gyroscope" and isinstance(first["time"], str)
    assert detect_format(out) == "sensor-logger"
    log = read_log(out)
    assert any(("JSON" if suffix == ".json" else "SQLite") + " export" in n for n in log.notes)
    np.testing.assert_array_equal(log.time_s, zipped.time_s)     # the ns clock survives the strings
    np.testing.assert_allclose(log.gyro_rad_s, zipped.gyro_rad_s, atol=1e-6)   # the zip: 9 digits
    np.testing.assert_allclose(log.acc_m_s2, zipped.acc_m_s2, atol=1e-5)
    np.testing.assert_allclose(log.quat_wxyz, zipped.quat_wxyz, atol=1e-6)
    # its Location table is GPS ground truth, on the IMU's UNIX clock
    t0, gt = read_ground_truth(out)
    assert gt.time_s.shape[0] == _location(gps_walk).shape[0]
    assert t0 == pytest.approx(gps_walk.t0_s, abs=1e-6)
    expected = gps_walk.ground_truth.pos_m[::100, :2] - gps_walk.ground_truth.pos_m[0, :2]
    np.testing.assert_allclose(gt.pos_m[:, :2], expected, atol=1e-3)


def test_a_zip_with_location_is_its_own_ground_truth(gps_walk, tmp_path):
    from ronin_cli.io import read_ground_truth

    with_gps = write_sensor_logger(gps_walk, str(tmp_path / "gps.zip"), "android", location=_location(gps_walk))
    assert read_ground_truth(with_gps)[1].time_s.shape[0] == _location(gps_walk).shape[0]
    without = write_sensor_logger(gps_walk, str(tmp_path / "no_gps.zip"), "android")
    with pytest.raises(RoninError, match="holds no Location"):
        read_ground_truth(without)


def test_the_http_push_body_and_nested_values_are_read(walk, tmp_path):
    import json

    out = write_sensor_logger(walk, str(tmp_path / "rec.json"), "android")
    records = json.load(open(out))
    pushed = {"messageId": 0, "sessionId": "s", "payload": [
        {"name": r["sensor"].lower(), "time": int(r["time"]) if "time" in r else 0,
         "values": {k: v for k, v in r.items() if k not in ("sensor", "time")}} for r in records]}
    path = tmp_path / "push.json"
    path.write_text(json.dumps(pushed))
    np.testing.assert_allclose(read_log(str(path)).gyro_rad_s, read_log(out).gyro_rad_s, atol=1e-12)


def test_a_json_export_cut_short_loses_its_last_record_only(walk, tmp_path):
    out = write_sensor_logger(walk, str(tmp_path / "rec.json"), "android")
    whole = read_log(out)
    text = open(out).read()
    cut = tmp_path / "cut.json"
    cut.write_text(text[:len(text) - 40])       # stops inside the last record (Orientation)
    log = read_log(str(cut))
    assert any("cut short" in n for n in log.notes)
    np.testing.assert_array_equal(log.gyro_rad_s, whole.gyro_rad_s[:log.gyro_rad_s.shape[0]])
    assert log.gyro_rad_s.shape[0] >= whole.gyro_rad_s.shape[0] - 1
    broken = tmp_path / "broken.json"
    broken.write_text(text.replace("},", "}},", 1))   # damaged near the start: refused, by position
    with pytest.raises(RoninError, match="not valid JSON .* line"):
        read_log(str(broken))


def test_a_text_cell_in_a_json_export_is_named(walk, tmp_path):
    import json

    out = write_sensor_logger(walk, str(tmp_path / "rec.json"), "android")
    records = json.load(open(out))
    records[3]["x"] = "n/a"
    path = tmp_path / "bad.json"
    path.write_text(json.dumps(records))
    with pytest.raises(RoninError, match=r"bad.json:Gyroscope.*column 'x' at data row 4"):
        read_log(str(path))


def test_android_game_orientation_is_preferred_to_the_magnetic_one(walk, tmp_path):
    out = tmp_path / "rec"
    write_sensor_logger(walk, str(out), "android")
    orientation = pd.read_csv(out / "Orientation.csv")
    orientation.to_csv(out / "GameOrientation.csv", index=False)        # the gyro + accelerometer one
    # the rotation vector pulled about by a disturbed magnetic field: the world turned about z
    yaw = np.radians(40.0) * np.sin(2 * np.pi * np.arange(len(orientation)) / 1500.0)
    rot = Rotation.from_euler("z", yaw[:, None]) * Rotation.from_quat(orientation[["qx", "qy", "qz", "qw"]].to_numpy())
    orientation[["qx", "qy", "qz", "qw"]] = rot.as_quat()
    orientation.to_csv(out / "Orientation.csv", index=False)
    log = read_log(str(out))
    assert any("GameOrientation.csv" in n and "not Orientation.csv" in n for n in log.notes)
    np.testing.assert_allclose(np.abs(np.sum(log.quat_wxyz * walk.quat_wxyz, axis=1)), 1.0, atol=1e-6)
    (out / "GameOrientation.csv").unlink()                                # without it: the magnetic one
    magnetic = read_log(str(out))
    assert np.abs(np.sum(magnetic.quat_wxyz * walk.quat_wxyz, axis=1)).min() < 0.99


def _uncalibrated_only(walk, out, platform, *, unit_g, empty_calibrated=False):
    """The recording as a user who logged only the raw sensors leaves it: GyroscopeUncalibrated.csv
    (with a bias) and AccelerometerUncalibrated.csv (gravity included, in g with iOS's sign, or
    m/s^2 with Android's)."""
    write_sensor_logger(walk, str(out), platform, total_acceleration=False)
    gyro = pd.read_csv(out / "Gyroscope.csv")
    gyro[["x", "y", "z"]] += [0.01, -0.02, 0.005]                     # rad/s, the raw gyro's bias
    gyro.to_csv(out / "GyroscopeUncalibrated.csv", index=False)
    raw = gyro.copy()
    sign, scale = (-1.0, 1 / 9.80665) if unit_g else (1.0, 1.0)
    raw[["x", "y", "z"]] = sign * scale * walk.acc_m_s2
    raw.to_csv(out / "AccelerometerUncalibrated.csv", index=False)
    for name in ("Gyroscope.csv", "Accelerometer.csv", "Gravity.csv"):
        if empty_calibrated:
            (out / name).write_text("")                                    # listed, but logged nothing
        else:
            (out / name).unlink()


@pytest.mark.parametrize("platform,unit_g", [("android", False), ("ios", True), ("ios", False)])
def test_uncalibrated_sensors_alone_are_read(walk, tmp_path, platform, unit_g):
    out = tmp_path / "rec"
    _uncalibrated_only(walk, out, platform, unit_g=unit_g)
    assert detect_format(str(out)) == "sensor-logger"
    log = read_log(str(out))
    text = " ".join(log.notes)
    assert "GyroscopeUncalibrated.csv" in text and "bias not removed" in text   # never still to measure it
    assert ("in g" in text) == unit_g
    np.testing.assert_allclose(log.gyro_rad_s - walk.gyro_rad_s, np.tile([0.01, -0.02, 0.005], (len(walk.time_s), 1)),
                               atol=1e-6)
    np.testing.assert_allclose(log.acc_m_s2, walk.acc_m_s2, atol=1e-4)   # +9.8 up, whatever the app wrote
    world = to_world(log.acc_m_s2, log.quat_wxyz)
    assert np.mean(world[:, 2]) == pytest.approx(9.8, abs=0.3)


def test_empty_sensor_files_are_passed_over_with_a_note(walk, tmp_path):
    out = tmp_path / "rec"
    _uncalibrated_only(walk, out, "android", unit_g=False, empty_calibrated=True)
    log = read_log(str(out))
    assert any("Gyroscope.csv is empty" in n for n in log.notes)
    assert any("GyroscopeUncalibrated.csv" in n for n in log.notes)
    (out / "GyroscopeUncalibrated.csv").unlink()
    with pytest.raises(RoninError, match="no Gyroscope.csv .* with data"):
        read_log(str(out))


def test_a_few_rows_written_out_of_order_are_sorted_a_clock_jump_is_refused(walk, tmp_path):
    out = tmp_path / "rec"
    write_sensor_logger(walk, str(out), "android")
    gyro = pd.read_csv(out / "Gyroscope.csv")
    whole = read_log(str(out))
    swapped = gyro.copy()
    for i in (100, 2000, 3000):                       # a sample written after the next one
        swapped.iloc[[i, i + 1]] = swapped.iloc[[i + 1, i]].to_numpy()
    swapped.to_csv(out / "Gyroscope.csv", index=False)
    log = read_log(str(out))
    assert any("3 row(s) written out of time order" in n for n in log.notes)
    np.testing.assert_array_equal(log.gyro_rad_s, whole.gyro_rad_s)
    jumped = gyro.copy()
    jumped.loc[2000:, "time"] -= 5_000_000_000        # the clock reset by 5 s
    jumped.to_csv(out / "Gyroscope.csv", index=False)
    with pytest.raises(RoninError, match=r"go backwards at data row 2001 \(1 place\(s\), by up to 4.99 s\)"):
        read_log(str(out))


def test_a_raw_gyros_bias_is_measured_where_the_phone_lies_still(walk, tmp_path):
    """3 s on a table before the walk: the raw gyro's bias is measured there and removed."""
    rng = np.random.default_rng(0)
    n = 300
    up = Rotation.from_quat(walk.quat_wxyz[0], scalar_first=True).inv().apply([0.0, 0.0, 9.80665])
    still = replace(walk, time_s=np.arange(n) * 0.01, gyro_rad_s=rng.normal(0, 0.003, (n, 3)),
                    acc_m_s2=up + rng.normal(0, 0.01, (n, 3)), quat_wxyz=np.tile(walk.quat_wxyz[0], (n, 1)))
    joined = replace(walk, time_s=np.concatenate([still.time_s, walk.time_s + 3.0]),
                     gyro_rad_s=np.vstack([still.gyro_rad_s, walk.gyro_rad_s]),
                     acc_m_s2=np.vstack([still.acc_m_s2, walk.acc_m_s2]),
                     quat_wxyz=np.vstack([still.quat_wxyz, walk.quat_wxyz]))
    out = tmp_path / "rec"
    _uncalibrated_only(joined, out, "android", unit_g=False)
    log = read_log(str(out))
    assert any("is raw: bias +0.5" in n and "3 s of stillness, removed" in n for n in log.notes), log.notes
    np.testing.assert_allclose(log.gyro_rad_s, joined.gyro_rad_s, atol=1e-3)   # the 0.01-0.02 rad/s bias gone
