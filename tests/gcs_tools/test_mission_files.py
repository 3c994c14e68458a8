"""Mission files: the format read from the content, polylines as missions, unreadable files
named, and missions written by either writer reading back exactly through read_mission."""
import json

import pytest

from gcs_tools.mission_files import read_mission, where_in_file
from gcs_tools.mission_model import M, Mission, MissionFileError
from gcs_tools.mission_plan import write_plan
from gcs_tools.mission_wpl import write_wpl
from tests.gcs_tools.mission_fixtures import DATA, error_of, fields, odd_mission, wpl, write


def test_format_comes_from_content_not_the_name(tmp_path):
    wrong = write(tmp_path, "mission.plan", (DATA / "inspection.waypoints").read_text())
    assert [fields(i) for i in read_mission(wrong).items] == \
        [fields(i) for i in read_mission(DATA / "inspection.waypoints").items]
    plan = write(tmp_path, "mission.txt", (DATA / "square.plan").read_text())
    assert len(read_mission(plan).items) == 7


@pytest.mark.parametrize("fixture", ["bike_path.geojson", "bike_path.csv"])
def test_polyline_becomes_takeoff_waypoints_and_rtl(fixture):
    m = read_mission(DATA / fixture, alt_m=10.0)
    assert [it.command for it in m.items] == [22, 16, 16, 16, 20]
    assert [it.x for it in m.items[1:4]] == [-157938000, -157936000, -157934000]
    assert all(it.frame == M.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT for it in m.items[:3])   # points without altitude
    assert m.items[0].z == 10.0 and (m.items[0].x, m.items[0].y) == (m.items[1].x, m.items[1].y)
    assert m.items[4].frame == M.MAV_FRAME_MISSION
    assert m.home is None


def test_polyline_point_altitude_is_amsl_and_wins_over_alt():
    m = read_mission(DATA / "bike_path.geojson", alt_m=10.0)
    assert [it.z for it in m.items[1:4]] == [10.0, 10.0, 12.5]
    assert [it.frame for it in m.items[1:4]] == [M.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT] * 2 + [M.MAV_FRAME_GLOBAL_INT]


def test_polyline_without_altitudes_needs_alt():
    assert error_of(DATA / "bike_path.csv") == \
        f"{DATA / 'bike_path.csv'}: point 0: altitude: not in the file: give one (--alt M)"


def test_polyline_errors_keep_the_polyline_line(tmp_path):
    path = write(tmp_path, "path.csv", "lat,lon\n-15.79,-47.88\n95.2,-47.88\n")
    assert error_of(path, alt_m=5) == f"{path}:3: lat: 95.2 is outside [-90, 90] degrees"


def test_a_missing_file_is_a_mission_file_error(tmp_path):
    assert error_of(tmp_path / "nope.waypoints").startswith(f"{tmp_path / 'nope.waypoints'}: cannot read")


def test_an_empty_mission_file_is_called_empty(tmp_path):
    path = tmp_path / "m.waypoints"
    path.write_text("")
    with pytest.raises(MissionFileError, match=r"m.waypoints: the file is empty"):
        read_mission(path)


@pytest.mark.parametrize("writer, name", [(write_wpl, "out.waypoints"), (write_plan, "out.plan")])
def test_written_files_read_back_exactly(tmp_path, writer, name):
    m = odd_mission()
    writer(tmp_path / name, m)
    back = read_mission(tmp_path / name)
    assert [fields(i) for i in back.items] == [fields(i) for i in m.items]
    assert back.home == m.home


@pytest.mark.parametrize("writer, name", [(write_wpl, "out.waypoints"), (write_plan, "out.plan")])
def test_no_home_round_trips_as_no_home(tmp_path, writer, name):
    m = Mission(odd_mission().items, None)
    writer(tmp_path / name, m)
    assert read_mission(tmp_path / name).home is None


def test_fixtures_round_trip_through_both_writers(tmp_path):
    for src in ("inspection.waypoints", "square.plan"):
        m = read_mission(DATA / src)
        write_plan(tmp_path / "a.plan", m)
        write_wpl(tmp_path / "b.waypoints", read_mission(tmp_path / "a.plan"))
        back = read_mission(tmp_path / "b.waypoints")
        assert [fields(i) for i in back.items] == [fields(i) for i in m.items], src


def test_mangled_files_give_a_mission_file_error_or_a_mission_that_round_trips(tmp_path):
    """Seeded mutations of every field: a user sees one error line, never a traceback; and
    whatever is accepted packs as MISSION_ITEM_INT and survives both writers exactly."""
    import random
    rng = random.Random(5)
    mav = M.MAVLink(None)
    wpl_lines = (DATA / "inspection.waypoints").read_text().splitlines()
    plan = json.loads((DATA / "square.plan").read_text())
    tokens = ["", "nan", "inf", "1e39", "abc", "3.5", "99999999999", "-1", "0", "256", "16", "177", "2", "6"]
    values = [None, "x", True, [], 1e39, float("inf"), -1, 3.5, 2**40, 0, 177, 16, 6, 2, 4e9]
    accepted = 0
    for trial in range(400):
        if trial % 2:
            lines = list(wpl_lines)
            k = rng.randrange(1, len(lines))
            cols = lines[k].split("\t")
            for _ in range(rng.randint(1, 3)):
                cols[rng.randrange(len(cols))] = rng.choice(tokens)
            lines[k] = "\t".join(cols)
            text = "\n".join(lines)
        else:
            doc = json.loads(json.dumps(plan))
            it = rng.choice(doc["mission"]["items"])
            key = rng.choice(["command", "frame", "autoContinue", "doJumpId", "params", "params"])
            if key == "params":
                it["params"][rng.randrange(7)] = rng.choice(values)
            else:
                it[key] = rng.choice(values)
            text = json.dumps(doc)
        path = write(tmp_path, "mangled", text)
        try:
            m = read_mission(path)
        except MissionFileError as exc:
            assert str(exc).startswith(str(path))
            continue
        accepted += 1
        for item in m.items:
            item.pack(mav)
        write_wpl(tmp_path / "a.waypoints", m)
        write_plan(tmp_path / "a.plan", m)
        for back in (read_mission(tmp_path / "a.waypoints"), read_mission(tmp_path / "a.plan")):
            assert [fields(i) for i in back.items] == [fields(i) for i in m.items]
    assert 0 < accepted < 400


def test_where_in_file_names_the_wpl_line_of_a_vehicle_item(tmp_path):
    path = write(tmp_path, "m.waypoints", wpl((1, 0, 3, 22, 0, 0, 0, 0, 0, 0, 5, 1),
                                             (2, 0, 3, 16, 0, 0, 0, 0, -15.7938, -47.8828, 5, 1)))
    assert where_in_file(path, 1) == "m.waypoints:4"        # header, home, item 0, then item 1
    assert where_in_file(path, 9) is None
