"""The reference a mission is flown with (navigation/reference.py): limits, straight legs."""
import math

from tests.firmware_py.navigation.helpers import item, ll, inspection, speed, fly_mission, WP


def test_the_reference_respects_speed_acceleration_and_yaw_rate_limits():
    items = inspection()
    items[2] = item(2, WP, *ll(40.0, 0.0), z=7.0, p4=90.0)
    items[4] = item(4, WP, *ll(80.0, 0.0), z=9.0, p4=-170.0)
    items[5] = item(5, WP, *ll(100.0, 10.0), z=10.0, p4=-170.0)     # NaN would face the waypoint
    m, cmd, sim = fly_mission(items)
    assert sim.run(200, until=lambda: m.mission_state == 5)
    p = cmd.params.values
    assert max(speed(r.vel_ned_m_s) for _, r in sim.refs) <= 0.9 * p["MPC_XY_VEL_MAX"] + 1e-6
    assert max(speed(r.accel_ned_m_s2) for _, r in sim.refs) <= p["MPC_ACC_HOR"] + 1e-6
    assert max(-r.vel_ned_m_s[2] for _, r in sim.refs) <= p["MPC_Z_VEL_MAX_UP"] + 1e-6
    assert max(abs(r.yaw_rate_rad_s) for _, r in sim.refs) <= math.radians(p["MC_YAWRATE_MAX"]) + 1e-6
    # the acceleration is continuous: no step bigger than the filter's jerk bound allows per tick
    acc = [r.accel_ned_m_s2 for _, r in sim.refs]
    assert max(speed([a - b for a, b in zip(x, y)]) for x, y in zip(acc, acc[1:])) < 0.05
    assert abs(math.degrees(sim.yaw) - -170.0) < 1.0

def test_the_path_between_two_waypoints_is_a_straight_line():
    items = [item(0, WP, *ll(0.0, 0.0), z=5.0, p1=2.0), item(1, WP, *ll(30.0, 40.0), z=5.0)]
    m, cmd, sim = fly_mission(items, tau_s=0.0)
    assert sim.run(200, until=lambda: m.reached == [0, 1])
    # distance of every reference point from the line (0,0) -> (30,40) once the first item is done
    legs = [r.pos_ned_m for _, r in sim.refs if math.hypot(*r.pos_ned_m[:2]) > 0.5]
    worst = max(abs(40.0 * n - 30.0 * e) / 50.0 for n, e, _ in legs)
    assert worst < 0.05
