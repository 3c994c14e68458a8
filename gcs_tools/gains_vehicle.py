"""The vehicle model a gain design uses (``quadsitl gains design --params``): a seed preset, or an
airframe turned into the firmware's VEH_*/MOT_* parameters and built as the firmware builds its
model (boot.vehicle_model), so a table is designed for what the vehicle will fly.
"""
from __future__ import annotations

from pathlib import Path

from firmware_py import boot
from firmware_py.control.design import presets
from firmware_py.hal.storage import MemoryStorage
from firmware_py.model import VehicleModel
from firmware_py.storage.boards import BOARDS
from firmware_py.storage.eeprom import Eeprom
from firmware_py.storage.param_table import TABLE
from firmware_py.storage.params import ParamStore
from sitl_plant import airframes

__all__ = ["AIRFRAME_PARAMS", "VehicleChoiceError", "airframe_params", "vehicle_for"]

# firmware parameter <- airframe preset value (the parameters boot.vehicle_model reads; same units)
AIRFRAME_PARAMS: dict[str, tuple] = {
    "VEH_MASS": ("body", "mass_kg"), "VEH_IXX": ("body", "inertia_xx_kg_m2"),
    "VEH_IYY": ("body", "inertia_yy_kg_m2"), "VEH_IZZ": ("body", "inertia_zz_kg_m2"),
    "VEH_ARM": ("body", "arm_m"), "VEH_KMF": ("body", "k_mf_m"), "VEH_DRAG": ("body", "drag_n_s_m"),
    **{f"MOT_C{i + 1}": ("motors", "c_kgf_per_v", i) for i in range(4)},
    **{f"MOT_V0{i + 1}": ("motors", "v0_kgf", i) for i in range(4)},
}


class VehicleChoiceError(ValueError):
    """``--params`` names no preset or airframe (``usage``: the command line is wrong), or an
    airframe that cannot be loaded or that the firmware would refuse."""

    def __init__(self, message: str, *, usage: bool = False):
        super().__init__(message)
        self.usage = usage


def airframe_params(af: dict) -> dict[str, float]:
    """The VEH_*/MOT_* parameter values of a loaded airframe preset (``airframes.load``)."""
    out = {}
    for name, (group, key, *index) in AIRFRAME_PARAMS.items():
        value = af[group][key]
        out[name] = float(value[index[0]] if index else value)
    return out


def vehicle_for(name: str) -> tuple[VehicleModel, str]:
    """(model, what it is) for ``--params``: a seed preset, or an airframe as the firmware sees it."""
    if name in presets.PRESETS:
        v = presets.PRESETS[name]
        return v, f"{name} preset (control/design/presets.py): {_model_note(v)}"
    if not Path(name).suffix and name not in airframes.available():
        raise VehicleChoiceError(f"--params {name!r} is neither a preset ({', '.join(presets.PRESETS)}) nor an "
                                 f"airframe ({', '.join(airframes.available())}, or a .json path)", usage=True)
    try:
        af = airframes.load(name)
    except airframes.AirframeError as exc:
        raise VehicleChoiceError(str(exc)) from None
    params = ParamStore(TABLE, Eeprom(MemoryStorage(BOARDS["pixhawk"].storage_bytes), "pixhawk"))
    for pname, value in airframe_params(af).items():
        ok, why = params.set(pname, value)
        if not ok:
            raise VehicleChoiceError(f"airframe {name}: the firmware would refuse it: {why}")
    v = boot.vehicle_model(params)
    note = f"airframe {name} as the firmware models it (VEH_*/MOT_* parameters, float32): {_model_note(v)}"
    if af["motors"]["model"] != "bench_fit":
        note += f"; the plant's motors are {af['motors']['model']}, the firmware's model is the bench fit"
    return v, note


def _model_note(v: VehicleModel) -> str:
    def one(values):
        return f"{values[0]:.6g}" if len(set(values)) == 1 else "(" + ", ".join(f"{x:.6g}" for x in values) + ")"
    return (f"m = {v.mass_kg:.6g} kg, I = diag({', '.join(f'{x:.6g}' for x in v.inertia_kg_m2)}) kg m^2, "
            f"d = {v.arm_m:.6g} m, K_MF = {v.k_mf_m:.6g} m, c = {one(v.c_kgf_per_v)} kgf/V, "
            f"V0 = {one(v.v0_kgf)} kgf, g = {v.g:.6g} m/s^2")
