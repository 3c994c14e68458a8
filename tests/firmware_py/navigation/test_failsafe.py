"""The failsafes (navigation/failsafe.py) and what the commander does about them."""
import pytest

from firmware_py.messages import StateEstimate
from firmware_py.navigation.failsafe import Action, Failsafe, FailsafeMonitor
from firmware_py.navigation.modes import NavState, Outcome
from tests.firmware_py.navigation.helpers import make, inspection, fly_mission, FakeParams


def test_link_loss_starts_rtl_after_com_dl_loss_t_only_once_a_gcs_was_seen():
    m, cmd, sim = fly_mission(inspection(1, alt=3.0), COM_DL_LOSS_T=5)
    sim.run(20)
    assert cmd.nav is not NavState.RTL              # no GCS ever: no link-loss failsafe
    cmd.gcs_heartbeat(sim.t_us)
    sim.run(6)
    assert cmd.nav is not NavState.RTL              # one heartbeat is not a connected GCS
    cmd.gcs_heartbeat(sim.t_us - 1_000_000)
    cmd.gcs_heartbeat(sim.t_us)
    sim.run(4.9)
    assert cmd.nav is not NavState.RTL and cmd.failsafe is None
    sim.run(0.2)
    assert cmd.nav is NavState.RTL and cmd.failsafe == "GCS link lost"
    assert any("GCS link lost" in t for t in sim.texts)
    cmd.gcs_heartbeat(sim.t_us)
    assert cmd.failsafe is None and cmd.nav is NavState.RTL   # PX4 keeps returning

def test_link_loss_on_the_ground_does_nothing():
    cmd, sim = make((), COM_DL_LOSS_T=5)
    cmd.gcs_heartbeat(0)
    cmd.arm()
    sim.run(10)
    assert cmd.nav is NavState.IDLE and cmd.failsafe is None

def test_low_battery_returns_and_critical_battery_lands():
    m, cmd, sim = fly_mission(inspection(3, alt=4.0))
    sim.run(15)
    cmd.battery(0.14)
    sim.run(1.0)
    assert cmd.nav is NavState.MISSION              # debounced
    sim.run(1.5)
    assert cmd.nav is NavState.RTL and "battery low" in cmd.failsafe
    assert m.mission_state == 4                     # paused
    cmd.battery(0.06)
    sim.run(2.5)
    assert cmd.nav is NavState.LAND and "battery critical" in cmd.failsafe
    assert sim.run(100, until=lambda: not cmd.armed)

def test_low_battery_blocks_arming():
    cmd, sim = make()
    cmd.battery(0.1)
    assert cmd.arm().outcome is Outcome.DENIED

@pytest.mark.parametrize("param, value", [("GF_MAX_HOR_DIST", 30.0), ("GF_MAX_VER_DIST", 7.0)])
def test_a_geofence_breach_returns_to_launch(param, value):
    m, cmd, sim = fly_mission(inspection(5, alt=5.0), RTL_RETURN_ALT=20.0)
    cmd.params.values[param] = value             # closed in flight (a mission crossing it is refused at the start)
    assert sim.run(200, until=lambda: cmd.nav is NavState.RTL)
    assert cmd.failsafe == "geofence breached"
    assert sim.run(300, until=lambda: not cmd.armed)
    if param == "GF_MAX_VER_DIST":                  # RTL stays under the fence's ceiling
        assert max(-r.pos_ned_m[2] for _, r in sim.refs) < value + 0.5

@pytest.mark.parametrize("action, nav", [(0, NavState.MISSION), (1, NavState.LOITER), (3, NavState.LAND)])
def test_nav_dll_act_chooses_what_link_loss_does(action, nav):
    m, cmd, sim = fly_mission(inspection(3, alt=3.0), COM_DL_LOSS_T=5, NAV_DLL_ACT=action)
    cmd.gcs_heartbeat(sim.t_us - 1_000_000)
    cmd.gcs_heartbeat(sim.t_us)
    sim.run(6)
    assert cmd.nav is nav
    assert (cmd.failsafe == "GCS link lost") == (action != 0)

def test_gf_action_warning_only_keeps_flying_the_mission():
    m, cmd, sim = fly_mission(inspection(5, alt=5.0), GF_MAX_HOR_DIST=30.0, GF_ACTION=1)
    assert sim.run(200, until=lambda: any("geofence breached (warning only)" in t for t in sim.texts))
    assert cmd.nav is NavState.MISSION and cmd.failsafe is None


# ---------------------------------------------------------------------------- the monitor on its own
def estimate_at(t_us, pos=(0.0, 0.0, -5.0)):
    return StateEstimate(t_us, pos, (0.0, 0.0, 0.0), (0.0, 0.0, 0.0), (0.0, 0.0, 0.0), (0.0, 0.0, 0.0),
                         (0.0, 0.0, 0.0), None, True)


def test_the_monitor_decides_link_loss_once_and_a_heartbeat_ends_it():
    p, home = FakeParams(COM_DL_LOSS_T=5), (0.0, 0.0, 0.0)
    mon = FailsafeMonitor()
    assert not mon.heartbeat(0, 5) and not mon.heartbeat(1_000_000, 5)
    assert mon.check(estimate_at(6_000_000), p, home) == []
    assert mon.check(estimate_at(6_000_001), p, home) == [Failsafe("GCS link lost", Action.RTL)]
    assert mon.reason == "GCS link lost"
    assert mon.check(estimate_at(7_000_000), p, home) == []           # decided once
    assert mon.heartbeat(7_000_000, 5) and mon.reason is None


def test_a_warning_only_geofence_is_no_failsafe_in_force():
    mon = FailsafeMonitor()
    got = mon.check(estimate_at(0, pos=(40.0, 0.0, -5.0)), FakeParams(GF_MAX_HOR_DIST=30.0, GF_ACTION=1), (0, 0, 0))
    assert [f.action for f in got] == [Action.WARN] and mon.reason is None


def test_a_missing_geofence_parameter_is_an_error_not_a_fence_turned_off():
    p = FakeParams()
    del p.values["GF_MAX_HOR_DIST"]
    with pytest.raises(KeyError):
        FailsafeMonitor().check(estimate_at(0), p, (0.0, 0.0, 0.0))
