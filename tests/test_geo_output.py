"""Trajectories on a map: GeoJSON and GPX anchored by --origin or by the recording's GPS."""

from __future__ import annotations

import json
import os
import xml.etree.ElementTree as ET

import numpy as np
import pytest
from click.testing import CliRunner

from ronin_cli.cli import cli
from ronin_cli.errors import RoninError
from ronin_cli.io.geo import anchor_by_origin, east_north_to_latlon, geo_track, parse_origin
from ronin_cli.io.gps import latlon_to_east_north_m

EXAMPLES = os.path.join(os.path.dirname(os.path.dirname(os.path.abspath(__file__))), "examples")


def test_east_north_and_latlon_are_inverse():
    en = np.array([[0.0, 0.0], [100.0, 0.0], [0.0, 250.0], [-1234.5, 987.6]])
    latlon = east_north_to_latlon(en, 51.5, -0.12)
    back = latlon_to_east_north_m(latlon[:, 0], latlon[:, 1], 51.5, -0.12)
    np.testing.assert_allclose(back, en, atol=0.01)


@pytest.mark.parametrize("heading, east_north", [(90.0, (100.0, 0.0)), (0.0, (0.0, 100.0)), (225.0, (-70.71, -70.71))])
def test_origin_and_heading_place_a_known_track(heading, east_north):
    t = np.linspace(0.0, 100.0, 1001)
    xy = np.column_stack([0.3 * t, 0.95 * t]) / np.hypot(0.3, 0.95) + [5.0, -2.0]   # 100 m in a made-up frame
    times, latlon = geo_track(t, xy, anchor_by_origin(xy, 51.5, -0.12, heading))
    assert latlon[0] == pytest.approx([51.5, -0.12], abs=1e-9)
    end = latlon_to_east_north_m(np.array([latlon[-1, 0]]), np.array([latlon[-1, 1]]), 51.5, -0.12)[0]
    np.testing.assert_allclose(end, east_north, atol=0.02)
    assert times.shape[0] == 101                                     # a position a second


def test_bad_origins_are_one_line():
    for text in ("51.5", "a,b", "95,0", "51.5,-0.12,90,1"):
        with pytest.raises(RoninError, match="--origin"):
            parse_origin(text)


def test_predict_writes_geojson_fitted_to_the_recordings_gps(tmp_path):
    zip_path = os.path.join(EXAMPLES, "sensor_logger_android.zip")
    out = tmp_path / "walk.geojson"
    result = CliRunner().invoke(cli, ["predict", zip_path, "-o", str(out), "--no-heading", "--method", "pdr"])
    assert result.exit_code == 0, result.output
    assert "GPS fixes (rigid 2-D)" in result.output
    feature = json.loads(out.read_text())["features"][0]
    coords = np.asarray(feature["geometry"]["coordinates"])            # [lon, lat]
    assert feature["properties"]["start_time"].startswith("20")
    from ronin_cli.io import read_ground_truth

    _t0, gps = read_ground_truth(zip_path)
    lat0, lon0 = gps.origin_latlon
    track = latlon_to_east_north_m(coords[:, 1], coords[:, 0], lat0, lon0)
    # the walk lies over the fixes it was fitted to: every fix within a few metres of the track
    gaps = [np.min(np.linalg.norm(track - p, axis=1)) for p in gps.pos_m[:, :2]]
    assert np.median(gaps) < 5.0


def test_predict_writes_gpx_at_an_origin_and_refuses_without_an_anchor(tmp_path):
    walk = os.path.join(EXAMPLES, "synthetic_walk.csv")
    out = tmp_path / "walk.gpx"
    refused = CliRunner().invoke(cli, ["predict", walk, "-o", str(out), "--method", "pdr"])
    assert refused.exit_code == 1 and "needs a position on the Earth" in refused.output and not out.exists()
    result = CliRunner().invoke(cli, ["predict", walk, "-o", str(out), "--method", "pdr", "--origin", "48.85,2.35,45"])
    assert result.exit_code == 0, result.output
    ns = {"g": "http://www.topografix.com/GPX/1/1"}
    points = ET.parse(out).getroot().findall(".//g:trkpt", ns)
    assert len(points) > 100
    assert float(points[0].get("lat")) == pytest.approx(48.85) and float(points[0].get("lon")) == pytest.approx(2.35)
    wrong = CliRunner().invoke(cli, ["predict", walk, "-o", str(tmp_path / "t.csv"), "--origin", "1,2"])
    assert wrong.exit_code != 0 and "map output" in wrong.output


def test_a_walk_fused_with_its_gps_goes_on_the_map_with_its_sigmas(tmp_path):
    zip_path = os.path.join(EXAMPLES, "sensor_logger_android.zip")
    out, csv = tmp_path / "walk.geojson", tmp_path / "walk.csv"
    runner = CliRunner()
    result = runner.invoke(cli, ["predict", zip_path, "-o", str(out), "--no-heading", "--fuse", "gps"])
    assert result.exit_code == 0, result.output
    assert "fused with the recording's GPS" in result.output and "fused with" in result.output
    features = json.loads(out.read_text())["features"]
    line, ellipses = features[0], features[1:]
    assert line["geometry"]["type"] == "LineString" and ellipses
    assert all(e["geometry"]["type"] == "Polygon" for e in ellipses)
    assert all(e["properties"]["sigma_east_m"] > 0 and e["properties"]["sigma_north_m"] > 0 for e in ellipses[1:])
    from ronin_cli.io import read_ground_truth

    _t0, gps = read_ground_truth(zip_path)
    lat0, lon0 = gps.origin_latlon
    last = ellipses[-1]
    ring = latlon_to_east_north_m(np.asarray(last["geometry"]["coordinates"][0])[:, 1],
                                  np.asarray(last["geometry"]["coordinates"][0])[:, 0], lat0, lon0)
    half = 0.5 * (ring.max(axis=0) - ring.min(axis=0))        # the ellipse's semi-axes: 2 sigma east, north
    want = 2 * np.array([last["properties"]["sigma_east_m"], last["properties"]["sigma_north_m"]])
    np.testing.assert_allclose(half, want, rtol=0.02, atol=0.002)
    assert ring[0].tolist() == ring[-1].tolist()
    coords = np.asarray(line["geometry"]["coordinates"])
    track = latlon_to_east_north_m(coords[:, 1], coords[:, 0], lat0, lon0)
    gaps = [np.min(np.linalg.norm(track - p, axis=1)) for p in gps.pos_m[:, :2]]
    assert np.median(gaps) < 5.0                                      # on the fixes it was fused with
    refused = runner.invoke(cli, ["predict", zip_path, "-o", str(tmp_path / "x.geojson"), "--fuse", "gps",
                                  "--origin", "51.5,-0.1"])
    assert refused.exit_code != 0 and "--fuse gps alone" in refused.output
    plain = runner.invoke(cli, ["predict", zip_path, "-o", str(csv), "--no-heading", "--fuse", "gps", "-q"])
    assert plain.exit_code == 0


def test_a_model_walk_on_the_map_has_its_ellipses_turned_with_the_track(tmp_path):
    walk = os.path.join(EXAMPLES, "synthetic_walk.csv")
    out = tmp_path / "walk.geojson"
    result = CliRunner().invoke(cli, ["predict", walk, "-o", str(out), "--no-heading", "--origin", "48.85,2.35,30"])
    assert result.exit_code == 0, result.output
    ellipses = json.loads(out.read_text())["features"][1:]
    assert ellipses and all("corr_east_north" in e["properties"] for e in ellipses)
    assert max(abs(e["properties"]["corr_east_north"]) for e in ellipses) > 0.2   # tilted, not along east / north
    for e in ellipses[1:]:
        ring = latlon_to_east_north_m(np.asarray(e["geometry"]["coordinates"][0])[:, 1],
                                      np.asarray(e["geometry"]["coordinates"][0])[:, 0], 48.85, 2.35)
        half = 0.5 * (ring.max(axis=0) - ring.min(axis=0))    # a tilted 2-sigma ellipse still spans 2 sigma per axis
        want = 2 * np.array([e["properties"]["sigma_east_m"], e["properties"]["sigma_north_m"]])
        np.testing.assert_allclose(half, want, rtol=0.03, atol=0.01)
