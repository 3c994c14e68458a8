"""The vehicle model of a gain design: an airframe gives the model the firmware builds from its
parameters."""
import json

import pytest

from firmware_py import boot
from firmware_py.hal.storage import MemoryStorage
from firmware_py.storage.boards import BOARDS
from firmware_py.storage.eeprom import Eeprom
from firmware_py.storage.param_table import TABLE
from firmware_py.storage.params import ParamStore
from gcs_tools.gains_vehicle import AIRFRAME_PARAMS, vehicle_for
from sitl_plant import airframes


def test_an_airframe_gives_the_model_the_firmware_builds_from_its_parameters():
    v, note = vehicle_for("savs")
    defaults = ParamStore(TABLE, Eeprom(MemoryStorage(BOARDS["pixhawk"].storage_bytes), "pixhawk"))
    assert v == boot.vehicle_model(defaults)                   # savs is what the firmware's defaults say
    assert "airframe savs" in note and "g = 9.80665" in note
    assert set(AIRFRAME_PARAMS) == {p.name for p in TABLE if p.name.startswith(("VEH_", "MOT_C", "MOT_V0"))}


def test_an_airframe_file_changes_the_model(tmp_path):
    raw = json.loads((airframes.PRESET_DIR / "savs.json").read_text())
    raw["body"]["mass_kg"]["value"] = 0.6
    path = tmp_path / "heavy.json"
    path.write_text(json.dumps(raw))
    v, _ = vehicle_for(str(path))
    assert v.mass_kg == pytest.approx(0.6, rel=1e-7) and v.hover_volts()[0] > 2.86
