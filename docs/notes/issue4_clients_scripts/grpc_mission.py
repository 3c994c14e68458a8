import asyncio
from mavsdk_grpc import System
from mavsdk_grpc.mission import MissionItem, MissionPlan

async def main(lat=47.397742, lon=8.545594):
    drone = System()                                   # spawns bundled mavsdk_server on :50051
    await drone.connect(system_address="udpin://0.0.0.0:14540")   # blocks until a vehicle heartbeats
    async for st in drone.core.connection_state():
        if st.is_connected: break
    async for ok in drone.telemetry.health_all_ok():
        print("health_all_ok", ok)
        if ok: break
    def item(la, lo):
        return MissionItem(la, lo, 10, 2, True, float('nan'), float('nan'), MissionItem.CameraAction.NONE,
                           float('nan'), float('nan'), 1.0, float('nan'), float('nan'), MissionItem.VehicleAction.NONE)
    await drone.mission.set_return_to_launch_after_mission(True)
    await drone.mission.upload_mission(MissionPlan([item(lat + 1e-4, lon), item(lat + 1e-4, lon + 1e-4)]))
    await drone.action.arm()
    await drone.mission.start_mission()
    async for p in drone.mission.mission_progress():
        print("progress", p.current, p.total)
        if p.current == p.total: break
    await drone.action.return_to_launch()

asyncio.run(main())
