"""MANUAL_CONTROL reaches the commander as PX4 reads it, and bad or foreign input never does."""
import pytest

from firmware_py.navigation.modes import NavState
from quadsitl_common.mavlink_udp import mavlink as M
from tests.firmware_py.gcs.fakes import Bench, of_type


@pytest.fixture
def b():
    bench = Bench()
    bench.sticks = []
    bench.commander.manual_control = lambda sticks, now: bench.sticks.append((sticks, now))
    return bench


def manual(b, x=0, y=0, z=500, r=0, buttons=0, target=1):
    b.send(b.client.manual_control_encode(target, x, y, z, r, buttons))
    return b.tick()


def test_axes_are_scaled_as_px4_reads_them(b):
    manual(b, x=1000, y=-500, z=250, r=-1000, buttons=0b101)
    (s, now), = b.sticks
    assert (s.pitch, s.roll, s.throttle, s.yaw, s.buttons) == (1.0, -0.5, 0.25, -1.0, 5)
    assert now == b.clock.t_us
    manual(b, target=0)                     # to every system: taken
    assert len(b.sticks) == 2 and b.sticks[1][0].throttle == 0.5


def test_another_systems_joystick_is_ignored_silently(b):
    out = manual(b, x=1000, target=2)
    assert b.sticks == [] and of_type(out, "STATUSTEXT") == []
    assert b.gcs.bad == {}


@pytest.mark.parametrize("axes, what", [
    (dict(x=1001), "x outside -1000..1000"), (dict(y=-1001), "y outside -1000..1000"),
    (dict(z=-1), "z outside 0..1000"), (dict(z=1001), "z outside 0..1000"),
    (dict(r=-32768), "r outside -1000..1000")])
def test_an_axis_out_of_range_refuses_the_whole_message_with_the_reason(b, axes, what):
    out = manual(b, **axes)
    assert b.sticks == []
    texts = [t.text for t in of_type(out, "STATUSTEXT")] + [t.text for t in of_type(b.tick(), "STATUSTEXT")]
    assert any(what in t for t in texts), texts
    assert sum(b.gcs.bad.values()) == 1
    manual(b, **axes)                                   # counted again, said once
    assert sum(b.gcs.bad.values()) == 2 and b.sticks == []


def test_an_axis_not_sent_int16_max_is_centred(b):
    manual(b, x=32767, y=32767, z=32767, r=32767)
    (s, _), = b.sticks
    assert (s.pitch, s.roll, s.throttle, s.yaw) == (0.0, 0.0, 0.5, 0.0)


@pytest.mark.parametrize("mode, taken", [(0, False), (1, True), (2, True), (3, True), (4, False)])
def test_com_rc_in_mode_off_or_rc_only_ignores_the_joystick(b, mode, taken):
    assert b.params.set("COM_RC_IN_MODE", mode)[0]
    manual(b, x=300)
    assert bool(b.sticks) is taken


def test_do_set_mode_altctl_reaches_the_commander(b):
    base = M.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED
    b.command(M.MAV_CMD_DO_SET_MODE, base, 2, 0)
    assert ("set_mode", NavState.ALTCTL) in b.commander.calls
