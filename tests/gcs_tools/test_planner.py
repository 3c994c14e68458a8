"""The inspection planner: camera geometry and speed limits against hand-computed numbers
(seed 000 sec. 5.1.2), the mission it writes, and the ``quadsitl plan`` command."""
import json
import math

import pytest
from pymavlink import mavutil

from gcs_tools import mission_model, planner
from gcs_tools.planner import (GOPRO_HERO8_LINEAR, Camera, PlanError, build_mission, camera_geometry,
                               distance_bearing, plan_inspection, shipped_path, speed_limit)
from gcs_tools.polyline import PathPoint, read_polyline
from quadsitl_common.geodesy import EARTH_RADIUS_M

M = mavutil.mavlink
# A camera with round numbers: HFOV 90 deg (tan 45 = 1), 4:3, the HERO8 shutter 1/2000 s.
SQUARE = Camera("test 90 deg", hfov_deg=90.0, width_px=4000, height_px=3000, shutter_s=1 / 2000, min_interval_s=0.5)
DEFAULT_HOME = (-15.7939, -47.8828)       # gcs_tools.sitl / the plant's default home, Brasilia


def north_path(lengths_m, start=(-15.7939, -47.8828)):
    """A path going north in legs of the given lengths (1 deg of latitude = pi R / 180 m)."""
    lat, lon = start
    points = [PathPoint(lat, lon, None)]
    for d in lengths_m:
        lat += math.degrees(d / EARTH_RADIUS_M)
        points.append(PathPoint(lat, lon, None))
    return points


# --------------------------------------------------------------------------- geometry

def test_footprint_gsd_and_trigger_distance_by_hand():
    g = camera_geometry(SQUARE, height_m=10.0, overlap=0.7)
    assert g.across_m == pytest.approx(20.0)           # 2 h tan(45 deg)
    assert g.along_m == pytest.approx(15.0)            # 4:3 -> 3/4 of the width
    assert g.gsd_m == pytest.approx(20.0 / 4000)       # 5 mm per pixel
    assert g.trigger_distance_m == pytest.approx(4.5)  # 15 m * (1 - 0.7)


def test_hero8_default_numbers():
    assert GOPRO_HERO8_LINEAR.shutter_s == 1 / 2000                 # seed 000 Tabela 5.2
    assert GOPRO_HERO8_LINEAR.vfov_deg == pytest.approx(70.6, abs=0.05)
    g = camera_geometry(GOPRO_HERO8_LINEAR, 10.0, 0.7)
    assert g.across_m == pytest.approx(18.880, abs=1e-3)            # 20 tan(43.35 deg) = 20 * 0.9440
    assert g.along_m == pytest.approx(14.160, abs=1e-3)             # 3/4 of it (4:3, rectilinear)
    assert g.trigger_distance_m == pytest.approx(4.248, abs=1e-3)   # 30 % of it
    assert g.gsd_m == pytest.approx(4.72e-3, abs=1e-5)


@pytest.mark.parametrize("height, overlap, message", [
    (0.0, 0.7, "height 0 m is outside"), (-5.0, 0.7, "height -5 m"), (500.0, 0.7, "outside (0, 120]"),
    (math.nan, 0.7, "height nan"), (10.0, 1.0, "forward overlap 1 is outside [0, 1)"), (10.0, -0.1, "overlap -0.1")])
def test_impossible_height_or_overlap_is_refused(height, overlap, message):
    with pytest.raises(PlanError, match=message.replace("(", r"\(").replace(")", r"\)").replace("[", r"\[")):
        camera_geometry(SQUARE, height, overlap)


# --------------------------------------------------------------------------- speed

def test_motion_blur_limit_is_seed_eq_5_25():
    # v_max = 2 mm / (1/2000 s) = 4 m/s (seed 000 eq. 5.24-5.25)
    limit = speed_limit(SQUARE, camera_geometry(SQUARE, 10.0, 0.7))
    assert limit.speed_m_s == pytest.approx(4.0)
    assert "motion blur" in limit.reason


def test_a_slower_shutter_lowers_the_speed():
    slow = Camera("1/1000", 90.0, 4000, 3000, shutter_s=1 / 1000, min_interval_s=0.5)
    limit = speed_limit(slow, camera_geometry(slow, 10.0, 0.7))
    assert limit.speed_m_s == pytest.approx(2.0)                    # 2 mm / 1 ms
    assert "1/1000 s" in limit.reason


def test_a_faster_shutter_is_capped_by_the_4_m_s_spec():
    fast = Camera("1/8000", 90.0, 4000, 3000, shutter_s=1 / 8000, min_interval_s=0.1)
    limit = speed_limit(fast, camera_geometry(fast, 10.0, 0.7))
    assert limit.speed_m_s == pytest.approx(4.0)                    # blur would allow 16 m/s
    assert "spec" in limit.reason


def test_low_flight_is_limited_by_the_photo_interval():
    # at 2 m: along = 3 m, trigger 0.9 m, one photo per 0.5 s -> 1.8 m/s
    limit = speed_limit(SQUARE, camera_geometry(SQUARE, 2.0, 0.7))
    assert limit.speed_m_s == pytest.approx(1.8)
    assert "one photo per 0.5 s" in limit.reason


def test_a_speed_above_the_limit_is_refused_with_the_reason():
    with pytest.raises(PlanError, match=r"speed 5 m/s is above the limit 4.00 m/s: motion blur"):
        plan_inspection(north_path([100]), 10.0, 0.7, speed_m_s=5.0, camera=SQUARE)
    with pytest.raises(PlanError, match="one photo per 0.5 s"):
        plan_inspection(north_path([100]), 2.0, 0.7, speed_m_s=3.0, camera=SQUARE)


def test_default_speed_is_the_limit_and_a_lower_one_is_kept():
    assert plan_inspection(north_path([100]), 10.0, 0.7, camera=SQUARE).speed_m_s == pytest.approx(4.0)
    assert plan_inspection(north_path([100]), 10.0, 0.7, speed_m_s=2.5, camera=SQUARE).speed_m_s == 2.5


# --------------------------------------------------------------------------- path, photos, time

def test_distance_and_bearing():
    d, b = distance_bearing((0.0, 0.0), (1.0, 0.0))
    assert d == pytest.approx(math.pi * EARTH_RADIUS_M / 180) and b == pytest.approx(0.0)
    d, b = distance_bearing((0.0, 0.0), (0.0, -0.001))
    assert d == pytest.approx(111.319, abs=1e-3) and b == pytest.approx(270.0)   # WGS-84 equatorial radius


def test_length_photos_and_time_by_hand():
    plan = plan_inspection(north_path([100.0, 50.0]), 10.0, 0.7, camera=SQUARE)
    assert plan.path_length_m == pytest.approx(150.0)
    assert plan.photo_count == 34                                   # floor(150 / 4.5) + 1
    # stop-and-go legs at 4 m/s, 2 m/s^2: 100/4 + 4/2 = 27 s, 50/4 + 2 = 14.5 s
    assert plan.time_path_s == pytest.approx(41.5)
    # take-off 10 m at 2 m/s, 2 m/s^2: 10/2 + 1 = 6 s
    assert plan.time_takeoff_s == pytest.approx(6.0)
    # RTL: climb 10 -> 30 m (20/2 + 1 = 11 s), back 150 m (150/4 + 2 = 39.5 s),
    # descend 27 m at 1 m/s and the last 3 m at 0.5 m/s (33 s)
    assert plan.time_return_s == pytest.approx(11 + 39.5 + 33)


def test_a_sharp_turn_on_a_short_leg_waits_for_the_yaw():
    east = [PathPoint(-15.7939, -47.8828, None), PathPoint(-15.7939, -47.88279, None)]   # ~1.07 m east
    plan = plan_inspection(east + [PathPoint(-15.7939, -47.8828, None)], 10.0, 0.7, camera=SQUARE)
    # the second leg turns 180 deg: 180 / 60 deg/s (MC_YAWRATE_MAX, under the seed's 75) = 3 s
    assert plan.time_path_s == pytest.approx(2 * math.sqrt(plan.legs[0][0] / 2) + 3.0, rel=1e-6)


def test_warns_when_a_2_mm_crack_is_under_one_pixel():
    assert any("2 mm crack" in w for w in plan_inspection(north_path([50]), 10.0, 0.7, camera=SQUARE).warnings)
    assert not any("crack" in w for w in plan_inspection(north_path([50]), 3.0, 0.7, camera=SQUARE).warnings)


# --------------------------------------------------------------------------- the mission

def test_mission_structure():
    points = north_path([100.0, 50.0])
    plan = plan_inspection(points, 10.0, 0.7, camera=SQUARE)
    mission = build_mission(plan)
    commands = [it.command for it in mission.items]
    assert commands == [M.MAV_CMD_NAV_TAKEOFF, M.MAV_CMD_DO_CHANGE_SPEED, M.MAV_CMD_DO_SET_CAM_TRIGG_DIST,
                        M.MAV_CMD_NAV_WAYPOINT, M.MAV_CMD_NAV_WAYPOINT, M.MAV_CMD_NAV_WAYPOINT,
                        M.MAV_CMD_DO_SET_CAM_TRIGG_DIST, M.MAV_CMD_NAV_RETURN_TO_LAUNCH]
    assert [it.seq for it in mission.items] == list(range(8))
    takeoff, speed, trig_on, *wps, trig_off, rtl = mission.items
    assert takeoff.z == 10.0 and takeoff.frame == M.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT
    assert (speed.param1, speed.param2) == (1.0, 4.0)                  # ground speed, 4 m/s
    assert trig_on.param1 == pytest.approx(4.5) and trig_off.param1 == 0.0
    for it, p in zip(wps, points):
        assert (it.x, it.y) == (round(p.lat_deg * 1e7), round(p.lon_deg * 1e7))
        assert it.z == 10.0 and it.param4 == pytest.approx(0.0, abs=0.01)   # heading north
    assert mission.home[:2] == pytest.approx((points[0].lat_deg, points[0].lon_deg))
    mission_model.validate_mission(mission)


def test_waypoints_follow_the_paths_altitudes_and_yaw_along_each_leg():
    lat, lon = DEFAULT_HOME
    points = [PathPoint(lat, lon, 1172.0), PathPoint(lat, lon - 0.001, 1173.0), PathPoint(lat - 0.001, lon - 0.001, 1175.5)]
    plan = plan_inspection(points, 10.0, 0.7, camera=SQUARE)
    wps = [it for it in build_mission(plan).items if it.command == M.MAV_CMD_NAV_WAYPOINT]
    assert [it.z for it in wps] == pytest.approx([10.0, 11.0, 13.5])    # 10 m above the path, home at 1172 m
    assert [it.param4 for it in wps] == pytest.approx([270.0, 270.0, 180.0], abs=0.01)
    assert plan.home[2] == 1172.0


def test_home_can_be_given():
    plan = plan_inspection(north_path([100.0]), 10.0, 0.7, camera=SQUARE, home=(-15.7940, -47.8829, 1172.0))
    assert build_mission(plan).home == pytest.approx((-15.7940, -47.8829, 1172.0))


# --------------------------------------------------------------------------- shipped data

def test_shipped_bike_path_is_a_real_looking_path_near_home():
    points = read_polyline(shipped_path())
    assert 6 <= len(points) <= 12
    length = sum(d for d, _ in planner.path_legs(points))
    assert 300 <= length <= 800
    start_from_home, _ = distance_bearing(DEFAULT_HOME, points[0])
    assert start_from_home <= 30
    doc = json.loads(shipped_path().read_text(encoding="utf-8"))
    assert "Eixo Monumental" in doc["features"][0]["properties"]["name"]


def test_path_altitudes_that_disagree_with_home_are_refused():
    lat, lon = DEFAULT_HOME
    points = [PathPoint(lat, lon, 1172.0), PathPoint(lat + 0.001, lon, 1173.0)]
    with pytest.raises(PlanError, match="would be 1183 m above home"):
        plan_inspection(points, 10.0, 0.7, camera=SQUARE, home=(lat, lon, 0.0))
    with pytest.raises(PlanError, match="give --home with its altitude"):
        plan_inspection(points, 10.0, 0.7, camera=SQUARE, home=(lat, lon, 1190.0))
