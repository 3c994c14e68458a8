"""The controller registry: the names every ground tool accepts and the parameters they stand for."""
import pytest

from quadsitl_common import controllers as C
from firmware_py.storage.param_table import TABLE

PARAMS = {p.name: p for p in TABLE}


def test_numbers_are_the_stored_ctrl_type_values():
    assert (C.CTRL_LQR, C.CTRL_ISMC, C.CTRL_SMC, C.CTRL_PD, C.CTRL_LEAD, C.CTRL_PID, C.CTRL_PID_OPT) == \
        (0, 1, 2, 3, 4, 5, 6)
    assert sorted(C.CTRL_TYPE_NAMES) == list(range(7))
    ctrl = PARAMS["CTRL_TYPE"]
    assert (ctrl.min, ctrl.max) == (0, 6)
    for number, name in C.CTRL_TYPE_NAMES.items():
        assert f"{number} {name}" in ctrl.description      # the parameter's doc lists every value


@pytest.mark.parametrize("name,expected", [
    ("lqr", {"CTRL_TYPE": 0}),
    ("ismc", {"CTRL_TYPE": 1, "ISMC_SWITCH": 2}),
    ("ismc-sgn", {"CTRL_TYPE": 1, "ISMC_SWITCH": 0}),
    ("smc-sat", {"CTRL_TYPE": 2, "ISMC_SWITCH": 1}),
    ("pd", {"CTRL_TYPE": 3, "CTRL_TRACK": 0, "CTRL_DOB": 0}),
    ("lead-track", {"CTRL_TYPE": 4, "CTRL_TRACK": 1, "CTRL_DOB": 0}),
    ("pid-dob", {"CTRL_TYPE": 5, "CTRL_TRACK": 0, "CTRL_DOB": 1}),
    ("pid-opt-track-dob", {"CTRL_TYPE": 6, "CTRL_TRACK": 1, "CTRL_DOB": 1}),
])
def test_a_name_stands_for_its_parameters(name, expected):
    assert C.controller_params(name) == expected


def test_plain_names_are_the_tanh_and_standard_forms():
    assert C.VARIANTS["ismc"] == C.VARIANTS["ismc-tanh"]
    assert C.VARIANTS["smc"] == C.VARIANTS["smc-tanh"]


def test_every_variant_sets_only_real_parameters_within_range():
    for name, values in C.VARIANTS.items():
        for pname, value in values.items():
            p = PARAMS[pname]
            assert p.min <= value <= p.max, (name, pname)
    assert set(C.COMPARE_ALL) <= set(C.VARIANTS)
    assert len(set(C.COMPARE_ALL)) == len(C.COMPARE_ALL)


def test_settings_are_param_items_ctrl_type_first():
    assert C.controller_settings("pd-track-dob") == ["CTRL_TYPE=3", "CTRL_TRACK=1", "CTRL_DOB=1"]
    assert C.controller_settings("lqr") == ["CTRL_TYPE=0"]


def test_unknown_name_lists_the_known_ones():
    with pytest.raises(ValueError, match="unknown controller 'nope'.*pd-track-dob"):
        C.controller_params("nope")
    with pytest.raises(ValueError, match="ismc-tanh"):
        C.controller_settings("PD")             # names are exact, as the firmware values are


def test_returned_params_are_a_copy():
    C.controller_params("pd")["CTRL_TYPE"] = 99
    assert C.VARIANTS["pd"]["CTRL_TYPE"] == 3


def test_controller_name():
    assert C.controller_name(6) == "PID (simulation-tuned)"
    with pytest.raises(ValueError, match="CTRL_TYPE 7"):
        C.controller_name(7)
