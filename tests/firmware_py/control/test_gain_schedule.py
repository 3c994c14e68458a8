"""The gain table as the scheduled law reads it: entries it refuses, the entry a reference picks."""
import dataclasses
import math

import numpy as np
import pytest

from firmware_py.control.design.table import design_table
from firmware_py.control.gain_schedule import entry_problem, flatten, nearest_entry
from firmware_py.messages import Reference
from firmware_py.model import DEFAULT_MODEL

GAINS = design_table("full12", "dlqr", ["hover"], DEFAULT_MODEL)[0].entry


def test_a_position_entry_away_from_psi_0_is_refused_it_is_flown_in_the_heading_frame():
    x = np.array(GAINS.x_eq, dtype=float)
    x[5] = math.pi / 2
    assert "psi = 0" in entry_problem(0, dataclasses.replace(GAINS, x_eq=x))
    assert entry_problem(0, GAINS) is None


def test_a_held_attitude_without_attitude6_entries_is_flown_by_the_position_entry():
    hold = Reference((0.0, 0.0, -2.0), attitude_rad=(0.0, 0.0, 0.0))
    assert nearest_entry([GAINS], [flatten(GAINS)], hold) == 0
    assert nearest_entry([GAINS], [flatten(GAINS)], Reference((9.0, 9.0, -9.0))) == 0


def test_a_reference_with_no_entry_that_can_fly_it_is_an_error():
    att = design_table("attitude6", "dlqr", ["hover"], DEFAULT_MODEL)[0].entry
    with pytest.raises(ValueError, match="no full12 entry"):
        nearest_entry([att], [flatten(att)], Reference((0.0, 0.0, -2.0)))
