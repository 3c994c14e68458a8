"""A fixed StateEstimate and reference for the control-law unit tests (hover at 2 m)."""
from firmware_py.messages import Reference, StateEstimate

REF = Reference((0.0, 0.0, -2.0))


def est(pos=(0.0, 0.0, -2.0), vel=(0.0, 0.0, 0.0), euler=(0.0, 0.0, 0.0), rates=(0.0, 0.0, 0.0),
        time_us=0):
    return StateEstimate(time_us, pos, vel, euler, rates, (0.0, 0.0, 0.0), (0.0, 0.0, 0.0), None, True)
