"""The controllers the firmware can fly, by the names the ground tools use.

One registry for `quadsitl sitl --controller`, the campaign's ``controller`` axis and
`quadsitl compare --controllers`: a name stands for the firmware parameters that select it
(``CTRL_TYPE`` and its options), so every tool means the same flight by the same word.
The CTRL_TYPE numbers are the firmware's stored values (``firmware_py/storage/param_table.py``
takes them from here): never renumber one, add new ones at the end.

Seed 000 (Cardoso 2020) ch. 5: PD, lead ("avanço") and PID by pole placement (sec. 5.1),
each optionally in tracking form (the reference through the inverse of the linearised plant,
sec. 5.1.4) and with the constant-disturbance observer (sec. 5.1.4); SMC and ISMC (sec. 5.2)
with sgn, sat or tanh switching; and the gain table's state feedback (seed 001) as the baseline.
"""
from __future__ import annotations

CTRL_LQR, CTRL_ISMC, CTRL_SMC, CTRL_PD, CTRL_LEAD, CTRL_PID, CTRL_PID_OPT = 0, 1, 2, 3, 4, 5, 6

CTRL_TYPE_NAMES: dict[int, str] = {
    CTRL_LQR: "state feedback (gain table)",
    CTRL_ISMC: "ISMC",
    CTRL_SMC: "SMC",
    CTRL_PD: "PD",
    CTRL_LEAD: "lead",
    CTRL_PID: "PID (double zero)",
    CTRL_PID_OPT: "PID (simulation-tuned)",
}

# ISMC_SWITCH values (the firmware's switching function, seed 000 eq. 5.79-5.81)
_SWITCH = {"sgn": 0, "sat": 1, "tanh": 2}


def _variants() -> dict[str, dict[str, float]]:
    v: dict[str, dict[str, float]] = {"lqr": {"CTRL_TYPE": CTRL_LQR}}
    for base, ctrl in (("ismc", CTRL_ISMC), ("smc", CTRL_SMC)):
        v[base] = {"CTRL_TYPE": ctrl, "ISMC_SWITCH": _SWITCH["tanh"]}    # the seed's choice
        for sw, number in _SWITCH.items():
            v[f"{base}-{sw}"] = {"CTRL_TYPE": ctrl, "ISMC_SWITCH": number}
    for base, ctrl in (("pd", CTRL_PD), ("lead", CTRL_LEAD), ("pid", CTRL_PID), ("pid-opt", CTRL_PID_OPT)):
        for suffix, track, dob in (("", 0, 0), ("-track", 1, 0), ("-dob", 0, 1), ("-track-dob", 1, 1)):
            v[base + suffix] = {"CTRL_TYPE": ctrl, "CTRL_TRACK": track, "CTRL_DOB": dob}
    return v


VARIANTS: dict[str, dict[str, float]] = _variants()

# `compare --controllers all`: the columns of seed 000 Table 5.7 plus the state feedback
COMPARE_ALL: tuple[str, ...] = ("lqr", "pd", "pd-track", "pd-track-dob", "lead", "lead-track",
                                "lead-track-dob", "pid", "pid-opt", "smc-sat", "smc-tanh",
                                "ismc-sat", "ismc-tanh")


def known_names() -> str:
    """The accepted names, for error messages and help texts."""
    return ", ".join(VARIANTS)


def controller_params(name: str) -> dict[str, float]:
    """The firmware parameters that select controller `name` (a copy); ValueError naming the
    known names when it is not one."""
    try:
        return dict(VARIANTS[name])
    except KeyError:
        raise ValueError(f"unknown controller {name!r} (known: {known_names()})") from None


def controller_settings(name: str) -> list[str]:
    """``NAME=VALUE`` items for the firmware's ``--param`` (CTRL_TYPE first)."""
    return [f"{k}={int(v) if float(v).is_integer() else v}" for k, v in controller_params(name).items()]


def controller_name(ctrl_type: int) -> str:
    """The human name of a CTRL_TYPE value (``CTRL_TYPE_NAMES``); ValueError for any other."""
    try:
        return CTRL_TYPE_NAMES[int(ctrl_type)]
    except (KeyError, ValueError, TypeError):
        raise ValueError(f"CTRL_TYPE {ctrl_type!r} is not one of {sorted(CTRL_TYPE_NAMES)}") from None
