"""MAVSDK (4.x native binding) offboard against the real processes, the shapes of MAVSDK's own
examples: arm, an initial setpoint, offboard.start() from the ground; position NED (a 5 m square at
5 m), velocity NED (a leg north, then east), velocity body (forward, then a yaw); offboard.stop();
land. The track is checked against LOCAL_POSITION_NED (MAVSDK's position_velocity_ned). And the
attitude form (SET_ATTITUDE_TARGET), flown by the default table's state feedback (one full12i
entry, no attitude6), the ISMC and the PID: -5 deg pitch for 2 s with thrust 0.5 (MPC_THR_HOVER:
the hover, flown open loop as PX4 flies it) moves it north at about the same altitude, then level,
stop, land. And the rates form (set_attitude_rate: body rates + thrust): 30 deg/s of yaw at 0.5
turns it ~90 deg in 3 s at about the same height."""
import asyncio
import math

import pytest

from tests.e2e.sitl_run import Sitl

pytest.importorskip("mavsdk.asyncio", reason="pip install mavsdk (the 4.x native binding)")
from mavsdk.asyncio import ComponentType, Configuration, Mavsdk  # noqa: E402
from mavsdk.asyncio.plugins.action import ActionAsync  # noqa: E402
from mavsdk.asyncio.plugins.offboard import OffboardAsync  # noqa: E402
from mavsdk.asyncio.plugins.param import ParamAsync  # noqa: E402
from mavsdk.asyncio.plugins.telemetry import TelemetryAsync  # noqa: E402
from mavsdk.plugins.offboard import (Attitude, AttitudeRate, PositionNedYaw,  # noqa: E402
                                     VelocityBodyYawspeed, VelocityNedYaw)

pytestmark = [pytest.mark.e2e, pytest.mark.slow]   # paced to the wall clock: see SPEED


async def first(stream, predicate, timeout_s):
    async def run():
        async for value in stream:
            if predicate(value):
                return value
    return await asyncio.wait_for(run(), timeout_s)


class Track:
    """The latest LOCAL_POSITION_NED, heading and pitch, kept by background subscriptions."""

    def __init__(self, tel):
        self.pos, self.yaw_deg, self.pitch_deg = None, None, None
        self.tasks = [asyncio.ensure_future(self._pos(tel)), asyncio.ensure_future(self._yaw(tel)),
                      asyncio.ensure_future(self._pitch(tel))]

    async def _pitch(self, tel):
        async for a in tel.subscribe_attitude_euler():
            self.pitch_deg = a.pitch_deg

    async def _pos(self, tel):
        async for pv in tel.subscribe_position_velocity_ned():
            self.pos = (pv.position.north_m, pv.position.east_m, pv.position.down_m)

    async def _yaw(self, tel):
        async for h in tel.subscribe_heading():
            self.yaw_deg = h.heading_deg

    async def until_near(self, target, tol_m, timeout_s):
        async def run():
            while self.pos is None or math.dist(self.pos, target) > tol_m:
                await asyncio.sleep(0.05)
        await asyncio.wait_for(run(), timeout_s)

    async def until_settled(self, target, tol_m, for_s, timeout_s):
        """Within tol_m of target for for_s (wall) without a break (a PID's climb overshoots)."""
        async def run():
            inside = 0.0
            while inside < for_s:
                await asyncio.sleep(0.05)
                near = self.pos is not None and math.dist(self.pos, target) <= tol_m
                inside = inside + 0.05 if near else 0.0
        await asyncio.wait_for(run(), timeout_s)


async def fly(api_port, log):
    cfg = Configuration.create_with_component_type(ComponentType.GROUND_STATION)
    async with Mavsdk(cfg) as m:
        await m.add_any_connection(f"udpin://0.0.0.0:{api_port}")
        system = await m.first_autopilot(timeout_s=30.0)
        tel, act, off = TelemetryAsync(system), ActionAsync(system), OffboardAsync(system)
        await first(tel.subscribe_health_all_ok(), bool, 60)
        track = Track(tel)
        await act.arm()
        await off.set_position_ned(PositionNedYaw(0.0, 0.0, 0.0, 0.0))      # the initial setpoint
        await off.start()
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
        await off.stop()
        await act.land()
        await first(tel.subscribe_armed(), lambda armed: not armed, 120)
        for t in track.tasks:
            t.cancel()
    return log


SPEED = 1        # the waits are wall-clock sleeps: at --speed 4 a loaded machine ran the lockstep
                 # slower than 4x and the legs came out short (CI flakes); 1x keeps sim time = wall time


@pytest.mark.slow
def test_mavsdk_offboard_position_square_velocity_ned_velocity_body_then_land(tmp_path):
    run = Sitl(tmp_path, firmware_args=["--wipe"], speed=str(SPEED))
    log = []
    try:
        asyncio.run(asyncio.wait_for(fly(run.api_port, log), 180))
    finally:
        run.stop()
    corners = [entry for entry in log if entry[0] == "corner"]
    assert len(corners) == 5                                    # every corner of the square reached
    _, start, mid, end = next(e for e in log if e[0] == "velocity ned")
    # legs last a wall-clock time at --speed 4; under load the lockstep runs slower than 4x and a
    # leg is shorter, so the bounds are on direction and order of magnitude
    assert 1.0 < mid[0] - start[0] < 5.5 and abs(mid[1] - start[1]) < 0.6     # 1 m/s north
    assert 1.0 < end[1] - mid[1] < 5.5 and abs(end[0] - mid[0]) < 1.5         # then east
    assert abs(end[2] - start[2]) < 0.5                         # at the same altitude
    _, b0, b1, yaw0, yaw1 = next(e for e in log if e[0] == "velocity body")
    assert b1[0] - b0[0] > 1.0 and abs(b1[1] - b0[1]) < 1.0     # forward was north
    turned = (yaw1 - yaw0 + 540.0) % 360.0 - 180.0
    assert 30.0 < turned < 130.0                                # 3 s (wall / 4) at 30 deg/s, to the right


async def fly_attitude(api_port, log, ctrl_type):
    cfg = Configuration.create_with_component_type(ComponentType.GROUND_STATION)
    async with Mavsdk(cfg) as m:
        await m.add_any_connection(f"udpin://0.0.0.0:{api_port}")
        system = await m.first_autopilot(timeout_s=30.0)
        tel, act, off = TelemetryAsync(system), ActionAsync(system), OffboardAsync(system)
        await first(tel.subscribe_health_all_ok(), bool, 60)
        track = Track(tel)
        await ParamAsync(system).set_param_int("CTRL_TYPE", ctrl_type)    # the law built at arming
        await act.arm()
        await off.set_position_ned(PositionNedYaw(0.0, 0.0, -5.0, 0.0))
        await off.start()
        await track.until_settled((0.0, 0.0, -5.0), 0.2, 1.0 / SPEED, 60)
        start = track.pos
        # MAVSDK's attitude form (SET_ATTITUDE_TARGET): thrust 0.5 = MPC_THR_HOVER, open loop
        await off.set_attitude(Attitude(0.0, -5.0, 0.0, 0.5))
        pitches = []
        for _ in range(20):                                # 2 s, pitch sampled every 0.1 s
            await asyncio.sleep(0.1 / SPEED)
            pitches.append(track.pitch_deg)
        held = track.pos
        await off.set_attitude(Attitude(0.0, 0.0, 0.0, 0.5))
        await asyncio.sleep(1.0 / SPEED)
        log.append(("attitude", start, held, track.pos, pitches, track.pitch_deg))
        await off.stop()
        mode = await first(tel.subscribe_flight_mode(), lambda fm: fm.name != "OFFBOARD", 10)
        log.append(("after stop", mode.name))
        await act.land()
        await first(tel.subscribe_armed(), lambda armed: not armed, 120)
        for t in track.tasks:
            t.cancel()
    return log


@pytest.mark.parametrize("ctrl_type", [0, 1, 5], ids=["lqi-default-table", "ismc", "pid"])
def test_mavsdk_offboard_attitude_pitch_moves_north_then_level_stop_land(tmp_path, ctrl_type):
    run = Sitl(tmp_path, firmware_args=["--wipe"], speed=str(SPEED))
    log = []
    try:
        asyncio.run(asyncio.wait_for(fly_attitude(run.api_port, log, ctrl_type), 120))
    finally:
        run.stop()
    _, start, held, level, pitches, pitch_level = next(e for e in log if e[0] == "attitude")
    # 2 s nose down 5 deg (reached in about 1 s): north, and still going north once level
    # (nothing holds the horizontal position in attitude mode; LQI measured 0.54 m, then 0.88 m)
    assert held[0] - start[0] > 0.3
    assert level[0] - held[0] > 0.3
    assert abs(level[1] - start[1]) < 0.5
    assert abs(held[2] + 5.0) < 0.6 and abs(level[2] + 5.0) < 0.6    # the hover thrust: about the height
    assert max(abs(p + 5.0) for p in pitches[10:]) < 1.5     # the second second at -5 deg
    assert abs(pitch_level) < 1.5                    # then level
    assert next(e for e in log if e[0] == "after stop")[1] == "HOLD"


async def fly_rates(api_port, log):
    cfg = Configuration.create_with_component_type(ComponentType.GROUND_STATION)
    async with Mavsdk(cfg) as m:
        await m.add_any_connection(f"udpin://0.0.0.0:{api_port}")
        system = await m.first_autopilot(timeout_s=30.0)
        tel, act, off = TelemetryAsync(system), ActionAsync(system), OffboardAsync(system)
        await first(tel.subscribe_health_all_ok(), bool, 60)
        track = Track(tel)
        await act.arm()
        await off.set_position_ned(PositionNedYaw(0.0, 0.0, -5.0, 0.0))
        await off.start()
        await track.until_settled((0.0, 0.0, -5.0), 0.2, 1.0 / SPEED, 60)
        start, yaw0 = track.pos, track.yaw_deg
        # body rates + thrust (attitude ignored): yaw at 30 deg/s with the hover thrust
        await off.set_attitude_rate(AttitudeRate(0.0, 0.0, 30.0, 0.5))
        await asyncio.sleep(3.0 / SPEED)
        log.append(("rates", start, track.pos, yaw0, track.yaw_deg, track.pitch_deg))
        await off.stop()
        mode = await first(tel.subscribe_flight_mode(), lambda fm: fm.name != "OFFBOARD", 10)
        log.append(("after stop", mode.name))
        await act.land()
        await first(tel.subscribe_armed(), lambda armed: not armed, 120)
        for t in track.tasks:
            t.cancel()
    return log


def test_mavsdk_offboard_attitude_rate_yaws_at_30_deg_s_at_about_the_same_height(tmp_path):
    run = Sitl(tmp_path, firmware_args=["--wipe"], speed=str(SPEED))
    log = []
    try:
        asyncio.run(asyncio.wait_for(fly_rates(run.api_port, log), 120))
    finally:
        run.stop()
    _, start, end, yaw0, yaw1, pitch = next(e for e in log if e[0] == "rates")
    turned = (yaw1 - yaw0 + 540.0) % 360.0 - 180.0
    assert 30.0 < turned < 130.0                                # 3 s (wall / 4) at 30 deg/s, less the rise
    assert abs(end[2] - start[2]) < 0.6                         # the hover thrust: about the height
    assert abs(pitch) < 3.0                                     # roll and pitch rates 0: still level
    assert next(e for e in log if e[0] == "after stop")[1] == "HOLD"
