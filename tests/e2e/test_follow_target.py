"""AUTO.FOLLOW_TARGET over the real processes: a pymavlink script takes off, switches to PX4's
AUTO.FOLLOW_TARGET (DO_SET_MODE 1 4 8), sends FOLLOW_TARGET at 5 Hz (vehicle time) for a target
walking east at 1.5 m/s; the vehicle follows FLW_TGT_DST = 8 m behind it, FLW_TGT_HT = 8 m up,
facing it; a far-away fix is ignored with a STATUSTEXT; when the fixes stop, after 3 s the vehicle
says so and holds, still in AUTO.FOLLOW_TARGET; then it lands."""
import math

import pytest

from firmware_py.gcs import px4_modes
from quadsitl_common.geodesy import geodetic_to_ned, ned_to_geodetic
from tests.e2e.sitl_run import Sitl
from tests.ground_station import M, GroundStation

FOLLOW = px4_modes.custom_mode("AUTO", "FOLLOW_TARGET")
SPEED_M_S, START_NE = 1.5, (10.0, -10.0)


def send_fix(gs, origin, n, e, vel):
    lat, lon, alt = ned_to_geodetic(n, e, 0.0, origin)
    gs.conn.mav.follow_target_send(0, 3, round(lat * 1e7), round(lon * 1e7), alt, list(vel), [0.0] * 3,
                                   [1.0, 0.0, 0.0, 0.0], [0.0] * 3, [0.0] * 3, 0)


@pytest.mark.slow
def test_pymavlink_target_at_5_hz_is_followed_8_m_behind_8_m_up_then_lost_and_held(tmp_path):
    run = Sitl(tmp_path, firmware_args=["--wipe"], speed="2")
    gs = GroundStation(run.gcs_port, target_system=run.instance + 1)
    texts = []
    try:
        gs.wait_heartbeat(timeout_s=30)
        gp = gs.wait(lambda m: True, "GLOBAL_POSITION_INT", 30, "global position")
        home = (gp.lat * 1e-7, gp.lon * 1e-7, (gp.alt - gp.relative_alt) / 1000.0)
        gs.arm()
        gs.takeoff(3.0)
        gs.wait_relative_alt(3.0, tol_m=0.3)
        ack = gs.command(M.MAV_CMD_DO_SET_MODE, 1, 4, 8)
        assert ack.result == M.MAV_RESULT_ACCEPTED
        gs.wait(lambda m: m.get_srcSystem() == gs.target and m.custom_mode == FOLLOW, "HEARTBEAT", 10,
                "AUTO.FOLLOW_TARGET")
        far = ned_to_geodetic(5000.0, 0.0, 0.0, home)
        gs.conn.mav.follow_target_send(0, 3, round(far[0] * 1e7), round(far[1] * 1e7), home[2], [0.0] * 3,
                                       [0.0] * 3, [1.0, 0, 0, 0], [0.0] * 3, [0.0] * 3, 0)
        t0 = gp_t = None
        next_fix, samples = 0.0, []
        while True:                              # 5 Hz of vehicle time, as a phone's GPS
            m = gs.recv(["GLOBAL_POSITION_INT", "STATUSTEXT"], timeout_s=5)
            if m.get_type() == "STATUSTEXT":
                texts.append(m.text)
                continue
            gp_t = m.time_boot_ms * 1e-3
            t0 = gp_t if t0 is None else t0
            t = gp_t - t0
            tn, te = START_NE[0], START_NE[1] + SPEED_M_S * t
            if t >= next_fix:
                send_fix(gs, home, tn, te, (0.0, SPEED_M_S, 0.0))
                next_fix += 0.2
            if t > 25.0:
                n, e, _ = geodetic_to_ned(m.lat * 1e-7, m.lon * 1e-7, 0.0, home)
                samples.append((tn - n, te - e, m.relative_alt / 1000.0, math.atan2(te - e, tn - n),
                                m.hdg / 100.0))
            if t > 30.0:
                break
        # the fixes stop: lost after 3 s, the vehicle holds still in FOLLOW_TARGET
        lost = gs.wait(lambda m: "Follow target lost" in m.text, "STATUSTEXT", 10, "target lost")
        texts.append(lost.text)
        gs.wait_sim_time(gp_t + 6.0, timeout_s=20)
        a = gs.wait(lambda m: True, "GLOBAL_POSITION_INT", 5, "held")
        gs.wait_sim_time(gp_t + 9.0, timeout_s=20)
        b = gs.wait(lambda m: True, "GLOBAL_POSITION_INT", 5, "held")
        hb = gs.wait(lambda m: m.get_srcSystem() == gs.target, "HEARTBEAT", 5, "heartbeat")
        gs.land()
        gs.wait_disarmed(timeout_s=60)
    finally:
        gs.close()
        run.stop()
    assert any("FOLLOW_TARGET: target 5.0 km away" in t for t in texts), texts
    dn = [s[0] for s in samples]
    de = [s[1] for s in samples]
    assert max(abs(x) for x in dn) < 1.0, dn              # on the target's track (walking east)
    assert de == pytest.approx([8.0] * len(de), abs=1.0)  # 8 m behind it (FLW_TGT_DST, FLW_TGT_FA 180)
    assert [s[2] for s in samples] == pytest.approx([8.0] * len(samples), abs=0.5)   # FLW_TGT_HT
    assert all(abs(((s[4] - math.degrees(s[3])) + 180) % 360 - 180) < 10 for s in samples)   # facing it
    moved = math.dist(geodetic_to_ned(a.lat * 1e-7, a.lon * 1e-7, 0, home)[:2],
                      geodetic_to_ned(b.lat * 1e-7, b.lon * 1e-7, 0, home)[:2])
    assert moved < 0.3 and hb.custom_mode == FOLLOW       # holding, still following mode
