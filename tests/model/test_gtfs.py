"""GTFS trips as routes (model/gtfs): small feeds written here for each awkward case of a
real timetable (shape_dist_traveled in km or m, a shape that comes back along itself, two
stops at one minute, blank times between timepoints, times past 24:00, no dwell), and the
excerpt of a real feed in tests/data/gtfs_cairns."""

import zipfile

import numpy as np
import pytest
from conftest import DATA

from socp.model import InputError, load_route
from socp.model.gtfs import parse_time_s, trip_route
from socp.model.gtfs.shape import EARTH_RADIUS_M, project_in_order
from socp.model.route_file import route_toml

LAT0, LON0 = 48.0, 11.0
CAIRNS = DATA / "gtfs_cairns"
CAIRNS_TRIP = "CNS2014-CNS_MUL-Weekday-00-4173208"


def latlon(x, y):
    """A point x m east and y m north of (LAT0, LON0)."""
    return LAT0 + np.degrees(y / EARTH_RADIUS_M), LON0 + np.degrees(x / (EARTH_RADIUS_M * np.cos(np.radians(LAT0))))


def write_feed(folder, stops, times, shape=None, stop_dist=None, shape_dist=None, trip="T1", bom=False):
    """A feed of one trip: ``stops`` [(stop_id, x, y)], ``times`` [(stop_id, arrival, departure)]
    in stop order, ``shape`` [(x, y)], shape_dist_traveled of the stop times and of the shape."""
    folder.mkdir(parents=True, exist_ok=True)

    def table(name, head, rows):
        text = "\n".join([",".join(head)] + [",".join(str(v) for v in r) for r in rows]) + "\n"
        (folder / f"{name}.txt").write_text(("\ufeff" if bom else "") + text, encoding="utf-8")

    table("agency", ["agency_name", "agency_url", "agency_timezone"], [["Test transit", "http://example.org", "UTC"]])
    table("routes", ["route_id", "route_short_name", "route_long_name", "route_type"], [["R", "7", "Test line", 3]])
    table("trips", ["route_id", "service_id", "trip_id", "trip_headsign", "shape_id"],
          [["R", "S", trip, "Terminus", "SH" if shape else ""]])
    table("stops", ["stop_id", "stop_name", "stop_lat", "stop_lon"],
          [[sid, f"Stop {sid}", *(f"{v:.7f}" for v in latlon(x, y))] for sid, x, y in stops])
    head = ["trip_id", "arrival_time", "departure_time", "stop_id", "stop_sequence"]
    rows = [[trip, a, d, sid, 10 * (i + 1)] for i, (sid, a, d) in enumerate(times)]
    if stop_dist is not None:
        head.append("shape_dist_traveled")
        rows = [r + [v] for r, v in zip(rows, stop_dist)]
    table("stop_times", head, rows)
    if shape:
        head = ["shape_id", "shape_pt_lat", "shape_pt_lon", "shape_pt_sequence"]
        rows = [["SH", *(f"{v:.7f}" for v in latlon(x, y)), i + 1] for i, (x, y) in enumerate(shape)]
        if shape_dist is not None:
            head.append("shape_dist_traveled")
            rows = [r + [v] for r, v in zip(rows, shape_dist)]
        table("shapes", head, rows)
    return folder


# an L-shaped street: 300 m east, then 400 m north (700 m); stops 6 m off it
L_SHAPE = [(0.0, 0.0), (300.0, 0.0), (300.0, 400.0)]
L_STOPS = [("A", 0.0, -6.0), ("B", 150.0, -6.0), ("C", 306.0, 0.0), ("D", 306.0, 200.0), ("E", 306.0, 400.0)]
L_TRUE_M = [0.0, 150.0, 300.0, 500.0, 700.0]
L_TIMES = [("A", "08:00:00", "08:00:00"), ("B", "08:01:00", "08:01:00"), ("C", "08:02:00", "08:02:00"),
           ("D", "08:03:00", "08:03:00"), ("E", "08:04:00", "08:04:00")]


@pytest.mark.parametrize("unit, scale", [("m", 1.0), ("km", 1e-3), ("ft", 1 / 0.3048)])
def test_shape_dist_traveled_in_the_feeds_unit(tmp_path, unit, scale):
    feed = write_feed(tmp_path / unit, L_STOPS, L_TIMES, shape=L_SHAPE,
                      stop_dist=[v * scale for v in L_TRUE_M], shape_dist=[0.0, 300.0 * scale, 700.0 * scale])
    made = trip_route(feed, "T1")
    assert made.placement.method == "shape_dist_traveled"
    assert np.allclose(made.route.stop_positions_m, L_TRUE_M, atol=0.15)


def test_shape_dist_traveled_is_scaled_by_the_measured_length(tmp_path):
    # the feed measures its shape 2 % long: a stop at its 306 m lies at the corner, 300 m
    feed = write_feed(tmp_path, L_STOPS, L_TIMES, shape=L_SHAPE, stop_dist=[0, 153, 306, 510, 714],
                      shape_dist=[0, 306, 714])
    assert np.allclose(trip_route(feed, "T1").route.stop_positions_m, L_TRUE_M, atol=0.15)


def test_without_shape_dist_traveled_stops_are_projected(tmp_path):
    made = trip_route(write_feed(tmp_path, L_STOPS, L_TIMES, shape=L_SHAPE), "T1")
    assert made.placement.method == "projected"
    assert np.allclose(made.route.stop_positions_m, L_TRUE_M, atol=0.15)
    assert np.allclose(made.placement.offset_m, 6.0, atol=0.05)


def test_a_shape_that_comes_back_along_itself(tmp_path):
    """Out along a street and back along it (a terminus loop), the same stops served both
    ways: each stop's nearest point is on the way out, so stop by stop the return would run
    backwards; chosen as a whole, the return's stops lie on the return."""
    shape = [(0.0, 0.0), (500.0, 0.0), (1000.0, 0.0), (1000.0, 3.0), (500.0, 3.0), (0.0, 3.0)]
    stops = [("P", 100.0, -6.0), ("Q", 500.0, -6.0), ("R", 900.0, -6.0), ("T", 1006.0, 1.5)]
    times = [("P", "08:00:00", "08:00:00"), ("Q", "08:01:00", "08:01:00"), ("R", "08:02:00", "08:02:00"),
             ("T", "08:03:00", "08:04:00"), ("Q", "08:05:00", "08:05:00"), ("P", "08:06:00", "08:06:00")]
    made = trip_route(write_feed(tmp_path, stops, times, shape=shape), "T1")
    expected = np.array([100.0, 500.0, 900.0, 1001.5, 1503.0, 1903.0]) - 100.0
    assert np.allclose(made.route.stop_positions_m, expected, atol=0.2)
    assert made.placement.backwards_if_nearest == 2
    assert any("nearest point alone would not have lain ahead" in n for n in made.notes)


def test_projection_in_order_needs_room():
    lat, lon = latlon(np.array([0.0, 100.0]), np.array([0.0, 0.0]))
    slat, slon = latlon(np.array([50.0, 50.5, 52.0]), np.array([5.0, 5.0, 5.0]))
    placed = project_in_order(slat, slon, lat, lon)  # 0.5 m apart: moved ahead to 1 m apart
    assert np.allclose(placed.position_m, [50.0, 51.0, 52.0], atol=1e-6) and "1 stop(s) moved ahead" in placed.note
    slat, slon = latlon(np.full(3, 50.0), np.full(3, 5.0))  # one place thrice on one segment: no room
    with pytest.raises(InputError, match="its 3 stops cannot be placed in order along the shape \\(two at one place"):
        project_in_order(slat, slon, lat, lon)


def test_two_stops_at_one_minute_are_never_a_zero_budget(tmp_path):
    times = [("A", "08:00:00", "08:00:00"), ("B", "08:01:00", "08:01:00"), ("C", "08:01:00", "08:01:00"),
             ("D", "08:03:00", "08:03:00"), ("E", "08:04:00", "08:04:00")]
    made = trip_route(write_feed(tmp_path, L_STOPS, times, shape=L_SHAPE), "T1", dwell_s=10.0)
    r = made.route
    # the minute's rounding: until the end of the printed minute, counted from the start of the first
    assert np.allclose(r.arrive_by_s, [np.nan, 119.0, 119.0, 239.0, 299.0], equal_nan=True)
    assert np.all(np.isinf(r.budget_s))
    text = route_toml(r)
    assert "max_time_s" not in text and text.count("arrive_by_s") == 4
    # the dwell of B (10 s) counts against C's arrive-by: 109 s left to drive to C
    assert r.arrive_by_driving_s()[2] == pytest.approx(109.0)


def test_blank_times_between_timepoints(tmp_path):
    times = [("A", "08:00:00", "08:00:00"), ("B", "", ""), ("C", "", ""), ("D", "08:03:00", "08:03:00"),
             ("E", "08:04:00", "08:04:00")]
    made = trip_route(write_feed(tmp_path, L_STOPS, times, shape=L_SHAPE), "T1")
    assert np.allclose(made.route.arrive_by_s, [np.nan, np.nan, np.nan, 239.0, 299.0], equal_nan=True)
    assert np.allclose(made.route.dwell_s, [0, 15, 15, 15, 0])  # the default dwell at stops without a time too
    assert np.allclose(made.route.budget_bound_s(), [209.0, 209.0, 209.0, 254.0])  # 239 - 2 dwells; 299 - 3
    assert any("2 stop(s) without a time" in n for n in made.notes)


def test_times_past_midnight(tmp_path):
    assert parse_time_s("25:10:00", "t") == 90600.0 and parse_time_s(" ", "t") is None
    with pytest.raises(InputError, match=r"t: time '8:3:00' is not H:MM:SS"):
        parse_time_s("8:3:00", "t")
    times = [("A", "23:58:00", "23:58:00"), ("B", "23:59:00", "23:59:00"), ("C", "24:00:00", "24:00:00"),
             ("D", "24:01:00", "24:01:00"), ("E", "25:02:00", "25:02:00")]
    made = trip_route(write_feed(tmp_path, L_STOPS, times, shape=L_SHAPE), "T1")
    assert np.allclose(made.route.arrive_by_s, [np.nan, 119.0, 179.0, 239.0, 3899.0], equal_nan=True)
    assert "23:58:00" in made.notes[1]


def test_dwell_from_the_feed_else_the_default_taken_out_of_the_timetable(tmp_path):
    times = [("A", "08:00:00", "08:00:30"), ("B", "08:01:10", "08:01:40"), ("C", "08:02:05", "08:02:05"),
             ("D", "08:03:00", "08:03:00"), ("E", "08:04:00", "08:04:20")]
    made = trip_route(write_feed(tmp_path, L_STOPS, times, shape=L_SHAPE), "T1", dwell_s=12.0)
    r = made.route
    assert np.allclose(r.dwell_s, [0.0, 30.0, 12.0, 12.0, 0.0])  # first and last 0: the trip is the drive between
    # times to the second: no rounding allowed; time 0 is the first departure (08:00:30)
    assert made.schedule.allowance_s == 0.0
    assert np.allclose(r.arrive_by_s, [np.nan, 40.0, 95.0, 150.0, 210.0], equal_nan=True)
    assert np.allclose(r.arrive_by_driving_s()[1:], [40.0, 65.0, 108.0, 156.0])


def test_a_stop_where_nobody_boards_or_alights_has_no_dwell(tmp_path):
    feed = write_feed(tmp_path, L_STOPS, L_TIMES, shape=L_SHAPE)
    text = (feed / "stop_times.txt").read_text().splitlines()
    text[0] += ",pickup_type,drop_off_type"
    text[1:] = [line + (",1,1" if i == 2 else ",0,0") for i, line in enumerate(text[1:])]
    (feed / "stop_times.txt").write_text("\n".join(text) + "\n")
    made = trip_route(feed, "T1")
    assert np.allclose(made.route.dwell_s, [0, 15, 0, 15, 0])
    assert "nobody boards or alights" in made.stop_comments()[2]


def test_zip_folder_bom_and_errors(tmp_path):
    folder = write_feed(tmp_path / "f", L_STOPS, L_TIMES, shape=L_SHAPE, bom=True)
    with zipfile.ZipFile(tmp_path / "feed.zip", "w") as z:
        for p in folder.iterdir():
            z.write(p, f"gtfs/{p.name}")  # a zip of a folder
    a, b = trip_route(folder, "T1"), trip_route(tmp_path / "feed.zip", "T1")
    assert np.array_equal(a.route.stop_positions_m, b.route.stop_positions_m)
    with pytest.raises(InputError, match=r"trip_id 'T11' is not in trips.txt; did you mean 'T1'"):
        trip_route(folder, "T11")
    with pytest.raises(InputError, match="GTFS feed not found"):
        trip_route(tmp_path / "nowhere", "T1")
    bad = [("A", "08:00:00", "08:00:00"), ("B", "08:02:00", "08:02:00"), ("C", "08:01:00", "08:01:00"),
           ("D", "08:03:00", "08:03:00"), ("E", "08:04:00", "08:04:00")]
    with pytest.raises(InputError, match=r"stop_times.txt line 4: the time 08:01:00 is before 08:02:00"):
        trip_route(write_feed(tmp_path / "g", L_STOPS, bad, shape=L_SHAPE), "T1")
    with pytest.raises(InputError, match=r"\(a smaller dwell_s leaves more time to drive\)$") as caught:
        trip_route(folder, "T1", dwell_s=200.0)
    assert caught.value.option == "dwell_s"  # the command line names its flag, --dwell-s


def test_without_a_shape_straight_lines(tmp_path):
    made = trip_route(write_feed(tmp_path, L_STOPS, L_TIMES), "T1")
    assert made.placement.method == "straight lines"
    assert made.route.length_m == pytest.approx(150.0 + np.hypot(156.0, 6.0) + 400.0, abs=0.15)
    assert any("no shape" in n for n in made.notes)


def test_the_route_file_reads_back(tmp_path):
    made = trip_route(CAIRNS, CAIRNS_TRIP)
    path = tmp_path / "route.toml"
    path.write_text(route_toml(made.route, header=made.notes, stop_names=[s.name for s in made.trip.stops],
                               stop_comments=made.stop_comments()))
    back = load_route(path)
    r = made.route
    for name in ("stop_positions_m", "dwell_s", "budget_s", "arrive_by_s", "speed_limit_mps"):
        assert np.array_equal(getattr(back, name), getattr(r, name), equal_nan=True), name
    assert back.name == r.name


def test_the_real_excerpt(tmp_path):
    """Trip 4173208 of the Cairns feed (route 140, 23:15 -> 24:04): whole minutes, stops 4 and
    5 at 23:21, two stops without a time, past midnight, no shape_dist_traveled."""
    made = trip_route(CAIRNS, CAIRNS_TRIP)
    r = made.route
    assert r.stop_positions_m.size == 31 and made.placement.method == "projected"
    assert np.all(np.diff(r.stop_positions_m) > 100.0)  # bus stops, not points of one stop
    assert 23_000 < r.length_m < 24_000 and np.max(made.placement.offset_m) < 25.0
    assert r.arrive_by_s[3] == r.arrive_by_s[4] == 6 * 60 + 59  # 23:21 and 23:21
    assert np.isnan(r.arrive_by_s[28]) and np.isnan(r.arrive_by_s[29])
    assert r.arrive_by_s[-1] == 49 * 60 + 59  # 24:04, from 23:15
    assert r.dwell_s[14] == 0.0  # nobody boards or alights at stop_sequence 15
