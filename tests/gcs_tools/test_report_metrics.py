"""The metrics of a recorded flight (gcs_tools.report_metrics) on a synthetic flight whose
numbers are known."""
import math

import pytest

from gcs_tools.report_metrics import compute_metrics
from gcs_tools.tlog_reader import load
from tests.gcs_tools.synthetic_flight import SWAY_M, TAU_S, fly_synthetic


@pytest.fixture
def flight(tmp_path):
    return fly_synthetic(tmp_path / "sortie.tlog")


def test_report_metrics_match_the_synthetic_flight(flight):
    table, seg = compute_metrics(load(flight))
    assert seg.takeoff[0] == pytest.approx(2.0) and seg.takeoff[1] == pytest.approx(15.0, abs=0.11)
    assert seg.flight == pytest.approx((2.0, 15.0))               # take-off start to LAND
    assert table.settling_time_z_s == pytest.approx(TAU_S * math.log(50), abs=0.03)
    assert table.overshoot_z == pytest.approx(0.0, abs=1e-4)          # float32 on the wire
    assert table.ess_z_m == pytest.approx(0.0, abs=1e-3)
    assert table.amplitude_x_m == pytest.approx(SWAY_M, rel=0.02)
    assert table.amplitude_y_m == pytest.approx(0.0)
    # u_i: four motors at the hover voltage over the 13 s flight, no change
    assert table.isu == pytest.approx(4 * 2.852 ** 2 * 13.0, rel=1e-3)
    assert table.iadu == pytest.approx(0.0)
    assert table.max_angular_speed_rad_s == pytest.approx(0.01, rel=1e-3)
    # ISE x of a sway of amplitude A over whole periods is A^2/2 per second (13 s ~ 3.25 periods)
    assert table.ise_x == pytest.approx(SWAY_M ** 2 / 2 * 13.0, rel=0.05)
    assert table.ise_psi == pytest.approx(0.0)
    assert any("outputs: estimate" in n for n in table.notes)


def test_window_option_sets_the_steady_state_window(flight):
    table, _ = compute_metrics(load(flight), window=(8.0, 10.0))
    # north = A sin(2 pi t / 4) on [8, 10] rises from 0 to A and back: the error -north spans [-A, 0]
    assert table.amplitude_x_m == pytest.approx(SWAY_M / 2, rel=0.02)
    assert table.mean_error_x_m == pytest.approx(-2 * SWAY_M / math.pi, rel=0.02)
