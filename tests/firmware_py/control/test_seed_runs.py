"""Seed 001 sec. 6.1-6.2 flown in the plant with scheduled gain tables (seed_runs.py).

What a user flying the seed's 20 s programmable-reference runs would notice, per method and
per 5 s segment; thresholds are the measured figures of docs/notes/seed_runs.md with margin.
The flights are shared through module fixtures (about 1-2 s of wall per 20 s flight).
"""
import math

import numpy as np
import pytest

from firmware_py.control.design.table import design_table, stability_margin
from firmware_py.model import DEFAULT_MODEL

from . import seed_runs as sr

HOVER_V = DEFAULT_MODEL.hover_volts()[0]
DEAD_ZONE_V = DEFAULT_MODEL.v0_kgf[0] / DEFAULT_MODEL.c_kgf_per_v[0]     # 2.51 V: no thrust below


# --------------------------------------------------------------------------- fixtures
@pytest.fixture(scope="module")
def attitude():
    """method -> (table, flight, segments) of the 20 s attitude schedule from 1.1 x_eq,1."""
    out = {}
    for m in sr.ATTITUDE_METHODS:
        tab = sr.attitude_table(m)
        f = sr.fly_attitude(m, entries=tab)
        out[m] = (tab, f, sr.segments(f, 0.0, 4, "attitude"))
    return out


@pytest.fixture(scope="module")
def position_methods():
    """label -> (entries, flight, segments) of the 12-state schedule, one table per method of
    design_table (sr.POSITION_METHODS) and the labelled variants (sr.position_variants)."""
    out = {}
    for m in sr.POSITION_METHODS:
        tab = sr.position_table(m)
        f = sr.fly_position_table(tab)
        out[m] = (tab, f, sr.segments(f, 0.0, 4, "position"))
    for label, (ents, ctrl) in sr.position_variants().items():
        f = sr.fly_position_table(ents, controller=ctrl)
        out[label] = (ents, f, sr.segments(f, 0.0, 4, "position"))
    return out


@pytest.fixture(scope="module")
def position(position_methods):
    """label -> (flight, segments) of the 12-state Batz-Kleinman runs ("0.8" is the
    batz-kleinman method run: design_table's full12 default tau is 0.8)."""
    runs = {"2.0": (2.0, {}), "2.0 unclamped": (2.0, sr.UNCLAMPED),
            "0.7": (0.7, {}), "0.65": (0.65, {}), "0.5": (0.5, {})}
    _, f8, s8 = position_methods["batz-kleinman"]
    out = {"0.8": (f8, s8)}
    for label, (tau, kw) in runs.items():
        f = sr.fly_position(tau, **kw)
        out[label] = (f, sr.segments(f, 0.0, 4, "position"))
    return out


@pytest.fixture(scope="module")
def packs():
    """Per-motor packs at (1, .8, .6, 1), 2200 mAh, the 20 s schedule: name -> (flight, figures,
    controller); plus the level hold of the same time ("level")."""
    out = {name: sr.pack_run(name) for name in sr.PACK_RUNS}
    out["level"] = sr.pack_run("elkrief", level=True)
    return out


@pytest.fixture(scope="module")
def low_packs():
    return {name: sr.pack_run(name, socs=sr.LOW_SOC) for name in sr.PACK_RUNS[:2]}


@pytest.fixture(scope="module")
def drained():
    """Accelerated (20 mAh packs at (1, .8, .6, 1)): the schedule until a crash (~35 s)."""
    return {name: sr.pack_run(name, repeats=3, capacity_mah=sr.FAST_CAPACITY_MAH, common_s=30.0)
            for name in sr.PACK_RUNS[:2]}


# --------------------------------------------------------------------------- attitude: every method
@pytest.mark.parametrize("method", sr.ATTITUDE_METHODS)
def test_attitude_schedule_is_flown_without_crash_tilt_or_altitude_loss(attitude, method):
    tab, f, segs = attitude[method]
    assert f.crashed_at is None
    assert f.t[-1] == pytest.approx(20.0 - sr.DT_S)
    assert max(stability_margin(e.entry, DEFAULT_MODEL, sr.DT_S) for e in tab) < 1.0
    assert f.tilt_deg.max() < 45.0
    assert max(s.alt_dev_m for s in segs) < 0.5            # the collective holds 5 m
    assert not f.saturated.any()
    assert [s.k for s in segs] == [1, 2, 3, 4]


@pytest.mark.parametrize("method", sr.ATTITUDE_METHODS)
def test_each_reference_change_switches_entry_once_without_a_gain_bump(attitude, method):
    _, f, _ = attitude[method]
    log = f.switch_log
    assert [(sw.time_us, sw.from_index, sw.to_index) for sw in log] == \
        [(5_000_000, 0, 1), (10_000_000, 1, 2), (15_000_000, 2, 3)]
    assert max(sw.bump_v for sw in log) < 0.2               # measured <= 0.144 V (batz-kleinman)


@pytest.mark.parametrize("method", ["elkrief", "bar-shalom", "batz-kleinman", "dlqr"])
def test_the_fast_laws_hold_every_reference_at_the_end_of_its_segment(attitude, method):
    _, _, segs = attitude[method]
    for s in segs:
        assert s.final < 0.05, (s.k, s.final)               # measured <= 0.001 deg
        assert s.t90_s is not None and s.t90_s < 1.3, (s.k, s.t90_s)


def test_elkrief_changes_attitude_in_about_a_second_with_at_most_3_2_v(attitude):
    """Seed: roll 0 -> 0.1 rad in ~1 s, largest command 3.15 V."""
    _, _, segs = attitude["elkrief"]
    for s in segs[1:]:
        assert 0.6 < s.t90_s < 1.3
        assert s.overshoot < 0.05
    assert max(s.peak_v for s in segs) < 3.2                # measured 3.093 V


def test_bar_shalom_fixed_m_overshoots_where_elkrief_does_not(attitude):
    """Seed (M = diag(1, .8, .6, 1)): overshoot at every change, mainly roll and pitch."""
    _, _, elk = attitude["elkrief"]
    _, _, bs = attitude["bar-shalom"]
    for e, b in zip(elk[1:], bs[1:]):
        assert b.overshoot > 0.3 and e.overshoot < 0.05, (b.k, b.overshoot, e.overshoot)
        assert b.tilt_max_deg >= e.tilt_max_deg - 0.1
    assert max(s.tilt_max_deg for s in bs) > 10.0          # measured 12.7 deg, refs <= 8.1


def test_batz_kleinman_is_the_fastest_and_asks_the_most_voltage(attitude):
    """Seed (tau = 0.25): roll in < 0.5 s, practically no overshoot, larger controls."""
    _, _, bk = attitude["batz-kleinman"]
    _, _, elk = attitude["elkrief"]
    for b, e in zip(bk, elk):
        assert b.t90_s < 0.65 and b.t90_s < e.t90_s        # measured 0.29-0.53 s
        assert b.overshoot < 0.1
    assert max(s.peak_v for s in bk) > max(s.peak_v for s in elk) + 0.5   # 4.30 vs 3.09 V
    assert max(s.peak_v for s in bk) < 5.0


def test_lqr_with_the_seeds_slow_poles_is_slow(attitude):
    """The seed's pole set keeps -0.5294 (roll, pitch) and -0.125 (yaw): 90 % of segment 1's
    small change takes ~4.4 s, and the later changes are not done within their 5 s."""
    _, _, segs = attitude["lqr"]
    assert segs[0].t90_s < 5.0 and segs[0].final < 0.1
    for s in segs[1:]:
        assert s.t90_s is None
        assert 1.0 < s.final < 15.0, (s.k, s.final)          # measured 3.3-12.1 deg
    assert max(s.peak_v for s in segs) < 2.95


def test_the_seeds_own_lqr_is_refused_and_flies_in_a_limit_cycle():
    """Poles at -1649 rad/s: unstable at 400 Hz (max |z| 3.1). In the plant it does not crash:
    the unstable mode is bounded by the motors' dead zone, a ~39 Hz limit cycle."""
    seed = design_table("attitude6", "lqr", sr.REFS, DEFAULT_MODEL)
    assert all(stability_margin(e.entry, DEFAULT_MODEL, sr.DT_S) > 1.0 for e in seed)
    f = sr.fly_attitude("lqr", entries=seed, duration_s=3.0)
    late = f.t > 1.0
    assert np.abs(np.diff(f.volts[late, 0])).mean() > 0.1          # measured 0.24 V per tick
    assert (f.volts[late] < DEAD_ZONE_V).any(axis=1).mean() > 0.5  # measured 96 % of the ticks


def test_the_lqr_fast_pair_at_40_rad_s_has_no_diagonal_q_at_x_eq_3():
    """Why the flown LQR has its fast pair at -20 rad/s (seed_runs.LQR_POLES)."""
    poles = tuple(-40.0 if abs(p) > 1000.0 else p for p in sr.SEED_POLES_ATTITUDE)
    with pytest.raises(ValueError, match="no diagonal Q"):
        design_table("attitude6", "lqr", ["3"], DEFAULT_MODEL, poles=poles)


def test_gramian_passes_through_each_reference_at_the_end_of_its_segment(attitude):
    """Seed fig. 6.25: x_eq,k is reached at t_k = 5 k s, not before."""
    _, f, segs = attitude["gramian"]
    for s in segs:
        assert s.end < 0.05, (s.k, s.end)                   # measured <= 0.021 deg
        assert 3.5 < s.t90_s < 5.0                          # measured 4.02 s
    for s in segs[1:]:
        assert s.final > 0.2                                # still on its way in the last second


def test_gramian_controls_barely_move_and_meet_at_mid_segment(attitude):
    """Seed: the controls change minutely at a reference change and all pass through u_eq
    at t = 7.5, 12.5 and 17.5 s."""
    _, f, segs = attitude["gramian"]
    assert max(s.peak_v for s in segs) < 2.9 and min(s.min_v for s in segs) > 2.8
    assert max(sw.step_v for sw in f.switch_log) < 0.005
    for tm in (7.5, 12.5, 17.5):
        v = f.volts[int(round(tm / sr.DT_S))]
        assert np.ptp(v) < 0.001 and np.all(np.abs(v - HOVER_V) < 0.003), (tm, v)


def test_take_off_then_attitude_hold_with_one_table_flies_like_the_air_start(attitude):
    """Hover LQI from the ground to 5 m, 1.1 x_eq,1 for 1 s, then the schedule: the switch from
    the position entry to the attitude entries is bumpless and the segments match."""
    f, t0 = sr.fly_takeoff_then_attitude("elkrief")
    assert f.crashed_at is None
    first = f.switch_log[0]
    assert (first.from_index, first.to_index) == (0, 1) and first.step_v < 0.01
    segs = sr.segments(f, t0, 4, "attitude")
    _, _, air = attitude["elkrief"]
    for s, a in zip(segs, air):
        assert s.final < 0.05 and abs(s.t90_s - a.t90_s) < 0.1
        assert s.alt_dev_m < 0.05


# --------------------------------------------------------------------------- position (12-state)
@pytest.mark.parametrize("label", ["0.8", "2.0"])
def test_position_schedule_reaches_each_reference(position, label):
    f, segs = position[label]
    assert f.crashed_at is None
    for s in segs[:3]:
        assert s.final < 0.01, (s.k, s.final)               # measured <= 0.003 m
    assert not f.saturated.any()


def test_smaller_tau_is_faster_with_larger_voltages_and_a_deeper_dip(position):
    """Seed: 1 m forward in ~1.5 s with tau 0.8, ~3 s with 2.0; larger controls; a ~25 cm dip
    at every horizontal move with tau 0.8, practically none with 2.0."""
    fast, slow = position["0.8"][1], position["2.0"][1]
    for a, b in zip(fast[1:3], slow[1:3]):
        assert a.t98_s < 1.6 and 2.4 < b.t98_s < 3.5        # measured 1.25 s and 2.90 s
        assert a.peak_v > b.peak_v + 0.3                    # 3.42 vs 2.87 V
        assert a.dip_m > 0.08 and b.dip_m < 0.04            # 13.7 vs 1.7 cm
    assert max(s.tilt_max_deg for s in fast) > 45.0         # the 1 m step tilts it 56 deg


def test_the_climb_is_a_ramp_under_the_altitude_clamp(position):
    """The firmware clamps the altitude error at 0.5 m; the seed's law (unclamped) climbs the
    2 m of x_eq,4 in ~4 s with tau 2.0."""
    clamped = position["2.0"][1][3]
    free = position["2.0 unclamped"][1][3]
    assert clamped.t90_s is None and clamped.final > 0.3
    assert free.t98_s < 4.5 and free.final < 0.05          # measured 3.76 s, 0.011 m
    assert position["0.8"][1][3].final < 0.01


def test_tau_below_0_7_crashes_on_the_first_1_m_step(position):
    """Seed: tau >= 0.6 works, ]0, 0.5] fails. In the plant 0.7 still flies (tilting 77 deg),
    0.65 and below tip over within 0.2 s of the 1 m forward step."""
    f, _ = position["0.7"]
    assert f.crashed_at is None and f.tilt_deg.max() > 60.0
    for label in ("0.65", "0.5"):
        f, segs = position[label]
        assert f.crashed_at is not None and 5.0 < f.crashed_at < 5.3, (label, f.crashed_at)
        assert segs[0].final < 0.01                          # the hover itself was fine


# --------------------------------------------------------------------------- 12-state: every method
FLYING = [m for m in sr.POSITION_METHODS if m not in sr.POSITION_CRASHES]
GAIN_LAWS = ["lqr", "batz-kleinman", "dlqr", "lqi"]
BELOW = f"elkrief lam {sr.ELKRIEF_LAM_BELOW:g} (below bound)"
BS_BELOW = f"bar-shalom lam {sr.ELKRIEF_LAM_BELOW:g} (below bound)"
ABOVE = f"elkrief lam {sr.ELKRIEF_LAM_ABOVE:g}"
GRAM_FIX = "gramian mid-tick plan (fix)"


def _poles(entry):
    from firmware_py.control.design import methods
    from firmware_py.control.design.models import linearize
    lin = linearize(entry.model, DEFAULT_MODEL, entry.x_eq, entry.u_eq)
    return methods.closed_loop_poles(lin.A, lin.B, np.asarray(entry.K))


def _entry(e):
    return e.entry if hasattr(e, "entry") else e


@pytest.mark.parametrize("method", FLYING + [BELOW, BS_BELOW, GRAM_FIX])
def test_full12_flies_the_schedule_and_holds_each_reference(position_methods, method):
    """Hover at 1 m, 1 m forward, 1 m right, climb 2 m (under the 0.5 m altitude clamp): no
    crash, each move done within its segment, the reference held in its last second (the
    Gramian arrives at the end of the segment by design: its climb is still 15 cm off in the
    last second, 6 mm at the end)."""
    tab, f, segs = position_methods[method]
    assert f.crashed_at is None
    assert f.t[-1] == pytest.approx(20.0 - sr.DT_S)
    assert [s.k for s in segs] == [1, 2, 3, 4]
    assert max(stability_margin(_entry(e), DEFAULT_MODEL, sr.DT_S) for e in tab) < 1.0
    assert f.tilt_deg.max() < 60.0                          # measured <= 56.3 deg (batz-kleinman)
    for s, rms in zip(segs, (0.08, 0.7, 0.7, 1.5)):         # measured <= 0.061 / 0.639 / 1.406 m
        assert s.rms < rms, (s.k, s.rms)
        assert s.t90_s is not None and s.t90_s < 4.5, (s.k, s.t90_s)
        gram = method.startswith("gramian")
        assert s.final < (0.2 if gram and s.k == 4 else 0.03), (s.k, s.final)   # <= 0.022 m
        assert s.end < 0.05, (s.k, s.end)                   # measured <= 0.035 m (gramian)


@pytest.mark.parametrize("method", sr.POSITION_CRASHES)
def test_full12_elkrief_and_bar_shalom_at_the_seeds_lambda_crash_on_the_first_1_m_step(
        position_methods, method):
    """Documented failure. On full12 max row/column sum of |A| is g (U' = -g theta, V' = g
    phi), so lambda* = g + 1 = 10.81 and Elkrief's poles sit at -2 lambda* = -21.6 rad/s, all
    twelve: that asks 60.8 V per metre of position error (the 1 m step: +-60.8 V on a 0..5 V
    ESC) and, with the 20 ms rotor lag, leaves a loop damped 0.05. The motors saturate at the
    step and the vehicle flips (tilt past 80 deg) within 0.1 s. The hover segment is held."""
    tab, f, segs = position_methods[method]
    d = tab[1].design
    assert d.info["mu_bound"] == pytest.approx(DEFAULT_MODEL.g, abs=1e-6)
    assert d.info["lambda"] == pytest.approx(DEFAULT_MODEL.g + 1.0, abs=1e-6)
    if method == "elkrief":
        assert np.allclose(d.poles.real, -2.0 * d.info["lambda"], atol=0.05)
    assert np.abs(np.asarray(tab[1].entry.K)[:, 0]).max() > 40.0      # 60.8 V/m
    assert sr.least_damping(tab[1].entry) < 0.1                       # 0.046 / 0.050
    assert f.crashed_at is not None and 5.0 < f.crashed_at < 5.2      # 5.10 s
    assert f.saturated[f.t >= 5.0].mean() > 0.9
    assert segs[0].final < 0.01 and segs[0].peak_v < 3.5


def test_full12_no_lambda_the_elkrief_bound_allows_flies(position_methods):
    """The bound (lambda* > g) keeps the poles beyond -19.6 rad/s: design_table refuses
    lambda* at the bound, and lambda* = 9.81, just above it, crashes like the seed's 10.81."""
    bound = position_methods["elkrief"][0][1].design.info["mu_bound"]     # 9.80665 = g
    with pytest.raises(ValueError, match="must exceed"):
        sr.position_table("elkrief", lam=bound)
    tab, f, _ = position_methods[ABOVE]
    assert np.allclose(tab[1].design.poles.real, -2.0 * sr.ELKRIEF_LAM_ABOVE, atol=0.05)
    assert f.crashed_at is not None and 5.0 < f.crashed_at < 5.2


def test_full12_elkrief_below_the_bound_flies_with_poles_at_minus_2_lambda(position_methods):
    """Labelled variant (sr.elkrief_below_bound, not design_table): eq. 4.33 is sufficient
    only; full12's A is nilpotent, so any lambda* > 0 places every pole at -2 lambda*.
    lambda* = 2.5 (poles at -5 rad/s, Batz-Kleinman 0.8's range) flies the schedule without
    overshoot, tilting 20 deg, commands within 2.68-3.28 V; Bar-Shalom with the seed's M
    on the same P flies too."""
    ents, f, segs = position_methods[BELOW]
    assert np.allclose(_poles(ents[1]).real, -2.0 * sr.ELKRIEF_LAM_BELOW, atol=0.05)
    for s in segs:
        assert s.final < 0.005 and s.overshoot < 0.02, (s.k, s.final, s.overshoot)
    for s in segs[1:3]:
        assert 1.2 < s.t90_s < 1.8 and 15.0 < s.tilt_max_deg < 25.0   # 1.44 s, 20.5 deg
    assert max(s.peak_v for s in segs) < 3.5 and min(s.min_v for s in segs) > 2.5
    _, fb, sb = position_methods[BS_BELOW]
    assert fb.crashed_at is None and max(s.final for s in sb) < 0.005


def test_full12_lqr_and_dlqr_move_1_m_in_under_2_s_tilting_20_deg_without_a_dip(
        position_methods):
    """Bryson on the physical maxima (0.30 m, 0.15 m altitude, 12 deg, 0.3 V): the 1 m step
    asks 1.4 V at once, commands 2.1-3.6 V, tilt 18 deg, and the tight altitude weight holds
    the height within 7 mm; the 2 m climb (a ramp under the 0.5 m altitude clamp) is at 98 %
    in 2.1 s."""
    for m in ("lqr", "dlqr"):
        _, f, segs = position_methods[m]
        for s in segs[1:]:
            assert s.t98_s < 2.5 and s.overshoot < 0.02, (m, s.k, s.t98_s)
        for s in segs[1:3]:
            assert s.t98_s < 2.0
            assert 15.0 < s.tilt_max_deg < 25.0 and s.dip_m < 0.01 and s.alt_dev_m < 0.03
            assert 3.2 < s.peak_v < 4.0 and 1.8 < s.min_v < 2.5
        assert not f.saturated.any()


def test_full12_lqi_overshoots_a_third_on_each_1_m_step_from_its_integrators(position_methods):
    """The integral of the position error gathered during the move carries the vehicle past
    the target: 33-34 % in the plant, 36 % in the linear model (so it is the design, not the
    plant), without saturating a motor (commands 1.6-4.1 V). The fastest t90 (0.78 s)."""
    _, f, segs = position_methods["lqi"]
    assert 0.3 < sr.lqi_linear_overshoot() < 0.4
    for s in segs[1:3]:
        assert 0.25 < s.overshoot < 0.45 and s.t90_s < 1.0, (s.k, s.overshoot, s.t90_s)
        assert 1.2 < s.min_v and s.peak_v < 4.5
    assert not f.saturated.any()
    assert max(s.final for s in segs) < 0.02


def test_full12_gramian_arrives_at_the_end_of_each_segment_with_barely_moving_controls(
        position_methods):
    """GT_GRAM_T = 5 s: every move takes the whole segment (t90 3.6-4.2 s), tilting 2 deg,
    commands within 2.82-2.87 V, and the switches step the output by nothing."""
    _, f, segs = position_methods["gramian"]
    for s in segs:
        assert s.t90_s > 3.4, (s.k, s.t90_s)
        assert s.peak_v < 2.87 and s.min_v > 2.81
    for s in segs[1:3]:
        assert s.final > 0.005                              # still arriving in the last second
        assert s.tilt_max_deg < 3.0 and s.dip_m < 0.005
    assert max(sw.step_v for sw in f.switch_log) < 1e-3


def test_full12_gramian_plan_ends_at_the_target(position_methods):
    """The plan holds its control over each tick at the mid-tick value (scheduled.py): held at
    the start-of-tick value, as it first was, the zero-order hold ended a 1 m step 3.5 cm past
    the target at 2.1 cm/s with T = 5 s (error ~ dt / T: 17.5 cm at T = 1 s)."""
    assert 0.03 < sr.gramian_plan_end(sr.GRAM_T_S)[0] < 0.04              # the old hold
    assert abs(sr.gramian_plan_end(sr.GRAM_T_S, midpoint=True)[0]) < 1e-4
    _, _, segs = position_methods["gramian"]
    for s in segs[1:3]:
        assert s.end < 0.002 and s.overshoot < 0.005, (s.k, s.end, s.overshoot)


@pytest.mark.parametrize("method", GAIN_LAWS)
def test_full12_switches_carry_no_gain_bump_only_the_reference_step(position_methods, method):
    """full12's A and B do not depend on position, so every entry of a table has the same K:
    bump_v is 0 and the output step at a switch is K times the reference step (clamped at
    1 m and 0.5 m), e.g. the 1 m step x |K_X| (lqr 1.89 V; lqi 2.9 V, saturating)."""
    tab, f, _ = position_methods[method]
    Ks = [np.asarray(e.entry.K) for e in tab]
    assert all(np.allclose(K, Ks[0], rtol=0.0, atol=1e-9) for K in Ks)
    log = f.switch_log
    assert [(sw.time_us, sw.from_index, sw.to_index) for sw in log] == \
        [(5_000_000, 0, 1), (10_000_000, 1, 2), (15_000_000, 2, 3)]
    assert max(sw.bump_v for sw in log) < 1e-9
    kx = np.abs(Ks[0][:, 0]).max()
    assert log[0].step_v == pytest.approx(min(kx, DEFAULT_MODEL.hover_volts()[0]), rel=0.02)


# --------------------------------------------------------------------------- packs
def test_packs_above_11_1_v_leave_m_at_1_so_bar_shalom_from_packs_is_elkrief(packs):
    """battery_weights (eq. 6.44) is 1 down to 11.1 V; 3S packs at 100/80/60 % read 12.6/12.0/
    11.6 V, so M from the packs is I and the flight is Elkrief's, tick for tick."""
    f_e, p_e, _ = packs["elkrief"]
    f_b, p_b, c_b = packs["bar-shalom-packs"]
    assert c_b._m == [1.0, 1.0, 1.0, 1.0]
    assert min(f_b.pack_v.min(axis=0)) > 11.1
    assert np.array_equal(f_b.volts, f_e.volts)
    assert p_b.consumed_mah == p_e.consumed_mah


def test_seed_m_asks_less_of_the_emptier_motors_but_draws_no_less_charge(packs):
    """M = diag(1, .8, .6, 1): motors 2 and 3 work less (effort), at the cost of overshoot;
    the charge each pack gives is the hover share's (within 0.5 %), not the effort's."""
    _, e, _ = packs["elkrief"]
    _, b, _ = packs["bar-shalom-seed-m"]
    assert b.effort_vs[2] < 0.97 * e.effort_vs[2] and b.effort_vs[1] < 0.98 * e.effort_vs[1]
    assert b.overshoot > 0.3 > e.overshoot and b.rms_deg > e.rms_deg + 0.5
    for cb, ce in zip(b.consumed_mah, e.consumed_mah):
        assert abs(cb - ce) < 0.005 * ce
    assert abs((b.spread_end - b.spread_start) - (e.spread_end - e.spread_start)) < 2e-5


def test_the_hover_share_is_the_charge_the_manoeuvre_only_adds_a_percent(packs):
    _, e, _ = packs["elkrief"]
    _, lvl, _ = packs["level"]
    for c, c0 in zip(e.consumed_mah, lvl.consumed_mah):
        assert c0 < c < 1.01 * c0                           # measured +0.5 %
    # the same power from a lower voltage: the 60 % pack gives more mAh than the full pack 4;
    # pack 1 also feeds the avionics (0.3 A) and gives the most
    c = lvl.consumed_mah
    assert c[2] > c[1] > c[3] and c[0] == max(c)
    # so the spread of charge grows whatever the law
    assert lvl.spread_end > lvl.spread_start and e.spread_end > e.spread_start


def test_low_packs_sag_and_both_laws_then_hold_attitude_degrees_off(low_packs):
    """At 10/8/6/10 % every pack is under the 11.1 V bench-fit voltage: the motors lose
    thrust unequally and the soft Elkrief gains (0.044 V/rad on roll and pitch) leave a steady
    error of degrees. The pack weights do act (m_3 < m_2 < m_1) but do not help."""
    _, e, _ = low_packs["elkrief"]
    _, b, c = low_packs["bar-shalom-packs"]
    assert c._m[2] < c._m[1] < c._m[0] <= 1.0
    assert e.crashed_at is None and b.crashed_at is None
    assert e.final_deg > 5.0 and b.final_deg >= e.final_deg    # measured 13.7 / 14.0 deg
    assert e.effort_vs[2] > e.effort_vs[0]                  # the weak motor needs more volts


def test_drained_packs_bar_shalom_does_not_make_them_last_longer(drained):
    """20 mAh packs: the 60 % pack runs out after ~35 s. Elkrief flies until it is empty; the
    Bar-Shalom weight on that motor falls (m_3 ~ 0.1) in the last seconds and the vehicle tips
    over about as soon, with charge left. Until then the flights are the same."""
    _, e, _ = drained["elkrief"]
    _, b, c = drained["bar-shalom-packs"]
    assert e.crashed_at is not None and b.crashed_at is not None
    assert e.first_empty == 3
    assert b.crashed_at < e.crashed_at + 1.0                 # measured 35.1 vs 35.5 s
    assert c._m[2] < 0.5
    assert abs(b.spread_common - e.spread_common) < 1e-4     # at 30 s
