"""A flight scenario as a small TOML file: what `quadsitl compare` and `quadsitl fly --scenario` fly.

    [scenario]
    name = "circle-step"
    description = "seed 000's circle with the 0.5 m/s^2 step in x"
    seed = 1                      # plant noise seed (default 1)
    duration_s = 40               # length of the trajectory segment [s]
    [start]
    takeoff_alt_m = 2.5           # hover height before the trajectory
    settle_s = 3                  # hover time before it
    [trajectory]
    kind = "circle"               # radius_m = 3, period_s = 18.85, rise_m = 1: seed 000 sec. 5.1.4
    # kind = "mission"; file = "../bike_path.geojson" (relative to this file); alt_m = 10 (polylines)
    [disturbance]                 # optional: the plant's --disturbance step
    at_s = 1                      # after the trajectory start
    accel_ned_m_s2 = [0.5, 0, 0]
    [wind]                        # optional: the plant's --wind and --turbulence
    ned_m_s = [3, 0, 0]
    turbulence_m_s = 0
    [metrics]
    steady_from_s = 20            # the steady-state window starts this long after the trajectory start

Every flight of a scenario runs the same firmware command script, so every controller starts the
trajectory at the same vehicle time T0: ``1:arm;1.5:takeoff ALT;T0:circle R PERIOD RISE`` (or
``T0:mission`` with the mission stored before boot). Unknown keys and bad values are refused
naming the file and the key: a typo must not silently become a default.
"""
from __future__ import annotations

import math
import tomllib
from dataclasses import dataclass
from importlib import resources
from pathlib import Path

from firmware_py.storage.param_table import TABLE

from ..file_limits import MiB, read_text_limited

SCENARIO_FILE_MAX_BYTES = 1 * MiB       # a scenario is a few lines
ARM_S, TAKEOFF_S = 1.0, 1.5             # the script's arm and take-off times [vehicle s]
CLIMB_MARGIN_S = 2.0                    # the take-off's smoothing and settling beyond alt / climb rate
CLIMB_RATE_M_S = next(p.default for p in TABLE if p.name == "MPC_Z_VEL_MAX_UP")
SHIPPED = ("circle", "circle-step", "wind", "bike-path")

_KEYS = {
    "scenario": {"name", "description", "seed", "duration_s"},
    "start": {"takeoff_alt_m", "settle_s"},
    "trajectory": {"kind", "radius_m", "period_s", "rise_m", "file", "alt_m"},
    "disturbance": {"at_s", "accel_ned_m_s2"},
    "wind": {"ned_m_s", "turbulence_m_s"},
    "metrics": {"steady_from_s"},
}
_CIRCLE_KEYS = {"kind", "radius_m", "period_s", "rise_m"}
_MISSION_KEYS = {"kind", "file", "alt_m"}


class ScenarioError(ValueError):
    """A scenario that cannot be flown; the message names the file, the key and why."""


@dataclass(frozen=True)
class Scenario:
    name: str
    path: str                                   # the file it was read from
    description: str = ""
    seed: int = 1
    duration_s: float = 40.0                    # the trajectory segment [s]
    takeoff_alt_m: float = 2.5
    settle_s: float = 3.0
    kind: str = "circle"                        # "circle" | "mission"
    radius_m: float = 3.0                       # seed 000 sec. 5.1.4: r = 3 m
    period_s: float = 18.85                     # 2 pi r / 1 m/s
    rise_m: float = 1.0                         # 1 m above the start
    mission_file: str | None = None             # absolute path (kind = "mission")
    mission_alt_m: float | None = None          # height of polyline points without one
    disturbance_at_s: float | None = None       # after T0
    disturbance_m_s2: tuple[float, float, float] = (0.0, 0.0, 0.0)
    wind_ned_m_s: tuple[float, float, float] | None = None
    turbulence_m_s: float = 0.0
    steady_from_s: float = 20.0                 # after T0

    @property
    def t0_s(self) -> float:
        """Vehicle time at which the trajectory starts: the same for every controller."""
        climb_s = math.ceil(self.takeoff_alt_m / CLIMB_RATE_M_S + CLIMB_MARGIN_S)
        return TAKEOFF_S + climb_s + self.settle_s

    @property
    def end_s(self) -> float:
        return self.t0_s + self.duration_s

    @property
    def steady_window_s(self) -> tuple[float, float]:
        return self.t0_s + self.steady_from_s, self.end_s

    def commands(self) -> str:
        """The firmware's --commands script."""
        head = f"{ARM_S:g}:arm;{TAKEOFF_S:g}:takeoff {self.takeoff_alt_m:g}"
        if self.kind == "circle":
            return f"{head};{self.t0_s:g}:circle {self.radius_m:g} {self.period_s:g} {self.rise_m:g}"
        return f"{head};{self.t0_s:g}:mission"

    def plant_args(self) -> list[str]:
        """The plant's options: wind, turbulence, the disturbance step (plant time = T0 + at_s)."""
        out = []
        if self.wind_ned_m_s is not None:
            out.append("--wind=" + ",".join(repr(float(v)) for v in self.wind_ned_m_s))
        if self.turbulence_m_s:
            out.append(f"--turbulence={self.turbulence_m_s!r}")
        if self.disturbance_at_s is not None:
            a = ",".join(repr(float(v)) for v in self.disturbance_m_s2)
            out.append(f"--disturbance={self.t0_s + self.disturbance_at_s!r}:{a}")
        return out

    def mission(self):
        """The mission (gcs_tools.mission_files.Mission) of a mission scenario, else None."""
        if self.kind != "mission":
            return None
        from ..mission_files import read_mission
        from ..mission_model import MissionFileError
        try:
            return read_mission(self.mission_file, alt_m=self.mission_alt_m)
        except (MissionFileError, OSError) as exc:
            raise ScenarioError(f"{self.path}: [trajectory] file: {exc}") from None


def shipped_path(name: str) -> Path:
    return Path(str(resources.files("gcs_tools") / "data" / "scenarios" / f"{name}.toml"))


def resolve(ref: str) -> Scenario:
    """A shipped scenario by name, or a scenario file; ScenarioError naming the shipped ones."""
    if ref in SHIPPED:
        return load(shipped_path(ref))
    p = Path(ref)
    if p.suffix == ".toml" or p.exists():
        return load(p)
    raise ScenarioError(f"unknown scenario {ref!r}: give a file or one of the shipped: {', '.join(SHIPPED)}")


def _num(path, where: str, value, *, lo: float = -math.inf, hi: float = math.inf, lo_open: bool = False) -> float:
    ok = isinstance(value, (int, float)) and not isinstance(value, bool) and math.isfinite(value)
    if ok and (value < lo or value > hi or (lo_open and value == lo)):
        ok = False
    if not ok:
        span = f"{'(' if lo_open else '['}{lo:g}, {hi:g}]"
        raise ScenarioError(f"{path}: {where} = {value!r} must be a finite number in {span}")
    return float(value)


def _vec3(path, where: str, value, limit: float) -> tuple[float, float, float]:
    if not (isinstance(value, list) and len(value) == 3):
        raise ScenarioError(f"{path}: {where} = {value!r} must be three numbers [N, E, D]")
    return tuple(_num(path, f"{where}[{i}]", v, lo=-limit, hi=limit) for i, v in enumerate(value))


def load(path) -> Scenario:
    """Read and check a scenario file; ScenarioError naming the key that is wrong."""
    path = Path(path)
    try:
        text = read_text_limited(path, SCENARIO_FILE_MAX_BYTES, "scenario file",
                                 lambda reason: ScenarioError(f"{path}: {reason}"), encoding="utf-8")
        doc = tomllib.loads(text)
    except OSError as exc:
        raise ScenarioError(f"{path}: {exc.strerror or exc}") from None
    except UnicodeDecodeError as exc:
        raise ScenarioError(f"{path}: not a text file (byte {exc.start} is not UTF-8)") from None
    except tomllib.TOMLDecodeError as exc:
        raise ScenarioError(f"{path}: not valid TOML: {exc}") from None
    unknown = set(doc) - set(_KEYS)
    if unknown:
        raise ScenarioError(f"{path}: unknown section(s) {sorted(unknown)} (sections: {', '.join(_KEYS)})")
    for section, keys in _KEYS.items():
        body = doc.get(section, {})
        if not isinstance(body, dict):
            raise ScenarioError(f"{path}: {section} must be a [{section}] table")
        bad = set(body) - keys
        if bad:
            raise ScenarioError(f"{path}: [{section}]: unknown key(s) {sorted(bad)} (keys: {', '.join(sorted(keys))})")
    s, start, traj = doc.get("scenario", {}), doc.get("start", {}), doc.get("trajectory", {})
    dist, wind, met = doc.get("disturbance", {}), doc.get("wind", {}), doc.get("metrics", {})
    kw: dict = {"path": str(path)}
    kw["name"] = s.get("name", path.stem)
    kw["description"] = s.get("description", "")
    for key in ("name", "description"):
        if not isinstance(kw[key], str):
            raise ScenarioError(f"{path}: [scenario] {key} = {kw[key]!r} must be a string")
    seed = s.get("seed", 1)
    if not (isinstance(seed, int) and not isinstance(seed, bool) and 0 <= seed < 2**31):
        raise ScenarioError(f"{path}: [scenario] seed = {seed!r} must be a non-negative integer")
    kw["seed"] = seed
    kw["duration_s"] = _num(path, "[scenario] duration_s", s.get("duration_s", 40.0), lo=0, hi=3600, lo_open=True)
    kw["takeoff_alt_m"] = _num(path, "[start] takeoff_alt_m", start.get("takeoff_alt_m", 2.5), lo=0.5, hi=100)
    kw["settle_s"] = _num(path, "[start] settle_s", start.get("settle_s", 3.0), lo=0, hi=600)
    kind = traj.get("kind", "circle")
    if kind == "circle":
        bad = set(traj) - _CIRCLE_KEYS
        if bad:
            raise ScenarioError(f"{path}: [trajectory] {sorted(bad)} do not apply to kind = \"circle\" "
                                f"(keys: {', '.join(sorted(_CIRCLE_KEYS))})")
        kw["radius_m"] = _num(path, "[trajectory] radius_m", traj.get("radius_m", 3.0), lo=0, hi=100, lo_open=True)
        kw["period_s"] = _num(path, "[trajectory] period_s", traj.get("period_s", 18.85), lo=2, hi=3600)
        kw["rise_m"] = _num(path, "[trajectory] rise_m", traj.get("rise_m", 1.0), lo=-20, hi=20)
    elif kind == "mission":
        bad = set(traj) - _MISSION_KEYS
        if bad:
            raise ScenarioError(f"{path}: [trajectory] {sorted(bad)} do not apply to kind = \"mission\" "
                                f"(keys: {', '.join(sorted(_MISSION_KEYS))})")
        ref = traj.get("file")
        if not isinstance(ref, str) or not ref:
            raise ScenarioError(f"{path}: [trajectory] file must name the mission file (relative to the scenario)")
        kw["mission_file"] = str((path.parent / ref).resolve())
        if "alt_m" in traj:
            kw["mission_alt_m"] = _num(path, "[trajectory] alt_m", traj["alt_m"], lo=0, hi=1000, lo_open=True)
    else:
        raise ScenarioError(f"{path}: [trajectory] kind = {kind!r} must be \"circle\" or \"mission\"")
    kw["kind"] = kind
    if dist:
        if "at_s" not in dist or "accel_ned_m_s2" not in dist:
            raise ScenarioError(f"{path}: [disturbance] needs at_s and accel_ned_m_s2")
        kw["disturbance_at_s"] = _num(path, "[disturbance] at_s", dist["at_s"], lo=0, hi=kw["duration_s"])
        kw["disturbance_m_s2"] = _vec3(path, "[disturbance] accel_ned_m_s2", dist["accel_ned_m_s2"], 20.0)
    if "ned_m_s" in wind:
        kw["wind_ned_m_s"] = _vec3(path, "[wind] ned_m_s", wind["ned_m_s"], 30.0)
    if "turbulence_m_s" in wind:
        kw["turbulence_m_s"] = _num(path, "[wind] turbulence_m_s", wind["turbulence_m_s"], lo=0, hi=10)
    kw["steady_from_s"] = _num(path, "[metrics] steady_from_s", met.get("steady_from_s", min(20.0, kw["duration_s"] / 2)),
                               lo=0, hi=kw["duration_s"], lo_open=False)
    if kw["steady_from_s"] >= kw["duration_s"]:
        raise ScenarioError(f"{path}: [metrics] steady_from_s = {kw['steady_from_s']:g} must be before the "
                            f"end of the trajectory (duration_s = {kw['duration_s']:g})")
    sc = Scenario(**kw)
    sc.mission()            # a bad mission file is refused now, not at the first flight
    return sc
