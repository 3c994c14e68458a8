"""MAVSDK (4.x native binding, PyPI `mavsdk`) against the real processes: it discovers a PX4
autopilot on the API port, reaches health_all_ok, reads the version, arms, takes off to
MIS_TAKEOFF_ALT, holds, lands and disarms; it flies a 10-waypoint mission to the end, returns to
launch, lands and disarms (also with the classic gRPC `mavsdk-grpc`, skipped if it or its bundled
mavsdk_server is missing); and MissionRaw imports a QGroundControl .plan and a QGC WPL 110 file and
flies each. Skipped when `mavsdk` is not installed. The mission tests run the SITL at --speed 2."""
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
        assert (version.flight_sw_major, version.flight_sw_minor) == (1, 15)     # the PX4 release emulated
        await act.arm()
        await act.takeoff()
        await first(tel.subscribe_in_air(), bool, 60)
        pos = await first(tel.subscribe_position(), lambda p: p.relative_altitude_m > 2.0, 60)
        await act.hold()
        await act.land()
        await first(tel.subscribe_armed(), lambda armed: not armed, 120)
        return pos


def test_mavsdk_health_all_ok_arm_takeoff_hold_land(tmp_path):
    run = Sitl(tmp_path, firmware_args=["--wipe"], speed="4")
    try:
        pos = asyncio.run(asyncio.wait_for(fly(run.api_port), 240))
    finally:
        run.stop()
    assert pos.relative_altitude_m == pytest.approx(2.5, abs=0.5)      # MIS_TAKEOFF_ALT


# ---- issue 4, "Must show" first bullet: a 10-waypoint mission flown from MAVSDK 4.x ----------

from mavsdk.asyncio.plugins.mission import MissionAsync, MissionItem, MissionPlan  # noqa: E402
from mavsdk.asyncio.plugins.telemetry import FlightMode  # noqa: E402

M_PER_DEG_LAT = 111_320.0


def ring_mission(lat0, lon0, n=10, radius_m=6.0, alt_m=4.0, speed=3.0):
    """n fly-through waypoints on a circle of radius_m around home."""
    import math
    m_per_deg_lon = M_PER_DEG_LAT * math.cos(math.radians(lat0))
    items = []
    for k in range(n):
        a = 2 * math.pi * k / n
        items.append(MissionItem(latitude_deg=lat0 + radius_m * math.cos(a) / M_PER_DEG_LAT,
                                 longitude_deg=lon0 + radius_m * math.sin(a) / m_per_deg_lon,
                                 relative_altitude_m=alt_m, speed_m_s=speed, is_fly_through=True,
                                 acceptance_radius_m=1.5))
    return items


async def fly_mission(api_port, log):
    cfg = Configuration.create_with_component_type(ComponentType.GROUND_STATION)
    async with Mavsdk(cfg) as m:
        await m.add_any_connection(f"udpin://0.0.0.0:{api_port}")
        system = await m.first_autopilot(timeout_s=30.0)
        assert system is not None, "no autopilot discovered"
        tel, act, mis = TelemetryAsync(system), ActionAsync(system), MissionAsync(system)
        await first(tel.subscribe_health_all_ok(), bool, 60)
        home = await first(tel.subscribe_home(), lambda h: h.latitude_deg == h.latitude_deg, 20)
        items = ring_mission(home.latitude_deg, home.longitude_deg)
        await mis.set_return_to_launch_after_mission(False)
        await mis.upload_mission(MissionPlan(items))
        await act.arm()
        await mis.start_mission()
        seen = set()

        def progress(p):
            seen.add(p.current)
            log.append((p.current, p.total))
            return p.total == len(items) and p.current == p.total
        await first(mis.subscribe_mission_progress(), progress, 80)
        assert await mis.is_mission_finished()
        await act.return_to_launch()
        await first(tel.subscribe_flight_mode(), lambda fm: fm == FlightMode.RETURN_TO_LAUNCH, 10)
        await first(tel.subscribe_in_air(), lambda air: not air, 80)
        await first(tel.subscribe_armed(), lambda armed: not armed, 30)
        return seen, home, await tel.position()


@pytest.mark.slow
def test_mavsdk_mission_10_waypoints_rtl_land_disarm(tmp_path):
    log = []
    run = Sitl(tmp_path, firmware_args=["--wipe"], speed="4")
    try:
        seen, home, pos = asyncio.run(asyncio.wait_for(fly_mission(run.api_port, log), 85))
    finally:
        run.stop()
    assert seen >= set(range(1, 11)), log                   # progress 1/10 .. 10/10 (finished)
    north = (pos.latitude_deg - home.latitude_deg) * M_PER_DEG_LAT
    assert abs(north) < 2.0 and pos.relative_altitude_m < 0.5   # back at launch, on the ground


# ---- MissionRaw: import a QGroundControl .plan and a QGC WPL 110 file, fly each -------------

from mavsdk.asyncio.plugins.mission_raw import MissionItem as MissionRawItem  # noqa: E402
from mavsdk.asyncio.plugins.mission_raw import MissionRawAsync  # noqa: E402


def offsets(lat0, lon0, pts):
    import math
    m_per_deg_lon = M_PER_DEG_LAT * math.cos(math.radians(lat0))
    return [(lat0 + n / M_PER_DEG_LAT, lon0 + e / m_per_deg_lon) for n, e in pts]


SQUARE = [(5.0, 0.0), (5.0, 5.0), (0.0, 5.0)]


def write_qgc_plan(path, home):
    import json
    wps = offsets(home.latitude_deg, home.longitude_deg, SQUARE)
    items = [{"type": "SimpleItem", "autoContinue": True, "command": 22, "frame": 3, "doJumpId": 1,
              "params": [0, 0, 0, None, home.latitude_deg, home.longitude_deg, 4]}]
    for k, (la, lo) in enumerate(wps):
        items.append({"type": "SimpleItem", "autoContinue": True, "command": 16, "frame": 3,
                      "doJumpId": k + 2, "params": [0, 1.5, 0, None, la, lo, 4]})
    items.append({"type": "SimpleItem", "autoContinue": True, "command": 20, "frame": 2,
                  "doJumpId": len(items) + 1, "params": [0, 0, 0, 0, 0, 0, 0]})
    plan = {"fileType": "Plan", "version": 1, "groundStation": "QGroundControl",
            "mission": {"version": 2, "firmwareType": 12, "vehicleType": 2, "cruiseSpeed": 3,
                        "hoverSpeed": 3, "items": items,
                        "plannedHomePosition": [home.latitude_deg, home.longitude_deg,
                                                home.absolute_altitude_m]},
            "geoFence": {"circles": [], "polygons": [], "version": 2},
            "rallyPoints": {"points": [], "version": 2}}
    path.write_text(json.dumps(plan, indent=1))
    return len(items)


def write_wpl(path, home):
    """QGC WPL 110 as Mission Planner/MAVProxy write it: line 0 is home (frame 0), then
    take-off, three waypoints and RTL (frame 3: relative altitude)."""
    wps = offsets(home.latitude_deg, home.longitude_deg, SQUARE)
    rows = [(1, 0, 16, 0, 0, 0, 0, home.latitude_deg, home.longitude_deg, home.absolute_altitude_m),
            (0, 3, 22, 0, 0, 0, 0, home.latitude_deg, home.longitude_deg, 4)]
    rows += [(0, 3, 16, 0, 1.5, 0, 0, la, lo, 4) for la, lo in wps]
    rows += [(0, 3, 20, 0, 0, 0, 0, 0, 0, 0)]
    lines = ["QGC WPL 110"]
    for seq, (cur, frame, cmd, p1, p2, p3, p4, x, y, z) in enumerate(rows):
        lines.append("\t".join(str(v) for v in (seq, cur, frame, cmd, p1, p2, p3, p4,
                                                 f"{x:.8f}", f"{y:.8f}", f"{z:.6f}", 1)))
    path.write_text("\n".join(lines) + "\n")


async def fly_raw(api_port, tmp_path, kind, log):
    cfg = Configuration.create_with_component_type(ComponentType.GROUND_STATION)
    async with Mavsdk(cfg) as m:
        await m.add_any_connection(f"udpin://0.0.0.0:{api_port}")
        system = await m.first_autopilot(timeout_s=30.0)
        assert system is not None, "no autopilot discovered"
        tel, act, raw = TelemetryAsync(system), ActionAsync(system), MissionRawAsync(system)
        await first(tel.subscribe_health_all_ok(), bool, 60)
        home = await first(tel.subscribe_home(), lambda h: h.latitude_deg == h.latitude_deg, 20)
        if kind == "plan":
            # our own .plan writer (the inspection planner's output) reads in MAVSDK's QGC importer
            # exactly as in gcs_tools: same commands, frames, params and coordinates
            from gcs_tools.cli import main as quadsitl
            from gcs_tools.mission_files import read_mission
            assert quadsitl(["plan", "sample", "--out", str(tmp_path / "bike")]) == 0
            theirs = (await raw.import_qgroundcontrol_mission_from_string(
                (tmp_path / "bike.plan").read_text())).mission_items
            ours = read_mission(tmp_path / "bike.plan").items
            as_int = {0: 5, 3: 6}           # MAVSDK keeps the file's frame 3 / 0; gcs_tools sends their _INT twins
            assert [(i.command, as_int.get(i.frame, i.frame), i.x, i.y) for i in theirs] == \
                [(i.command, i.frame, i.x, i.y) for i in ours]
            assert [i.z for i in theirs] == pytest.approx([i.z for i in ours], abs=1e-3)
            assert [i.param2 for i in theirs] == pytest.approx([i.param2 for i in ours], nan_ok=True)
            write_qgc_plan(tmp_path / "square.plan", home)
            data = await raw.import_qgroundcontrol_mission_from_string(
                (tmp_path / "square.plan").read_text())
        else:
            write_wpl(tmp_path / "square.waypoints", home)
            data = await raw.import_mission_planner_mission_from_string(
                (tmp_path / "square.waypoints").read_text())
        items = list(data.mission_items)
        log.append([(i.seq, i.command, i.frame, i.current) for i in items])
        if kind == "wpl":
            # MAVSDK keeps the file's line 0 (home, frame 0, current 1) as item 0; for PX4 it is
            # the home position, not a waypoint (QGC drops it too): upload from line 1 on.
            assert (items[0].command, items[0].frame, items[0].current) == (16, 0, 1)
            items = [MissionRawItem(seq=k, frame=i.frame, command=i.command, current=int(k == 0),
                                    autocontinue=i.autocontinue, param1=i.param1, param2=i.param2,
                                    param3=i.param3, param4=i.param4, x=i.x, y=i.y, z=i.z,
                                    mission_type=i.mission_type) for k, i in enumerate(items[1:])]
        assert [i.command for i in items] == [22, 16, 16, 16, 20]
        await raw.upload_mission(items)
        await act.arm()
        await raw.start_mission()
        far = {"n": 0.0, "e": 0.0, "alt": 0.0}

        async def watch():
            async for p in tel.subscribe_position():
                n, e = ned_of(home, p)
                if min(n, e) > min(far["n"], far["e"]):
                    far.update(n=n, e=e)
                far["alt"] = max(far["alt"], p.relative_altitude_m)
        watcher = asyncio.ensure_future(watch())
        try:
            await first(tel.subscribe_flight_mode(), lambda fm: fm == FlightMode.RETURN_TO_LAUNCH, 60)
            await first(tel.subscribe_armed(), lambda armed: not armed, 60)
        finally:
            watcher.cancel()
        return home, far, await tel.position()


def ned_of(home, p):
    import math
    n = (p.latitude_deg - home.latitude_deg) * M_PER_DEG_LAT
    e = (p.longitude_deg - home.longitude_deg) * M_PER_DEG_LAT * math.cos(math.radians(home.latitude_deg))
    return n, e


@pytest.mark.slow
@pytest.mark.parametrize("kind", ["plan", "wpl"])
def test_mavsdk_mission_raw_import_and_fly(tmp_path, kind):
    log = []
    run = Sitl(tmp_path, firmware_args=["--wipe"], speed="4")
    try:
        home, far, pos = asyncio.run(asyncio.wait_for(fly_raw(run.api_port, tmp_path, kind, log), 85))
    finally:
        run.stop()
    assert far["alt"] > 3.0 and far["n"] > 3.5 and far["e"] > 3.5, (far, log)   # flew the (5 m, 5 m) corner
    north = (pos.latitude_deg - home.latitude_deg) * M_PER_DEG_LAT
    assert abs(north) < 2.0 and pos.relative_altitude_m < 0.5, log


# ---- the classic gRPC MAVSDK-Python (PyPI `mavsdk-grpc`, spawns its bundled mavsdk_server) ----

def free_tcp_port():
    import socket
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


async def fly_mission_grpc(api_port, log):
    from mavsdk_grpc import System
    from mavsdk_grpc.mission import MissionItem as GItem, MissionPlan as GPlan
    from mavsdk_grpc.telemetry import FlightMode as GMode

    async def gfirst(stream, predicate, timeout_s):
        return await first(stream, predicate, timeout_s)

    drone = System(port=free_tcp_port())
    try:
        connect = asyncio.ensure_future(drone.connect(system_address=f"udpin://0.0.0.0:{api_port}"))
        for _ in range(300):                         # mavsdk_server serves gRPC only after discovery
            await asyncio.sleep(0.1)
            proc = drone._server_process
            if proc is not None and proc.poll() is not None:
                connect.cancel()
                pytest.skip(f"mavsdk_server exited with {proc.returncode}")
            if connect.done():
                break
        await asyncio.wait_for(connect, 30)
        await gfirst(drone.core.connection_state(), lambda s: s.is_connected, 30)
        await gfirst(drone.telemetry.health_all_ok(), bool, 60)
        home = await gfirst(drone.telemetry.home(), lambda h: h.latitude_deg == h.latitude_deg, 20)
        nan = float("nan")
        items = [GItem(la, lo, 4.0, 3.0, True, nan, nan, GItem.CameraAction.NONE, nan, nan, 1.5, nan,
                       nan, GItem.VehicleAction.NONE)
                 for la, lo in [(it.latitude_deg, it.longitude_deg)
                                for it in ring_mission(home.latitude_deg, home.longitude_deg)]]
        await drone.mission.set_return_to_launch_after_mission(False)
        await drone.mission.upload_mission(GPlan(items))
        await drone.action.arm()
        await drone.mission.start_mission()
        seen = set()

        def progress(p):
            seen.add(p.current)
            log.append((p.current, p.total))
            return p.total == len(items) and p.current == p.total
        await gfirst(drone.mission.mission_progress(), progress, 80)
        assert await drone.mission.is_mission_finished()
        await drone.action.return_to_launch()
        await gfirst(drone.telemetry.flight_mode(), lambda fm: fm == GMode.RETURN_TO_LAUNCH, 10)
        await gfirst(drone.telemetry.in_air(), lambda air: not air, 80)
        await gfirst(drone.telemetry.armed(), lambda armed: not armed, 30)
        pos = await gfirst(drone.telemetry.position(), lambda p: True, 5)
        return seen, home, pos
    finally:
        drone._stop_mavsdk_server()


def mavsdk_server_or_skip():
    """Skip unless mavsdk_grpc imports and its bundled mavsdk_server runs (`--help`)."""
    import subprocess
    from pathlib import Path
    grpc_pkg = pytest.importorskip("mavsdk_grpc", reason="pip install mavsdk-grpc (classic gRPC MAVSDK-Python)")
    server = Path(grpc_pkg.__file__).parent / "bin" / "mavsdk_server"
    if not server.is_file():
        pytest.skip(f"no bundled mavsdk_server at {server}")
    try:
        subprocess.run([str(server), "--help"], capture_output=True, timeout=10)
    except (OSError, subprocess.TimeoutExpired) as exc:
        pytest.skip(f"mavsdk_server does not start: {exc}")


@pytest.mark.slow
@pytest.mark.filterwarnings("ignore::DeprecationWarning")      # mavsdk_grpc's importlib.resources.path
def test_mavsdk_grpc_mission_10_waypoints_rtl_land_disarm(tmp_path):
    mavsdk_server_or_skip()
    log = []
    run = Sitl(tmp_path, firmware_args=["--wipe"], speed="4")
    try:
        seen, home, pos = asyncio.run(asyncio.wait_for(fly_mission_grpc(run.api_port, log), 85))
    finally:
        run.stop()
    assert seen >= set(range(1, 11)), log
    north = (pos.latitude_deg - home.latitude_deg) * M_PER_DEG_LAT
    assert abs(north) < 2.0 and pos.relative_altitude_m < 0.5
