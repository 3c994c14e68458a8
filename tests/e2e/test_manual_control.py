"""Issue 14, a joystick over the real processes: pymavlink sends MANUAL_CONTROL at 50 Hz (as
QGroundControl does with a joystick) to a vehicle paced to the wall clock, arms it by stick
(throttle low, yaw right for COM_RC_ARM_HYST), takes off by command into POSCTL (the first
joystick input selected it on the ground, as PX4), pushes the pitch stick forward for 3 s (the
vehicle flies north near MPC_XY_VEL_MAX), centres it (it brakes and holds), then stops sending:
the RC-loss failsafe (COM_RC_LOSS_T 0.5 s, NAV_RCL_ACT 2) says so, switches to AUTO.RTL and the
vehicle lands at home."""
import math
import threading
import time

import pytest

from firmware_py.gcs import px4_modes
from tests.e2e.sitl_run import Sitl
from tests.ground_station import M, GroundStation

pytestmark = pytest.mark.slow


class Joystick:
    """MANUAL_CONTROL at 50 Hz of wall time from a thread, on the ground station's connection."""

    def __init__(self, gs: GroundStation):
        self.gs, self.axes, self.on = gs, (0, 0, 500, 0), True
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, daemon=True)
        self._thread.start()

    def _run(self):
        while not self._stop.wait(0.02):
            if self.on:
                x, y, z, r = self.axes
                self.gs.conn.mav.manual_control_send(self.gs.target, x, y, z, r, 0)

    def close(self):
        self._stop.set()
        self._thread.join(2.0)


class Watch:
    """What the vehicle says while the test waits: STATUSTEXTs, its mode, its position."""

    def __init__(self, gs: GroundStation):
        self.gs, self.texts, self.mode, self.armed, self.pos = gs, [], None, False, None

    def run(self, seconds, until=None):
        deadline = time.monotonic() + seconds
        while time.monotonic() < deadline:
            msg = self.gs.recv(timeout_s=0.2)
            if msg is None:
                continue
            kind = msg.get_type()
            if kind == "STATUSTEXT" and msg.text:
                self.texts.append(msg.text)
            elif kind == "HEARTBEAT" and msg.type == M.MAV_TYPE_QUADROTOR:
                self.mode = px4_modes.decode(msg.custom_mode)
                self.armed = bool(msg.base_mode & M.MAV_MODE_FLAG_SAFETY_ARMED)
            elif kind == "LOCAL_POSITION_NED":
                self.pos = (msg.x, msg.y, msg.z, msg.time_boot_ms * 1e-3)
            if until is not None and until():
                return True
        return until is None


POSCTL = (px4_modes.MAIN["POSCTL"], 0)
RTL = (px4_modes.MAIN["AUTO"], px4_modes.AUTO_SUB["RTL"])


def test_joystick_arms_flies_posctl_and_its_loss_returns_the_vehicle(tmp_path):
    run = Sitl(tmp_path, firmware_args=["--wipe", "--param", "RTL_RETURN_ALT=3"], speed="1")
    gs = GroundStation(run.gcs_port, target_system=run.instance + 1)
    stick = None
    try:
        gs.wait_heartbeat(60)
        w = Watch(gs)
        stick = Joystick(gs)
        # arm by stick: the gesture held 1 s; retried (centred between) until the prearm checks pass
        deadline = time.monotonic() + 60
        while not w.armed:
            assert time.monotonic() < deadline, f"never armed by stick: {w.texts[-5:]}"
            stick.axes = (0, 0, 0, 1000)
            w.run(1.6, until=lambda: w.armed)
            if not w.armed:
                stick.axes = (0, 0, 500, 0)
                w.run(0.3)
        stick.axes = (0, 0, 500, 0)
        assert "Armed" in w.texts and w.mode == POSCTL
        ack = gs.takeoff(3.0)
        assert ack.result == M.MAV_RESULT_ACCEPTED
        assert w.run(40, until=lambda: "Takeoff complete, holding" in w.texts), w.texts[-5:]
        w.run(2.0)
        assert w.mode == POSCTL
        n0, e0, d0, t0 = w.pos
        # full forward for 3 s (heading north after the take-off: the vehicle faces where it armed)
        stick.axes = (1000, 0, 500, 0)
        w.run(3.0)
        n1, e1, d1, t1 = w.pos
        stick.axes = (0, 0, 500, 0)
        pushed_m = math.hypot(n1 - n0, e1 - e0)
        vmax = 4.0                                    # MPC_XY_VEL_MAX
        assert 4.0 < pushed_m < vmax * (t1 - t0) + 0.5, (pushed_m, t1 - t0)
        assert abs(d1 - d0) < 0.5                     # centred throttle: the altitude held
        w.run(5.0)                                    # braked: holds where it stopped
        n2, e2, d2, _ = w.pos
        w.run(2.0)
        n3, e3, d3, _ = w.pos
        assert math.dist((n2, e2, d2), (n3, e3, d3)) < 0.3 and w.mode == POSCTL
        braked_m = math.hypot(n2 - n1, e2 - e1)
        # the joystick stops: RC loss after COM_RC_LOSS_T -> NAV_RCL_ACT 2 (return)
        stick.on = False
        assert w.run(5.0, until=lambda: w.mode == RTL), (w.mode, w.texts[-5:])
        assert "Failsafe: manual control lost, returning to launch" in w.texts
        assert w.run(60, until=lambda: not w.armed), w.texts[-5:]
        nh, eh, _, _ = w.pos
        assert math.hypot(nh, eh) < 1.0, (nh, eh)     # landed at home (where it armed: 0, 0)
        print(f"pushed {pushed_m:.2f} m in {t1 - t0:.2f} s, braked {braked_m:.2f} m, landed {math.hypot(nh, eh):.2f} m from home")
    finally:
        if stick is not None:
            stick.close()
        gs.close()
        run.stop()
