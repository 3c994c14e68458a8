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


# ---- MAVSDK's follow_me plugin (4.x native binding) ------------------------------------------

async def mavsdk_follow_me(api_port):
    import asyncio
    import time
    from mavsdk.asyncio import ComponentType, Configuration, Mavsdk
    from mavsdk.asyncio.plugins.action import ActionAsync
    from mavsdk.asyncio.plugins.follow_me import FollowMeAsync
    from mavsdk.asyncio.plugins.telemetry import FlightMode, TelemetryAsync
    from mavsdk.plugins.follow_me import Config, TargetLocation
    from tests.e2e.test_gcs_mavsdk import first
    cfg = Configuration.create_with_component_type(ComponentType.GROUND_STATION)
    async with Mavsdk(cfg) as m:
        await m.add_any_connection(f"udpin://0.0.0.0:{api_port}")
        system = await m.first_autopilot(timeout_s=30.0)
        assert system is not None, "no autopilot discovered"
        tel, act, fm = TelemetryAsync(system), ActionAsync(system), FollowMeAsync(system)
        await first(tel.subscribe_health_all_ok(), bool, 60)
        await fm.set_config(Config(follow_height_m=10.0, follow_distance_m=6.0, follow_angle_deg=180.0))
        home = await first(tel.subscribe_home(), lambda h: h.latitude_deg == h.latitude_deg, 20)
        origin = (home.latitude_deg, home.longitude_deg, home.absolute_altitude_m)
        await act.arm()
        await act.takeoff()
        await first(tel.subscribe_position(), lambda p: p.relative_altitude_m > 2.0, 60)
        await fm.start()
        mode = await first(tel.subscribe_flight_mode(), lambda f: f == FlightMode.FOLLOW_ME, 10)
        t0 = time.monotonic()
        while (t := time.monotonic() - t0) < 22.0:      # a phone walking east at 1.5 m/s, 5 Hz
            lat, lon, _ = ned_to_geodetic(START_NE[0], START_NE[1] + SPEED_M_S * t, 0.0, origin)
            await fm.set_target_location(TargetLocation(lat, lon, origin[2], 0.0, SPEED_M_S, 0.0))
            await asyncio.sleep(0.2)
        p = await first(tel.subscribe_position(), lambda p: True, 5)
        target = (START_NE[0], START_NE[1] + SPEED_M_S * (time.monotonic() - t0))
        await fm.stop()
        after = await first(tel.subscribe_flight_mode(), lambda f: f != FlightMode.FOLLOW_ME, 10)
        await act.land()
        await first(tel.subscribe_armed(), lambda armed: not armed, 60)
        n, e, _ = geodetic_to_ned(p.latitude_deg, p.longitude_deg, 0.0, origin)
        return mode, after, (target[0] - n, target[1] - e), p.relative_altitude_m


@pytest.mark.slow
def test_mavsdk_follow_me_sets_the_distance_and_height_and_follows(tmp_path):
    pytest.importorskip("mavsdk.asyncio", reason="pip install mavsdk (the 4.x native binding)")
    import asyncio
    from mavsdk.asyncio.plugins.telemetry import FlightMode
    run = Sitl(tmp_path, firmware_args=["--wipe"], speed="1")     # MAVSDK's target moves on the wall clock
    try:
        mode, after, rel, height = asyncio.run(asyncio.wait_for(mavsdk_follow_me(run.api_port), 150))
    finally:
        run.stop()
    assert mode == FlightMode.FOLLOW_ME and after == FlightMode.HOLD    # AUTO.FOLLOW_TARGET, then AUTO.LOITER
    assert rel == pytest.approx((0.0, 6.0), abs=1.0)       # FLW_TGT_DST 6 m behind, set by set_config
    assert height == pytest.approx(10.0, abs=0.5)           # FLW_TGT_HT 10 m
