"""Seed 000 Table 5.7 metrics on signals whose values are known in closed form."""
import dataclasses
import math

import numpy as np
import pytest

from gcs_tools import metrics as mt

T = np.linspace(0.0, 2 * np.pi, 20001)


def test_iadu_of_a_sine_over_one_period_is_four():
    assert mt.iadu(T, np.sin(T)) == pytest.approx(4.0, rel=1e-6)


def test_iadu_sums_the_channels_and_ignores_a_constant_offset():
    u = np.column_stack([np.sin(T) + 3.0, 2 * np.sin(T), np.full_like(T, 2.85), -np.sin(T)])
    assert mt.iadu(T, u) == pytest.approx(4.0 + 8.0 + 0.0 + 4.0, rel=1e-6)


def test_isu_is_the_integral_of_the_square_not_of_u():
    t = np.linspace(0.0, 10.0, 101)
    u = np.full((t.size, 4), 2.852)           # hover voltage on every motor (seed 001 eq. 6.5)
    assert mt.isu(t, u) == pytest.approx(4 * 2.852 ** 2 * 10.0)
    # the printed "int u dt" would give 0 for a sine; the square gives pi over one period
    assert mt.isu(T, np.sin(T)) == pytest.approx(math.pi, rel=1e-6)


def test_ise_of_a_linear_error_is_t_cubed_over_three():
    t = np.linspace(0.0, 3.0, 30001)
    assert mt.ise(t, t) == pytest.approx(9.0, rel=1e-6)


def test_max_planar_speed_ignores_the_vertical_and_takes_the_norm():
    vx = np.array([0.0, 3.0, 1.0])
    vy = np.array([0.0, 4.0, -1.0])
    assert mt.max_planar_speed(vx, vy) == pytest.approx(5.0)


def test_max_angular_speed_counts_negative_rates():
    rates = np.array([[0.1, -1.5, 0.2], [0.3, 0.2, 0.1]])
    assert mt.max_angular_speed(rates) == pytest.approx(1.5)


def test_euler_rates_equal_body_rates_when_level_and_couple_when_rolled():
    level = mt.euler_rates([0.0], [0.0], [0.1], [0.2], [0.3])
    np.testing.assert_allclose(level, [[0.1, 0.2, 0.3]])
    # rolled 90 deg, a body yaw rate r turns the pitch angle: thetadot = -r
    rolled = mt.euler_rates([math.pi / 2], [0.0], [0.0], [0.0], [0.5])
    np.testing.assert_allclose(rolled, [[0.0, -0.5, 0.0]], atol=1e-12)


def test_steady_state_amplitude_of_a_sine_is_its_amplitude_and_ignores_the_transient():
    t = np.linspace(0.0, 40.0, 40001)
    e = 0.3 * np.sin(2 * t) + 0.05 + np.where(t < 10, 5.0 * np.exp(-t), 0.0)
    assert mt.steady_state_amplitude(t, e, 20.0, 40.0) == pytest.approx(0.3, rel=1e-4)
    assert mt.steady_state_amplitude(t, e) > 2.0        # the whole record includes the transient


def test_mean_error_over_a_window_averages_out_whole_periods():
    t = np.linspace(0.0, 40.0, 40001)
    e = 0.3 * np.sin(np.pi * t) + 0.05
    assert mt.mean_error(t, e, 20.0, 40.0) == pytest.approx(0.05, abs=1e-6)
    assert mt.mean_error(t, np.where(t < 20, 1.0, 0.0), 20.5, 40.0) == pytest.approx(0.0)


def test_first_order_step_settles_in_tau_ln_50_without_overshoot():
    tau = 0.8
    t = np.linspace(0.0, 20 * tau, 16001)
    y = 2.0 * (1 - np.exp(-t / tau))              # a 2 m climb from the ground
    s = mt.step_response(t, y, t_start_s=0.0, reference_final=2.0)
    assert s.settling_time_s == pytest.approx(tau * math.log(50), rel=1e-3)
    assert s.overshoot == pytest.approx(0.0, abs=1e-6)
    assert s.final == pytest.approx(2.0, abs=1e-6)
    assert s.steady_state_error == pytest.approx(0.0, abs=1e-6)


def test_settling_time_is_measured_from_the_step_start_and_the_initial_height():
    tau, t0 = 1.0, 5.0
    t = np.linspace(0.0, 40.0, 40001)
    y = 10.0 + np.where(t > t0, 3.0 * (1 - np.exp(-(t - t0) / tau)), 0.0)   # climbing from 10 m
    s = mt.step_response(t, y, t_start_s=t0)
    assert s.initial == pytest.approx(10.0)
    assert s.settling_time_s == pytest.approx(tau * math.log(50), rel=1e-3)


@pytest.mark.parametrize("zeta", [0.3, 0.591, 0.8])
def test_second_order_overshoot_matches_eq_5_17(zeta):
    wn = 6.75                                      # seed 000 eq. 5.22
    t = np.linspace(0.0, 30.0, 60001)
    wd = wn * math.sqrt(1 - zeta ** 2)
    y = 1 - np.exp(-zeta * wn * t) * (np.cos(wd * t) + zeta / math.sqrt(1 - zeta ** 2) * np.sin(wd * t))
    s = mt.step_response(t, y, t_start_s=0.0, final=1.0)
    assert s.overshoot == pytest.approx(math.exp(-zeta * math.pi / math.sqrt(1 - zeta ** 2)), rel=1e-4)
    # eq. 5.19 is a conservative bound on the 2 % settling time (it takes the cosine at its peak)
    assert 0 < s.settling_time_s <= -math.log(0.02 * math.sqrt(1 - zeta ** 2)) / (zeta * wn)


def test_overshoot_of_a_descent_is_an_excursion_below_the_final_value():
    assert mt.overshoot([2.0, 1.0, -0.2, 0.0], initial=2.0, final=0.0) == pytest.approx(0.1)


def test_a_response_still_outside_the_band_at_the_end_has_not_settled():
    t = np.linspace(0.0, 1.0, 101)
    assert math.isnan(mt.settling_time(t, 1 - np.exp(-t), t_start_s=0.0, initial=0.0, final=1.0))


def test_bad_time_vectors_are_refused_with_a_clear_error():
    with pytest.raises(ValueError, match="strictly increasing"):
        mt.ise([0.0, 1.0, 1.0], [1.0, 2.0, 3.0])
    with pytest.raises(ValueError, match="does not match"):
        mt.isu([0.0, 1.0], [1.0, 2.0, 3.0])


def test_table_rows_follow_the_seed_order_and_missing_values_print_na():
    keys = {f.name for f in dataclasses.fields(mt.MetricsTable)} - {"notes"}
    assert keys == set(mt.ROWS)
    table = mt.MetricsTable(iadu=59.63279, isu=25.071594, ise_psi=0.0, notes=("no truth in the log",))
    rows = table.rows()
    assert [r[0] for r in rows][:2] == ["IADu", "ISu"] and rows[-1][0] == "ISE psi"
    text = mt.format_table(table)
    lines = text.splitlines()
    assert lines[2].split()[0] == "IADu" and "59.6328" in lines[2] and lines[2].endswith("V")
    assert "sum_i int u_i^2 dt" in text
    assert "n/a" in next(line for line in lines if line.startswith("UP% in z"))
    assert text.endswith("note: no truth in the log")


def test_tracking_errors_split_the_error_along_and_across_the_reference_while_it_cruises():
    t = np.linspace(0.0, 10.0, 1001)
    ref_v = np.column_stack([np.where(t > 2.0, 4.0, 0.0), np.zeros_like(t), np.zeros_like(t)])
    ref_p = np.column_stack([np.cumsum(ref_v[:, 0]) * 0.01, np.zeros_like(t), np.full_like(t, -10.0)])
    pos = ref_p + np.array([-0.03, 0.02, 0.01])             # 3 cm behind, 2 cm right, 1 cm low
    tr = mt.tracking_errors(t, pos, t, ref_p, ref_v, 3.8)
    assert tr.along_m == pytest.approx(0.03) and tr.cross_m == pytest.approx(0.02)
    assert tr.vertical_m == pytest.approx(0.01) and tr.samples == int((t > 2.0).sum())
    assert mt.tracking_errors(t, pos, t, ref_p, ref_v, 5.0).samples == 0
