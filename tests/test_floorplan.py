"""Floor plans: GeoJSON read into the plan's metres, rasterised, and a walk kept out of the walls by
the particle filter (synthetic plans and walks with known truth)."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from ronin_cli.core.map_filter import MapFilterConfig, Start, inside_walls_fraction, map_filter
from ronin_cli.errors import DataError
from ronin_cli.floorplan_protocol import dead_reckoned, floorplan_row, start_from_waypoints
from ronin_cli.io.floorplan import EARTH_RADIUS_M, FREE, OUTSIDE, ROOM, WALL, rasterise, read_floorplan


def _square(x0, y0, x1, y1):
    return [[x0, y0], [x1, y0], [x1, y1], [x0, y1], [x0, y0]]


def _write(path, features, **top):
    doc = {"type": "FeatureCollection", "features": [{"type": "Feature", "properties": {}, "geometry": g}
                                                     for g in features], **top}
    path.write_text(json.dumps(doc))
    return str(path)


def _l_corridor_plan(tmp_path):
    """A 60 x 60 m floor whose only free space is an L: a corridor 4 m wide along y = 0..4 from x = 0
    to 60, then up x = 56..60 to y = 60; everything else is two rooms."""
    outline = {"type": "MultiPolygon", "coordinates": [[_square(0, 0, 60, 60)]]}
    rooms = [{"type": "Polygon", "coordinates": [_square(0, 4, 56, 60)]}]
    return _write(tmp_path / "plan.json", [outline, *rooms], units="m")


def test_degrees_become_metres_from_the_outlines_south_west_corner(tmp_path):
    lon0, lat0 = 120.0, 30.0
    d_lon, d_lat = 0.001, 0.0005
    outline = {"type": "MultiPolygon", "coordinates": [[_square(lon0, lat0, lon0 + d_lon, lat0 + d_lat)]]}
    room = {"type": "Polygon", "coordinates": [_square(lon0 + d_lon / 2, lat0, lon0 + d_lon, lat0 + d_lat / 2)]}
    plan = read_floorplan(_write(tmp_path / "p.json", [room, outline]))
    width = math.radians(d_lon) * EARTH_RADIUS_M * math.cos(math.radians(lat0 + d_lat / 2))
    height = math.radians(d_lat) * EARTH_RADIUS_M
    ring = plan.outline[0][0]
    assert ring.min(axis=0) == pytest.approx([0.0, 0.0], abs=1e-9)
    assert ring.max(axis=0) == pytest.approx([width, height], rel=1e-9)   # the competition's map_info
    assert len(plan.rooms) == 1 and plan.origin_lonlat == (lon0, lat0)
    grid = rasterise(plan, cell_m=0.5)
    probe = np.array([[width * 0.25, height * 0.75], [width * 0.75, height * 0.25], [-3.0, 1.0], [1e4, 1e4]])
    assert grid.lookup(probe).tolist() == [FREE, ROOM, OUTSIDE, OUTSIDE]


def test_holes_lines_and_units(tmp_path):
    outline = {"type": "Polygon", "coordinates": [_square(0, 0, 20, 20)]}
    atrium = {"type": "Polygon", "coordinates": [_square(2, 2, 10, 10), _square(4, 4, 8, 8)]}   # a ring
    wall = {"type": "LineString", "coordinates": [[15, 0], [15, 20]]}
    grid = rasterise(read_floorplan(_write(tmp_path / "p.json", [outline, atrium, wall], units="m")), cell_m=0.25)
    probe = np.array([[3.0, 3.0], [6.0, 6.0], [12.0, 12.0], [15.05, 7.0], [25.0, 5.0]])
    assert grid.lookup(probe).tolist() == [ROOM, FREE, FREE, WALL, OUTSIDE]
    # small metre coordinates read as degrees without "units", and then refused as far too large
    assert read_floorplan(_write(tmp_path / "q.json", [outline], units="deg")).origin_lonlat == (0.0, 0.0)


@pytest.mark.parametrize("text, match", [
    ("{not json", "not JSON"),
    ('{"type": "FeatureCollection", "features": []}', "no polygons or lines"),
    ('{"type": "FeatureCollection", "units": "ft", "features": [{"type": "Feature", "geometry": '
     '{"type": "Polygon", "coordinates": [[[0,0],[1,0],[1,1],[0,0]]]}}]}', "units"),
    ('{"type": "FeatureCollection", "features": [{"type": "Feature", "geometry": '
     '{"type": "Polygon", "coordinates": [[[0,0],["a",0],[1,1],[0,0]]]}}]}', "malformed|not numbers"),
    ("[1, 2]", "not a GeoJSON object"),
])
def test_a_bad_plan_is_refused_with_a_reason(tmp_path, text, match):
    path = tmp_path / "bad.json"
    path.write_text(text)
    with pytest.raises(DataError, match=match):
        read_floorplan(str(path))


def _l_walk(rate_hz=10.0, speed=1.2):
    """The truth along the L corridor's middle (y = 2 eastwards, then x = 58 northwards) and its time."""
    leg1 = np.linspace(0, 1, int(56 / speed * rate_hz), endpoint=False)[:, None] * [56.0, 0.0] + [2.0, 2.0]
    leg2 = np.linspace(0, 1, int(50 / speed * rate_hz))[:, None] * [0.0, 50.0] + [58.0, 2.0]
    truth = np.concatenate([leg1, leg2])
    return np.arange(truth.shape[0]) / rate_hz, truth


def test_the_filter_keeps_a_drifting_walk_in_the_corridor_and_cuts_its_error(tmp_path):
    grid = rasterise(read_floorplan(_l_corridor_plan(tmp_path)), cell_m=0.2)
    t, truth = _l_walk()
    # dead reckoning in its own world: turned 70 deg, 7 % short, drifting 8 deg a minute
    drift = math.radians(70.0) + math.radians(8.0 / 60.0) * t
    d = np.diff(truth, axis=0, prepend=truth[:1]) * 0.93
    own = np.cumsum(np.stack([np.cos(drift) * d[:, 0] - np.sin(drift) * d[:, 1],
                              np.sin(drift) * d[:, 0] + np.cos(drift) * d[:, 1]], axis=1), axis=0)
    v = np.gradient(own, t, axis=0)
    start = start_from_waypoints(t[::50], truth[::50], 3.0)
    assert start.bearing_deg == pytest.approx(90.0, abs=1.0)   # east
    plain = dead_reckoned(t, own, start, 3.0)
    result = map_filter(t, own, v, grid, start, None, MapFilterConfig(particles=500, seed=3))
    plain_err = np.hypot(*(plain - truth).T).mean()
    fused_err = np.hypot(*(result.xy_m - truth).T).mean()
    assert plain_err > 3.0
    assert fused_err < 0.5 * plain_err
    assert inside_walls_fraction(result.xy_m, grid) < 0.05 < inside_walls_fraction(plain, grid)
    assert result.sigma_xy_m.shape == truth.shape and np.all(result.sigma_xy_m >= 0)
    # the protocol scores the same walk at its "waypoints", every 5 s
    wp = slice(None, None, 50)
    row = floorplan_row(t, own, v, None, t[wp], truth[wp], grid, MapFilterConfig(particles=500, seed=3))
    assert row is not None and row["floorplan_mean_m"] < 0.5 * row["unconstrained_mean_m"]
    assert row["floorplan_inside_walls"] < row["unconstrained_inside_walls"]


def test_an_unknown_bearing_is_found_from_the_plan(tmp_path):
    grid = rasterise(read_floorplan(_l_corridor_plan(tmp_path)), cell_m=0.2)
    t, truth = _l_walk()
    own = truth @ np.array([[0.0, 1.0], [-1.0, 0.0]])   # turned 90 deg, otherwise exact
    v = np.gradient(own, t, axis=0)
    result = map_filter(t, own, v, grid, Start(xy_m=(2.0, 2.0)), None, MapFilterConfig(particles=2000, seed=1))
    assert np.hypot(*(result.xy_m - truth).T)[-100:].mean() < 2.0   # the L's corner told it which way


def test_a_trajectory_shorter_than_two_frames_is_refused(tmp_path):
    from ronin_cli.errors import RoninError

    grid = rasterise(read_floorplan(_l_corridor_plan(tmp_path)))
    with pytest.raises(RoninError):
        map_filter(np.zeros(1), np.zeros((1, 2)), np.zeros((1, 2)), grid, Start(xy_m=(2.0, 2.0)))


def test_predict_on_a_floor_plan(tmp_path, sim_files):
    from click.testing import CliRunner

    from ronin_cli.cli import cli

    # a floor large enough for the 40 s walk from its middle, with a room far away
    outline = {"type": "Polygon", "coordinates": [_square(-100, -100, 100, 100)]}
    room = {"type": "Polygon", "coordinates": [_square(90, 90, 95, 95)]}
    plan = _write(tmp_path / "plan.json", [outline, room], units="m")
    out, plot = tmp_path / "t.csv", tmp_path / "t.png"
    runner = CliRunner()
    ok = runner.invoke(cli, ["predict", sim_files["csv"], "-o", str(out), "--no-heading", "--floorplan", plan,
                             "--start", "3,4", "--bearing", "45", "--plot", str(plot)])
    assert ok.exit_code == 0, ok.output
    assert "kept on the floor plan" in ok.output and "% of frames in rooms" in ok.output
    rows = np.loadtxt(out, delimiter=",", skiprows=1)
    header = out.read_text().splitlines()[0].split(",")
    assert header[:3] == ["time_s", "x_m", "y_m"] and header[-2:] == ["sigma_x_m", "sigma_y_m"]
    assert np.hypot(rows[0, 1] - 3.0, rows[0, 2] - 4.0) < 1.5
    first = rows[np.argmax(np.hypot(rows[:, 1] - rows[0, 1], rows[:, 2] - rows[0, 2]) >= 3.0)]
    bearing = math.degrees(math.atan2(first[1] - rows[0, 1], first[2] - rows[0, 2]))
    assert abs((bearing - 45.0 + 180.0) % 360.0 - 180.0) < 30.0
    assert plot.stat().st_size > 0
    for args, hint in ((["--bearing", "10"], "--bearing"), (["--floorplan", plan, "--chunked", "--start", "3,4"],
                                                          "--floorplan"),
                       (["--floorplan", str(tmp_path / "none.json"), "--start", "3,4"], "no such file"),
                       (["--floorplan", plan], "--start"),
                       (["--floorplan", plan, "--start", "500,4"], "outside the floor")):
        bad = runner.invoke(cli, ["predict", sim_files["csv"], "-o", str(tmp_path / "b.csv"), *args])
        assert bad.exit_code != 0 and hint in bad.output, bad.output


def test_a_wall_line_is_passed_through_its_door(tmp_path):
    outline = {"type": "Polygon", "coordinates": [_square(0, 0, 40, 10)]}
    walls = [{"type": "LineString", "coordinates": [[20, 0], [20, 4]]},
             {"type": "LineString", "coordinates": [[20, 6], [20, 10]]}]
    grid = rasterise(read_floorplan(_write(tmp_path / "door.json", [outline, *walls], units="m")), cell_m=0.2)
    t = np.arange(0.0, 30.0, 0.1)
    # the walker goes east through the door at y = 5; dead reckoning turns north, 1 deg/s
    drift = np.radians(1.0) * t
    v = 1.2 * np.stack([np.cos(drift), np.sin(drift)], 1)
    own = np.concatenate([[[0.0, 0.0]], np.cumsum(0.5 * (v[1:] + v[:-1]) * 0.1, axis=0)])
    result = map_filter(t, own, v, grid, Start(xy_m=(2.0, 5.0), bearing_deg=90.0, bearing_sigma_deg=10.0),
                        None, MapFilterConfig(particles=1000, seed=2, start_travel_m=0.5))
    at_wall = result.xy_m[np.argmin(np.abs(result.xy_m[:, 0] - 20.0))]
    assert 4.0 < at_wall[1] < 6.0
    plain = dead_reckoned(t, own, Start(xy_m=(2.0, 5.0), bearing_deg=90.0), 0.5)
    assert grid.lookup(plain).tolist().count(WALL) > 0 and grid.lookup(result.xy_m).tolist().count(WALL) == 0


def test_evaluate_reports_where_the_aligned_walk_falls_on_a_plan(tmp_path, sim_files):
    from click.testing import CliRunner

    from ronin_cli.cli import cli
    from ronin_cli.io import read_log
    from ronin_cli.io.indoor_location import write_indoor_location

    walk = read_log(sim_files["hdf5_dir"])
    trace = tmp_path / "site1_F1_5dda14979191710006b5720e.txt"
    write_indoor_location(walk, str(trace), waypoints_s=np.arange(2.0, walk.time_s[-1] - 2.0, 5.0))
    gt_xy = read_log(str(trace)).ground_truth.pos_m[:, :2]
    lo, hi = gt_xy.min(axis=0), gt_xy.max(axis=0)
    # the floor holds the walk with 30 m to spare; a room covers the half of it east of the truth's middle
    mid = 0.5 * (lo[0] + hi[0])
    outline = {"type": "Polygon", "coordinates": [_square(lo[0] - 30, lo[1] - 30, hi[0] + 30, hi[1] + 30)]}
    room = {"type": "Polygon", "coordinates": [_square(mid, lo[1] - 20, hi[0] + 20, hi[1] + 20)]}
    plan = _write(tmp_path / "plan.json", [outline, room], units="m")
    out = tmp_path / "e.json"
    ran = CliRunner().invoke(cli, ["evaluate", "--gt", str(trace), "--method", "pdr", "--floorplan", plan,
                                   "--json", str(out)])
    assert ran.exit_code == 0, ran.output
    assert "floor plan: sequence" in ran.output and "blocked %" in ran.output
    row = json.loads(out.read_text())["sequences"][0]
    # the truth's scored points (those inside the IMU's span) that lie in the room east of mid
    assert abs(row["floorplan_gt_room"] - float(np.mean(gt_xy[:, 0] >= mid))) < 0.2
    assert row["floorplan_gt_outside"] == 0.0 and row["floorplan_pred_outside"] == 0.0
    assert 0.0 < row["floorplan_pred_room"] < 1.0 and row["floorplan_pred_blocked"] == row["floorplan_pred_room"]


def test_a_sparse_result_keeps_the_whole_aligned_track():
    from ronin_cli.evaluate import evaluate_trajectory
    from ronin_cli.imulog import GroundTruth

    t = np.arange(0.0, 60.0, 0.01)
    xy = np.stack([1.1 * t, 3.0 * np.sin(t / 9.0)], axis=1)
    marks = np.arange(1.0, 59.0, 5.5)
    truth = np.stack([np.interp(marks, t, xy[:, c]) for c in range(2)], axis=1) @ np.array([[0, -1], [1, 0]]).T + 7.0
    gt = GroundTruth(time_s=marks, pos_m=np.column_stack([truth, np.zeros(marks.shape[0])]))
    result = evaluate_trajectory("w", t, xy, 0.0, gt, "full", "model")
    track = result.aligned_track_m
    assert track.shape[0] > 50 * result.pred_xy_m.shape[0]
    scored = t[(t >= marks[0]) & (t <= marks[-1])]
    at_marks = np.stack([np.interp(marks, scored, track[:, c]) for c in range(2)], axis=1)
    np.testing.assert_allclose(at_marks, result.pred_xy_m, atol=1e-6)
    np.testing.assert_allclose(result.pred_xy_m, truth, atol=1e-6)
