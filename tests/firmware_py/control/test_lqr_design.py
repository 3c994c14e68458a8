"""LQR with the Bryson rule (seed 001 sec. 4.2.3) and the default hover design."""
import dataclasses
import math

import numpy as np
import pytest
import scipy.linalg

from firmware_py.control.linearize import hover_linearization
from firmware_py.control.lqr_design import (DEFAULT_X_MAX, LEAD_X_MAX, SEED_ATTITUDE_X_MAX,
                                            bryson_weights, closed_loop_eigenvalues,
                                            design_attitude_lqr, design_hover_lqr, full_x_max,
                                            hover_maxima_for_poles, lqr_bryson)
from firmware_py.model import DEFAULT_MODEL

SEED_LAMBDA_SPEC = [-0.5294, -1649.1, -1649.1, -42.961, -0.1250, -0.5294]   # seed 001 eq. 6.32


def discrete_with_rotor_lag(K, tau_s=0.02, dt_s=0.0025):
    """Continuous s-plane equivalents of the 400 Hz loop with a first-order rotor lag."""
    lin = hover_linearization(DEFAULT_MODEL)
    n, m = 12, 4
    Aa = np.block([[lin.A, lin.B], [np.zeros((m, n)), -np.eye(m) / tau_s]])
    Ba = np.vstack([np.zeros((n, m)), np.eye(m) / tau_s])
    E = scipy.linalg.expm(np.block([[Aa, Ba], [np.zeros((m, n + 2 * m))]]) * dt_s)
    Ad, Bd = E[:n + m, :n + m], E[:n + m, n + m:]
    z = np.linalg.eigvals(Ad - Bd @ np.hstack([K, np.zeros((m, m))]))
    return z, np.log(z.astype(complex)) / dt_s


def test_bryson_rule_with_the_esc_limit_gives_r_0_04():
    Q, R = bryson_weights([0.5, 2.0], 5.0)
    np.testing.assert_allclose(R, 0.04 * np.eye(4))        # seed 001 eq. 6.31
    np.testing.assert_allclose(np.diag(Q), [4.0, 0.25])
    with pytest.raises(ValueError):
        bryson_weights([0.5, 0.0], 5.0)


def test_seed_attitude_lqr_reproduces_lambda_spec():
    # The seed's g = 9.81 (seed 001 L1453) and its Bryson maxima (control_spec.md A5).
    seed_model = dataclasses.replace(DEFAULT_MODEL, g=9.81)
    _, res = design_attitude_lqr(seed_model, SEED_ATTITUDE_X_MAX, u_max=5.0)
    np.testing.assert_allclose(np.sort(res.E.real), np.sort(SEED_LAMBDA_SPEC), rtol=2e-4)
    assert np.abs(res.E.imag).max() < 1e-6
    np.testing.assert_allclose(np.diag(res.Q)[3:], 1.6211, rtol=1e-4)    # 1/(pi/4)^2 = Q_optima's 1.6211


def test_attitude_entry_has_the_att6_layout():
    entry, res = design_attitude_lqr(DEFAULT_MODEL)
    assert entry.method == "lqr" and entry.states == "att6"
    assert entry.K.shape == (4, 6) and entry.x_eq.shape == (6,)
    np.testing.assert_allclose(entry.u_eq, DEFAULT_MODEL.hover_volts())


def test_hover_design_returns_a_full12_gain_entry():
    entry = design_hover_lqr(DEFAULT_MODEL)
    assert entry.method == "lqr" and entry.states == "full12"
    assert entry.K.shape == (4, 12)
    np.testing.assert_array_equal(entry.x_eq, np.zeros(12))
    np.testing.assert_allclose(entry.u_eq, DEFAULT_MODEL.hover_volts())


def test_default_hover_poles_are_the_documented_ones():
    entry = design_hover_lqr(DEFAULT_MODEL)
    lin = hover_linearization(DEFAULT_MODEL)
    E = closed_loop_eigenvalues(lin.A, lin.B, entry.K)
    expected = [-1.832 + 0.790j, -4.740 + 3.602j, -2.139 + 2.112j, -2.199 + 2.197j]
    for pole in expected:
        for p in (pole, pole.conjugate()):
            assert np.min(np.abs(E - p)) < 0.01, (p, E)
    assert np.all(E.real < -1.5)


def test_default_design_is_well_damped_at_400_hz_with_a_20_ms_rotor_lag():
    z, s = discrete_with_rotor_lag(design_hover_lqr(DEFAULT_MODEL).K)
    assert np.abs(z).max() < 1.0
    zeta = -s.real / np.abs(s)
    assert zeta.min() > 0.7


def test_first_parameter_defaults_put_the_rate_loop_out_of_reach_of_a_400_hz_loop():
    K = design_hover_lqr(DEFAULT_MODEL, LEAD_X_MAX).K
    lin = hover_linearization(DEFAULT_MODEL)
    E = closed_loop_eigenvalues(lin.A, lin.B, K)
    assert E.real.min() < -1600.0                  # the seed-style -1650 rad/s rate pole
    z, _ = discrete_with_rotor_lag(K)
    assert np.abs(z).max() > 1.0                   # unstable as sampled


def test_pole_assignment_maxima_place_the_requested_poles():
    xm = hover_maxima_for_poles(DEFAULT_MODEL, (2.0, 0.9), (6.0, 0.8), 3.0, 3.0)
    lin = hover_linearization(DEFAULT_MODEL)
    res = lqr_bryson(lin.A, lin.B, full_x_max(xm))
    for w, zeta in ((2.0, 0.9), (6.0, 0.8)):
        p = complex(-zeta * w, w * math.sqrt(1 - zeta * zeta))
        assert np.min(np.abs(res.E - p)) < 1e-4
    # altitude and yaw: omega as asked
    alt_yaw = [e for e in res.E if abs(abs(e) - 3.0) < 1e-3]
    assert len(alt_yaw) == 4
    # the rounded defaults are within 10 % of these maxima
    for k, v in DEFAULT_X_MAX.items():
        assert v == pytest.approx(xm[k], rel=0.1)


def test_pole_assignment_refuses_a_pattern_a_diagonal_q_cannot_give():
    with pytest.raises(ValueError):
        hover_maxima_for_poles(DEFAULT_MODEL, (2.0, 0.3), (6.0, 0.3), 3.0, 3.0)


def test_x_max_mapping_fills_defaults_and_refuses_unknown_keys():
    xm = full_x_max({"pos": 1.0})
    assert xm[0] == xm[1] == 1.0 and xm[2] == DEFAULT_X_MAX["alt"]
    with pytest.raises(ValueError, match="unknown"):
        full_x_max({"poss": 1.0})
    with pytest.raises(ValueError):
        full_x_max([1.0] * 11)


def test_scaling_every_maximum_and_u_max_together_leaves_k_unchanged():
    # the same design in parameter-table-friendly numbers: x_max / 100 with u_max = 0.05 V
    scaled = {k: v / 100.0 for k, v in DEFAULT_X_MAX.items()}
    np.testing.assert_allclose(design_hover_lqr(DEFAULT_MODEL, scaled, u_max=0.05).K,
                               design_hover_lqr(DEFAULT_MODEL).K, rtol=1e-9, atol=1e-12)
