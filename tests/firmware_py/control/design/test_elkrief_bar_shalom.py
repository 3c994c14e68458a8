"""Elkrief (eq. 4.33-4.36, sec. 6.2.5) and Bar-Shalom (eq. 4.37-4.38, 6.43-6.46): the
properties the seed states, and the battery weights of eq. 6.44."""
import numpy as np
import pytest

from firmware_py.control.design import methods, models, presets

from .conftest import REFS, lin_at, within_print

SEED_LAMBDA = {"1": 2.105, "2": 2.000, "3": 2.200, "4": 2.095}    # sec. 6.2.5, 3 decimals
MODELS6_12 = ("attitude6", "full12")


# ----------------------------------------------------------------------------- Elkrief
@pytest.mark.parametrize("ref", REFS)
def test_elkrief_lambda_star_rule_gives_the_seeds_2_105_2_000_2_200_2_095(ref):
    lam = methods.elkrief_lambda(lin_at("attitude6", ref).A)
    assert within_print(lam, SEED_LAMBDA[ref], 3)
    d = methods.elkrief(lin_at("attitude6", ref))
    assert d.info["lambda"] == lam and d.info["mu_bound"] == pytest.approx(lam - 1.0)


def test_elkrief_lambda_star_is_max_row_or_column_sum_plus_one():
    A = np.array([[1.0, -2.0], [0.5, 0.0]])       # rows 3, 0.5; columns 1.5, 2
    assert methods.elkrief_lambda(A) == 4.0
    assert methods.elkrief_lambda(A.T) == 4.0
    assert methods.elkrief_lambda(A, margin=0.25) == 3.25


@pytest.mark.parametrize("model", MODELS6_12)
@pytest.mark.parametrize("ref", REFS)
def test_elkrief_poles_lie_left_of_minus_lambda_star(model, ref):
    d = methods.elkrief(lin_at(model, ref))
    assert d.poles.real.max() < -d.info["lambda"]


@pytest.mark.parametrize("model", MODELS6_12)
@pytest.mark.parametrize("ref", REFS)
def test_elkrief_closed_loop_is_similar_to_minus_a_transpose_minus_two_lambda(model, ref):
    """From A^P + PA^' = -BB': (A - BK) P = -P (A' + 2 lambda* I), so the poles are
    -(2 lambda* + lambda_i(A)); A is nilpotent here, so every pole sits at -2 lambda*."""
    lin = lin_at(model, ref)
    d = methods.elkrief(lin)
    lam, n = d.info["lambda"], lin.A.shape[0]
    lhs = (lin.A - lin.B @ d.K) @ d.P
    rhs = -d.P @ (lin.A.T + 2.0 * lam * np.eye(n))
    assert np.linalg.norm(lhs - rhs) < 1e-9 * np.linalg.norm(rhs)
    np.testing.assert_allclose(d.poles.real, -2.0 * lam, rtol=1e-3)


@pytest.mark.parametrize("excess", [0.0, -0.5, -3.0])
def test_elkrief_refuses_a_lambda_star_at_or_below_the_bound(excess):
    lin = lin_at("attitude6", "3")
    bound = methods.elkrief_lambda(lin.A, 0.0)
    with pytest.raises(ValueError, match=r"must exceed max\(mu_bar, mu_under\)"):
        methods.elkrief(lin, bound + excess)
    with pytest.raises(ValueError, match="must exceed"):
        methods.bar_shalom(lin, presets.BAR_SHALOM_M, bound + excess)
    d = methods.elkrief(lin, bound + 1e-6)                  # just above: accepted, stable
    assert d.poles.real.max() < -bound


def test_elkrief_larger_lambda_star_gives_faster_poles_and_larger_gains():
    lin = lin_at("attitude6", "1")
    designs = [methods.elkrief(lin, lam) for lam in (2.2, 3.0, 5.0, 10.0)]
    fastest = [d.poles.real.max() for d in designs]
    norms = [np.linalg.norm(d.K) for d in designs]
    assert all(a > b for a, b in zip(fastest, fastest[1:]))
    assert all(a < b for a, b in zip(norms, norms[1:]))


# ----------------------------------------------------------------------------- Bar-Shalom
@pytest.mark.parametrize("model", MODELS6_12)
@pytest.mark.parametrize("ref", REFS)
def test_bar_shalom_scales_each_motor_row_of_elkriefs_gain_by_m_i(model, ref):
    lin = lin_at(model, ref)
    e = methods.elkrief(lin)
    bs = methods.bar_shalom(lin, presets.BAR_SHALOM_M)
    np.testing.assert_allclose(bs.K, np.diag(presets.BAR_SHALOM_M) @ e.K, rtol=1e-12, atol=0)
    np.testing.assert_array_equal(bs.P, e.P)                     # Elkrief's P, unchanged
    # motor 3 (back, m_3 = 0.6, eq. 6.46): its gain is 60 % of Elkrief's, entry by entry
    big = np.abs(e.K[2]) > 1e-9 * np.abs(e.K).max()
    np.testing.assert_allclose(bs.K[2, big] / e.K[2, big], 0.6, rtol=1e-12)
    big2 = np.abs(e.K[1]) > 1e-9 * np.abs(e.K).max()
    np.testing.assert_allclose(bs.K[1, big2] / e.K[1, big2], 0.8, rtol=1e-12)
    np.testing.assert_array_equal(bs.K[[0, 3]], e.K[[0, 3]])
    assert bs.poles.real.max() < 0.0                              # still stable


@pytest.mark.parametrize("model", MODELS6_12)
@pytest.mark.parametrize("motor", range(4))
def test_bar_shalom_with_one_m_i_of_0_05_is_still_stable_at_every_reference(model, motor):
    M = np.ones(4)
    M[motor] = 0.05                                   # battery_weights' floor
    for ref in REFS:
        d = methods.bar_shalom(lin_at(model, ref), M)
        assert d.poles.real.max() < -0.5, (model, ref, d.poles.real.max())


@pytest.mark.parametrize("motor", range(4))
def test_attitude_still_stabilises_with_one_motor_weight_at_zero_as_the_seed_reports(motor):
    """Sec. 6.2.6: with m_1 = 0 "the quadrotor still flies": the attitude stabilises. On the
    linear attitude model M = diag(1, 1, 1, 1) with one 0 (outside eq. 4.38's 0 < m_i, so
    applied by hand) keeps every pole left of about -lambda*/2: three motors still give
    roll, pitch and yaw."""
    M = np.ones(4)
    M[motor] = 0.0
    for ref in REFS:
        lin = lin_at("attitude6", ref)
        e = methods.elkrief(lin)
        poles = methods.closed_loop_poles(lin.A, lin.B, np.diag(M) @ e.K)
        assert poles.real.max() < -0.45 * e.info["lambda"]


@pytest.mark.parametrize("motor", range(4))
def test_full_model_with_one_motor_weight_at_zero_keeps_an_uncontrolled_pole_at_the_origin(motor):
    """The seed's three-motor flight is an attitude result only: three motors cannot command
    thrust and three moments, so in the 12-state model one integrator mode is left
    uncontrolled (a pole at 0) and m_i = 0 cannot hold position."""
    M = np.ones(4)
    M[motor] = 0.0
    others = [i for i in range(4) if i != motor]
    for ref in REFS:
        lin = lin_at("full12", ref)
        e = methods.elkrief(lin)
        poles = methods.closed_loop_poles(lin.A, lin.B, np.diag(M) @ e.K)
        assert abs(poles.real.max()) < 1e-5
        assert models.ctrb_rank(lin._replace(B=lin.B[:, others])) < 12
        att = lin_at("attitude6", ref)
        assert models.ctrb_rank(att._replace(B=att.B[:, others])) == 6     # attitude: still 6


@pytest.mark.parametrize("M", [(0.0, 1, 1, 1), (1, 1, 1.2, 1), (1, 1, 1), (1, -0.5, 1, 1),
                               (1, float("nan"), 1, 1)])
def test_bar_shalom_refuses_weights_outside_0_to_1(M):
    with pytest.raises(ValueError, match=r"\(0, 1\]"):
        methods.bar_shalom(lin_at("attitude6", "1"), M)


# ----------------------------------------------------------------------------- eq. 6.44
def test_battery_weights_give_1_for_full_packs():
    np.testing.assert_array_equal(methods.battery_weights([11.1] * 4), 1.0)
    np.testing.assert_array_equal(methods.battery_weights([12.6, 11.5, 11.1, 12.0]), 1.0)


def test_battery_weights_fall_monotonically_as_a_pack_empties():
    v = np.linspace(9.5, 11.6, 400)
    m = methods.battery_weights(v)
    assert np.all(np.diff(m) >= 0.0)
    inside = (v > 9.9 + 0.02) & (v < 11.1)
    assert np.all(np.diff(m[inside]) > 0.0)                 # strictly, above the floor
    assert np.all((m > 0.0) & (m <= 1.0))
    assert m[v <= 9.9].max() == 0.05                         # floor at empty: never m_i = 0
    half = methods.battery_weights([11.1, 11.1, 10.5, 11.1])  # one pack half-used (sec. 6.2.6)
    assert half[2] < 1.0 and np.all(half[[0, 1, 3]] == 1.0)


def test_battery_weights_as_printed_tanh_3v_would_never_fall_in_the_3s_range():
    """Eq. 6.44 as printed, m_i = tanh(3 V_i), is 1 to 1e-12 from 9.9 to 11.1 V, so it
    cannot give fig. 6.18's decay: the design normalises the argument to the usable range."""
    assert np.all(1.0 - np.tanh(3.0 * np.linspace(9.9, 11.1, 13)) < 1e-12)
    assert methods.battery_weights([9.9 + 0.6])[0] < 0.95
