"""A campaign file (TOML) and the matrix of runs it stands for.

    [campaign]
    name = "smoke"
    seed = 1                        # draws the samples of the random axes
    duration_s = 40                 # sim time of each flight
    mission = "../missions/square.plan"   # relative to this file; none: a take-off and landing
    commands = "1:arm;1.2:mission"  # the firmware's --commands (this is the default with a mission)

    [axes]                          # the matrix: every combination of every axis, in this order
    seed = { from = 1, count = 4 }  # plant and sensor-noise seeds
    wind_ned_m_s = [[0, 0, 0], [3, 0, 0]]
    turbulence_m_s = { uniform = [0.0, 0.5], samples = 2 }
    battery_soc = [1.0, 0.4]
    [axes.airframe]                 # plant airframe values (GROUP.KEY), nominal from the airframe file
    "body.mass_kg" = { tolerance = 0.10, samples = 3 }   # uniform within +-10 %
    [axes.param]                    # firmware parameters
    MPC_XY_VEL_MAX = [3.0, 4.0]

    [pass]                          # what a run must keep to pass
    items_reached = true
    max_speed_m_s = 4.5
    max_tilt_deg = 35

    [metrics]
    keep = ["flight_time_s", "energy_wh", "iadu", "ise_x"]

A run is a row of plain values; flying it is a pure function of the row (``flight.fly_row``),
so every row can be recomputed anywhere and equals the original. Unknown keys raise: a typo
must not silently become a default.
"""
from __future__ import annotations

import hashlib
import itertools
import json
import math
import tomllib
import zlib
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from firmware_py.storage.param_table import TABLE
from quadsitl_common.controllers import VARIANTS

from ..file_limits import CAMPAIGN_FILE_MAX_BYTES, read_text_limited
from .criteria import CRITERIA, METRICS


class CampaignError(ValueError):
    """A campaign file that cannot be run; the message names the file, the key and why."""


# axis name -> what it sets, as the runner builds the plant / firmware command lines
SCALAR_AXES = {
    "seed": "the plant's --seed (sensor noise, turbulence)",
    "wind_ned_m_s": "the plant's --wind N,E,D [m/s]",
    "turbulence_m_s": "the plant's --turbulence sigma [m/s]",
    "disturbance": "the plant's --disturbance 'T:AX,AY,AZ;...' [s: m/s^2 NED]",
    "battery_soc": "the plant's battery.initial_soc (state of charge, 0-1)",
    "board": "the firmware's --board (mega2560 or pixhawk)",
    "controller": "the firmware's controller by name (" + ", ".join(VARIANTS) + ")",
}
BOARDS = ("mega2560", "pixhawk")
CAMPAIGN_KEYS = {"name", "seed", "duration_s", "mission", "commands", "board", "description"}
SECTIONS = {"campaign", "axes", "pass", "metrics"}
MAX_RUNS = 1_000_000


@dataclass(frozen=True)
class Axis:
    name: str                 # "seed", "airframe.body.mass_kg", "param.MPC_XY_VEL_MAX", ...
    values: tuple             # plain values (numbers, strings, lists of numbers)
    random: bool = False      # drawn from a distribution (with the campaign seed)


@dataclass(frozen=True)
class Campaign:
    name: str
    path: str                          # the file it was read from
    duration_s: float
    commands: str
    board: str
    mission_items: tuple = ()          # MISSION_ITEM_INT fields as plain tuples (sent to workers)
    mission_home: tuple | None = None  # the plan's home (lat, lon, alt): the plant's --home
    axes: tuple[Axis, ...] = ()
    criteria: dict = field(default_factory=dict)
    keep: tuple[str, ...] = ()
    digest: str = ""                   # of everything a result depends on: --resume checks it

    @property
    def size(self) -> int:
        return math.prod(len(a.values) for a in self.axes) if self.axes else 1

    def rows(self) -> list[dict]:
        """The runs, in matrix order: {"run_id": "r00012", axis name: value, ...}."""
        names = [a.name for a in self.axes]
        width = max(4, len(str(self.size - 1)))
        return [{"run_id": f"r{i:0{width}d}", **dict(zip(names, combo))}
                for i, combo in enumerate(itertools.product(*(a.values for a in self.axes)))]

    def row(self, run_id: str) -> dict:
        for r in self.rows():
            if r["run_id"] == run_id:
                return r
        raise CampaignError(f"{self.path}: no run {run_id!r} (runs r0..r{self.size - 1})")


def _err(path, msg: str) -> CampaignError:
    return CampaignError(f"{path}: {msg}")


def _finite_number(x) -> bool:
    return isinstance(x, (int, float)) and not isinstance(x, bool) and math.isfinite(x)


def _rng(seed: int, axis: str) -> np.random.Generator:
    # one stream per axis: adding an axis does not move another axis's samples
    return np.random.default_rng([seed, zlib.crc32(axis.encode())])


def _round(x: float) -> float:
    return float(f"{x:.6g}")           # short, exact in text: rows print and reload unchanged


def _sample(path, name: str, spec: dict, seed: int, nominal=None) -> Axis:
    unknown = set(spec) - {"uniform", "tolerance", "samples"}
    if unknown:
        raise _err(path, f"axis {name}: unknown key(s) {sorted(unknown)} (uniform, tolerance, samples)")
    n = spec.get("samples")
    if not (isinstance(n, int) and n >= 1):
        raise _err(path, f"axis {name}: samples must be a positive integer, not {n!r}")
    rng = _rng(seed, name)
    if "tolerance" in spec:
        tol = spec["tolerance"]
        if nominal is None:
            raise _err(path, f"axis {name}: tolerance needs a nominal value (airframe axes only); use uniform")
        if not (_finite_number(tol) and 0 <= tol < 1):
            raise _err(path, f"axis {name}: tolerance {tol!r} must be a fraction in [0, 1)")
        nom = np.atleast_1d(np.asarray(nominal, dtype=float))
        draws = [nom * rng.uniform(1 - tol, 1 + tol, size=nom.shape) for _ in range(n)]
    elif "uniform" in spec:
        lo_hi = spec["uniform"]
        try:
            lo, hi = (np.atleast_1d(np.asarray(v, dtype=float)) for v in lo_hi)
        except (TypeError, ValueError):
            raise _err(path, f"axis {name}: uniform must be [low, high], not {lo_hi!r}") from None
        if lo.shape != hi.shape or not (np.all(np.isfinite(lo)) and np.all(np.isfinite(hi)) and np.all(lo <= hi)):
            raise _err(path, f"axis {name}: uniform [low, high] must be finite with low <= high")
        draws = [rng.uniform(lo, hi) for _ in range(n)]
        nominal = lo_hi[0]
    else:
        raise _err(path, f"axis {name}: a random axis needs uniform = [low, high] or tolerance = fraction")
    scalar = not isinstance(nominal, (list, tuple))
    values = tuple(_round(float(d[0])) if scalar else [_round(float(x)) for x in d] for d in draws)
    return Axis(name, values, random=True)


def _listed(path, name: str, values) -> Axis:
    if not isinstance(values, list) or not values:
        raise _err(path, f"axis {name}: give a non-empty list of values or a table "
                         "({ from, count } for seeds, { uniform, samples }, { tolerance, samples })")
    return Axis(name, tuple(values))


def _check_values(path, axis: Axis, nominal=None) -> None:
    name = axis.name
    for v in axis.values:
        if name == "seed":
            ok = isinstance(v, int) and not isinstance(v, bool) and 0 <= v < 2**32
        elif name == "wind_ned_m_s":
            ok = isinstance(v, list) and len(v) == 3 and all(map(_finite_number, v))
        elif name == "turbulence_m_s":
            ok = _finite_number(v) and v >= 0
        elif name == "battery_soc":
            ok = _finite_number(v) and 0 < v <= 1
        elif name == "disturbance":
            ok = isinstance(v, str)
        elif name == "board":
            ok = v in BOARDS
        elif name == "controller":
            ok = isinstance(v, str) and v in VARIANTS
        else:                                   # airframe.GROUP.KEY: same shape as the nominal
            ok = (isinstance(v, list) and isinstance(nominal, list) and len(v) == len(nominal)
                  and all(map(_finite_number, v))) or (_finite_number(v) and not isinstance(nominal, list))
        if not ok:
            raise _err(path, f"axis {name}: value {v!r} is not valid ({_describe(name)})")


def _describe(name: str) -> str:
    if name in SCALAR_AXES:
        return SCALAR_AXES[name]
    if name.startswith("param."):
        return "a number inside the parameter's range"
    return "a number (or a list as long as the airframe's) for the airframe value"


def _param_names() -> dict:
    return {p.name: p for p in TABLE}


def _airframe_nominal(path, key: str):
    from sitl_plant import airframes
    af = airframes.load("savs")
    group, _, item = key.partition(".")
    try:
        return af[group][item]
    except (KeyError, TypeError):
        raise _err(path, f"axis airframe.{key}: the airframe has no {key!r} "
                         f"(groups: {', '.join(sorted(g for g in af if not g.startswith('_')))})") from None


def _axes(path, table: dict, seed: int) -> list[Axis]:
    out: list[Axis] = []
    params = _param_names()
    for name, spec in table.items():
        if name in ("airframe", "param"):
            if not isinstance(spec, dict):
                raise _err(path, f"[axes.{name}] must be a table of KEY = values")
            for key, sub in spec.items():
                full = f"{name}.{key}"
                nominal = None
                if name == "param":
                    if key not in params:
                        raise _err(path, f"axis {full}: no parameter {key!r} in the firmware's table")
                else:
                    nominal = _airframe_nominal(path, key)
                axis = _sample(path, full, sub, seed, nominal) if isinstance(sub, dict) else _listed(path, full, sub)
                if name == "param":
                    row = params[key]
                    bad = [v for v in axis.values if not (_finite_number(v) and row.min <= v <= row.max)]
                    if bad:
                        raise _err(path, f"axis {full}: {bad[0]!r} outside {key}'s range {row.min:g}..{row.max:g}")
                else:
                    _check_values(path, axis, nominal)
                out.append(axis)
            continue
        if name not in SCALAR_AXES:
            raise _err(path, f"unknown axis {name!r} (axes: {', '.join(SCALAR_AXES)}, [axes.airframe], [axes.param])")
        if name == "seed" and isinstance(spec, dict):
            if set(spec) != {"from", "count"} or not all(isinstance(spec[k], int) for k in spec) or spec["count"] < 1:
                raise _err(path, "axis seed: use { from = FIRST, count = N } or a list of seeds")
            axis = Axis("seed", tuple(range(spec["from"], spec["from"] + spec["count"])))
        elif isinstance(spec, dict):
            axis = _sample(path, name, spec, seed)
        else:
            axis = _listed(path, name, spec)
        _check_values(path, axis)
        out.append(axis)
    return out


def _mission(path: Path, ref: str):
    from ..mission_files import read_mission
    from ..mission_model import MissionFileError
    mission_path = (path.parent / ref).resolve()
    try:
        m = read_mission(mission_path)
    except (MissionFileError, OSError) as exc:
        raise _err(path, f"mission {ref!r}: {exc}") from None
    items = tuple((it.seq, it.frame, it.command, float(it.param1), float(it.param2), float(it.param3),
                   float(it.param4), int(it.x), int(it.y), float(it.z), int(it.autocontinue)) for it in m.items)
    if not items:
        raise _err(path, f"mission {ref!r} has no items")
    return items, (tuple(m.home) if m.home else None)


def load(path) -> Campaign:
    """Read and check a campaign file; raises CampaignError naming the key that is wrong."""
    path = Path(path)
    try:
        doc = tomllib.loads(read_text_limited(path, CAMPAIGN_FILE_MAX_BYTES, "campaign file",
                                              lambda reason: _err(path, reason), encoding="utf-8"))
    except OSError as exc:
        raise CampaignError(f"{path}: {exc.strerror or exc}") from None
    except tomllib.TOMLDecodeError as exc:
        raise _err(path, f"not valid TOML: {exc}") from None
    unknown = set(doc) - SECTIONS
    if unknown:
        raise _err(path, f"unknown section(s) {sorted(unknown)} (sections: {', '.join(sorted(SECTIONS))})")
    c = doc.get("campaign", {})
    unknown = set(c) - CAMPAIGN_KEYS
    if unknown:
        raise _err(path, f"[campaign]: unknown key(s) {sorted(unknown)} ({', '.join(sorted(CAMPAIGN_KEYS))})")
    seed = c.get("seed", 0)
    duration = c.get("duration_s", 30.0)
    if not (_finite_number(duration) and 0 < duration <= 24 * 3600):
        raise _err(path, f"[campaign] duration_s {duration!r} must be a positive number of seconds")
    if not (isinstance(seed, int) and seed >= 0):
        raise _err(path, f"[campaign] seed {seed!r} must be a non-negative integer")
    board = c.get("board", "pixhawk")
    if board not in BOARDS:
        raise _err(path, f"[campaign] board {board!r} is not one of {', '.join(BOARDS)}")
    items, home = ((), None)
    if "mission" in c:
        items, home = _mission(path, c["mission"])
    commands = c.get("commands", "1:arm;1.2:mission" if items else "1:arm;1.2:takeoff 2;8:land")
    axes = _axes(path, doc.get("axes", {}), seed)
    size = math.prod(len(a.values) for a in axes) if axes else 1
    if size > MAX_RUNS:
        raise _err(path, f"the matrix has {size} runs, more than {MAX_RUNS}")
    crit = doc.get("pass", {})
    unknown = set(crit) - set(CRITERIA)
    if unknown:
        raise _err(path, f"[pass]: unknown criteria {sorted(unknown)} (criteria: {', '.join(CRITERIA)})")
    for k, v in crit.items():
        if not CRITERIA[k].valid(v):
            raise _err(path, f"[pass] {k} = {v!r}: {CRITERIA[k].doc}")
    keep = doc.get("metrics", {}).get("keep", list(METRICS))
    unknown = set(doc.get("metrics", {})) - {"keep"}
    bad = [k for k in keep if k not in METRICS]
    if unknown or bad or not isinstance(keep, list):
        raise _err(path, f"[metrics]: unknown {sorted(unknown) or bad} (keep = [...] of {', '.join(METRICS)})")
    body = {"name": c.get("name", path.stem), "duration_s": float(duration), "commands": commands,
            "board": board, "mission": items, "home": home, "axes": [[a.name, list(a.values)] for a in axes],
            "pass": crit, "keep": keep}
    digest = hashlib.sha256(json.dumps(body, sort_keys=True, default=list).encode()).hexdigest()[:16]
    return Campaign(name=body["name"], path=str(path), duration_s=float(duration), commands=commands,
                    board=board, mission_items=items, mission_home=home, axes=tuple(axes),
                    criteria=dict(crit), keep=tuple(keep), digest=digest)
