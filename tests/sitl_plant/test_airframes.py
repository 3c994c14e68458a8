"""Airframes are data with units and sources; mistakes are errors, never silent defaults."""
import json

import pytest

from sitl_plant import airframes


def test_every_value_of_the_default_airframe_has_unit_and_source():
    raw = json.loads((airframes.PRESET_DIR / "savs.json").read_text())
    for group, keys in airframes.SCHEMA.items():
        for key in keys:
            entry = raw[group][key]
            assert entry["unit"] == airframes.SCHEMA[group][key]
            assert entry["source"].strip()


def test_default_airframe_is_seed_001():
    af = airframes.load("savs")
    assert af["body"]["mass_kg"] == 0.540
    assert (af["body"]["inertia_xx_kg_m2"], af["body"]["inertia_zz_kg_m2"]) == (0.0081, 0.0162)
    assert af["motors"]["c_kgf_per_v"] == [0.398] * 4 and af["motors"]["v0_kgf"] == [1.0] * 4


def write(tmp_path, mutate):
    raw = json.loads((airframes.PRESET_DIR / "savs.json").read_text())
    mutate(raw)
    path = tmp_path / "af.json"
    path.write_text(json.dumps(raw))
    return str(path)


def test_unknown_key_is_an_error(tmp_path):
    path = write(tmp_path, lambda r: r["body"].update(
        {"k_d": {"value": 0.1, "unit": "-", "source": "typo"}}))
    with pytest.raises(airframes.AirframeError, match=r"unknown key\(s\) \['body.k_d'\]"):
        airframes.load(path)


def test_missing_key_is_an_error(tmp_path):
    path = write(tmp_path, lambda r: r["body"].pop("mass_kg"))
    with pytest.raises(airframes.AirframeError, match="missing body.mass_kg"):
        airframes.load(path)


def test_wrong_unit_is_an_error(tmp_path):
    path = write(tmp_path, lambda r: r["body"]["mass_kg"].update(unit="g"))
    with pytest.raises(airframes.AirframeError, match="unit 'g', expected 'kg'"):
        airframes.load(path)


def test_unknown_preset_names_the_available_ones():
    with pytest.raises(airframes.AirframeError, match="available: savs"):
        airframes.load("nope")


def test_bad_values_are_errors():
    with pytest.raises(airframes.AirframeError, match="motors.model"):
        airframes.load("savs", {"motors.model": "magic"})
    with pytest.raises(airframes.AirframeError, match="body.mass_kg must be positive"):
        airframes.load("savs", {"body.mass_kg": -1})
    with pytest.raises(airframes.AirframeError, match="4 numbers"):
        airframes.load("savs", {"motors.c_kgf_per_v": [0.4, 0.4]})
