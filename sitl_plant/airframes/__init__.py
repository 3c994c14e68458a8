"""Airframe presets as data. Every value carries its unit and its source.

A preset is a JSON file ``<name>.json`` in this folder (or any path) of the form
``{"group": {"key": {"value": ..., "unit": "...", "source": "..."}}}``. The
schema below is the single list of what an airframe must say; a missing key, an
unknown key or a unit that does not match the schema is an error, never a
silent default.
"""
from __future__ import annotations

import json
from pathlib import Path
from typing import Any

PRESET_DIR = Path(__file__).parent

# group -> key -> expected unit ("-" for dimensionless, "enum" for a choice)
SCHEMA: dict[str, dict[str, str]] = {
    "body": {
        "mass_kg": "kg", "inertia_xx_kg_m2": "kg m^2", "inertia_yy_kg_m2": "kg m^2",
        "inertia_zz_kg_m2": "kg m^2", "arm_m": "m", "k_mf_m": "m", "drag_n_s_m": "N s/m",
    },
    "motors": {
        "model": "enum", "frame": "enum",
        "c_kgf_per_v": "kgf/V", "v0_kgf": "kgf", "max_thrust_kgf": "kgf",
        "kv_rpm_per_v": "rpm/V", "dead_zone_v": "V", "max_rpm": "rpm",
        "time_constant_s": "s", "efficiency": "-",
    },
    "propeller": {
        "radius_m": "m", "ct": "-", "cp": "-", "rotor_inertia_kg_m2": "kg m^2",
    },
    "battery": {
        "layout": "enum", "cells": "-", "capacity_mah": "mAh", "internal_resistance_ohm": "ohm",
        "cutoff_cell_v": "V", "fit_pack_voltage_v": "V", "avionics_current_a": "A",
        "initial_soc": "-",
    },
    "sensors": {
        "gyro_noise_rad_s": "rad/s", "gyro_bias_walk_rad_s_sqrt_s": "rad/s/sqrt(s)",
        "accel_noise_m_s2": "m/s^2", "accel_bias_walk_m_s2_sqrt_s": "m/s^2/sqrt(s)",
        "mag_noise_gauss": "gauss", "mag_rate_hz": "Hz",
        "baro_noise_pa": "Pa", "baro_rate_hz": "Hz",
        "gps_rate_hz": "Hz", "gps_latency_s": "s", "gps_horizontal_noise_m": "m",
        "gps_vertical_noise_m": "m", "gps_velocity_noise_m_s": "m/s",
    },
}

ENUMS = {
    ("motors", "model"): ("bench_fit", "square_law"),
    ("motors", "frame"): ("+", "x"),
    ("battery", "layout"): ("shared", "per_motor"),
}
PER_MOTOR = {("motors", "c_kgf_per_v"), ("motors", "v0_kgf")}   # 4 values, or one for all


class AirframeError(ValueError):
    pass


def available() -> list[str]:
    return sorted(p.stem for p in PRESET_DIR.glob("*.json"))


def load(name_or_path: str, overrides: dict[str, Any] | None = None) -> dict[str, dict[str, Any]]:
    """Load a preset by name (``savs``) or path and return ``{group: {key: value}}``.

    ``overrides`` maps ``"group.key"`` to a value (used by tests and ``--set``).
    """
    path = Path(name_or_path)
    if not path.suffix:
        path = PRESET_DIR / f"{name_or_path}.json"
        if not path.exists():
            raise AirframeError(f"unknown airframe {name_or_path!r}; available: {', '.join(available())}")
    try:
        raw = json.loads(path.read_text())
    except OSError as exc:
        raise AirframeError(f"cannot read airframe file {path}: {exc.strerror}") from None
    except json.JSONDecodeError as exc:
        raise AirframeError(f"airframe file {path} is not valid JSON: {exc}") from None
    return validate(raw, str(path), overrides or {})


def validate(raw: Any, where: str, overrides: dict[str, Any]) -> dict[str, dict[str, Any]]:
    if not isinstance(raw, dict):
        raise AirframeError(f"{where}: top level must be an object of groups")
    raw = {k: v for k, v in raw.items() if k != "_doc"}
    unknown = sorted(set(raw) - set(SCHEMA))
    if unknown:
        raise AirframeError(f"{where}: unknown group(s) {unknown}; expected {sorted(SCHEMA)}")
    out: dict[str, dict[str, Any]] = {}
    for group, keys in SCHEMA.items():
        entries = raw.get(group)
        if not isinstance(entries, dict):
            raise AirframeError(f"{where}: missing group {group!r}")
        unknown = sorted(set(entries) - set(keys))
        if unknown:
            raise AirframeError(f"{where}: unknown key(s) {[group + '.' + k for k in unknown]}")
        out[group] = {}
        for key, unit in keys.items():
            entry = entries.get(key)
            if entry is None:
                raise AirframeError(f"{where}: missing {group}.{key} [{unit}]")
            if not isinstance(entry, dict) or set(entry) != {"value", "unit", "source"}:
                raise AirframeError(f"{where}: {group}.{key} must be {{value, unit, source}}")
            if entry["unit"] != unit:
                raise AirframeError(f"{where}: {group}.{key} has unit {entry['unit']!r}, expected {unit!r}")
            out[group][key] = entry["value"]
    for dotted, value in overrides.items():
        group, _, key = dotted.partition(".")
        if key not in SCHEMA.get(group, {}):
            raise AirframeError(f"unknown airframe key {dotted!r} in override")
        out[group][key] = value
    _check_values(out, where)
    return out


def _check_values(af: dict[str, dict[str, Any]], where: str) -> None:
    for (group, key), choices in ENUMS.items():
        if af[group][key] not in choices:
            raise AirframeError(f"{where}: {group}.{key} = {af[group][key]!r}; choose one of {list(choices)}")
    for group, keys in SCHEMA.items():
        for key in keys:
            if (group, key) in ENUMS:
                continue
            value = af[group][key]
            if (group, key) in PER_MOTOR:
                value = [value] * 4 if isinstance(value, (int, float)) else value
                if not (isinstance(value, list) and len(value) == 4):
                    raise AirframeError(f"{where}: {group}.{key} must be a number or 4 numbers")
                af[group][key] = [float(_number(v, group, key, where)) for v in value]
            else:
                af[group][key] = _number(value, group, key, where)
    if af["battery"]["cells"] < 1 or int(af["battery"]["cells"]) != af["battery"]["cells"]:
        raise AirframeError(f"{where}: battery.cells must be a positive integer")
    for group, key in (("body", "mass_kg"), ("body", "inertia_xx_kg_m2"), ("body", "inertia_yy_kg_m2"),
                       ("body", "inertia_zz_kg_m2"), ("body", "arm_m"), ("battery", "capacity_mah"),
                       ("motors", "efficiency"), ("propeller", "radius_m"), ("propeller", "ct")):
        if af[group][key] <= 0:
            raise AirframeError(f"{where}: {group}.{key} must be positive")


def _number(value: Any, group: str, key: str, where: str) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise AirframeError(f"{where}: {group}.{key} must be a number, got {value!r}")
    if value != value or value in (float("inf"), float("-inf")):
        raise AirframeError(f"{where}: {group}.{key} must be finite")
    return value
