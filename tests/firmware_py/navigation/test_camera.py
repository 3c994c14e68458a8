"""The camera trigger (navigation/camera.py): by distance, by time, stopped at disarm."""
from firmware_py.navigation.camera import Camera
from firmware_py.navigation.modes import Outcome
from tests.firmware_py.navigation.helpers import (item, ll, inspection, fly_mission, WP, LOITER_TIME, LAND,
    TAKEOFF, CAM_TRIGG_DIST, IMAGE_START)


def test_camera_trigger_distance_takes_a_photo_every_so_many_metres_of_the_path():
    items = [item(0, TAKEOFF, z=5.0), item(1, CAM_TRIGG_DIST, p1=10.0),
             item(2, WP, *ll(100.0, 0.0), z=5.0), item(3, CAM_TRIGG_DIST, p1=0.0),
             item(4, WP, *ll(100.0, 50.0), z=5.0)]
    m, cmd, sim = fly_mission(items)
    assert sim.run(200, until=lambda: m.mission_state == 5)
    photos = len(cmd.camera_triggers)
    assert 10 <= photos <= 12            # first one at the start, then every 10 m of 100 m; none on the last leg
    assert cmd.camera.trigger_dist_m == 0.0

def test_image_capture_items_take_count_photos_interval_apart():
    items = [item(0, TAKEOFF, z=4.0), item(1, IMAGE_START, frame=2, p2=2.0, p3=5.0),
             item(2, LOITER_TIME, *ll(0.0, 0.0), z=4.0, p1=20.0)]
    m, cmd, sim = fly_mission(items)
    assert sim.run(120, until=lambda: 2 in m.reached)
    shots = cmd.camera_triggers
    assert len(shots) == 5
    assert [round((b - a) * 1e-6, 3) for a, b in zip(shots, shots[1:])] == [2.0] * 4
    cmd.start_capture(1.0, 0)                                      # until stopped
    sim.run(3.5)
    cmd.stop_capture()
    sim.run(3)
    assert len(cmd.camera_triggers) == 9                           # at 0, 1, 2, 3 s

def test_timed_capture_stops_at_disarm_and_a_too_short_interval_is_refused():
    m, cmd, sim = fly_mission(inspection(1, alt=3.0) + [item(2, LAND, *ll(20.0, 10.0), z=0.0)])
    assert cmd.start_capture(0.05, 0).outcome is Outcome.DENIED           # 20 photos/s: no camera
    assert cmd.start_capture(1.0, 0).outcome is Outcome.ACCEPTED
    assert sim.run(300, until=lambda: not cmd.armed)
    n = len(cmd.camera_triggers)
    sim.run(5)
    assert len(cmd.camera_triggers) == n


def test_the_camera_on_its_own_queues_photo_times_and_says_why_it_refuses():
    cam = Camera()
    assert "interval 0.05 s" in cam.start_capture(0.05, 0, now_us=0)
    assert cam.start_capture(0.0, 0, now_us=123) is None and cam.triggers == [123]   # no interval: one photo
    cam.triggers.clear()
    cam.set_trigger_distance(-1.0)
    assert cam.trigger_dist_m == 0.0
