"""QGroundControl .params files: exact round trip of every firmware parameter, QGC's layout,
errors that name the line and the field."""
import struct

import pytest
from pymavlink import mavutil

from firmware_py.storage.param_table import TABLE
from gcs_tools.param_files import ParamFileError, params_file_text, read_params_file, write_params_file
from gcs_tools.param_values import ParamValue

M = mavutil.mavlink
INT32, REAL32 = M.MAV_PARAM_TYPE_INT32, M.MAV_PARAM_TYPE_REAL32


def table_params():
    """Every parameter of the real firmware table, with the types it reports."""
    out = {}
    for i, row in enumerate(TABLE):
        ptype = INT32 if row.type == "INT32" else REAL32
        value = row.default if ptype == INT32 else struct.unpack("<f", struct.pack("<f", row.default))[0]
        out[row.name] = ParamValue(row.name, value, ptype, i)
    return out


def test_params_file_round_trips_every_firmware_parameter_exactly(tmp_path):
    original = table_params()
    path = tmp_path / "vehicle.params"
    write_params_file(path, original, sysid=3, compid=1)
    read, ids = read_params_file(path)
    assert ids == {(3, 1)}
    assert set(read) == set(original)
    for name, p in original.items():
        assert read[name].type == p.type
        assert read[name].value == p.value, name      # float32-exact, not merely close


def test_params_file_is_qgroundcontrol_layout(tmp_path):
    text = params_file_text({"PWM_MIN": ParamValue("PWM_MIN", 1000, INT32),
                             "BAT_LOW_THR": ParamValue("BAT_LOW_THR", 0.15, REAL32)}, sysid=1)
    lines = text.splitlines()
    assert lines[0] == "# Onboard parameters for Vehicle 1"
    rows = [line for line in lines if not line.startswith("#")]
    assert rows == ["1\t1\tBAT_LOW_THR\t0.15\t9", "1\t1\tPWM_MIN\t1000\t6"]    # sorted, tab-separated


def test_a_qgroundcontrol_file_with_long_floats_reads(tmp_path):
    path = tmp_path / "qgc.params"
    path.write_text("# Onboard parameters for Vehicle 1\n#\n# Vehicle-Id Component-Id Name Value Type\n"
                    "1\t1\tBAT_LOW_THR\t0.150000005960464478\t9\n1\t1\tCOM_DL_LOSS_T\t10\t6\n")
    read, _ = read_params_file(path)
    assert read["BAT_LOW_THR"].value == pytest.approx(0.15) and read["COM_DL_LOSS_T"].value == 10


@pytest.mark.parametrize("row, message", [
    ("1\t1\tPWM_MIN\t1000", "vehicle.params:3: expected 5 fields"),
    ("x\t1\tPWM_MIN\t1000\t6", "vehicle.params:3: sysid: 'x' is not an integer"),
    ("1\t1\tPWM_MIN\tlots\t6", "vehicle.params:3: value: PWM_MIN is INT32: 'lots' is not a number"),
    ("1\t1\tPWM_MIN\t10.5\t6", "vehicle.params:3: value: PWM_MIN is INT32: '10.5' is not an integer"),
    ("1\t1\tVEH_MASS\tinf\t9", "vehicle.params:3: value: VEH_MASS is REAL32: 'inf' is not a finite number"),
    ("1\t1\tVEH_MASS\t0.5\t10", "vehicle.params:3: type: 10 is not a MAV_PARAM_TYPE"),
    ("1\t1\tA_NAME_LONGER_THAN_16\t1\t6", "vehicle.params:3: name:"),
    ("1\t1\tVEH_MASS\t0.5\t9\n1\t1\tVEH_MASS\t0.6\t9", "vehicle.params:4: name: VEH_MASS appears twice"),
])
def test_bad_params_file_lines_name_line_and_field(tmp_path, row, message):
    path = tmp_path / "vehicle.params"
    path.write_text("# Onboard parameters for Vehicle 1\n#\n" + row + "\n")
    with pytest.raises(ParamFileError) as err:
        read_params_file(path)
    assert str(err.value).startswith(str(tmp_path / message))


def test_missing_and_empty_params_files_are_clear_errors(tmp_path):
    with pytest.raises(ParamFileError, match="no such file"):
        read_params_file(tmp_path / "absent.params")
    empty = tmp_path / "empty.params"
    empty.write_text("# Onboard parameters for Vehicle 1\n")
    with pytest.raises(ParamFileError, match="no parameters in the file"):
        read_params_file(empty)
