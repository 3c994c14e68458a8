"""The offboard flight of test_offboard_mavsdk.py, driven by the classic gRPC MAVSDK-Python (PyPI
`mavsdk-grpc`, which spawns its bundled mavsdk_server): arm, an initial setpoint, offboard.start();
position NED (a 5 m square at 5 m), velocity NED (a leg north, then east), velocity body (forward,
then a yaw), attitude (5 deg nose down for 2 s at the hover thrust, then level); offboard.stop();
land; disarmed. The track is checked against LOCAL_POSITION_NED
(telemetry position_velocity_ned). Skipped when mavsdk_grpc or its server binary is missing."""
import asyncio
import math

import pytest

from tests.e2e.sitl_run import Sitl

pytestmark = [pytest.mark.e2e, pytest.mark.slow,    # ~70 s: paced to the wall clock (SPEED)
              pytest.mark.filterwarnings("ignore::DeprecationWarning")]    # mavsdk_grpc's importlib.resources

SPEED = 1        # the waits are wall-clock sleeps: at --speed 4 a loaded machine ran the lockstep
                 # slower than 4x and the legs came out short; 1x keeps sim time = wall time


def free_tcp_port():
    import socket
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def mavsdk_server_or_skip():
    """Skip unless mavsdk_grpc imports and its bundled mavsdk_server runs (`--help`); kept here, not
    imported from test_gcs_mavsdk, which skips whole when the native 4.x binding is absent."""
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


async def first(stream, predicate, timeout_s):
    async def run():
        async for value in stream:
            if predicate(value):
                return value
    return await asyncio.wait_for(run(), timeout_s)


class Track:
    """The latest LOCAL_POSITION_NED, heading and flight mode, kept by background subscriptions."""

    def __init__(self, drone):
        self.pos, self.yaw_deg, self.modes = None, None, []
        tel = drone.telemetry
        self.tasks = [asyncio.ensure_future(self._pos(tel)), asyncio.ensure_future(self._yaw(tel)),
                      asyncio.ensure_future(self._mode(tel))]

    async def _pos(self, tel):
        async for pv in tel.position_velocity_ned():
            self.pos = (pv.position.north_m, pv.position.east_m, pv.position.down_m)

    async def _yaw(self, tel):
        async for h in tel.heading():
            self.yaw_deg = h.heading_deg

    async def _mode(self, tel):
        async for fm in tel.flight_mode():
            if not self.modes or self.modes[-1] != fm.name:
                self.modes.append(fm.name)

    async def until_near(self, target, tol_m, timeout_s):
        async def run():
            while self.pos is None or math.dist(self.pos, target) > tol_m:
                await asyncio.sleep(0.05)
        await asyncio.wait_for(run(), timeout_s)


async def connect(drone, api_port):
    """System.connect() returns only once mavsdk_server serves gRPC, i.e. after discovery."""
    task = asyncio.ensure_future(drone.connect(system_address=f"udpin://0.0.0.0:{api_port}"))
    for _ in range(300):
        await asyncio.sleep(0.1)
        proc = drone._server_process
        if proc is not None and proc.poll() is not None:
            task.cancel()
            pytest.skip(f"mavsdk_server exited with {proc.returncode}")
        if task.done():
            break
    await asyncio.wait_for(task, 30)
    await first(drone.core.connection_state(), lambda s: s.is_connected, 30)


async def fly(api_port, log):
    from mavsdk_grpc import System
    from mavsdk_grpc.offboard import Attitude, PositionNedYaw, VelocityBodyYawspeed, VelocityNedYaw

    drone = System(port=free_tcp_port())
    track = None
    try:
        await connect(drone, api_port)
        off, act = drone.offboard, drone.action
        await first(drone.telemetry.health_all_ok(), bool, 60)
        track = Track(drone)
        await act.arm()
        await off.set_position_ned(PositionNedYaw(0.0, 0.0, 0.0, 0.0))      # the initial setpoint
        await off.start()
        log.append(("active", await off.is_active()))
        # position NED: a 5 m square at 5 m
        square = [(0.0, 0.0, -5.0), (5.0, 0.0, -5.0), (5.0, 5.0, -5.0), (0.0, 5.0, -5.0), (0.0, 0.0, -5.0)]
        for corner in square:
            await off.set_position_ned(PositionNedYaw(*corner, 0.0))
            await track.until_near(corner, 0.3, 30)
            log.append(("corner", corner, track.pos))
        # velocity NED: 1 m/s north for 4 s, then 1 m/s east for 4 s, then stop
        start = track.pos
        await off.set_velocity_ned(VelocityNedYaw(1.0, 0.0, 0.0, 0.0))
        await asyncio.sleep(4.0 / SPEED)
        mid = track.pos
        await off.set_velocity_ned(VelocityNedYaw(0.0, 1.0, 0.0, 0.0))
        await asyncio.sleep(4.0 / SPEED)
        await off.set_velocity_ned(VelocityNedYaw(0.0, 0.0, 0.0, 0.0))
        await asyncio.sleep(2.0 / SPEED)
        log.append(("velocity ned", start, mid, track.pos))
        # velocity body: forward 1 m/s (heading 0: north), then turn at 30 deg/s in place
        body0 = track.pos
        await off.set_velocity_body(VelocityBodyYawspeed(1.0, 0.0, 0.0, 0.0))
        await asyncio.sleep(3.0 / SPEED)
        await off.set_velocity_body(VelocityBodyYawspeed(0.0, 0.0, 0.0, 30.0))
        yaw0 = track.yaw_deg
        await asyncio.sleep(3.0 / SPEED)
        await off.set_velocity_body(VelocityBodyYawspeed(0.0, 0.0, 0.0, 0.0))
        await asyncio.sleep(1.0 / SPEED)
        log.append(("velocity body", body0, track.pos, yaw0, track.yaw_deg))
        # attitude (SET_ATTITUDE_TARGET): back to heading 0 and 5 m, then 5 deg nose down for 2 s at
        # the hover thrust (0.5 = MPC_THR_HOVER): it goes north; then level
        await off.set_position_ned(PositionNedYaw(*track.pos[:2], -5.0, 0.0))
        await asyncio.sleep(3.0 / SPEED)
        att0 = track.pos
        await off.set_attitude(Attitude(0.0, -5.0, 0.0, 0.5))
        await asyncio.sleep(2.0 / SPEED)
        await off.set_attitude(Attitude(0.0, 0.0, 0.0, 0.5))
        await asyncio.sleep(1.0 / SPEED)
        log.append(("attitude", att0, track.pos))
        await off.stop()
        log.append(("active after stop", await off.is_active()))
        await act.land()
        await first(drone.telemetry.armed(), lambda armed: not armed, 120)
        log.append(("landed", track.pos, list(track.modes)))
    finally:
        if track is not None:
            for t in track.tasks:
                t.cancel()
        drone._stop_mavsdk_server()
    return log


def test_mavsdk_grpc_offboard_position_square_velocity_ned_velocity_body_then_land(tmp_path):
    mavsdk_server_or_skip()
    run = Sitl(tmp_path, firmware_args=["--wipe"], speed=str(SPEED))
    log = []
    try:
        asyncio.run(asyncio.wait_for(fly(run.api_port, log), 180))
    finally:
        run.stop()
    print(*log, sep="\n")
    entries = {e[0]: e for e in log}
    assert entries["active"][1] is True and entries["active after stop"][1] is False, log
    corners = [e for e in log if e[0] == "corner"]
    assert len(corners) == 5                                    # every corner of the square reached
    for _, target, pos in corners:
        assert math.dist(target, pos) < 0.5
    _, start, mid, end = entries["velocity ned"]
    # the legs last a wall-clock time (asyncio.sleep) at --speed 4: under load the lockstep runs
    # slower than 4x and a leg is shorter (2.3 m measured instead of 3.2-3.9 m), so the bounds are
    # on direction and order of magnitude
    assert 1.0 < mid[0] - start[0] < 5.5 and abs(mid[1] - start[1]) < 0.6     # 1 m/s north
    assert 1.0 < end[1] - mid[1] < 5.5 and abs(end[0] - mid[0]) < 1.5         # then east
    assert abs(end[2] - start[2]) < 0.5                         # at the same altitude
    _, b0, b1, yaw0, yaw1 = entries["velocity body"]
    assert b1[0] - b0[0] > 1.0 and abs(b1[1] - b0[1]) < 1.0     # forward was north
    turned = (yaw1 - yaw0 + 540.0) % 360.0 - 180.0
    assert 30.0 < turned < 130.0                                # 3 s (wall / 4) at 30 deg/s, to the right
    _, a0, a1 = entries["attitude"]
    assert a1[0] - a0[0] > 0.5 and abs(a1[1] - a0[1]) < 0.6     # nose down at heading 0: north
    assert abs(a1[2] - a0[2]) < 0.7                             # the hover thrust: about the height
    _, landed, modes = entries["landed"]
    assert landed[2] > -0.5                                     # on the ground where it stopped
    assert "OFFBOARD" in modes and modes[-1] != "OFFBOARD", modes
