"""Issue 14, the commands PX4 SITL users script beyond missions, from real clients over the real
processes: MAVSDK (4.x native) takes off, orbits a point at 5 m radius for one lap with the
radius held within 0.5 m (GLOBAL_POSITION_INT as MAVSDK reads it), flies a goto_location, and
lands; MAVProxy connects without announcing "fence breach" (SYS_STATUS' geofence bits, with and
without a fence) and its `takeoff 5` (param7 = 5, an AMSL altitude below home) takes off to
MIS_TAKEOFF_ALT, as PX4 does, saying so."""
import asyncio
import math
import time

import pytest

from tests.e2e.sitl_run import Sitl

M_PER_DEG_LAT = 111_320.0


def north_east_m(lat0, lon0, lat, lon):
    return ((lat - lat0) * M_PER_DEG_LAT, (lon - lon0) * M_PER_DEG_LAT * math.cos(math.radians(lat0)))


async def first(stream, predicate, timeout_s):
    async def run():
        async for value in stream:
            if predicate(value):
                return value
    return await asyncio.wait_for(run(), timeout_s)


async def orbit_and_goto(api_port):
    from mavsdk.asyncio import ComponentType, Configuration, Mavsdk
    from mavsdk.asyncio.plugins.action import ActionAsync, OrbitYawBehavior
    from mavsdk.asyncio.plugins.telemetry import TelemetryAsync
    cfg = Configuration.create_with_component_type(ComponentType.GROUND_STATION)
    async with Mavsdk(cfg) as m:
        await m.add_any_connection(f"udpin://0.0.0.0:{api_port}")
        system = await m.first_autopilot(timeout_s=30.0)
        assert system is not None, "no autopilot discovered"
        tel, act = TelemetryAsync(system), ActionAsync(system)
        await first(tel.subscribe_health_all_ok(), bool, 60)
        home = await first(tel.subscribe_home(), lambda h: h.latitude_deg == h.latitude_deg, 20)
        lat0, lon0, alt0 = home.latitude_deg, home.longitude_deg, home.absolute_altitude_m
        await act.arm()
        await act.takeoff()
        await first(tel.subscribe_position(), lambda p: p.relative_altitude_m > 2.3, 60)
        # the centre 5 m north of home, at 4 m: the vehicle flies 1.5 m up and 10 m out to the circle first
        c_lat = lat0 - 5.0 / M_PER_DEG_LAT
        await act.do_orbit(5.0, 2.0, OrbitYawBehavior.HOLD_FRONT_TO_CIRCLE_CENTER, c_lat, lon0, alt0 + 4.0)
        radii, swept, last_angle = [], 0.0, None
        t_end = time.monotonic() + 120
        async for p in tel.subscribe_position():
            n, e = north_east_m(c_lat, lon0, p.latitude_deg, p.longitude_deg)
            r = math.hypot(n, e)
            if last_angle is None and abs(r - 5.0) < 0.1 and abs(p.relative_altitude_m - 4.0) < 0.2:
                last_angle = math.atan2(e, n)            # on the circle: the lap starts
            elif last_angle is not None:
                a = math.atan2(e, n)
                swept += math.remainder(a - last_angle, 2 * math.pi)
                last_angle = a
                radii.append(r)
                if abs(swept) >= 2 * math.pi:
                    break
            assert time.monotonic() < t_end, f"no lap: swept {swept:.2f} rad"
        # goto: 6 m east of home at 3 m, facing east
        g_lat, g_lon = lat0, lon0 + 6.0 / (M_PER_DEG_LAT * math.cos(math.radians(lat0)))
        await act.goto_location(g_lat, g_lon, alt0 + 3.0, 90.0)
        at = await first(tel.subscribe_position(), lambda p: math.hypot(
            *north_east_m(g_lat, g_lon, p.latitude_deg, p.longitude_deg)) < 0.3
            and abs(p.relative_altitude_m - 3.0) < 0.2, 60)
        heading = await first(tel.subscribe_heading(), lambda h: True, 10)
        await act.land()
        await first(tel.subscribe_armed(), lambda armed: not armed, 90)
        return radii, swept, at, heading.heading_deg


def test_mavsdk_orbit_one_lap_at_5_m_then_goto_and_land(tmp_path):
    pytest.importorskip("mavsdk.asyncio", reason="pip install mavsdk (the 4.x native binding)")
    run = Sitl(tmp_path, firmware_args=["--wipe"], speed="4")
    try:
        radii, swept, at, heading = asyncio.run(asyncio.wait_for(orbit_and_goto(run.api_port), 240))
    finally:
        run.stop()
    assert swept > 0                                         # positive radius: clockwise seen from above
    assert len(radii) > 50 and max(abs(r - 5.0) for r in radii) < 0.5, (min(radii), max(radii))
    assert at.relative_altitude_m == pytest.approx(3.0, abs=0.2)
    assert heading == pytest.approx(90.0, abs=5.0)


# ---- MAVProxy: no "fence breach" on connect; `takeoff 5` as PX4 reads param7 -----------------

def test_mavproxy_connects_without_fence_breach_and_takeoff_5_uses_the_minimum(tmp_path):
    pytest.importorskip("MAVProxy")
    from tests.e2e.test_gcs_mavproxy import MavProxy
    run = Sitl(tmp_path, firmware_args=["--wipe"], speed="1")
    mp = MavProxy(tmp_path, run.gcs_port)
    try:
        mp.expect("parameters", timeout_s=30)
        mp.send("module load fence")
        time.sleep(2.0)                              # a few SYS_STATUS with no fence
        mp.send("param set GF_MAX_HOR_DIST 100")
        mp.expect("fence present", timeout_s=15)     # GF_ACTION 3 (RTL) and a 100 m fence
        mp.arm()
        mp.send("takeoff 5")
        mp.expect("Using minimum takeoff altitude: 2.50 m", timeout_s=15)
        mp.expect("Takeoff complete", timeout_s=30)
        assert not any("fence breach" in line for line in mp.lines), "\n".join(mp.lines[-40:])
    finally:
        mp.close()
        run.stop()
