"""Batz-Kleinman (eq. 4.39-4.41, sec. 6.1.4-6.1.6, 6.2.7) and the controllability-Gramian
law (eq. 4.42-4.44, sec. 6.2.8)."""
import numpy as np
import pytest
from scipy.integrate import solve_ivp
from scipy.linalg import expm

from firmware_py.control.design import methods, presets

from .conftest import REFS, lin_at, within_print

MODELS6_12 = ("attitude6", "full12")
TAUS = (0.25, 0.8, 2.0)             # sec. 6.2.7 (attitude) and 6.1.4 (position)


def simpson_p(lin, tau: float, intervals: int = 400) -> np.ndarray:
    """Composite Simpson of P(tau) = int_0^tau e^-At BB' e^-A't dt, the seed's suggestion."""
    t = np.linspace(0.0, tau, intervals + 1)
    w = np.ones(intervals + 1)
    w[1:-1:2], w[2:-1:2] = 4.0, 2.0
    BB = lin.B @ lin.B.T
    P = np.zeros_like(lin.A)
    for wk, tk in zip(w, t):
        E = expm(-lin.A * tk)
        P += wk * (E @ BB @ E.T)
    return P * (tau / intervals) / 3.0


# ----------------------------------------------------------------------------- Batz-Kleinman
@pytest.mark.parametrize("model", MODELS6_12)
@pytest.mark.parametrize("ref", REFS)
def test_batz_kleinman_smaller_tau_gives_larger_gains_and_faster_poles(model, ref):
    lin = lin_at(model, ref)
    designs = [methods.batz_kleinman(lin, tau) for tau in TAUS]
    norms = [np.linalg.norm(d.K) for d in designs]
    slowest = [d.poles.real.max() for d in designs]
    fastest = [d.poles.real.min() for d in designs]
    assert norms[0] > norms[1] > norms[2]
    assert slowest[0] < slowest[1] < slowest[2] < 0.0
    assert fastest[0] < fastest[1] < fastest[2]


@pytest.mark.parametrize("model", MODELS6_12)
@pytest.mark.parametrize("ref", REFS)
def test_batz_kleinman_poles_scale_exactly_as_one_over_tau(model, ref):
    """A is nilpotent (chains of integrators) at every seed reference, so changing tau only
    rescales time: tau * poles(tau) is the same set for every tau (the slowest real part is
    -2/tau: -8 at 0.25 s, -2.5 at 0.8 s, -1 at 2 s)."""
    lin = lin_at(model, ref)
    scaled = []
    for tau in TAUS:
        poles = methods.batz_kleinman(lin, tau).poles
        assert poles.real.max() == pytest.approx(-2.0 / tau, rel=1e-6)
        p = poles * tau
        scaled.append((np.sort(p.real), np.sort(np.abs(p.imag))))
    for re, im in scaled[1:]:
        np.testing.assert_allclose(re, scaled[0][0], rtol=1e-6)
        np.testing.assert_allclose(im, scaled[0][1], rtol=1e-6, atol=1e-6)


@pytest.mark.parametrize("model", MODELS6_12)
def test_batz_kleinman_is_stable_for_every_tau_tried(model):
    for ref in REFS + ("hover",):
        lin = lin_at(model, ref)
        for tau in np.geomspace(0.05, 10.0, 9):
            assert methods.batz_kleinman(lin, tau).poles.real.max() < 0.0, (ref, tau)


@pytest.mark.parametrize("tau", [0.0, -0.25, float("nan")])
def test_batz_kleinman_refuses_tau_not_above_zero(tau):
    with pytest.raises(ValueError, match="tau must be > 0"):
        methods.batz_kleinman(lin_at("attitude6", "1"), tau)


@pytest.mark.parametrize("model", MODELS6_12)
@pytest.mark.parametrize("tau", TAUS)
def test_batz_kleinman_p_by_expm_equals_composite_simpson_of_eq_4_41(model, tau):
    for ref in ("1", "3"):
        lin = lin_at(model, ref)
        P = methods.batz_kleinman(lin, tau).P
        Ps = simpson_p(lin, tau)
        assert np.linalg.norm(Ps - P) / np.linalg.norm(P) < 1e-8


def test_batz_kleinman_tau_min_0_6_is_where_the_1_m_step_leaves_the_esc_range():
    """Sec. 6.1.6: tau = 0.6 is the least that flies the 12-state mission, tau in ]0, 0.5]
    fails (found by trial). The linear law is stable for any tau (above); what changes at
    0.5-0.6 is the first-instant demand of the 1 m forward step x_eq,1 -> x_eq,2,
    u = u_eq - L (x_eq,1 - x_eq,2): inside the ESC's [0, 5] V for tau >= 0.6, outside it
    (saturated, so the linear guarantee is lost) for tau <= 0.5. [interp: the seed gives
    no reason for its 0.6]"""
    lin = lin_at("full12", "2")
    dx = np.array(presets.FULL_REFS["1"]) - np.array(presets.FULL_REFS["2"])
    for tau, inside in ((0.3, False), (0.4, False), (0.5, False), (0.6, True), (0.8, True),
                        (2.0, True)):
        u = lin.u_eq - methods.batz_kleinman(lin, tau).K @ dx
        assert bool(np.all((u >= 0.0) & (u <= 5.0))) == inside, (tau, u)


# ----------------------------------------------------------------------------- Gramian
@pytest.mark.parametrize("model", MODELS6_12)
@pytest.mark.parametrize("T", [0.25, 0.8, 2.0, 5.0])
def test_gramian_feedback_gain_over_horizon_t_equals_batz_kleinman_with_tau_t(model, T):
    for ref in REFS:
        lin = lin_at(model, ref)
        g, bk = methods.gramian(lin, T), methods.batz_kleinman(lin, T)
        np.testing.assert_allclose(g.K, bk.K, rtol=0, atol=1e-9 * np.abs(bk.K).max())
        assert g.poles.real.max() < 0.0


def _fly_open_loop(lin, transfer, x0):
    sol = solve_ivp(lambda t, x: lin.A @ x + lin.B @ transfer.u(t), (0.0, transfer.T), x0,
                    method="DOP853", rtol=1e-12, atol=1e-14)
    assert sol.success
    return sol.y[:, -1]


@pytest.mark.parametrize("model, ref, T", [("attitude6", "3", 5.0), ("attitude6", "1", 0.5),
                                           ("full12", "2", 2.0), ("full12", "4", 5.0)])
def test_gramian_transfer_drives_x0_to_x1_in_exactly_t_on_the_linear_model(model, ref, T):
    lin = lin_at(model, ref)
    rng = np.random.default_rng(7)
    n = lin.A.shape[0]
    x0, x1 = 0.1 * rng.normal(size=n), 0.1 * rng.normal(size=n)
    tr = methods.gramian_transfer(lin, x0, x1, T)
    x_T = _fly_open_loop(lin, tr, x0)
    assert np.abs(x_T - x1).max() < 1e-9
    # and not before: halfway there it is still far from x1
    sol = solve_ivp(lambda t, x: lin.A @ x + lin.B @ tr.u(t), (0.0, T / 2), x0, rtol=1e-10,
                    atol=1e-12)
    assert np.abs(sol.y[:, -1] - x1).max() > 1e-3


@pytest.mark.parametrize("i", [0, 1, 2])
def test_gramian_rest_to_rest_controls_pass_through_u_eq_at_mid_segment(i):
    """Sec. 6.2.8: "the controls pass through 2.852 V at t = 7.5, 12.5, 17.5 s", the middle
    of each 5 s transfer x_eq,i -> x_eq,i+1. Rest to rest, the minimum-energy u~ is odd
    about T/2, so u = u_eq there, and u~(T - t) = -u~(t)."""
    refs = presets.reference_states("attitude6", REFS)
    (_, xa), (_, xb) = refs[i], refs[i + 1]
    lin = lin_at("attitude6", REFS[i + 1])                     # the target's linear model
    T = presets.SEGMENT_S
    tr = methods.gramian_transfer(lin, xa - xb, np.zeros(6), T)
    assert np.abs(_fly_open_loop(lin, tr, xa - xb)).max() < 1e-9   # arrives at x_eq,i+1
    u_mid = lin.u_eq + tr.u(T / 2)
    assert within_print(u_mid, [2.852] * 4, 3)
    assert np.abs(tr.u(T / 2)).max() < 1e-12
    for t in (0.0, 0.7, 1.9, 2.4):
        np.testing.assert_allclose(tr.u(T - t), -tr.u(t), rtol=0, atol=1e-12)
    assert np.abs(tr.u(0.0)).max() > 1e-4                      # it does move the motors


def test_gramian_refuses_a_horizon_not_above_zero():
    with pytest.raises(ValueError, match="horizon T must be > 0"):
        methods.gramian(lin_at("attitude6", "1"), 0.0)
