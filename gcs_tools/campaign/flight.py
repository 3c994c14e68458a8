"""One campaign run: a pure function of its row. Builds the plant and firmware command lines
from the row, flies them in process (``gcs_tools.inprocess``), and returns the row's result.

The same row gives the same result on any worker: the flight is lockstep on sim time, every
random draw is seeded by the row, and the board's EEPROM starts from a template made once per
worker by a wiped boot (the default gain table designed once, not once per run: a design takes
about a second, most of a short flight). Wall-clock figures (``wall_s``) are the only fields
that differ between two computations of a row.
"""
from __future__ import annotations

import io
import json
import math
import os
import shutil
import tempfile
import time
import traceback
from pathlib import Path

from firmware_py.storage.param_table import TABLE
from quadsitl_common.controllers import controller_settings
from quadsitl_common.geodesy import geodetic_to_ned
from quadsitl_common.mission_items import (AMSL_FRAMES, CMD_NAV_LOITER_TIME, CMD_NAV_LOITER_TO_ALT,
                                           CMD_NAV_LOITER_TURNS, CMD_NAV_LOITER_UNLIM, CMD_NAV_WAYPOINT,
                                           FRAME_LOCAL_NED, RELATIVE_ALT_FRAMES, xy_counts)
from sitl_plant.plant import DEFAULT_HOME

from . import criteria
from .tlog_link import TlogLink

REFERENCE_EVERY = 8            # sample the controller's reference and the pack every 8 ticks (50 Hz)
REACH_MARGIN_M = 1.0           # an item counts as reached within its acceptance radius + this
TARGET_COMMANDS = (CMD_NAV_WAYPOINT, CMD_NAV_LOITER_UNLIM, CMD_NAV_LOITER_TURNS, CMD_NAV_LOITER_TIME,
                   CMD_NAV_LOITER_TO_ALT)
NAV_ACC_RAD_DEFAULT = next(p.default for p in TABLE if p.name == "NAV_ACC_RAD")


def command_lines(campaign, row: dict) -> tuple[list[str], list[str]]:
    """(plant args, firmware args) of a row, as ``quadsitl sitl`` would pass them."""
    plant: list[str] = []
    firmware = [f"--board={row.get('board', campaign.board)}", f"--commands={campaign.commands}"]
    if campaign.mission_home is not None:
        plant.append("--home=" + ",".join(repr(float(v)) for v in campaign.mission_home))
    if "controller" in row:       # its settings before any param.* axis, which may refine them
        firmware += [f"--param={item}" for item in controller_settings(row["controller"])]
    for name, value in row.items():
        if name == "wind_ned_m_s":
            plant.append("--wind=" + ",".join(repr(float(v)) for v in value))
        elif name == "turbulence_m_s":
            plant.append(f"--turbulence={float(value)!r}")
        elif name == "disturbance" and value:
            plant.append(f"--disturbance={value}")
        elif name == "battery_soc":
            plant.append(f"--set=battery.initial_soc={json.dumps(value)}")
        elif name.startswith("airframe."):
            plant.append(f"--set={name[len('airframe.'):]}={json.dumps(value)}")
        elif name.startswith("param."):
            firmware.append(f"--param={name[len('param.'):]}={value!r}")
    return plant, firmware


def mission_targets(campaign) -> tuple[list[tuple[float, float, float]], float]:
    """NED positions [m] of the located items the vehicle must pass, and the reach radius."""
    home = campaign.mission_home or DEFAULT_HOME
    targets, radius = [], NAV_ACC_RAD_DEFAULT
    for (_, frame, command, p1, p2, _p3, _p4, x, y, z, _) in campaign.mission_items:
        if command not in TARGET_COMMANDS:
            continue
        if command == CMD_NAV_WAYPOINT and p2 > 0:
            radius = max(radius, p2)
        if frame == FRAME_LOCAL_NED:
            targets.append((x / xy_counts(frame), y / xy_counts(frame), z))
            continue
        alt = home[2] + z if frame in RELATIVE_ALT_FRAMES else z if frame in AMSL_FRAMES else math.nan
        n, e, d = geodetic_to_ned(x / 1e7, y / 1e7, alt, home)
        targets.append((n, e, d))
    return targets, radius + REACH_MARGIN_M


class EepromTemplate:
    """The wiped-boot EEPROM image of a board, made once per worker process."""
    _dir: str | None = None

    @classmethod
    def path(cls, board: str) -> Path:
        if cls._dir is None:
            cls._dir = tempfile.mkdtemp(prefix="quadsitl-campaign-")
        path = Path(cls._dir) / f"eeprom-{board}.bin"
        if not path.exists():
            from ..inprocess import InProcessVehicle
            v = InProcessVehicle(plant_args=["--duration", "0.05"],
                                 firmware_args=["--board", board, "--wipe", "--eeprom", str(path)],
                                 gcs_links=False, record=False, log=io.StringIO())
            try:
                v.run()
            finally:
                v.close()
        return path


def _items(campaign):
    from firmware_py.storage.mission_store import MissionItem
    return [MissionItem(seq, frame, cmd, (p1, p2, p3, p4), x, y, z, bool(ac))
            for (seq, frame, cmd, p1, p2, p3, p4, x, y, z, ac) in campaign.mission_items]


def fly_row(campaign, row: dict, log_dir: str | None = None, keep_logs: str = "none") -> dict:
    """Fly one row; the result holds the row's inputs, outcome, metrics and its tlog when kept.

    ``keep_logs``: "all" keeps every run's tlog in ``log_dir``, "failed" only a failed run's,
    "none" records nothing. Never raises for a flight that goes wrong: the error is the outcome.
    """
    from ..inprocess import InProcessVehicle
    wall0 = time.monotonic()
    result = {"run_id": row["run_id"], "inputs": json.dumps({k: v for k, v in row.items() if k != "run_id"},
                                                             sort_keys=True)}
    board = row.get("board", campaign.board)
    work = tempfile.mkdtemp(prefix=f"quadsitl-{row['run_id']}-")
    tlog_path = Path(log_dir) / f"{row['run_id']}.tlog" if keep_logs != "none" and log_dir else None
    text = io.StringIO()
    try:
        eeprom = Path(work) / "eeprom.bin"
        shutil.copyfile(EepromTemplate.path(board), eeprom)
        plant_args, fw_args = command_lines(campaign, row)
        plant_args.append(f"--duration={float(campaign.duration_s)!r}")
        fw_args.append(f"--eeprom={eeprom}")
        holder = {}
        links = None
        if tlog_path is not None:
            tlog_path.parent.mkdir(parents=True, exist_ok=True)
            links = lambda sysid: [TlogLink(tlog_path, lambda: holder["v"].plant.time_us)]   # noqa: E731
        v = InProcessVehicle(plant_args=plant_args, firmware_args=fw_args, seed=int(row.get("seed", 0)),
                             gcs_links=False, mission=_items(campaign) or None, log=text,
                             make_links=links)
        holder["v"] = v
        try:
            ref, energy_j = _fly(v, campaign)
            truth = v.truth()
        finally:
            v.close()
        targets, radius = mission_targets(campaign)
        metrics, landed = criteria.compute(truth, ref, energy_j, targets, radius)
        said = text.getvalue().splitlines()
        facts = {"landed": landed, "failsafes": [s.split("Failsafe:", 1)[1].strip() for s in said if "Failsafe:" in s],
                 "mission_done": any("Mission finished" in s for s in said)
                 or (landed and bool(campaign.mission_items))}
        failures = criteria.evaluate(campaign.criteria, metrics, facts)
        result.update(outcome="passed" if not failures else "failed", failures="; ".join(failures), error="",
                      sim_s=round(float(truth["time_s"][-1]) if len(truth["time_s"]) else 0.0, 6),
                      **{f"m_{k}": _clean(metrics[k]) for k in campaign.keep})
    except Exception as exc:  # noqa: BLE001 - one run's failure is its row's outcome, never the campaign's end
        result.update(outcome="error", failures="", error=f"{type(exc).__name__}: {exc}",
                      sim_s=0.0, **{f"m_{k}": math.nan for k in campaign.keep})
        if os.environ.get("QUADSITL_CAMPAIGN_TRACEBACK"):
            result["error"] += "\n" + traceback.format_exc()
    finally:
        shutil.rmtree(work, ignore_errors=True)
    keep = tlog_path is not None and tlog_path.exists() and (keep_logs == "all" or result["outcome"] != "passed")
    if tlog_path is not None and tlog_path.exists() and not keep:
        tlog_path.unlink()
    result["tlog"] = str(tlog_path) if keep else ""
    result["wall_s"] = round(time.monotonic() - wall0, 3)
    return result


def _clean(x: float) -> float:
    return float(x) if x is not None else math.nan


def _fly(v, campaign) -> tuple[dict, float]:
    """Step to the end; sample the controller's reference and the pack's power at 50 Hz."""
    import numpy as np
    vehicle = v.firmware.vehicle
    plant = v.plant
    dt_s = REFERENCE_EVERY * plant.period_s
    rows, energy_j, k = [], 0.0, 0
    step = v.step
    while step():
        k += 1
        if k % REFERENCE_EVERY:
            continue
        ref = vehicle.reference
        if ref is not None and vehicle.commander.flying:
            rows.append((plant.time_us * 1e-6, *ref.pos_ned_m, ref.yaw_rad))
        for b in plant.batteries():
            energy_j += b.voltage_v * b.current_a * dt_s
    data = np.array(rows, dtype=float).reshape(-1, 5)
    return {"time_s": data[:, 0], "n_m": data[:, 1], "e_m": data[:, 2], "d_m": data[:, 3],
            "yaw_rad": data[:, 4]}, energy_j
