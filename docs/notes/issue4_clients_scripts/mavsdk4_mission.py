import asyncio
from mavsdk.asyncio import Mavsdk, Configuration, ComponentType
from mavsdk.asyncio.plugins.action import ActionAsync
from mavsdk.asyncio.plugins.mission import MissionAsync, MissionItem, MissionPlan
from mavsdk.asyncio.plugins.telemetry import TelemetryAsync

async def main(url="udpin://0.0.0.0:14540", lat=47.397742, lon=8.545594):
    cfg = Configuration.create_with_component_type(ComponentType.GROUND_STATION)
    async with Mavsdk(cfg) as m:
        await m.add_any_connection(url)
        sysm = await m.first_autopilot(timeout_s=20.0)          # None on timeout
        tel, act, mis = TelemetryAsync(sysm), ActionAsync(sysm), MissionAsync(sysm)
        async for ok in tel.subscribe_health_all_ok():          # needs HOME_POSITION etc.
            print("health_all_ok", ok)
            if ok: break
        item = lambda la, lo: MissionItem(latitude_deg=la, longitude_deg=lo, relative_altitude_m=10,
                                          speed_m_s=2, is_fly_through=True, acceptance_radius_m=1)
        await mis.set_return_to_launch_after_mission(True)
        await mis.upload_mission(MissionPlan([item(lat + 1e-4, lon), item(lat + 1e-4, lon + 1e-4)]))
        await act.arm()
        await mis.start_mission()
        async for p in mis.subscribe_mission_progress():
            print("progress", p.current, p.total)
            if p.current == p.total: break
        await act.return_to_launch()

asyncio.run(main())
