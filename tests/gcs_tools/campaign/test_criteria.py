"""The pass criteria read a flight the way a test engineer would."""
import math

import numpy as np
import pytest

from gcs_tools.campaign import criteria


def hover_truth(n=400, tilt_deg=0.0, land=True, end_n_m=0.0):
    t = np.arange(n) * 0.01
    on_ground = np.zeros(n)
    on_ground[:20] = 1.0
    if land:
        on_ground[-20:] = 1.0
    z = {c: np.zeros(n) for c in ("vn_m_s", "ve_m_s", "vd_m_s", "p_rad_s", "q_rad_s", "r_rad_s", "yaw_rad")}
    truth = {"time_s": t, "on_ground": on_ground, "n_m": np.linspace(0, end_n_m, n), "e_m": np.zeros(n),
             "d_m": np.where(on_ground > 0, 0.0, -2.0), "roll_rad": np.full(n, math.radians(tilt_deg)),
             "pitch_rad": np.zeros(n), **z}
    for i in range(1, 5):
        truth[f"pwm{i}_us"] = np.full(n, 1463.0)
    return truth


def empty_ref():
    return {"time_s": np.zeros(0), "n_m": np.zeros(0), "e_m": np.zeros(0), "d_m": np.zeros(0)}


def test_a_calm_hover_passes_every_limit():
    m, landed = criteria.compute(hover_truth(), empty_ref(), 360.0, [], 2.0)
    assert landed and m["energy_wh"] == pytest.approx(0.1)
    assert m["flight_time_s"] == pytest.approx(3.6, abs=0.02)
    facts = {"landed": landed, "failsafes": [], "mission_done": True}
    limits = {"max_tilt_deg": 5, "landed": True, "failsafe": False, "landing_distance_m": 1.0, "items_reached": True}
    assert criteria.evaluate(limits, m, facts) == []


def test_each_broken_limit_is_named():
    m, landed = criteria.compute(hover_truth(tilt_deg=8.0, land=False, end_n_m=3.0), empty_ref(), 0.0,
                                 [(0.0, 0.0, -2.0), (50.0, 0.0, -2.0)], 2.0)
    assert m["items_reached"] == 1 and m["items_total"] == 2
    facts = {"landed": landed, "failsafes": ["GCS link lost, returning to launch"], "mission_done": False}
    why = criteria.evaluate({"max_tilt_deg": 5, "landed": True, "failsafe": False, "landing_distance_m": 1.0,
                             "items_reached": True}, m, facts)
    assert why == ["max_tilt_deg 8 deg > 5", "did not land", "failsafe: GCS link lost, returning to launch",
                   "did not land (landing_distance_m)", "reached 1 of 2 mission items"]


def test_items_must_be_reached_in_order():
    truth = hover_truth(end_n_m=10.0)
    assert criteria.items_reached(truth, [(5.0, 0.0, -2.0), (9.0, 0.0, -2.0)], 0.5) == 2
    assert criteria.items_reached(truth, [(9.0, 0.0, -2.0), (5.0, 0.0, -2.0)], 0.5) == 1
