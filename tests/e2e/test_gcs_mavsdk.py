"""MAVSDK (4.x native binding, PyPI `mavsdk`) against the real processes: it discovers a PX4
autopilot on the API port, reaches health_all_ok, reads the version, arms, takes off to
MIS_TAKEOFF_ALT, holds, lands and disarms. Skipped when `mavsdk` is not installed."""
import asyncio

import pytest

from tests.e2e.sitl_run import Sitl

mavsdk = pytest.importorskip("mavsdk.asyncio", reason="pip install mavsdk (the 4.x native binding)")
from mavsdk.asyncio import ComponentType, Configuration, Mavsdk  # noqa: E402
from mavsdk.asyncio.plugins.action import ActionAsync  # noqa: E402
from mavsdk.asyncio.plugins.info import InfoAsync  # noqa: E402
from mavsdk.asyncio.plugins.telemetry import TelemetryAsync  # noqa: E402


async def first(stream, predicate, timeout_s):
    async def run():
        async for value in stream:
            if predicate(value):
                return value
    return await asyncio.wait_for(run(), timeout_s)


async def fly(api_port):
    cfg = Configuration.create_with_component_type(ComponentType.GROUND_STATION)
    async with Mavsdk(cfg) as m:
        await m.add_any_connection(f"udpin://0.0.0.0:{api_port}")
        system = await m.first_autopilot(timeout_s=30.0)
        assert system is not None, "no autopilot discovered"
        tel, act, info = TelemetryAsync(system), ActionAsync(system), InfoAsync(system)
        await first(tel.subscribe_health_all_ok(), bool, 60)
        version = await info.get_version()
        assert (version.flight_sw_major, version.flight_sw_minor) == (0, 4)
        await act.arm()
        await act.takeoff()
        await first(tel.subscribe_in_air(), bool, 60)
        pos = await first(tel.subscribe_position(), lambda p: p.relative_altitude_m > 2.0, 60)
        await act.hold()
        await act.land()
        await first(tel.subscribe_armed(), lambda armed: not armed, 120)
        return pos


def test_mavsdk_health_all_ok_arm_takeoff_hold_land(tmp_path):
    run = Sitl(tmp_path, firmware_args=["--wipe"], speed="1")
    try:
        pos = asyncio.run(asyncio.wait_for(fly(run.api_port), 240))
    finally:
        run.stop()
    assert pos.relative_altitude_m == pytest.approx(2.5, abs=0.5)      # MIS_TAKEOFF_ALT
