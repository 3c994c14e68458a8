"""The seed 001 linear models at its reference states (Velosa 2011 eq. 6.1-6.9, 6.16-6.28,
annex B.1), reproduced to the precision the seed prints them."""
import numpy as np
import pytest

from firmware_py.control.design import models, presets

from .conftest import REFS, SEED, lin_at, within_print

# eq. 6.24-6.27: the upper-right block of the attitude A (Euler-rate matrix at x_eq)
PRINTED_ATTITUDE_A_UR = {
    "1": [[1, 0, -0.1003], [0, 1, 0], [0, 0, 1.0050]],
    "2": [[1, 0, 0], [0, 1, 0], [0, 0, 1]],
    "3": [[1, 0.0100, 0.0998], [0, 0.9950, -0.0998], [0, 0.1003, 1]],
    "4": [[1, 0, 0], [0, 0.9950, 0.0998], [0, -0.0998, 0.9950]],
}
# eq. 6.24-6.27: B = 100 * [...], the same at every reference
PRINTED_ATTITUDE_B_OVER_100 = [[0, 0, 0, 0], [0, 0, 0, 0], [0, 0, 0, 0],
                               [0, -1.8317, 0, 1.8317],
                               [1.8317, 0, -1.8317, 0],
                               [-0.0337, 0.0337, -0.0337, 0.0337]]
# annex B.1 (1.0e+002 * ...), rows W, P, Q, R of the 12-state B, as printed (15 digits)
ANNEX_B_W = -0.072297218327577
ANNEX_B_PQ = 1.831529530956955
ANNEX_B_R = 0.033738701886049
ANNEX_A_G = 9.809999999836501            # the annex's |A(U,theta)| = |A(V,phi)|
X, Y, Z, PHI, THETA, PSI, U, V, W, P, Q, R = range(12)


# ----------------------------------------------------------------------------- attitude6
@pytest.mark.parametrize("ref", REFS)
def test_attitude_a_upper_right_block_matches_eq_6_24_to_6_27_to_four_decimals(ref):
    lin = lin_at("attitude6", ref)
    assert within_print(lin.A[:3, 3:], PRINTED_ATTITUDE_A_UR[ref], 4)
    # the rest of A is zero: at rest the angles do not enter the rates (A = [[0, T], [0, 0]])
    rest = lin.A.copy()
    rest[:3, 3:] = 0.0
    assert np.abs(rest).max() < 1e-9


@pytest.mark.parametrize("ref", REFS)
def test_attitude_b_is_100_times_the_printed_matrix_with_1_8317_and_0_0337(ref):
    lin = lin_at("attitude6", ref)
    assert within_print(lin.B / 100.0, PRINTED_ATTITUDE_B_OVER_100, 4)


def test_attitude_b_of_eq_6_24_is_the_c_0_398_preset_not_the_annex_one():
    # 1.8317 is c g d / I with c = 0.398; the annex-B preset gives 1.8315 and does not round to it
    assert within_print(lin_at("attitude6", "1").B[3, 3] / 100, 1.8317, 4)
    assert not within_print(lin_at("attitude6", "1", "seed001-annexb").B[3, 3] / 100, 1.8317, 4)


@pytest.mark.parametrize("ref", REFS)
def test_attitude_u_eq_is_2_852_volts_on_every_motor(ref):
    lin = lin_at("attitude6", ref)
    assert within_print(lin.u_eq, [2.852] * 4, 3)
    assert lin.trim_residual < 1e-12


@pytest.mark.parametrize("ref", REFS)
def test_attitude_model_is_controllable_rank_6_eq_6_28(ref):
    assert models.ctrb_rank(lin_at("attitude6", ref)) == 6


# ----------------------------------------------------------------------------- full12
@pytest.mark.parametrize("ref", REFS)
def test_full_a_has_only_the_kinematic_ones_and_plus_minus_g_of_annex_b1(ref):
    lin = lin_at("full12", ref, "seed001-annexb")
    expected = np.zeros((12, 12))
    for i in range(6):
        expected[i, i + 6] = 1.0                 # X'=U, Y'=V, Z'=W, phi'=P, theta'=Q, psi'=R
    expected[U, THETA] = -ANNEX_A_G              # U' = -g theta (annex B.1, OCR-placed)
    expected[V, PHI] = +ANNEX_A_G                # V' = +g phi
    np.testing.assert_allclose(lin.A, expected, rtol=0, atol=1e-11)


def test_full_a_reproduces_the_annex_9_80999999983650_of_central_differences_h_1e_5():
    # -g sin(h)/h with h = 1e-5 (eq. 4.14): the annex's 16 printed digits, not -9.81
    lin = lin_at("full12", "1")
    assert abs(lin.A[U, THETA] + ANNEX_A_G) < 1e-11
    assert abs(lin.A[V, PHI] - ANNEX_A_G) < 1e-11
    assert abs(lin.A[U, THETA] + 9.81) > 1e-10


@pytest.mark.parametrize("ref", REFS)
def test_full_b_matches_annex_b1_with_the_annex_preset(ref):
    B = lin_at("full12", ref, "seed001-annexb").B / 100.0
    expected = np.zeros((12, 4))
    expected[W] = ANNEX_B_W
    expected[P] = ANNEX_B_PQ * np.array([0, -1, 0, 1])
    expected[Q] = ANNEX_B_PQ * np.array([1, 0, -1, 0])
    expected[R] = ANNEX_B_R * np.array([-1, 1, -1, 1])
    np.testing.assert_allclose(B, expected, rtol=1e-9, atol=1e-15)
    # as printed to 4 decimals of B itself: -7.2297, 183.1530, 3.3739
    assert within_print(B[W] * 100, [-7.2297] * 4, 4)
    assert within_print(B[R] * 100, [-3.3739, 3.3739, -3.3739, 3.3739], 4)


def test_the_annex_numbers_come_from_c_equal_1_135_over_2_852_not_from_c_0_398():
    """Annex B.1 is ~0.008 % below c = 0.398: its c is (m/4 + V0) / 2.852 (the printed hover
    volts taken as exact), which SEED001_ANNEX_B reproduces to ~1e-11; SEED001 misses the
    printed -7.2297 and 1.8315 in the fourth decimal."""
    annex = lin_at("full12", "1", "seed001-annexb").B
    seed = lin_at("full12", "1").B
    assert abs(annex[W, 0] / (ANNEX_B_W * 100) - 1) < 1e-10
    assert abs(annex[P, 3] / (ANNEX_B_PQ * 100) - 1) < 1e-10
    assert abs(annex[R, 3] / (ANNEX_B_R * 100) - 1) < 1e-10
    assert not within_print(seed[W, 0], -7.2297, 4)             # -7.2303
    assert not within_print(seed[P, 3] / 100, 1.8315, 4)         # 1.8317
    assert presets.SEED001_ANNEX_B.hover_volts() == pytest.approx((2.852,) * 4, abs=1e-12)


@pytest.mark.parametrize("preset", ["seed001", "seed001-annexb"])
@pytest.mark.parametrize("ref", REFS)
def test_full_u_eq_is_the_trimmed_2_852_volts_eq_6_5_to_6_8(ref, preset):
    lin = lin_at("full12", ref, preset)
    assert within_print(lin.u_eq, [2.852] * 4, 3)
    np.testing.assert_allclose(lin.u_eq, presets.PRESETS[preset].hover_volts(), atol=1e-9)
    assert lin.trim_residual < 1e-9


@pytest.mark.parametrize("ref", REFS)
def test_full_model_is_controllable_rank_12_eq_6_9(ref):
    assert models.ctrb_rank(lin_at("full12", ref)) == 12


def test_full12i_appends_the_integrals_of_x_y_z_psi_and_stays_controllable():
    lin = lin_at("full12i", "1")
    assert lin.A.shape == (16, 16) and lin.B.shape == (16, 4)
    expected = np.zeros((4, 16))
    for row, state in enumerate((X, Y, Z, PSI)):
        expected[row, state] = 1.0
    np.testing.assert_array_equal(lin.A[12:], expected)
    np.testing.assert_array_equal(lin.B[12:], 0.0)
    np.testing.assert_allclose(lin.A[:12, :12], lin_at("full12", "1").A)
    assert models.ctrb_rank(lin) == 16


# ----------------------------------------------------------------------------- refusals
@pytest.mark.parametrize("state, value", [(PHI, 0.1), (THETA, -0.1), (U, 1.0), (P, 0.2)])
def test_full_reference_that_is_not_an_equilibrium_is_refused_naming_the_residual(state, value):
    x = np.zeros(12)
    x[state] = value
    with pytest.raises(ValueError, match=r"not an equilibrium: \|f\(x_eq, u_eq\)\| = [0-9.]+"):
        models.linearize("full12", SEED, x)
    with pytest.raises(ValueError, match="not an equilibrium"):
        models.linearize("full12i", SEED, np.concatenate([x, np.zeros(4)]))


def test_full_tilt_residual_is_g_sin_phi():
    x = np.zeros(12)
    x[PHI] = 0.1
    with pytest.raises(ValueError, match=r"= 0\.979 "):            # 9.81 sin(0.1), no volts hold it
        models.linearize("full12", SEED, x)


def test_full_reference_at_a_yaw_is_an_equilibrium():
    x = np.zeros(12)
    x[PSI] = 0.5
    lin = models.linearize("full12", SEED, x)
    assert lin.trim_residual < 1e-9


def test_attitude_reference_with_a_rate_is_refused_saying_the_rates_must_be_zero():
    with pytest.raises(ValueError, match=r"not an equilibrium.*P = Q = R = 0"):
        models.linearize("attitude6", SEED, [0, 0, 0, 0.1, 0, 0])


def test_unknown_model_and_wrong_length_are_refused():
    with pytest.raises(ValueError, match="unknown model"):
        models.linearize("full6", SEED, np.zeros(6))
    with pytest.raises(ValueError, match="5 values, attitude6 has 6"):
        models.linearize("attitude6", SEED, np.zeros(5))
    with pytest.raises(ValueError, match="unknown reference"):
        presets.reference_states("full12", ["5"])
