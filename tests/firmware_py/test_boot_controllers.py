"""Every CTRL_TYPE is built from the parameters at arming, flies, and an unbuildable one is refused.

Seed 000 ch. 5's family (quadsitl_common/controllers.py): the prearm check designs the linear
cascade from the parameters at the loop period and refuses one that the sampled loop would not
hold, with the reason in a STATUSTEXT; an armed vehicle keeps the law it flies.
"""
import io
import time

import pytest
from pymavlink.dialects.v20 import common as M

from firmware_py import boot
from firmware_py.control.ismc import Ismc
from firmware_py.control.scheduled import ScheduledStateFeedback
from gcs_tools.inprocess import InProcessVehicle
from quadsitl_common.controllers import CTRL_TYPE_NAMES, VARIANTS, controller_settings
from tests.firmware_py.test_boot import booted

TAKEOFF_M = 2.0


def linear_cascade():
    from firmware_py.control.linear_cascade import LinearCascade
    return LinearCascade


@pytest.fixture
def vehicle_params():
    _, _, params, _ = booted()
    model = boot.vehicle_model(params)
    return params, model, boot.GainTable(boot.default_gain_table(params, model, 400))


def apply(params, name):
    for item in controller_settings(name):
        key, value = item.split("=")
        assert params.set(key, int(value))[0]


@pytest.mark.parametrize("name", sorted(VARIANTS))
def test_every_variant_builds_from_the_default_parameters(vehicle_params, name):
    params, model, gains = vehicle_params
    apply(params, name)
    assert boot.controller_problem(params, gains) is None
    law = boot.build_controller(params, model, gains, 400)
    ctrl = params.get("CTRL_TYPE")
    expected = {0: ScheduledStateFeedback, 1: Ismc, 2: Ismc}.get(ctrl) or linear_cascade()
    assert isinstance(law, expected)
    if ctrl == 2:
        assert law.switching == ("sgn", "sat", "tanh")[params.get("ISMC_SWITCH")]


def test_smc_is_the_ismc_without_its_integral(vehicle_params):
    from firmware_py.messages import Reference
    from tests.firmware_py.control.estimates import est
    params, model, gains = vehicle_params
    out = {}
    for name in ("ismc", "smc"):
        apply(params, name)
        law = boot.build_controller(params, model, gains, 400)
        law.armed = True
        for k in range(400):            # 1 s held 0.3 m north of the reference
            v = law.update(est(pos=(0.3, 0.0, -2.0), time_us=2500 * k), Reference((0.0, 0.0, -2.0))).volts_v
        out[name] = v[0] - v[2]           # front minus back: how hard it pitches back south
    assert out["ismc"] > out["smc"] > 0.0   # the integral surface pushes harder and harder


def test_the_drag_parameter_reaches_every_law(vehicle_params):
    params, model, gains = vehicle_params
    assert params.set("VEH_DRAG", 0.25)[0]
    for name in ("lqr", "ismc", "pd"):
        apply(params, name)
        law = boot.build_controller(params, model, gains, 400)
        assert law.drag_per_kg == pytest.approx(0.25 / model.mass_kg), name


def test_an_unstable_pid_opt_tuning_is_refused_naming_the_type_and_the_loop(vehicle_params):
    params, model, gains = vehicle_params
    apply(params, "pid-opt")
    assert params.set("PIDO_K", 0.001)[0]           # in range, but the sampled loop does not hold
    why = boot.controller_problem(params, gains)
    assert why.startswith("Preflight Fail: ") and "CTRL_TYPE 6" in why and "attitude loop" in why
    assert "400 Hz" in why and "|z| = " in why
    with pytest.raises(ValueError, match="CTRL_TYPE 6"):
        boot.build_controller(params, model, gains, 400)
    assert params.set("PIDO_K", 153.27)[0]
    assert boot.controller_problem(params, gains) is None


def test_a_spec_faster_than_the_loop_can_sample_is_refused(vehicle_params):
    params, _, gains = vehicle_params
    apply(params, "lead")
    assert params.set("LIN_RATE_MAX", 1000.0)[0] and params.set("LIN_ATT_STEP", 1.0)[0]   # w_n ~ 2250 rad/s
    why = boot.controller_problem(params, gains)
    assert why is not None and why.startswith("Preflight Fail: lead (CTRL_TYPE 4)") and "400 Hz" in why, why


def test_a_design_the_rule_cannot_build_is_named_as_such():
    kind, spec, mult, pido = "pid", (75.0, 25.0, 0.1, 10.0), 1.0, (153.27, 2.238, 0.09211, 10.53)
    design, why = boot._linear_design(kind, spec, mult, pido, 400)       # a pole on the double zero
    assert design is None and why.startswith("PID (double zero) (CTRL_TYPE 5) cannot be designed"), why


def test_the_observer_is_refused_on_laws_with_their_own_integral_action(vehicle_params):
    params, _, gains = vehicle_params
    for name, label in (("lqr", "CTRL_TYPE 0"), ("ismc", "CTRL_TYPE 1"), ("smc", "CTRL_TYPE 2")):
        apply(params, name)
        assert params.set("CTRL_DOB", 1)[0]
        why = boot.controller_problem(params, gains)
        assert "CTRL_DOB" in why and "PD/lead/PID" in why and label in why
    apply(params, "pid-dob")
    assert boot.controller_problem(params, gains) is None


def test_the_prearm_check_is_cheap_enough_for_every_status_message(vehicle_params):
    params, _, gains = vehicle_params
    apply(params, "pid")
    boot.controller_problem(params, gains)
    t0 = time.perf_counter()
    for _ in range(100):
        assert boot.controller_problem(params, gains) is None
    assert (time.perf_counter() - t0) / 100 < 1e-3       # cached by value: no eigenvalues each time


def test_the_check_follows_the_loop_rate(vehicle_params):
    params, _, gains = vehicle_params
    apply(params, "pid-opt")
    assert params.set("PIDO_K", 0.001)[0]
    assert "400 Hz" in boot.controller_problem(params, gains)
    assert "200 Hz" in boot.controller_problem(params, gains, loop_hz=200)


# ---------------------------------------------------------------- in process
class TextLink:
    """A GCS link that keeps the STATUSTEXTs the vehicle sends."""
    name = "texts"

    def __init__(self):
        self.mav = M.MAVLink(None)
        self.texts: list[str] = []
        self._chunks: dict[int, str] = {}

    def send(self, data: bytes) -> None:
        for msg in self.mav.parse_buffer(data) or []:
            if msg.get_type() != "STATUSTEXT":
                continue
            if msg.id == 0:                    # MAVLink 2: a long text comes in 50-character chunks
                self.texts.append(msg.text)
                continue
            text = self._chunks.get(msg.id, "") + msg.text
            if len(msg.text) < 50:
                self.texts.append(text)
                self._chunks.pop(msg.id, None)
            else:
                self._chunks[msg.id] = text

    def receive(self, max_datagrams: int = 1 << 16) -> list[bytes]:
        return []

    def close(self) -> None:
        pass


def fly(settings, commands, duration_s):
    link = TextLink()
    args = ["--wipe", "--commands", commands, *(f"--param={s}" for s in settings)]
    v = InProcessVehicle(firmware_args=args, gcs_links=False, make_links=lambda sysid: [link], log=io.StringIO())
    try:
        v.run(duration_s)
        return v, v.truth(), link.texts
    finally:
        v.close()


@pytest.mark.parametrize("ctrl", sorted(CTRL_TYPE_NAMES))
def test_every_ctrl_type_takes_off_and_hovers_in_process(ctrl):
    # the linear laws' translational loop is LIN_SLOW (10) times slower than the attitude's
    # (seed 000 sec. 5.1.2): they settle on the climb in about 10 s, with 15-35 % overshoot
    v, truth, texts = fly([f"CTRL_TYPE={ctrl}"], f"1:arm;1.5:takeoff {TAKEOFF_M}", 14.0)
    law = v.firmware.vehicle.controller
    assert type(law).__name__ == {0: "ScheduledStateFeedback", 1: "Ismc", 2: "Ismc"}.get(ctrl, "LinearCascade")
    assert "Armed" in texts, texts
    assert -truth["d_m"].min() < 2 * TAKEOFF_M
    hover = truth["time_s"] > 12.0
    height = -truth["d_m"][hover]
    assert abs(height.mean() - TAKEOFF_M) < 0.3 and height.min() > TAKEOFF_M - 0.3, (ctrl, height.min())
    assert abs(truth["n_m"][hover]).max() < 0.3 and abs(truth["e_m"][hover]).max() < 0.3


def test_an_unstable_tuning_is_refused_at_arming_with_the_reason_in_a_statustext():
    v, truth, texts = fly(["CTRL_TYPE=6", "PIDO_K=0.001"], f"1:arm;1.5:takeoff {TAKEOFF_M}", 3.0)
    assert not v.firmware.vehicle.commander.armed
    refusal = [t for t in texts if t.startswith("Preflight Fail:")]
    assert refusal and "CTRL_TYPE 6" in refusal[0] and "unstable" in refusal[0], texts
    assert "Armed" not in texts
    assert truth["d_m"].min() > -0.05                     # it never left the ground


def test_an_armed_vehicle_keeps_its_law_when_the_parameters_become_unbuildable():
    link = TextLink()
    v = InProcessVehicle(firmware_args=["--wipe", "--commands", f"1:arm;1.5:takeoff {TAKEOFF_M}", "--param=CTRL_TYPE=6"],
                         gcs_links=False, make_links=lambda sysid: [link], log=io.StringIO())
    try:
        v.run(6.0)
        fw = v.firmware.vehicle
        flying = fw.controller
        assert fw.params.set("PIDO_K", 0.001)[0]          # what a PARAM_SET in flight does
        v.run(10.0)
        assert fw.controller is flying and fw.commander.armed
        assert "CTRL_TYPE 6" in fw.commander.prearm_failure()   # the next arming would be refused
        height = -v.truth()["d_m"][-400:]
        assert abs(height - TAKEOFF_M).max() < 0.3        # and it still holds its height
        # a forced arm skips the prearm check: the rebuild fails, the previous law flies on
        assert fw.commander.disarm(force=True).outcome.name == "ACCEPTED"
        v.run(10.5)
        assert fw.commander.arm(force=True).outcome.name == "ACCEPTED"
        v.run(11.0)
        assert fw.controller is flying
        assert any(t.startswith("controller not rebuilt") for t in link.texts), link.texts
    finally:
        v.close()
