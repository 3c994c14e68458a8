"""The controller parameters of seed 000 ch. 5: new keys, units, ranges and the defaults the seed designs with."""
import pytest

from firmware_py.control.design.seed000 import PIDO_SEED, LoopSpec
from firmware_py.storage.param_table import NEXT_KEY, TABLE
from firmware_py.storage.params import ParamStore

P = {p.name: p for p in TABLE}
NEW = ("CTRL_TRACK", "CTRL_DOB", "CTRL_DOB_W", "LIN_RATE_MAX", "LIN_ATT_STEP", "LIN_OVERSHOOT", "LIN_SLOW",
       "PID_POLE_MUL", "PIDO_K", "PIDO_Z1", "PIDO_Z2", "PIDO_P", "VEH_DRAG")


def test_the_new_parameters_take_new_keys_and_say_their_unit_and_source():
    keys = [P[n].key for n in NEW]
    assert len(set(keys)) == len(keys) and min(keys) >= 85 and max(keys) < NEXT_KEY
    assert P["CTRL_DOB_W"].unit == "rad/s" and P["LIN_RATE_MAX"].unit == "deg/s"
    assert P["LIN_ATT_STEP"].unit == "deg" and P["VEH_DRAG"].unit == "N s/m"
    for n in ("CTRL_TRACK", "CTRL_DOB", "LIN_RATE_MAX", "LIN_OVERSHOOT", "PID_POLE_MUL", "PIDO_K"):
        assert "seed 000" in P[n].description, n
    assert (P["CTRL_TRACK"].min, P["CTRL_TRACK"].max) == (0, 1) == (P["CTRL_DOB"].min, P["CTRL_DOB"].max)


def test_the_defaults_are_the_seeds_design_inputs_and_the_plants_drag():
    assert LoopSpec(P["LIN_RATE_MAX"].default, P["LIN_ATT_STEP"].default, P["LIN_OVERSHOOT"].default,
                    P["LIN_SLOW"].default) == LoopSpec()
    assert tuple(P[n].default for n in ("PIDO_K", "PIDO_Z1", "PIDO_Z2", "PIDO_P")) == PIDO_SEED
    assert P["PID_POLE_MUL"].default == 10.0 and P["CTRL_DOB_W"].default == 1.5
    from sitl_plant import airframes
    assert P["VEH_DRAG"].default == airframes.load("savs")["body"]["drag_n_s_m"]


@pytest.mark.parametrize("name, value", [("CTRL_TYPE", 7), ("CTRL_DOB", 2), ("PIDO_K", 0.0), ("PIDO_P", 1e4),
                                         ("LIN_OVERSHOOT", 1.0), ("VEH_DRAG", -0.1), ("LIN_SLOW", 1.0)])
def test_values_no_law_can_use_are_refused(name, value):
    params = ParamStore(TABLE, None)
    ok, why = params.set(name, value)
    assert not ok and name in why
