"""`quadsitl fly` and `quadsitl sitl --count N` as a CI user runs them: real processes, real UDP."""
from __future__ import annotations

import os
import random
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from gcs_tools import mission_client
from gcs_tools.link import Link, M
from gcs_tools.mission_files import read_mission
from gcs_tools.mission_model import Mission, make_item
from quadsitl_common.geodesy import geodetic_to_ned, ned_to_geodetic
from tests.e2e.sitl_run import next_instance

HOME = (-15.7939, -47.8828, 1172.0)
ROOT = Path(__file__).resolve().parents[2]


def quadsitl(*args, cwd, timeout=600):
    env = dict(os.environ, OPENBLAS_NUM_THREADS="1", PYTHONPATH=str(ROOT))
    return subprocess.run([sys.executable, "-m", "gcs_tools", *args], cwd=cwd, capture_output=True, text=True,
                          timeout=timeout, env=env)


def instance(n: int = 1) -> int:
    return next_instance(n)


def free_port_run(n: int) -> int:
    """The first of n consecutive free UDP ports."""
    import socket
    for _ in range(50):
        base = random.randrange(30000, 60000)
        socks = []
        try:
            for k in range(n):
                s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
                socks.append(s)
                s.bind(("127.0.0.1", base + k))
            return base
        except OSError:
            continue
        finally:
            for s in socks:
                s.close()
    raise RuntimeError("no run of free ports")


def port_args(n: int = 1) -> list[str]:
    return ["--instance", str(instance()), "--sim-port-base", str(free_port_run(n)),
            "--gcs-port-base", str(free_port_run(n)), "--api-port-base", str(free_port_run(n))]


def short_mission(north_m: float, east_m: float, alt_m: float = 5.0) -> Mission:
    lat, lon, _ = ned_to_geodetic(north_m, east_m, 0.0, HOME)
    return Mission([make_item(0, M.MAV_CMD_NAV_TAKEOFF, 0.0, 0.0, alt_m),
                    make_item(1, M.MAV_CMD_NAV_WAYPOINT, lat, lon, alt_m),
                    make_item(2, M.MAV_CMD_NAV_RETURN_TO_LAUNCH, 0.0, 0.0, 0.0)], None)


@pytest.mark.slow
def test_fly_the_shipped_inspection_mission_succeeds_and_reports(tmp_path):
    r = quadsitl("plan", "sample", "--out", "bike", cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    r = quadsitl("fly", "bike.plan", "--wipe", "--workdir", "run", *port_args(), cwd=tmp_path, timeout=900)
    assert r.returncode == 0, r.stdout + r.stderr
    n = len(read_mission(tmp_path / "bike.plan").items)
    assert f"items reached      {n}/{n}" in r.stdout
    assert "mission complete, landed and disarmed" in r.stdout
    photos = int(next(line.split()[1] for line in r.stdout.splitlines() if line.strip().startswith("photos")))
    planned = int(next(line.split()[-2] for line in
                       quadsitl("plan", "sample", "--out", "again", cwd=tmp_path).stdout.splitlines()
                       if line.startswith("trigger")))
    assert planned <= photos <= planned * 1.1      # one photo every trigger distance along the path
    assert (tmp_path / "run" / "flight.tlog").stat().st_size > 100_000
    assert (tmp_path / "run" / "report" / "report.html").exists()
    # the default gain table (hover LQI) tracks the 4 m/s legs within 5 cm (before it: 34 cm along)
    cruise = next(line for line in r.stdout.splitlines() if "cruise tracking" in line)
    along, cross = (float(cruise.split(word)[1].split()[0]) for word in ("along-track", "cross-track"))
    assert along < 5.0 and cross < 5.0, cruise                          # cm


@pytest.mark.slow
def test_fly_in_process_flies_the_mission_with_no_sim_link_process(tmp_path):
    """--in-process: plant and firmware run inside `quadsitl fly`; the GCS side is unchanged."""
    from gcs_tools.mission_plan import write_plan
    write_plan(tmp_path / "out.plan", Mission(short_mission(30.0, 10.0).items, HOME))
    r = quadsitl("fly", "out.plan", "--in-process", "--wipe", "--workdir", "run", "--no-report", *port_args(),
                 cwd=tmp_path, timeout=600)
    assert r.returncode == 0, r.stdout + r.stderr
    assert "items reached      3/3" in r.stdout and "mission complete, landed and disarmed" in r.stdout
    assert (tmp_path / "run" / "flight.tlog").stat().st_size > 10_000
    log = next((tmp_path / "run").glob("vehicle-*.log")).read_text()
    assert "Ready for takeoff" in log and "stopped at t=" in log          # the firmware ran, and shut down


def test_fly_a_broken_mission_file_exits_nonzero_with_the_line_and_starts_nothing(tmp_path):
    lat, lon, _ = ned_to_geodetic(20.0, 0.0, 0.0, HOME)
    (tmp_path / "bad.waypoints").write_text(
        "QGC WPL 110\n"
        f"0\t1\t0\t16\t0\t0\t0\t0\t{HOME[0]}\t{HOME[1]}\t{HOME[2]}\t1\n"
        "1\t0\t3\t22\t0\t0\t0\t0\t0\t0\t5\t1\n"
        f"2\t0\t3\t16\t0\t0\t0\t0\t95.5\t{lon}\t5\t1\n")
    r = quadsitl("fly", "bad.waypoints", "--workdir", "run", *port_args(), cwd=tmp_path, timeout=60)
    assert r.returncode == 1
    assert "bad.waypoints:4" in r.stderr and "95.5" in r.stderr
    assert not (tmp_path / "run" / "flight.tlog").exists()


def test_fly_a_mission_with_lat_and_lon_swapped_is_refused_by_the_vehicle_before_take_off(tmp_path):
    from gcs_tools.mission_wpl import write_wpl
    lat, lon, _ = ned_to_geodetic(20.0, 0.0, 0.0, HOME)
    swapped = [make_item(0, M.MAV_CMD_NAV_TAKEOFF, 0.0, 0.0, 5.0),
               make_item(1, M.MAV_CMD_NAV_WAYPOINT, lon, lat, 5.0)]             # lon, lat: 3600 km away
    write_wpl(tmp_path / "swapped.waypoints", Mission(swapped, HOME))
    r = quadsitl("fly", "swapped.waypoints", "--wipe", "--workdir", "run", "--no-report", *port_args(),
                 cwd=tmp_path, timeout=300)
    assert r.returncode == 1, r.stdout + r.stderr
    assert "vehicle: Mission rejected: first waypoint too far away" in r.stdout
    assert "mission start refused" in r.stderr and "900 max" in r.stderr


@pytest.mark.slow
def test_fly_with_a_forced_link_loss_exits_nonzero_saying_failsafe(tmp_path):
    from gcs_tools.mission_plan import write_plan
    write_plan(tmp_path / "out.plan", Mission(short_mission(60.0, 0.0).items, HOME))
    r = quadsitl("fly", "out.plan", "--wipe", "--workdir", "run", "--fail", "link-loss@2", "--no-report",
                 *port_args(), cwd=tmp_path, timeout=600)
    assert r.returncode == 1, r.stdout + r.stderr
    assert "failsafe" in r.stderr and "GCS link lost" in r.stderr
    assert "ground heartbeats stopped" in r.stdout


@pytest.mark.slow
def test_three_vehicles_from_one_launcher_each_fly_their_own_upload_with_ismc(tmp_path):
    gcs_base = free_port_run(3)
    inst = instance(3)
    env = dict(os.environ, OPENBLAS_NUM_THREADS="1", PYTHONPATH=str(ROOT))
    launcher = subprocess.Popen([sys.executable, "-m", "gcs_tools", "sitl", "--count", "3", "--speed", "max",
                                 "--wipe", "--workdir", str(tmp_path), "--instance", str(inst),
                                 "--sim-port-base", str(free_port_run(3)), "--gcs-port-base", str(gcs_base),
                                 "--api-port-base", str(free_port_run(3)), "--no-pin", "--controller", "ismc"],
                                stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env)
    links = []
    try:
        line = ""
        deadline = time.monotonic() + 120
        while "ready" not in line and time.monotonic() < deadline:
            line = launcher.stdout.readline()
            assert line or launcher.poll() is None, launcher.stderr.read()
        assert "3 vehicles ready" in line
        # each vehicle gets a different mission through the CLI, then is flown
        goals = [(40.0, 0.0), (0.0, 40.0), (-40.0, -20.0)]
        for k, (n, e) in enumerate(goals):
            from gcs_tools.mission_wpl import write_wpl
            path = tmp_path / f"v{k}.waypoints"
            write_wpl(path, Mission(short_mission(n, e).items[:2], HOME))
            r = quadsitl("mission", "upload", str(path), "--master", f"udpin:127.0.0.1:{gcs_base + k}",
                         cwd=tmp_path, timeout=120)
            assert r.returncode == 0, r.stderr
        r = quadsitl("param", "get", "CTRL_TYPE", "MAV_SYS_ID", "--master", f"udpin:127.0.0.1:{gcs_base + 2}",
                     cwd=tmp_path, timeout=60)
        assert r.returncode == 0 and r.stdout.split()[:4] == ["CTRL_TYPE", "1", "MAV_SYS_ID", str(inst + 3)], r.stdout
        for k in range(3):
            link = Link.open(f"udpin:127.0.0.1:{gcs_base + k}", target_system=inst + k + 1)
            link.wait_heartbeat()
            links.append(link)
            assert mission_client.download(link).items[1].x == short_mission(*goals[k]).items[1].x
            link.command_ok(M.MAV_CMD_COMPONENT_ARM_DISARM, 1)
            link.command_ok(M.MAV_CMD_MISSION_START, 0, 0)
        # read every link in turn: reading is what keeps each vehicle's GCS heartbeats going
        at_goal, deadline = {}, time.monotonic() + 180
        while len(at_goal) < 3 and time.monotonic() < deadline:
            for k, link in enumerate(links):
                msg = link.recv(["MISSION_ITEM_REACHED", "GLOBAL_POSITION_INT"], timeout_s=0.05)
                if msg is not None and msg.get_type() == "MISSION_ITEM_REACHED" and msg.seq == 1:
                    at_goal.setdefault(k, None)
                elif msg is not None and k in at_goal and at_goal[k] is None:
                    at_goal[k] = geodetic_to_ned(msg.lat * 1e-7, msg.lon * 1e-7, msg.alt / 1000, HOME)
        assert sorted(at_goal) == [0, 1, 2], f"only {sorted(at_goal)} reached their waypoints"
        for k, ned in at_goal.items():
            while ned is None:
                gp = links[k].wait(lambda m: True, "GLOBAL_POSITION_INT", 10, "position")
                ned = geodetic_to_ned(gp.lat * 1e-7, gp.lon * 1e-7, gp.alt / 1000, HOME)
            assert abs(ned[0] - goals[k][0]) < 2.0 and abs(ned[1] - goals[k][1]) < 2.0, (k, ned)
    finally:
        for link in links:
            link.close()
        launcher.send_signal(signal.SIGINT)
        code = launcher.wait(timeout=60)
    assert code == 0
    time.sleep(0.5)
    ps = subprocess.run(["ps", "-eo", "args"], capture_output=True, text=True).stdout
    assert f"--instance {inst} " not in ps and f"--instance {inst + 2} " not in ps, "processes left behind"


@pytest.mark.slow
@pytest.mark.parametrize("kind, text", [("battery", "battery low"), ("geofence", "geofence breached")])
def test_fly_with_a_battery_or_geofence_failsafe_exits_nonzero_saying_which(tmp_path, kind, text):
    from gcs_tools.mission_plan import write_plan
    write_plan(tmp_path / "out.plan", Mission(short_mission(60.0, 0.0).items, HOME))
    r = quadsitl("fly", "out.plan", "--wipe", "--workdir", "run", "--fail", kind, "--no-report",
                 *port_args(), cwd=tmp_path, timeout=600)
    assert r.returncode == 1, r.stdout + r.stderr
    assert "failsafe" in r.stderr and text in r.stderr, r.stderr


def test_fly_reports_a_crash_when_the_vehicle_hits_the_ground(tmp_path):
    from gcs_tools.mission_plan import write_plan
    write_plan(tmp_path / "out.plan", Mission(short_mission(60.0, 0.0).items, HOME))
    # a 100 m/s^2 downward push from t = 12 s, beyond the motors' reserve (4 x 9.7 N at 5 V lifts
    # 0.54 kg at 62 m/s^2 above gravity; the integral action holds 25 m/s^2): driven into the ground
    r = quadsitl("fly", "out.plan", "--wipe", "--workdir", "run", "--no-report", "--plant-arg=--disturbance",
                 "--plant-arg=12:0,0,100", *port_args(), cwd=tmp_path, timeout=600)
    assert r.returncode == 1, r.stdout + r.stderr
    assert "crash: hit the ground at" in r.stderr


def _children_of(pid: int) -> list[int]:
    out = []
    for d in Path("/proc").iterdir():
        if d.name.isdigit():
            try:
                stat = (d / "stat").read_text()
            except OSError:
                continue
            fields = stat.rsplit(")", 1)[1].split()         # after "(comm)": state, ppid, ...
            if int(fields[1]) == pid:
                out.append(int(d.name))
    return out


def _alive(pid: int) -> bool:
    try:
        return Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0] != "Z"
    except OSError:
        return False


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="parent-death signal is Linux's")
def test_a_killed_launcher_leaves_no_vehicle_behind(tmp_path):
    """kill -9 of `quadsitl sitl` (a CI job cancelled) must not leave plants and firmwares holding ports."""
    workdir = tmp_path / "vehicles"
    env = dict(os.environ, OPENBLAS_NUM_THREADS="1", PYTHONPATH=str(ROOT))
    launcher = subprocess.Popen([sys.executable, "-m", "gcs_tools", "sitl", "--count", "2", "--speed", "max",
                                 "--wipe", "--workdir", str(workdir), *port_args(2), "--no-pin"],
                                stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env)
    children: list[int] = []
    try:
        line, deadline = "", time.monotonic() + 120
        while "ready" not in line and time.monotonic() < deadline:
            line = launcher.stdout.readline()
            assert line or launcher.poll() is None, launcher.stderr.read()
        children = _children_of(launcher.pid)
        assert len(children) == 4, children                  # two plants and two firmwares
        launcher.send_signal(signal.SIGKILL)
        launcher.wait()
        deadline = time.monotonic() + 20
        while any(_alive(pid) for pid in children) and time.monotonic() < deadline:
            time.sleep(0.2)
        assert [pid for pid in children if _alive(pid)] == []
    finally:
        if launcher.poll() is None:
            launcher.kill()
        for pid in children:
            if _alive(pid):
                os.kill(pid, signal.SIGKILL)
