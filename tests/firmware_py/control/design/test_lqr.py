"""LQR (eq. 4.2-4.5), Bryson (4.17), pole assignment (4.23-4.31) with the seed's attitude
design (eq. 6.31-6.32), and the 400 Hz discrete LQR the firmware flies."""
import math

import numpy as np
import pytest

from firmware_py.control.design import methods, presets, table

from .conftest import LOOP_DT_S, REFS, SEED, lin_at, within_print

R_SEED = np.full(4, presets.SEED_R)                          # eq. 6.31: Bryson, 5 V
DEG = math.pi / 180.0
# [interp, docs/notes/control_spec.md A5] the Bryson maxima whose Q gives eq. 6.32's poles
X_MAX = np.array([85 * DEG, 85 * DEG, 2 * math.pi, 45 * DEG, 45 * DEG, 45 * DEG])
Q_BRYSON_PRINTED = [0.45437, 0.45437, 0.025330, 1.62114, 1.62114, 1.62114]
POLES_PRINTED = [(-1649.1, 1), (-1649.1, 1), (-42.961, 3), (-0.5294, 4), (-0.5294, 4),
                 (-0.1250, 4)]                               # eq. 6.32 with its decimals


def sorted_poles(p):
    p = np.asarray(p, dtype=complex)
    return p[np.argsort(p.real)]


def rel_pole_error(got, want) -> float:
    g, w = sorted_poles(got), sorted_poles(want)
    return float(np.max(np.abs(g - w) / np.abs(w)))


def test_bryson_rule_is_one_over_the_maxima_squared_and_r_0_04_at_5_volts():
    np.testing.assert_allclose(methods.bryson([5.0] * 4), np.diag(R_SEED))
    np.testing.assert_allclose(np.diag(methods.bryson(X_MAX)), Q_BRYSON_PRINTED, rtol=2e-5)
    for bad in ([1.0, 0.0], [1.0, -2.0], [float("inf")]):
        with pytest.raises(ValueError, match="positive and finite"):
            methods.bryson(bad)


def test_pole_assignment_places_the_seeds_poles_at_hover_to_1e_6(hover_q):
    d = methods.lqr(lin_at("attitude6", "hover"), hover_q, R_SEED)
    assert rel_pole_error(d.poles, presets.SEED_POLES_ATTITUDE) < 1e-6
    assert np.abs(d.poles.imag).max() < 1e-6


def test_pole_assignment_finds_the_bryson_q_of_85_deg_85_deg_2pi_and_45_deg_s(hover_q):
    """The Q found is diag(1/x_max^2), x_max = [85 deg, 85 deg, 2 pi, 45 deg/s x3], to ~4
    significant digits (the rest is the rounding of the printed poles)."""
    np.testing.assert_allclose(hover_q, np.diag(methods.bryson(X_MAX)), rtol=1e-4)
    np.testing.assert_allclose(hover_q, Q_BRYSON_PRINTED, rtol=1e-4)


def test_the_bryson_q_design_has_the_printed_poles_of_eq_6_32_to_print_precision():
    d = methods.lqr(lin_at("attitude6", "hover"), np.diag(methods.bryson(X_MAX)), R_SEED)
    for p, (printed, decimals) in zip(sorted_poles(d.poles), sorted(POLES_PRINTED)):
        assert within_print(p.real, printed, decimals), (p, printed)


def test_the_printed_q_optima_of_eq_6_31_does_not_place_the_printed_poles():
    """Documented finding (docs/notes/control_spec.md A5): Q_optima = diag(1, 1, 1, 1.6211,
    1.6211, 1) with R = 0.04 I gives -1649.08 x2, -33.73, -1.0004, -0.785 x2, not eq. 6.32
    (only the fast pair agrees): the printed Q is not the one the printed poles came from."""
    d = methods.lqr(lin_at("attitude6", "hover"), presets.SEED_Q_ATTITUDE, R_SEED)
    p = sorted_poles(d.poles)
    np.testing.assert_allclose(p[:2].real, -1649.08, atol=0.01)
    np.testing.assert_allclose(p[2].real, -33.73, atol=0.01)
    np.testing.assert_allclose(p[3].real, -1.0004, atol=1e-4)
    np.testing.assert_allclose(p[4:].real, -0.785, atol=1e-3)
    assert rel_pole_error(d.poles, presets.SEED_POLES_ATTITUDE) > 0.2


def test_pole_assignment_works_at_all_four_references_with_continuity(design, hover_q):
    """design_table starts each reference from the previous Q; every reference gets the
    poles and, as sec. 6.2.4 says, "Q is practically the same for all references"."""
    entries = design("attitude6", "lqr")
    assert [te.at for te in entries] == list(REFS)
    for te in entries:
        d = te.design
        assert d.info["pole_error"] < 1e-5
        assert rel_pole_error(d.poles, presets.SEED_POLES_ATTITUDE) < 1e-5
        np.testing.assert_allclose(d.info["Q"], hover_q, rtol=0.02)
        np.testing.assert_allclose(d.info["R"], R_SEED)


def test_pole_assignment_refuses_poles_no_diagonal_q_can_place():
    lin = lin_at("attitude6", "hover")
    with pytest.raises(ValueError, match="negative real parts"):
        methods.pole_assignment_q(lin, [-1.0] * 5 + [0.5], R_SEED)
    with pytest.raises(ValueError, match="6 poles"):
        methods.pole_assignment_q(lin, [-1.0] * 4, R_SEED)


def test_lqr_refuses_an_r_that_is_not_positive_definite():
    with pytest.raises(ValueError, match="R must be positive definite"):
        methods.lqr(lin_at("attitude6", "hover"), np.ones(6), [0.04, 0.04, 0.0, 0.04])


def test_the_seeds_lqr_attitude_design_is_unstable_at_a_400_hz_loop(design):
    """Documented reason the firmware refuses it: the -1649 rad/s pair is 4.1 loop periods'
    worth of bandwidth per period at 400 Hz (|1 - 1649 dt| ~ 3.1), so the sampled loop has
    |z| > 1 at every reference though the continuous loop is stable."""
    for te in design("attitude6", "lqr"):
        assert te.design.poles.real.max() < 0.0
        assert te.design.poles.real.min() == pytest.approx(-1649.1, abs=0.01)
        margin = table.stability_margin(te.entry, SEED, LOOP_DT_S)
        assert margin > 3.0, margin


# ----------------------------------------------------------------------------- dlqr
@pytest.mark.parametrize("model, method", [("attitude6", "dlqr"), ("full12", "dlqr"),
                                           ("full12", "lqi")])
def test_dlqr_poles_are_inside_the_unit_circle_and_reported_as_s_poles(design, model, method):
    for te in design(model, method):
        d = te.design
        z = d.info["z_poles"]
        assert d.info["dt"] == LOOP_DT_S
        assert np.abs(z).max() < 1.0
        assert d.poles.real.max() < 0.0
        # s = ln(z) / dt: each reported s pole maps back onto a z pole
        back = np.exp(d.poles * LOOP_DT_S)
        assert max(np.abs(z - b).min() for b in back) < 1e-9
        assert max(np.abs(back - zz).min() for zz in z) < 1e-9
        # the firmware's own check of the entry agrees with the design's z poles
        assert table.stability_margin(te.entry, SEED, LOOP_DT_S) == pytest.approx(
            np.abs(z).max(), abs=1e-9)


def test_dlqr_at_the_loop_period_approaches_the_continuous_lqr_as_dt_shrinks():
    lin = lin_at("full12", "1")
    Q, R = np.diag(methods.bryson(table.Maxima().state("full12"))), np.full(4, 1 / 0.8 ** 2)
    Kc = methods.lqr(lin, Q, R).K
    dts = (0.01, 0.0025, 0.0005, 0.0001)
    errs = [np.linalg.norm(methods.dlqr(lin, dt, Q, R).K - Kc) / np.linalg.norm(Kc)
            for dt in dts]
    assert all(a > b for a, b in zip(errs, errs[1:])) and errs[-1] < 0.01
    # first order in dt (13 % at 400 Hz, where the 131 rad/s rate poles have |s| dt = 0.33)
    slopes = [e / dt for e, dt in zip(errs[1:], dts[1:])]
    assert max(slopes) / min(slopes) < 1.2


def test_dlqr_refuses_a_period_not_above_zero():
    with pytest.raises(ValueError, match="dt must be > 0"):
        methods.dlqr(lin_at("attitude6", "1"), 0.0, np.ones(6), np.ones(4))
