"""The scheduled gain-table law u = u_eq - K (x_hat - x_ref) (seed 001 eq. 6.30): signs, limits,
faults, entry choice, bumpless switches and integral action."""
import math

import pytest

import numpy as np

from firmware_py.control.design.table import design_table
from firmware_py.control.scheduled import ScheduledStateFeedback
from firmware_py.messages import Reference
from firmware_py.model import DEFAULT_MODEL
from tests.firmware_py.control.estimates import REF, est

GAINS = design_table("full12", "dlqr", ["hover"], DEFAULT_MODEL)[0].entry
DT = 0.0025


def StateFeedback(entry, model, **kw):          # one hover entry, as the old single-entry law
    return ScheduledStateFeedback([entry], model, dt_s=DT, **kw)
HOVER = DEFAULT_MODEL.hover_volts()


@pytest.fixture
def ctrl():
    return StateFeedback(GAINS, DEFAULT_MODEL, armed=True)


def test_at_the_reference_it_outputs_the_hover_volts(ctrl):
    out = ctrl.update(est(), REF)
    assert out.volts_v == pytest.approx(HOVER)
    assert not out.saturated and not out.nonfinite


def test_north_of_the_reference_it_pitches_up_to_go_back_south(ctrl):
    v1, v2, v3, v4 = ctrl.update(est(pos=(0.3, 0.0, -2.0)), REF).volts_v
    assert v1 > v3                      # M_y = (F1 - F3) d > 0: nose up, U' = -g theta < 0
    assert v2 == pytest.approx(v4)


def test_east_of_the_reference_it_rolls_left(ctrl):
    v1, v2, v3, v4 = ctrl.update(est(pos=(0.0, 0.3, -2.0)), REF).volts_v
    assert v2 > v4                      # M_x = (F4 - F2) d < 0: roll left, V' = g phi < 0
    assert v1 == pytest.approx(v3)


def test_below_the_reference_it_adds_thrust_on_every_motor(ctrl):
    volts = ctrl.update(est(pos=(0.0, 0.0, -1.8)), REF).volts_v     # NED: 20 cm too low
    assert all(v > h for v, h in zip(volts, HOVER))


def test_yaw_error_is_corrected_with_the_reaction_torque(ctrl):
    v1, v2, v3, v4 = ctrl.update(est(euler=(0.0, 0.0, 0.2)), REF).volts_v
    assert v1 + v3 > v2 + v4            # M_z = (F2 + F4 - F1 - F3) K_MF < 0


def test_yaw_error_is_wrapped(ctrl):
    a = ctrl.update(est(euler=(0.0, 0.0, math.radians(179.0))),
                    Reference((0.0, 0.0, -2.0), yaw_rad=math.radians(-179.0))).volts_v
    b = ctrl.update(est(euler=(0.0, 0.0, math.radians(-1.0))),
                    Reference((0.0, 0.0, -2.0), yaw_rad=math.radians(1.0))).volts_v
    assert a == pytest.approx(b, abs=1e-9)   # -2 deg both times, not +358


def test_position_error_is_taken_in_the_heading_frame(ctrl):
    # facing east, 30 cm north of the reference: the way back is to the vehicle's right
    v1, v2, v3, v4 = ctrl.update(est(pos=(0.3, 0.0, -2.0), euler=(0.0, 0.0, math.pi / 2)),
                                 Reference((0.0, 0.0, -2.0), yaw_rad=math.pi / 2)).volts_v
    assert v4 > v2                      # roll right
    assert v1 == pytest.approx(v3)


def test_a_far_waypoint_asks_no_more_than_the_error_limit(ctrl):
    lim = ctrl.limits.max_pos_err_m
    far = ctrl.update(est(pos=(100.0, 0.0, -2.0)), REF).volts_v
    edge = ctrl.update(est(pos=(lim, 0.0, -2.0)), REF).volts_v
    assert far == pytest.approx(edge)
    diag = ctrl.update(est(pos=(60.0, 80.0, -2.0)), REF)     # direction kept: 0.6 N, 0.8 E
    assert ctrl.last_error[0] == pytest.approx(0.6 * lim) and ctrl.last_error[1] == pytest.approx(0.8 * lim)
    assert not diag.saturated
    high = ctrl.update(est(pos=(0.0, 0.0, -50.0)), REF)
    assert ctrl.last_error[2] == pytest.approx(-ctrl.limits.max_alt_err_m)
    assert all(v < h for v, h in zip(high.volts_v, HOVER))


def test_acceleration_reference_is_fed_forward_as_tilt_and_collective(ctrl):
    v1, v2, v3, v4 = ctrl.update(est(), Reference((0.0, 0.0, -2.0), accel_ned_m_s2=(1.0, 0.0, 0.0))).volts_v
    assert v3 > v1                      # nose down to accelerate north
    up = ctrl.update(est(), Reference((0.0, 0.0, -2.0), accel_ned_m_s2=(0.0, 0.0, -1.0))).volts_v
    assert all(v > h for v, h in zip(up, HOVER))


def test_output_is_clamped_to_the_esc_range_and_flagged(ctrl):
    out = ctrl.update(est(euler=(1.0, 0.0, 0.0), rates=(100.0, 0.0, 0.0)), REF)
    assert out.saturated
    assert all(0.0 <= v <= 5.0 for v in out.volts_v)


@pytest.mark.parametrize("bad", [math.nan, math.inf])
def test_non_finite_estimate_gives_hover_volts_and_is_counted(ctrl, bad):
    out = ctrl.update(est(pos=(bad, 0.0, -2.0)), REF)
    assert out.nonfinite and out.volts_v == pytest.approx(HOVER)
    assert ctrl.fault_count == 1
    assert not ctrl.update(est(), REF).nonfinite


def test_disarmed_outputs_zero_volts():
    c = StateFeedback(GAINS, DEFAULT_MODEL)
    assert not c.armed
    assert c.update(est(pos=(0.0, 0.0, -1.0)), REF).volts_v == (0.0, 0.0, 0.0, 0.0)


def test_an_attitude_only_table_cannot_hold_position():
    entry = design_table("attitude6", "elkrief", ["hover"], DEFAULT_MODEL)[0].entry
    c = StateFeedback(entry, DEFAULT_MODEL, armed=True)
    out = c.update(est(), REF)
    assert out.nonfinite and c.fault_count == 1         # hover volts, and counted


def test_heading_error_is_limited(ctrl):
    big = ctrl.update(est(euler=(0.0, 0.0, 2.0)), REF).volts_v
    edge = ctrl.update(est(euler=(0.0, 0.0, ctrl.limits.max_yaw_err_rad)), REF).volts_v
    assert big == pytest.approx(edge)


SEED_FULL = design_table("full12", "batz-kleinman", ["1", "2", "3", "4"], DEFAULT_MODEL, tau=0.8)
SEED_ATT = design_table("attitude6", "elkrief", ["1", "2", "3", "4"], DEFAULT_MODEL)


def test_the_entry_nearest_the_reference_is_flown():
    c = ScheduledStateFeedback([t.entry for t in SEED_FULL], DEFAULT_MODEL, dt_s=DT, armed=True)
    assert c.choose(Reference((0.1, -0.1, -1.2))) == 0          # x_eq,1 = (0, 0, -1)
    assert c.choose(Reference((0.9, 0.2, -1.0))) == 1          # x_eq,2 = (1, 0, -1)
    assert c.choose(Reference((1.0, 1.0, -2.9))) == 3          # x_eq,4 = (1, 1, -3)
    a = ScheduledStateFeedback([t.entry for t in SEED_ATT + SEED_FULL], DEFAULT_MODEL, dt_s=DT)
    hold = Reference((0.0, 0.0, -2.0), attitude_rad=(0.1, 0.1, -0.1))
    assert a.choose(hold) == 2                                  # x_eq,3 of the attitude entries
    assert a.choose(Reference((1.0, 1.0, -1.0))) == 4 + 2       # position entries for positions


def test_a_gain_switch_does_not_step_the_motor_voltage():
    entries = [t.entry for t in SEED_ATT]
    c = ScheduledStateFeedback(entries, DEFAULT_MODEL, dt_s=DT, armed=True, blend_s=0.3)
    raw = ScheduledStateFeedback(entries, DEFAULT_MODEL, dt_s=DT, armed=True, blend_s=0.0)
    e = est(euler=(0.05, -0.05, 0.02), rates=(0.1, 0.0, 0.0))
    # reference half-way between x_eq,1 and x_eq,2, then just past: only the entry changes
    r1 = Reference((0.0, 0.0, -2.0), attitude_rad=(0.0, -0.05, 0.0499))
    r2 = Reference((0.0, 0.0, -2.0), attitude_rad=(0.0, -0.0499, 0.05))
    for ctrl in (c, raw):
        ctrl.update(e, r1)
        ctrl.update(e, r2)
    assert c.active == 1 and raw.active == 1
    bump = raw.switch_log[-1].bump_v
    assert bump > 1e-3                                  # the gains differ: a raw switch steps
    assert raw.switch_log[-1].step_v == pytest.approx(bump, rel=0.05)
    assert c.switch_log[-1].step_v < 0.05 * bump        # blended: what is left is the reference's own move


def test_lqi_integrals_reject_a_constant_offset_and_reset_at_arming():
    entry = design_table("full12", "lqi", ["hover"], DEFAULT_MODEL)[0].entry
    c = ScheduledStateFeedback([entry], DEFAULT_MODEL, dt_s=DT, armed=True)
    first = c.update(est(pos=(0.1, 0.0, -2.0)), REF).volts_v
    for _ in range(400):                                # 1 s, 10 cm north of the reference
        later = c.update(est(pos=(0.1, 0.0, -2.0)), REF).volts_v
    assert (later[0] - later[2]) > (first[0] - first[2])  # more and more nose-up
    c.reset()
    assert c.update(est(pos=(0.1, 0.0, -2.0)), REF).volts_v == pytest.approx(first)


def test_bar_shalom_weights_follow_the_packs_only_when_enabled():
    bs = design_table("attitude6", "bar-shalom", ["hover"], DEFAULT_MODEL, m_diag=(1, 1, 1, 1))
    on = ScheduledStateFeedback([bs[0].entry, GAINS], DEFAULT_MODEL, dt_s=DT, armed=True,
                                battery_weighting=True)
    off = ScheduledStateFeedback([bs[0].entry, GAINS], DEFAULT_MODEL, dt_s=DT, armed=True)
    for c in (on, off):
        c.pack_voltages([12.6, 12.6, 10.0, 12.6])      # pack 3 nearly empty
    ref = Reference((0.0, 0.0, -2.0), attitude_rad=(0.0, 0.1, 0.0))
    d_on = np.array(on.update(est(), ref).volts_v)
    d_off = np.array(off.update(est(), ref).volts_v)
    hover = np.array(on._attitude_error(0, est(), ref, False)[1])
    assert abs(d_on[2] - hover[2]) < 0.5 * abs(d_off[2] - hover[2])   # motor 3 asked less
    assert d_on[0] - hover[0] == pytest.approx(d_off[0] - hover[0])


def test_leaving_attitude_hold_for_position_hold_is_continuous():
    hover = design_table("full12", "lqi", ["hover"], DEFAULT_MODEL)[0].entry
    c = ScheduledStateFeedback([t.entry for t in SEED_ATT] + [hover], DEFAULT_MODEL, dt_s=DT,
                               armed=True)
    e = est(euler=(0.0, -0.1, 0.0), vel=(1.0, 0.0, 0.0))
    held = c.update(e, Reference((0.0, 0.0, -2.0), attitude_rad=(0.0, -0.1, 0.0))).volts_v
    after = c.update(e, Reference((0.0, 0.0, -2.0)))          # ALTCTL -> LOITER
    assert not after.nonfinite and c.active == 4
    assert max(abs(a - b) for a, b in zip(after.volts_v, held)) < 1e-6
    back = c.update(e, Reference((0.0, 0.0, -2.0), attitude_rad=(0.0, -0.1, 0.0)))
    assert not back.nonfinite and c.entries[c.active].model == "attitude6"


def test_an_entry_scheduled_on_a_state_no_reference_names_is_refused():
    import dataclasses
    from firmware_py.control.gain_schedule import entry_problem
    bad = dataclasses.replace(GAINS, sched=(6,))                  # U: a reference has no U
    assert "scheduled on U" in entry_problem(0, bad)
    with pytest.raises(ValueError, match="scheduled on U"):
        ScheduledStateFeedback([bad], DEFAULT_MODEL, dt_s=DT)


def test_an_entry_without_sched_states_is_the_fallback_of_its_mode():
    hover = design_table("full12", "lqi", ["hover"], DEFAULT_MODEL)[0].entry
    c = ScheduledStateFeedback([hover] + [t.entry for t in SEED_FULL], DEFAULT_MODEL, dt_s=DT)
    assert c.choose(Reference((1.0, 0.1, -1.0))) == 2           # x_eq,2 of the scheduled ones
    only = ScheduledStateFeedback([hover] + [t.entry for t in SEED_ATT], DEFAULT_MODEL, dt_s=DT)
    assert only.choose(Reference((5.0, 5.0, -9.0))) == 0         # no scheduled position entry


def test_a_non_finite_estimate_at_a_gramian_switch_gives_hover_volts_and_no_plan():
    gram = [t.entry for t in design_table("full12", "gramian", ["1", "2"], DEFAULT_MODEL)]
    c = ScheduledStateFeedback(gram, DEFAULT_MODEL, dt_s=DT, armed=True)
    c.update(est(pos=(0.0, 0.0, -1.0)), Reference((0.0, 0.0, -1.0)))
    out = c.update(est(pos=(math.nan, 0.0, -1.0)), Reference((1.0, 0.0, -1.0)))
    assert out.nonfinite and out.volts_v == pytest.approx(HOVER) and c.active == 0
    assert not c.update(est(pos=(0.0, 0.0, -1.0)), Reference((1.0, 0.0, -1.0))).nonfinite
    assert c.active == 1


def _line_4_m_s(t0=6.0, v=4.0, acc=2.0):
    """Hold 2 m up, then north along a straight line, ramped at `acc` to `v` from t0."""
    ta = v / acc

    def ref(t: float) -> Reference:
        s = t - t0
        if s <= 0.0:
            return Reference((0.0, 0.0, -2.0))
        if s < ta:
            return Reference((0.5 * acc * s * s, 0.0, -2.0), (acc * s, 0.0, 0.0), (acc, 0.0, 0.0))
        return Reference((0.5 * acc * ta * ta + v * (s - ta), 0.0, -2.0), (v, 0.0, 0.0))
    return ref


@pytest.mark.parametrize("drag_n_s_m, lag_min_m, lag_max_m", [(0.0, 0.10, 1.0), (0.10, -0.01, 0.01)])
def test_the_airframe_drag_is_fed_forward_so_a_4_m_s_line_is_flown_without_lag(drag_n_s_m, lag_min_m, lag_max_m):
    """Issue 13: nothing fed the drag forward, so a law without integral action sat behind its
    reference by the position error whose feedback balances D v (here 0.18 m at 4 m/s)."""
    from tests.firmware_py.control.closed_loop import fly
    entry = design_table("full12", "dlqr", ["hover"], DEFAULT_MODEL, dt=DT)[0].entry    # no integral
    c = ScheduledStateFeedback([entry], DEFAULT_MODEL, dt_s=DT, drag_n_s_m=drag_n_s_m)
    ref = _line_4_m_s()
    tr = fly(c, ref, 16.0)                          # the plant's airframe: D = 0.10 N s/m
    w = tr.window(12.0)
    lag = np.array([ref(t).pos_ned_m[0] for t in tr.t[w]]) - tr.pos[w, 0]
    assert abs(tr.vel[w, 0].mean() - 4.0) < 0.01
    assert lag_min_m < lag.mean() < lag_max_m


def test_drag_feed_forward_tilts_into_the_reference_velocity_and_climbs_harder():
    still = StateFeedback(GAINS, DEFAULT_MODEL, armed=True, drag_n_s_m=0.1)
    moving = StateFeedback(GAINS, DEFAULT_MODEL, armed=True, drag_n_s_m=0.1)
    base = still.update(est(), REF).volts_v
    north = moving.update(est(vel=(4.0, 0.0, 0.0)), Reference(REF.pos_ned_m, (4.0, 0.0, 0.0))).volts_v
    assert base == pytest.approx(HOVER, abs=1e-6)
    assert north[2] - north[0] > 0.0          # nose down to push north: back motor harder than front
    up = StateFeedback(GAINS, DEFAULT_MODEL, armed=True, drag_n_s_m=0.1).update(
        est(vel=(0.0, 0.0, -1.0)), Reference(REF.pos_ned_m, (0.0, 0.0, -1.0))).volts_v
    assert min(up) > max(HOVER)              # climbing against the drag takes more thrust
    with pytest.raises(ValueError, match="drag"):
        StateFeedback(GAINS, DEFAULT_MODEL, drag_n_s_m=-0.1)
