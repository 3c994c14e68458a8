"""The circle flown by the whole vehicle in process (plant, estimator, controller): seed 000's
test trajectory, "radius 3 m, 1 m above the starting position", tracked after one lap."""
import math

import numpy as np
import pytest

from gcs_tools.inprocess import simulate
from quadsitl_common.controllers import CTRL_ISMC, CTRL_LQR

R_M, PERIOD_S, RISE_M, START_S = 3.0, 18.85, 1.0, 10.0


@pytest.mark.parametrize("ctrl", [CTRL_ISMC, CTRL_LQR], ids=["ismc", "lqr"])
def test_the_vehicle_flies_within_half_a_metre_of_the_circle_after_one_lap(ctrl):
    log = simulate(duration_s=45, commands=f"1:arm;1.5:takeoff 2;{START_S:g}:circle {R_M:g} {PERIOD_S:g} {RISE_M:g}",
                   firmware_args=["--param", f"CTRL_TYPE={ctrl}"])
    t, n, e, d = log["time_s"], log["n_m"], log["e_m"], log["d_m"]
    i0 = int(np.searchsorted(t, START_S))
    cn, ce, cd = n[i0], e[i0], d[i0]          # holding at 2 m: the centre is where it held (within cm)
    assert cd == pytest.approx(-2.0, abs=0.1)
    tc = t - t[i0]
    w = 2.0 * math.pi / PERIOD_S
    err = np.sqrt((n - (cn + R_M * np.cos(w * tc))) ** 2 + (e - (ce + R_M * np.sin(w * tc))) ** 2 +
                  (d - (cd - RISE_M)) ** 2)
    lap = tc >= PERIOD_S
    assert tc[-1] > 1.5 * PERIOD_S
    assert err[lap].max() < 0.5                          # on the circle, at the right phase
    assert np.hypot(n - cn, e - ce)[lap].min() > R_M - 0.5     # really circling, not holding
