"""The gains are steady-state discrete Kalman gains: c2d models and control.dlqe (kalmd),
computed in plain numpy at boot and held here to python-control's own answers."""
from __future__ import annotations

import math

import control
import numpy as np
import pytest
from scipy.integrate import quad_vec
from scipy.linalg import expm

from firmware_py.estimation import (Estimator, EstimatorConfig, attitude_model, design_estimator,
                                    pressure_altitude_m, seed_attitude_design, van_loan_qd)
from firmware_py.estimation.design import (baro_height_noise_m, design_nav_baro, design_nav_gps,
                                           filter_dare, mag_yaw_noise_rad)
from firmware_py.model import DEFAULT_MODEL

T = 1.0 / 400.0


@pytest.fixture(scope="module")
def est():
    return Estimator(DEFAULT_MODEL, EstimatorConfig(), loop_rate_hz=400.0)


def test_attitude_model_is_the_seed_hover_model():
    A, B, u_eq = attitude_model(DEFAULT_MODEL)
    assert np.array_equal(A[0:3, 3:6], np.eye(3)) and np.count_nonzero(A) == 3
    g = DEFAULT_MODEL.g
    # control_spec A4 (seed eq. 6.24-6.27): 100 * 1.8317 and 100 * 0.0337 with g = 9.81
    assert B[3, 3] == pytest.approx(0.398 * g * 0.38 / 0.0081) == pytest.approx(183.17, rel=1e-3)
    assert B[5, 1] == pytest.approx(0.398 * g * 0.014 / 0.0162) == pytest.approx(3.37, rel=2e-3)
    assert list(np.sign(B[3])) == [0, -1, 0, 1] and list(np.sign(B[4])) == [1, 0, -1, 0]
    assert list(np.sign(B[5])) == [-1, 1, -1, 1]
    assert np.allclose(u_eq, 2.852, atol=1e-3)                # seed eq. 5.5


def test_filter_form_gain_is_p_ct_over_innovation_covariance(est):
    for d in est.design.channels():
        P, C, R = d.P, d.C, d.Rd
        assert np.allclose(d.M, P @ C.T @ np.linalg.inv(C @ P @ C.T + R)), d.name
        # python-control's dlqe returns the predictor gain L = Phi M
        assert np.allclose(d.L, d.Phi @ d.M), d.name
        # P solves the filter DARE: P = Phi (P - M C P) Phi' + Qd
        assert np.allclose(P, d.Phi @ (P - d.M @ C @ P) @ d.Phi.T + d.Qd, rtol=1e-8, atol=1e-14), d.name
        assert np.all(np.abs(d.poles) < 1.0), d.name


@pytest.mark.parametrize("cfg, hz", [(EstimatorConfig(), 400.0), (EstimatorConfig(), 200.0),
                                     (EstimatorConfig(accel_bias_walk_m_s2_sqrt_s=0.0,
                                                      gyro_bias_walk_rad_s_sqrt_s=0.0), 400.0)])
def test_every_channel_is_python_controls_c2d_and_dlqe(cfg, hz):
    """The boot designs without scipy or python-control (zoh + filter_dare); the result is
    theirs to round-off, also with zero bias walks (poles on the unit circle)."""
    design = design_estimator(DEFAULT_MODEL, cfg, hz)
    for d in [*design.channels(), seed_attitude_design(DEFAULT_MODEL)]:
        n = d.A.shape[0]
        sysd = control.c2d(control.ss(d.A, d.B, d.C, np.zeros((d.C.shape[0], d.B.shape[1]))), d.ts_s, "zoh")
        assert np.allclose(d.Phi, sysd.A, rtol=1e-13, atol=1e-15), d.name
        assert np.allclose(d.Gamma, sysd.B, rtol=1e-13, atol=1e-15 * np.abs(sysd.B).max()), d.name
        L, P, E = control.dlqe(sysd.A, np.eye(n), d.C, d.Qd, d.Rd)
        assert np.allclose(d.P, P, rtol=1e-10, atol=1e-12 * np.abs(P).max()), d.name
        assert np.allclose(d.L, L, rtol=1e-10, atol=1e-12 * np.abs(L).max()), d.name
        assert np.allclose(np.sort(np.abs(d.poles)), np.sort(np.abs(E)), rtol=1e-9), d.name


def test_filter_dare_solves_the_dare_to_round_off():
    d = design_nav_gps(EstimatorConfig(), T, 0.05, "nav")
    P = filter_dare(d.Phi, d.C, d.Qd, d.Rd)
    S = d.C @ P @ d.C.T + d.Rd
    residual = d.Phi @ P @ d.Phi.T - d.Phi @ P @ d.C.T @ np.linalg.solve(S, d.C @ P @ d.Phi.T) + d.Qd - P
    assert np.abs(residual).max() <= 1e-14 * np.abs(P).max()
    assert np.array_equal(P, P.T)
    assert np.array_equal(P, filter_dare(d.Phi, d.C, d.Qd, d.Rd))      # deterministic


def test_tilt_gain_equals_dlqe_on_the_c2d_model(est):
    """Independent of design.py: c2d by hand, Qd in closed form, dlqe, filter form."""
    cfg = est.config
    qa, qb = cfg.angle_noise_rad_sqrt_s ** 2, cfg.gyro_bias_walk_rad_s_sqrt_s ** 2
    sysd = control.c2d(control.ss([[0, -1], [0, 0]], [[1], [0]], [[1, 0]], 0), T)
    # Van Loan for angle' = w - b: closed form
    Qd = np.array([[qa * T + qb * T ** 3 / 3, -qb * T ** 2 / 2], [-qb * T ** 2 / 2, qb * T]])
    R = np.array([[cfg.tilt_noise_rad ** 2]])
    C = np.array([[1.0, 0.0]])
    L, P, _ = control.dlqe(sysd.A, np.eye(2), C, Qd, R)
    M = P @ C.T / (C @ P @ C.T + R)
    assert np.allclose(est.gains.m_tilt, M.ravel(), rtol=1e-9)
    assert np.allclose(est.design.tilt.M, M, rtol=1e-9)
    assert np.allclose(L, sysd.A @ M)


def test_every_runtime_gain_is_the_design_gain(est):
    d = est.design
    assert est.gains.m_rate == tuple(np.diag(d.rate.M))
    assert est.gains.m_level == tuple(d.tilt_level.M[:, 0])
    assert est.gains.m_head == tuple(d.heading.M[:, 0])
    assert np.array_equal(np.array(est.gains.m_h), d.nav_h.M)
    assert np.array_equal(np.array(est.gains.m_baro), d.nav_baro.M[:, 0])
    assert np.array_equal(np.array(est.gains.m_vgps), d.nav_v_gps.M)
    assert est.gains.m_off == d.origin_alt.M[0, 0]
    report = est.design_report()
    assert report[d.tilt.name]["M"] == d.tilt.M.tolist()
    assert set(report) == {c.name for c in d.channels()}


def test_each_sensor_is_designed_at_its_own_period(est):
    d, cfg = est.design, est.config
    assert d.rate.ts_s == d.tilt.ts_s == T
    assert d.heading.ts_s == pytest.approx(1.0 / cfg.mag_rate_hz)
    assert d.nav_baro.ts_s == pytest.approx(1.0 / cfg.baro_rate_hz)
    assert d.nav_h.ts_s == d.nav_v_gps.ts_s == d.origin_alt.ts_s == pytest.approx(1.0 / cfg.gps_rate_hz)
    assert d.heading.Rd[0, 0] == pytest.approx(mag_yaw_noise_rad(cfg) ** 2)
    assert d.nav_baro.Rd[0, 0] == pytest.approx(baro_height_noise_m(cfg) ** 2)
    assert np.allclose(d.nav_h.Rd, np.diag([cfg.gps_pos_noise_m ** 2, cfg.gps_vel_noise_m_s ** 2]))


def test_van_loan_matches_the_integral():
    A = np.array([[0.0, 1.0, 0.0], [0.0, 0.0, -1.0], [0.0, 0.0, 0.0]])
    Qc = np.diag([0.0, 0.3, 0.02])
    ts = 0.1
    integral, _ = quad_vec(lambda t: expm(A * t) @ Qc @ expm(A * t).T, 0.0, ts)
    assert np.allclose(van_loan_qd(A, np.eye(3), Qc, ts), integral, rtol=1e-9, atol=1e-15)


def test_steady_state_gain_is_the_limit_of_the_time_varying_filter():
    d = design_nav_gps(EstimatorConfig(), T, 0.15, "nav")     # time constants ~3 s at 10 Hz
    P = np.eye(3)
    for _ in range(3000):
        S = d.C @ P @ d.C.T + d.Rd
        M = P @ d.C.T @ np.linalg.inv(S)
        P = d.Phi @ (P - M @ d.C @ P) @ d.Phi.T + d.Qd
    assert np.allclose(M, d.M, rtol=1e-6)


def test_gain_at_the_sensor_period_is_the_multirate_steady_state():
    """The barometer arrives every N = 8 loop ticks; the channel predicts every tick with the
    c2d model at T. Iterating that schedule converges, at the baro instants, to dlqe on the
    model discretised at N T."""
    cfg = EstimatorConfig()
    d_slow = design_nav_baro(cfg, T)
    n = round(1.0 / (cfg.baro_rate_hz * T))
    A = d_slow.A
    Qc = np.diag([0.0, cfg.accel_noise_m_s2 ** 2 * T, cfg.accel_bias_walk_m_s2_sqrt_s ** 2])
    phi_t = np.asarray(control.c2d(control.ss(A, d_slow.B, d_slow.C, 0), T).A)
    qd_t = van_loan_qd(A, np.eye(3), Qc, T)
    P = np.eye(3)
    for _ in range(3000):
        for _ in range(n):                      # n prediction ticks
            P = phi_t @ P @ phi_t.T + qd_t
        M = P @ d_slow.C.T @ np.linalg.inv(d_slow.C @ P @ d_slow.C.T + d_slow.Rd)
        P = P - M @ d_slow.C @ P                # the baro update
    assert np.allclose(M, d_slow.M, rtol=1e-6)


def test_startup_gains_run_the_riccati_recursion_into_the_dlqe_gain(est):
    d = est.design
    for sched, steady in ((d.nav_h_startup, d.nav_h), (d.origin_alt_startup, d.origin_alt)):
        assert np.array_equal(sched[-1], steady.M)
        assert np.allclose(sched[-2], steady.M, rtol=2e-3, atol=2e-3 * np.abs(steady.M).max())
        assert len(sched) > 10
    # the origin altitude starts from one GPS height: the first gains average the fixes
    first = [float(M[0, 0]) for M in d.origin_alt_startup[:3]]
    assert np.allclose(first, [1 / 2, 1 / 3, 1 / 4], rtol=1e-3)
    # and the runtime uses exactly these tables
    assert est.gains.m_off_startup[-1] == d.origin_alt.M[0, 0]
    assert np.array_equal(np.array(est.gains.m_h_startup[-1]), d.nav_h.M)


def test_seed_kalmd_design_reproduces_the_seed_setup():
    """Seed 001 eq. 5.23-5.29: G = I, C = I6, Qk = Rk = 1e-4 I6, ts = 1 ms."""
    d = seed_attitude_design(DEFAULT_MODEL)
    assert d.ts_s == 0.001 and d.M.shape == (6, 6)
    assert np.allclose(d.Phi, expm(d.A * 0.001))
    assert np.all(np.abs(d.poles) < 1.0)
    # block structure: each angle pairs with its own rate only (hover model)
    assert np.allclose(d.M, d.M * np.tile(np.eye(3), (2, 2)))


def test_loop_rate_is_a_constructor_argument():
    for hz in (100.0, 250.0, 1000.0):
        d = design_estimator(DEFAULT_MODEL, EstimatorConfig(), hz)
        assert d.rate.ts_s == pytest.approx(1.0 / hz) and d.tilt.ts_s == pytest.approx(1.0 / hz)
    with pytest.raises(ValueError):
        Estimator(DEFAULT_MODEL, EstimatorConfig(), loop_rate_hz=50.0)   # slower than the mag
    with pytest.raises(ValueError):
        Estimator(DEFAULT_MODEL, EstimatorConfig(), loop_rate_hz=0.0)


def test_config_refuses_unknown_keys_and_bad_values():
    with pytest.raises(TypeError):
        EstimatorConfig(gyro_nosie_rad_s=0.004)
    with pytest.raises(ValueError):
        EstimatorConfig(baro_noise_pa=0.0)
    with pytest.raises(ValueError):
        EstimatorConfig(gps_rate_hz=float("nan"))
    EstimatorConfig(mag_declination_rad=-0.38, gps_delay_s=0.0, motor_time_constant_s=0.0)


def test_zero_bias_walks_design_a_constant_bias():
    """EST_ABIAS_PNOISE / EST_GBIAS_PNOISE may be 0: a valid (if stubborn) filter."""
    d = design_estimator(DEFAULT_MODEL, EstimatorConfig(accel_bias_walk_m_s2_sqrt_s=0.0,
                                                        gyro_bias_walk_rad_s_sqrt_s=0.0), 400.0)
    assert abs(d.nav_h.M[2]).max() < 1e-12 and abs(d.tilt.M[1, 0]) < 1e-12
    assert all(np.all(np.isfinite(c.M)) and np.all(np.abs(c.poles) <= 1.0 + 1e-9) for c in d.channels())
    assert abs(d.nav_h_startup[0][2]).max() > 1e-3          # but learnt after a reset


def test_pressure_altitude_is_isa():
    assert pressure_altitude_m(101325.0) == pytest.approx(0.0, abs=1e-9)
    # ISA: 1000 m -> 89874.6 Pa
    assert pressure_altitude_m(89874.6) == pytest.approx(1000.0, abs=0.05)
    assert math.isclose(baro_height_noise_m(EstimatorConfig()), 1.2 / (1.225 * 9.80665), rel_tol=1e-3)
