"""Issue 14, geofence and rally points over the real processes with real clients.

One QGroundControl .plan carries a mission, a geofence (an inclusion polygon and an exclusion
circle) and rally points. (a) MAVSDK's mission_raw imports it (import_qgroundcontrol_mission),
uploads the three parts (upload_mission / upload_geofence / upload_rally_points) and downloads
each back identical; (b) `quadsitl mission upload FILE.plan` then `download OUT.plan` gives the
same three parts; (c) MAVProxy's own `fence` and `rally` modules (mission protocol with
mission_type, as MAVProxy 1.8.x speaks to PX4) load WPL files and list them back, driven
non-interactively with `repeat add`; (d) a flight: the mission's RTL, with a rally point nearer
than home, lands at the rally point (plant truth within 1.5 m).
"""
import argparse
import asyncio
import json
import math
import os
import re
import shutil
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest

from sitl_plant import truth_log
from sitl_plant.plant import DEFAULT_HOME
from tests.e2e.sitl_run import Sitl

LAT0, LON0, ALT0 = DEFAULT_HOME
M_PER_DEG_LAT = 111_320.0
M_PER_DEG_LON = M_PER_DEG_LAT * math.cos(math.radians(LAT0))
RALLY_NE = (20.0, 6.0)          # 21 m from home, 12 m from the last waypoint: nearer than home
FAR_N_M = 30.0                  # the mission's turning point, north of home


def ll(n_m, e_m):
    return [round(LAT0 + n_m / M_PER_DEG_LAT, 7), round(LON0 + e_m / M_PER_DEG_LON, 7)]


def plan_doc():
    """A .plan as QGroundControl writes it: take-off, a waypoint 30 m north, RTL; a fence
    square of 120 m with an exclusion circle off the route; one rally point."""
    items = [{"type": "SimpleItem", "autoContinue": True, "command": 22, "frame": 3, "doJumpId": 1,
              "params": [0, 0, 0, None, *ll(0, 0), 5]},
             {"type": "SimpleItem", "autoContinue": True, "command": 16, "frame": 3, "doJumpId": 2,
              "params": [0, 1.0, 0, None, *ll(FAR_N_M, 0), 5]},
             {"type": "SimpleItem", "autoContinue": True, "command": 20, "frame": 2, "doJumpId": 3,
              "params": [0, 0, 0, 0, 0, 0, 0]}]
    return {"fileType": "Plan", "version": 1, "groundStation": "QGroundControl",
            "mission": {"version": 2, "firmwareType": 12, "vehicleType": 2, "cruiseSpeed": 3,
                        "hoverSpeed": 3, "items": items, "plannedHomePosition": [LAT0, LON0, ALT0]},
            "geoFence": {"version": 2,
                         "polygons": [{"inclusion": True, "version": 1,
                                       "polygon": [ll(-60, -60), ll(60, -60), ll(60, 60), ll(-60, 60)]}],
                         "circles": [{"inclusion": False, "version": 1,
                                      "circle": {"center": ll(-30, 30), "radius": 10}}]},
            "rallyPoints": {"version": 2, "points": [[*ll(*RALLY_NE), 5]]}}


def write_plan(tmp_path: Path) -> Path:
    path = tmp_path / "fenced.plan"
    path.write_text(json.dumps(plan_doc(), indent=1))
    return path


def key(i):
    """What a vehicle must keep of an item (targets and current are the link's, not the plan's)."""
    nan = lambda v: "nan" if v != v else round(v, 4)          # noqa: E731
    return (i.seq, i.command, i.frame, i.mission_type, nan(i.param1), nan(i.param2), nan(i.param3),
            nan(i.param4), i.x, i.y, nan(i.z))


# ---- (a) + (d): MAVSDK mission_raw imports the .plan, uploads all three, downloads them, flies --

async def mavsdk_upload_download_fly(api_port, plan_path, log):
    from mavsdk.asyncio import ComponentType, Configuration, Mavsdk
    from mavsdk.asyncio.plugins.action import ActionAsync
    from mavsdk.asyncio.plugins.mission_raw import MissionRawAsync
    from mavsdk.asyncio.plugins.telemetry import TelemetryAsync
    from tests.e2e.test_gcs_mavsdk import first
    cfg = Configuration.create_with_component_type(ComponentType.GROUND_STATION)
    async with Mavsdk(cfg) as m:
        await m.add_any_connection(f"udpin://0.0.0.0:{api_port}")
        system = await m.first_autopilot(timeout_s=30.0)
        assert system is not None, "no autopilot discovered"
        tel, act, raw = TelemetryAsync(system), ActionAsync(system), MissionRawAsync(system)
        await first(tel.subscribe_health_all_ok(), bool, 60)
        data = await raw.import_qgroundcontrol_mission(str(plan_path))
        mission, fence, rally = list(data.mission_items), list(data.geofence_items), list(data.rally_items)
        log["imported"] = [len(mission), len(fence), len(rally)]
        await raw.upload_mission(mission)
        await raw.upload_geofence(fence)
        await raw.upload_rally_points(rally)
        back = (await raw.download_mission(), await raw.download_geofence(), await raw.download_rallypoints())
        log["sent"] = [[key(i) for i in part] for part in (mission, fence, rally)]
        log["back"] = [[key(i) for i in part] for part in back]
        await act.arm()
        await raw.start_mission()
        await first(tel.subscribe_in_air(), bool, 30)
        await first(tel.subscribe_armed(), lambda armed: not armed, 120)


@pytest.mark.slow
def test_mavsdk_uploads_plan_mission_fence_rally_downloads_them_and_rtl_lands_at_the_rally_point(tmp_path):
    pytest.importorskip("mavsdk.asyncio", reason="pip install mavsdk (the 4.x native binding)")
    plan = write_plan(tmp_path)
    run = Sitl(tmp_path, firmware_args=["--wipe", "--param", "RTL_RETURN_ALT=6"], speed="4")
    log: dict = {}
    try:
        asyncio.run(asyncio.wait_for(mavsdk_upload_download_fly(run.api_port, plan, log), 150))
    finally:
        run.stop()
    assert log["imported"] == [3, 5, 1]            # 4 polygon vertices + 1 circle; 1 rally point
    assert log["back"] == log["sent"]              # every field of every item, per mission type
    truth = truth_log.load(run.truth_path)
    far = max(truth["n_m"])
    assert far > FAR_N_M - 2.0                     # it flew the mission's waypoint first
    n, e = truth["n_m"][-1], truth["e_m"][-1]
    assert truth["on_ground"][-1] == 1
    assert math.hypot(n - RALLY_NE[0], e - RALLY_NE[1]) < 1.5, (n, e)   # landed at the rally point
    assert "rally point" in run.log_text()


# ---- (b): quadsitl mission upload / download of the same .plan -------------------------------

def quadsitl(master, *argv):
    from gcs_tools.mission_cli import register
    ap = argparse.ArgumentParser(prog="quadsitl")
    register(ap.add_subparsers(dest="cmd", required=True))
    args = ap.parse_args(["mission", *argv, "--master", master, "--timeout", "60"])
    return args.func(args)


def test_quadsitl_mission_upload_and_download_keep_mission_fence_and_rally(tmp_path, capsys):
    from gcs_tools import mission_files as mf
    from gcs_tools.mission_model import diff_missions
    plan = write_plan(tmp_path)
    run = Sitl(tmp_path, firmware_args=["--wipe"])
    master = f"udpin:127.0.0.1:{run.gcs_port}"
    try:
        assert quadsitl(master, "upload", str(plan)) == 0
        out = capsys.readouterr().out
        assert "5 fence items" in out and "1 rally points" in out, out
        assert quadsitl(master, "download", str(tmp_path / "back.plan")) == 0
    finally:
        run.stop()
    sent, back = mf.read_mission(plan), mf.read_mission(tmp_path / "back.plan")
    assert diff_missions(sent, back) == []
    assert diff_missions(sent.fence, back.fence) == [] and len(back.fence) == 5
    assert diff_missions(sent.rally, back.rally) == [] and len(back.rally) == 1
    doc = json.loads((tmp_path / "back.plan").read_text())
    assert [p["inclusion"] for p in doc["geoFence"]["polygons"]] == [True]
    assert [(c["inclusion"], c["circle"]["radius"]) for c in doc["geoFence"]["circles"]] == [(False, 10)]
    assert doc["rallyPoints"]["points"] == [[*ll(*RALLY_NE), 5]]


# ---- (c): MAVProxy's fence and rally modules, non-interactive ---------------------------------

MAVPROXY = shutil.which("mavproxy.py", path=str(Path(sys.executable).parent) + os.pathsep
                        + os.environ.get("PATH", ""))
MODULES = "log,wp,fence,rally,param,cmdlong,misc"


def wpl_rows(rows):
    """QGC WPL 110 as pymavlink's MissionItemProtocol_Fence / _Rally read it (seq from 0)."""
    text = ["QGC WPL 110"]
    for seq, (frame, cmd, p1, lat, lon, alt) in enumerate(rows):
        text.append("\t".join(str(v) for v in (seq, 0, frame, cmd, p1, 0, 0, 0, f"{lat:.7f}", f"{lon:.7f}",
                                                alt, 1)))
    return "\n".join(text) + "\n"


FENCE_ROWS = [(0, 5001, 4, *ll(-60, -60), 0), (0, 5001, 4, *ll(60, -60), 0),
              (0, 5001, 4, *ll(60, 60), 0), (0, 5001, 4, *ll(-60, 60), 0),
              (0, 5004, 10, *ll(-30, 30), 0)]
RALLY_ROWS = [(3, 5100, 0, *ll(*RALLY_NE), 5), (3, 5100, 0, *ll(-20, -15), 8)]


@pytest.mark.skipif(MAVPROXY is None, reason="mavproxy.py not installed")
def test_mavproxy_fence_and_rally_load_and_list(tmp_path):
    pytest.importorskip("serial")
    from tests.e2e.test_gcs_mavproxy import Api
    from tests.ground_station import M
    fence_file, rally_file = tmp_path / "fence.txt", tmp_path / "rally.txt"
    fence_file.write_text(wpl_rows(FENCE_ROWS))
    rally_file.write_text(wpl_rows(RALLY_ROWS))
    run = Sitl(tmp_path, firmware_args=["--wipe"], speed="1")
    api = Api(run.api_port, target_system=run.instance + 1)
    # every command is idempotent (a re-load sends the same items), so `repeat` may run them twice
    script = ";".join(f"repeat add {period} {c}" for period, c in (
        (4, f"fence load {fence_file}"), (5, "fence list"), (4.5, f"rally load {rally_file}"), (5.5, "rally list")))
    proc = subprocess.Popen([sys.executable, MAVPROXY, "--master", f"udpin:127.0.0.1:{run.gcs_port}",
                             "--non-interactive", "--default-modules", MODULES, "--state-basedir", str(tmp_path),
                             "--cmd", script],
                            stdin=subprocess.DEVNULL, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
                            cwd=tmp_path, env={**os.environ, "PYTHONUNBUFFERED": "1"})
    out: list[str] = []
    threading.Thread(target=lambda: out.extend(proc.stdout), daemon=True).start()
    # `load` answers "Sent all N", `list` downloads them and saves what it got ("Saved N ... to FILE")
    wanted = [re.compile(r"Sent all 5 fence items"), re.compile(r"Sent all 2 rally items"),
              re.compile(r"Saved 5 fence items to (\S+)"), re.compile(r"Saved 2 rally items to (\S+)")]
    try:
        api.wait_heartbeat(timeout_s=30)
        deadline = time.monotonic() + 40
        while time.monotonic() < deadline and not all(w.search("".join(out)) for w in wanted):
            time.sleep(0.2)
        stop(proc)                  # its `repeat`ed lists would meet our download mid-transfer
        fence = download(api, M.MAV_MISSION_TYPE_FENCE)
        rally = download(api, M.MAV_MISSION_TYPE_RALLY)
    finally:
        stop(proc)
        api.close()
        run.stop()
    text = "".join(out)
    for w in wanted:
        assert w.search(text), (w.pattern, text[-3000:])
    # what MAVProxy listed (and saved) is what it loaded, item for item
    for regex, sent in ((wanted[2], fence_file), (wanted[3], rally_file)):
        listed = Path(regex.search(text).group(1)).read_text().splitlines()[1:]
        def values(rows):               # frame command p1..p4 lat lon alt autocontinue; it writes 6 decimals
            return [[float(v) for v in row.split()[2:]] for row in rows]
        got, loaded = values(listed), values(sent.read_text().splitlines()[1:])
        assert len(got) == len(loaded) and all(g == pytest.approx(w, abs=1e-6) for g, w in zip(got, loaded))
    assert [(i.command, i.param1, i.x, i.y) for i in fence] == \
        [(r[1], r[2], round(r[3] * 1e7), round(r[4] * 1e7)) for r in FENCE_ROWS]
    assert [(i.command, i.x, i.y, i.z) for i in rally] == \
        [(r[1], round(r[3] * 1e7), round(r[4] * 1e7), r[5]) for r in RALLY_ROWS]


def stop(proc):
    if proc.poll() is None:
        proc.send_signal(2)
        try:
            proc.wait(timeout=15)
        except subprocess.TimeoutExpired:
            proc.kill()


def download(api, mission_type, tries=3):
    """The vehicle's items of one mission type, by pymavlink on the API link; a transfer the
    vehicle still has open with MAVProxy is waited out by asking again."""
    from gcs_tools.link import LinkTimeout
    for k in range(tries):
        try:
            return download_once(api, mission_type)
        except LinkTimeout:
            if k == tries - 1:
                raise


def download_once(api, mission_type, timeout_s=5.0):
    from tests.ground_station import M
    api.conn.mav.mission_request_list_send(api.target, 1, mission_type)
    count = api.wait(lambda m: m.mission_type == mission_type, "MISSION_COUNT", timeout_s, "MISSION_COUNT").count
    items = []
    for seq in range(count):
        api.conn.mav.mission_request_int_send(api.target, 1, seq, mission_type)
        items.append(api.wait(lambda m, s=seq: m.seq == s and m.mission_type == mission_type,
                              "MISSION_ITEM_INT", timeout_s, f"item {seq}"))
    api.conn.mav.mission_ack_send(api.target, 1, M.MAV_MISSION_ACCEPTED, mission_type)
    return items
