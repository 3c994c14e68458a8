"""Hover linearisation by central differences (seed 001 sec. 4.2.2) against the closed form."""
import math

import control
import numpy as np
import pytest

from firmware_py.control.linearize import (attitude_linearization, full_dynamics,
                                           hover_ab_closed_form, hover_linearization)
from firmware_py.model import DEFAULT_MODEL


def test_hover_trim_is_an_equilibrium():
    f = full_dynamics(DEFAULT_MODEL, np.zeros(12), DEFAULT_MODEL.hover_volts())
    assert np.abs(f).max() < 1e-12
    assert DEFAULT_MODEL.hover_volts() == pytest.approx((2.85176,) * 4, abs=1e-5)   # eq. 5.5


def test_central_differences_match_the_closed_form_hover_model():
    lin = hover_linearization(DEFAULT_MODEL)
    A, B = hover_ab_closed_form(DEFAULT_MODEL)
    np.testing.assert_allclose(lin.A, A, atol=1e-8)
    np.testing.assert_allclose(lin.B, B, rtol=1e-8, atol=1e-8)


def test_closed_form_entries_are_the_annex_b1_ones():
    _, B = hover_ab_closed_form(DEFAULT_MODEL)
    A, _ = hover_ab_closed_form(DEFAULT_MODEL)
    g = DEFAULT_MODEL.g
    assert A[6, 4] == -g and A[7, 3] == g                       # U' = -g theta, V' = +g phi
    assert B[8] == pytest.approx([-7.2281] * 4, abs=1e-3)       # -c g / m
    assert B[9] == pytest.approx([0, -183.106, 0, 183.106], abs=1e-2)
    assert B[10] == pytest.approx([183.106, 0, -183.106, 0], abs=1e-2)
    assert B[11] == pytest.approx([-3.3731, 3.3731, -3.3731, 3.3731], abs=1e-3)


def test_the_hover_model_is_controllable():
    lin = hover_linearization(DEFAULT_MODEL)
    assert np.linalg.matrix_rank(control.ctrb(lin.A, lin.B)) == 12     # seed eq. 6.9


def test_attitude_model_at_a_pitched_reference_has_the_euler_rate_block():
    # seed 001 eq. 6.24: x_eq,1 = [0 -0.1 0 0 0 0] -> upper-right block T(phi, theta)
    lin = attitude_linearization(DEFAULT_MODEL, [0.0, -0.1, 0.0, 0.0, 0.0, 0.0])
    np.testing.assert_allclose(lin.A[:3, 3:], [[1, 0, -0.1003], [0, 1, 0], [0, 0, 1.0050]], atol=1e-4)
    assert np.abs(lin.A[:, :3]).max() < 1e-9 and np.abs(lin.A[3:, 3:]).max() < 1e-9
    np.testing.assert_allclose(lin.B[3:], hover_ab_closed_form(DEFAULT_MODEL)[1][9:], rtol=1e-7)


def test_yawed_hover_model_rotates_the_position_rows():
    psi = math.radians(90.0)
    x = np.zeros(12)
    x[5] = psi
    lin = hover_linearization(DEFAULT_MODEL, x_eq=x)
    np.testing.assert_allclose(lin.A[0, 6:9], [0, -1, 0], atol=1e-8)    # X' = -V facing east
    np.testing.assert_allclose(lin.A[1, 6:9], [1, 0, 0], atol=1e-8)


def test_expm_matches_scipy_and_closed_forms():
    from scipy.linalg import expm as scipy_expm
    from firmware_py.control.linearize import expm
    rng = np.random.default_rng(7)
    for scale in (1e-6, 1e-2, 0.5, 3.0, 40.0):          # 40: several squarings
        for n in (1, 2, 3, 6, 16):
            M = rng.normal(size=(n, n)) * scale
            ref = scipy_expm(M)                          # itself off by up to ~3e-12 at 40
            assert np.abs(expm(M) - ref).max() <= 1e-10 * np.abs(ref).max(), (scale, n)
    for t in (1e-3, 0.7, 25.0):                          # a rotation: [[cos, -sin], [sin, cos]]
        R = expm([[0.0, -t], [t, 0.0]])
        assert np.allclose(R, [[math.cos(t), -math.sin(t)], [math.sin(t), math.cos(t)]], rtol=0, atol=1e-13)
    N = np.diag([1.0, 1.0], 1) * 0.3                     # nilpotent: the series ends at N^2 / 2
    assert np.allclose(expm(N), np.eye(3) + N + N @ N / 2.0, rtol=0, atol=1e-15)
    assert np.array_equal(expm(np.zeros((3, 3))), np.eye(3))
    with pytest.raises(ValueError):
        expm(np.ones((2, 3)))
    with pytest.raises(ValueError):
        expm([[np.nan]])


def test_zoh_is_control_c2d_on_the_design_models():
    from firmware_py.control.design.models import linearize
    from firmware_py.control.linearize import zoh
    for name, n in (("attitude6", 6), ("full12", 12), ("full12i", 16)):
        lin = linearize(name, DEFAULT_MODEL, np.zeros(n))
        for dt in (1 / 400, 1 / 200, 0.1):
            Phi, Gam = zoh(lin.A, lin.B, dt)
            ref = control.c2d(control.ss(lin.A, lin.B, np.eye(n), 0), dt, method="zoh")
            assert np.allclose(Phi, ref.A, rtol=1e-13, atol=1e-15), (name, dt)
            assert np.allclose(Gam, ref.B, rtol=1e-13, atol=1e-15 * np.abs(ref.B).max()), (name, dt)
    with pytest.raises(ValueError):
        zoh(np.zeros((2, 2)), np.zeros((3, 1)), 0.01)
    with pytest.raises(ValueError):
        zoh(np.zeros((2, 2)), np.zeros((2, 1)), 0.0)
