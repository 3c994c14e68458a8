"""'+' frame allocation (seed 001 eq. 3.45-3.46) and the inverted bench fit (eq. 3.44)."""
import math

import numpy as np
import pytest

from firmware_py.control.allocation import PlusAllocator, mixing_matrix
from firmware_py.control.linearize import motor_wrench
from firmware_py.model import DEFAULT_MODEL

ALLOC = PlusAllocator(DEFAULT_MODEL)
WEIGHT_N = DEFAULT_MODEL.mass_kg * DEFAULT_MODEL.g


def test_mixing_matrix_is_eq_3_46():
    f = np.array([1.0, 2.0, 3.0, 4.0])
    T, mx, my, mz = mixing_matrix(DEFAULT_MODEL) @ f
    d, k = DEFAULT_MODEL.arm_m, DEFAULT_MODEL.k_mf_m
    assert (T, mx, my, mz) == pytest.approx((10.0, (4 - 2) * d, (1 - 3) * d, (2 + 4 - 1 - 3) * k))


def test_weight_gives_the_hover_volts():
    out = ALLOC.volts(WEIGHT_N, 0.0, 0.0, 0.0)
    assert out.volts_v == pytest.approx(DEFAULT_MODEL.hover_volts())
    assert not out.saturated


def test_round_trip_through_the_bench_fit():
    demand = (6.0, 0.05, -0.08, 0.004)
    out = ALLOC.volts(*demand)
    assert not out.saturated
    assert motor_wrench(DEFAULT_MODEL, out.volts_v) == pytest.approx(demand, rel=1e-9, abs=1e-12)


def test_forces_are_clamped_and_flagged():
    forces, sat = ALLOC.forces(WEIGHT_N, 10.0, 0.0, 0.0)            # far more roll than available
    assert sat and forces[1] == 0.0 and forces[3] == pytest.approx(ALLOC.f_max_n[3])
    out = ALLOC.volts(1000.0, 0.0, 0.0, 0.0)
    assert out.saturated and all(v == pytest.approx(5.0) for v in out.volts_v)
    out = ALLOC.volts(-5.0, 0.0, 0.0, 0.0)
    assert out.saturated and all(v == pytest.approx(1.0 / 0.398) for v in out.volts_v)   # dead-zone edge


def test_non_finite_demand_gives_hover_volts_flagged():
    a = PlusAllocator(DEFAULT_MODEL)
    out = a.volts(math.nan, 0.0, 0.0, 0.0)
    assert out.nonfinite and out.volts_v == pytest.approx(DEFAULT_MODEL.hover_volts())
    assert a.fault_count == 1
