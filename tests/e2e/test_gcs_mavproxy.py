"""Issue 4 "Must show", MAVProxy: a real headless MAVProxy on the GCS port loads a QGC WPL 110
mission, shows and sets a parameter, changes the mode and arms; the vehicle (read back with
pymavlink on the API port) has the mission of the file, the new parameter value, is armed
and flies it in AUTO.MISSION, then holds in AUTO.LOITER; and MAVProxy's .tlog reads back with pymavlink.

MAVProxy is driven the way docs/notes/issue4_clients.md records works: commands piped on stdin
one at a time once the previous one was answered (`--cmd` runs before the first heartbeat), and
`long DO_SET_MODE 1 4 4` / `1 4 3` (AUTO.MISSION / AUTO.LOITER) for the mode, since `mode X` is broken for PX4 vehicles in MAVProxy
1.8.75 + pymavlink 2.4.50 (pymavlink passes the px4_map tuple as param1)."""
import os
import queue
import re
import shutil
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest

pytest.importorskip("MAVProxy")
pytest.importorskip("serial")            # the one hard import of mavproxy.py besides pymavlink

from firmware_py.gcs import px4_modes    # noqa: E402
from tests.ground_station import M, GroundStation   # noqa: E402
from tests.e2e.sitl_run import Sitl      # noqa: E402

MAVPROXY = shutil.which("mavproxy.py", path=str(Path(sys.executable).parent) + os.pathsep
                        + os.environ.get("PATH", ""))
pytestmark = pytest.mark.skipif(MAVPROXY is None, reason="mavproxy.py not installed")

LOITER = px4_modes.custom_mode("AUTO", "LOITER")
AUTO_MISSION = px4_modes.custom_mode("AUTO", "MISSION")
MODULES = "log,wp,ftp,param,arm,mode,cmdlong,misc,rc"   # headless: no terrain (numpy) / adsb (PIL)

# seq current frame cmd p1 p2 p3 p4 lat lon alt autocontinue; near the default home (Brasilia);
# no ArduPilot home line: for PX4 seq 0 is the first item
MISSION = [
    (0, 1, 3, 22, 0, 0, 0, 0, -15.793900, -47.882800, 5.0, 1),      # NAV_TAKEOFF
    (1, 0, 3, 16, 0, 2, 0, 0, -15.793700, -47.882800, 5.0, 1),      # NAV_WAYPOINT
    (2, 0, 3, 16, 0, 2, 0, 0, -15.793700, -47.882600, 6.0, 1),      # NAV_WAYPOINT
    (3, 0, 2, 20, 0, 0, 0, 0, 0.0, 0.0, 0.0, 1),                    # NAV_RETURN_TO_LAUNCH
]


class MavProxy:
    """mavproxy.py with stdin and a reader thread collecting its output lines."""

    def __init__(self, tmp: Path, port: int):
        self.tlog = tmp / "mavproxy.tlog"
        cmd = [sys.executable, MAVPROXY, "--master", f"udpin:127.0.0.1:{port}",
               "--default-modules", MODULES, "--state-basedir", str(tmp),
               "--logfile", str(self.tlog)]
        # no --non-interactive: with it MAVProxy ignores stdin (the notes, section 6)
        self.proc = subprocess.Popen(cmd, stdin=subprocess.PIPE, stdout=subprocess.PIPE,
                                     stderr=subprocess.STDOUT, text=True, bufsize=1, cwd=tmp,
                                     env={**os.environ, "PYTHONUNBUFFERED": "1"})
        self.lines: list[str] = []
        self._q: queue.Queue[str] = queue.Queue()
        threading.Thread(target=self._read, daemon=True).start()

    def _read(self):
        for line in self.proc.stdout:
            self.lines.append(line.rstrip("\n"))
            self._q.put(self.lines[-1])

    def send(self, line: str):
        self.proc.stdin.write(line + "\n")
        self.proc.stdin.flush()

    def expect(self, text: str, timeout_s: float = 20.0) -> str:
        """The next output line containing text (lines before it are skipped, kept in .lines)."""
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline:
            try:
                line = self._q.get(timeout=0.2)
            except queue.Empty:
                if self.proc.poll() is not None:
                    break
                continue
            if text in line:
                return line
        raise TimeoutError(f"MAVProxy never printed {text!r}; output:\n" + "\n".join(self.lines[-60:]))

    def arm(self, within_s: float = 30.0) -> None:
        """`arm throttle` until ACCEPTED: the prearm checks (estimator settling, GPS fix) may need
        a few seconds, so retry like a user."""
        deadline = time.monotonic() + within_s
        while True:
            self.send("arm throttle")
            ack = self.expect("Got COMMAND_ACK: COMPONENT_ARM_DISARM", timeout_s=10)
            if ack.rstrip().endswith("ACCEPTED"):
                return
            assert time.monotonic() < deadline, "vehicle never armed:\n" + "\n".join(self.lines[-40:])
            time.sleep(1.0)

    def close(self) -> int:
        try:
            self.proc.stdin.close()              # EOF on stdin: MAVProxy exits
        except OSError:
            pass
        try:
            return self.proc.wait(timeout=10)
        except subprocess.TimeoutExpired:
            self.proc.kill()
            return self.proc.wait(timeout=5)


class Api(GroundStation):
    def read_param(self, name: str, timeout_s: float = 10.0):
        self.conn.mav.param_request_read_send(self.target, 1, name.encode(), -1)
        return self.wait(lambda m: m.param_id == name, "PARAM_VALUE", timeout_s, name)

    def download_mission(self, timeout_s: float = 10.0):
        self.conn.mav.mission_request_list_send(self.target, 1, M.MAV_MISSION_TYPE_MISSION)
        count = self.wait(lambda m: True, "MISSION_COUNT", timeout_s, "MISSION_COUNT").count
        items = []
        for seq in range(count):
            self.conn.mav.mission_request_int_send(self.target, 1, seq, M.MAV_MISSION_TYPE_MISSION)
            items.append(self.wait(lambda m, s=seq: m.seq == s, "MISSION_ITEM_INT", timeout_s,
                                   f"item {seq}"))
        self.conn.mav.mission_ack_send(self.target, 1, M.MAV_MISSION_ACCEPTED,
                                       M.MAV_MISSION_TYPE_MISSION)
        return items


def write_wpl(path: Path):
    rows = ["QGC WPL 110"]
    for r in MISSION:
        rows.append("\t".join(f"{v:.6f}" if isinstance(v, float) else str(v) for v in r))
    path.write_text("\n".join(rows) + "\n")


def test_mavproxy_loads_mission_sets_param_changes_mode_and_arms(tmp_path):
    wpl = tmp_path / "mission.txt"
    write_wpl(wpl)
    run = Sitl(tmp_path, firmware_args=["--wipe"], speed="1")
    api = Api(run.api_port, target_system=run.instance + 1)
    mp = MavProxy(tmp_path, run.gcs_port)
    try:
        api.wait_heartbeat(timeout_s=30)
        assert api.read_param("MPC_XY_VEL_MAX").param_value == pytest.approx(4.0)

        # MAVProxy downloads the parameters by MAVFTP (@PARAM/param.pck)
        mp.expect(f"parameters to {tmp_path}/mav_{api.target}_1.parm", timeout_s=30)   # the download for this vehicle (the first is for target 0)

        mp.send(f"wp load {wpl}")
        mp.expect("Loaded 4 waypoint", timeout_s=10)
        mp.expect("Got MISSION_ACK: TYPE_MISSION: ACCEPTED", timeout_s=15)

        mp.send("param show MPC_XY_VEL_MAX")
        shown = mp.expect("MPC_XY_VEL_MAX", timeout_s=10)
        assert float(shown.split()[-1]) == pytest.approx(4.0), shown

        mp.send("param set MPC_XY_VEL_MAX 3.5")
        mp.send("param show MPC_XY_VEL_MAX")         # the cache, updated from the echoed PARAM_VALUE
        deadline = time.monotonic() + 10
        while True:
            shown = mp.expect("MPC_XY_VEL_MAX", timeout_s=10)
            try:
                if float(shown.split()[-1]) == pytest.approx(3.5):
                    break
            except ValueError:
                pass
            assert time.monotonic() < deadline, shown
            mp.send("param show MPC_XY_VEL_MAX")

        mp.arm()

        armed = lambda m: m.get_srcSystem() == api.target and m.base_mode & M.MAV_MODE_FLAG_SAFETY_ARMED
        hb = api.wait(armed, "HEARTBEAT", 10, "armed")
        assert hb.custom_mode == LOITER                 # on the ground the vehicle reports AUTO.LOITER

        # mode changes: AUTO.MISSION (the vehicle takes off on the uploaded mission), then AUTO.LOITER
        mp.send("long DO_SET_MODE 1 4 4")               # `mode MISSION` is broken for PX4
        mp.expect("Got COMMAND_ACK: DO_SET_MODE: ACCEPTED", timeout_s=10)
        api.wait(lambda m: armed(m) and m.custom_mode == AUTO_MISSION, "HEARTBEAT", 10, "AUTO.MISSION")
        api.wait(lambda m: m.relative_alt > 500, "GLOBAL_POSITION_INT", 20, "climbing above 0.5 m")
        mp.send("long DO_SET_MODE 1 4 3")               # AUTO.LOITER: hold where it is
        mp.expect("Got COMMAND_ACK: DO_SET_MODE: ACCEPTED", timeout_s=10)
        api.wait(lambda m: armed(m) and m.custom_mode == LOITER, "HEARTBEAT", 10, "AUTO.LOITER")

        assert api.read_param("MPC_XY_VEL_MAX").param_value == pytest.approx(3.5)
        items = api.download_mission()
        assert len(items) == len(MISSION)
        for it, (seq, _cur, frame, cmd, p1, p2, p3, p4, lat, lon, alt, auto) in zip(items, MISSION):
            assert (it.seq, it.command, it.autocontinue) == (seq, cmd, auto)
            assert it.frame in ((frame, 6) if frame == 3 else (frame,)), (seq, it.frame)
            assert (it.param1, it.param2, it.param3, it.param4) == pytest.approx((p1, p2, p3, p4), nan_ok=True)
            # MAVProxy truncates lat/lon * 1e7 to int (mavwp float -> MISSION_ITEM_INT): 1e-7 deg
            assert it.x == pytest.approx(lat * 1e7, abs=1) and it.y == pytest.approx(lon * 1e7, abs=1), seq
            assert it.z == pytest.approx(alt, abs=1e-3)
        # MAVProxy saw it too: it prints ARMED, and its prompt follows HEARTBEAT custom_mode
        mp.send("status HEARTBEAT")                     # any output, to flush the current prompt
        mp.expect("HEARTBEAT", timeout_s=10)
        text = "\n".join(mp.lines)
        assert re.search(r"(?<!DIS)ARMED", text), text
        in_mission = [i for i, line in enumerate(mp.lines) if line.startswith("MISSION>")]
        assert in_mission, text
        assert any(line.startswith("LOITER>") for line in mp.lines[in_mission[-1]:]), text
    finally:
        mp.close()
        api.close()
        run.stop()

    # the telemetry log MAVProxy wrote reads back with pymavlink
    from pymavlink import mavutil
    assert mp.tlog.exists() and mp.tlog.stat().st_size > 0
    log = mavutil.mavlink_connection(str(mp.tlog))
    assert log.recv_match(type="HEARTBEAT") is not None
    pv = []
    while (m := log.recv_match(type="PARAM_VALUE")) is not None:
        pv.append(m)
    assert any(m.param_id == "MPC_XY_VEL_MAX" and m.param_value == pytest.approx(3.5) for m in pv)


@pytest.mark.slow
def test_mavproxy_non_interactive_scripted_cmd_uploads_sets_arms_and_flies(tmp_path):
    """`--non-interactive --cmd`: MAVProxy runs --cmd before its first heartbeat, so the script
    schedules each command with MAVProxy's own `repeat add SECONDS CMD` (every one here is
    idempotent: a re-upload of the same mission, the same value, arm when armed, the same mode).
    It talks udpout to the vehicle's own port (18570 + instance), as a GCS behind NAT would."""
    wpl = tmp_path / "mission.txt"
    write_wpl(wpl)
    run = Sitl(tmp_path, firmware_args=["--wipe"], speed="1")
    api = Api(run.api_port, target_system=run.instance + 1)
    tlog = tmp_path / "scripted.tlog"
    script = ";".join(f"repeat add 3 {c}" for c in (
        f"wp load {wpl}", "param set MPC_XY_VEL_MAX 3.5", "arm throttle", "long DO_SET_MODE 1 4 4"))
    proc = subprocess.Popen([sys.executable, MAVPROXY, "--master", f"udpout:127.0.0.1:{18570 + run.instance}",
                             "--non-interactive", "--default-modules", MODULES, "--state-basedir", str(tmp_path),
                             "--logfile", str(tlog), "--cmd", script],
                            stdin=subprocess.DEVNULL, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
                            cwd=tmp_path, env={**os.environ, "PYTHONUNBUFFERED": "1"})
    out: list[str] = []
    threading.Thread(target=lambda: out.extend(proc.stdout), daemon=True).start()
    try:
        api.wait_heartbeat(timeout_s=30)
        api.wait(lambda m: m.get_srcSystem() == api.target and m.base_mode & M.MAV_MODE_FLAG_SAFETY_ARMED
                 and m.custom_mode == AUTO_MISSION, "HEARTBEAT", 60, "armed in AUTO.MISSION")
        api.wait(lambda m: m.relative_alt > 2000, "GLOBAL_POSITION_INT", 30, "climbing on the mission")
        assert api.read_param("MPC_XY_VEL_MAX").param_value == pytest.approx(3.5)
        items = api.download_mission()
        assert [(it.seq, it.command) for it in items] == [(r[0], r[3]) for r in MISSION]
    finally:
        proc.send_signal(2)                      # Ctrl-C: MAVProxy closes its log
        try:
            proc.wait(timeout=15)
        except subprocess.TimeoutExpired:
            proc.kill()
        api.close()
        run.stop()
    text = "".join(out)
    assert "Got MISSION_ACK: TYPE_MISSION: ACCEPTED" in text, text[-3000:]
    assert "Got COMMAND_ACK: COMPONENT_ARM_DISARM: ACCEPTED" in text
    assert "Got COMMAND_ACK: DO_SET_MODE: ACCEPTED" in text
    from pymavlink import mavutil
    log = mavutil.mavlink_connection(str(tlog))
    kinds = set()
    while (m := log.recv_match()) is not None:
        kinds.add(m.get_type())
    assert {"HEARTBEAT", "PARAM_VALUE", "GLOBAL_POSITION_INT", "COMMAND_ACK"} <= kinds


def test_quadsitl_tools_reach_the_vehicle_over_tcp_through_a_mavproxy_router(tmp_path):
    """`--master tcp:HOST:PORT`, the way a vehicle behind MAVProxy (`--out tcpin:...`) is reached."""
    from tests.conftest import free_udp_port
    run = Sitl(tmp_path, firmware_args=["--wipe"], speed="1")
    tcp_port = free_udp_port()                   # a free number; TCP and UDP spaces are apart, good enough here
    router = subprocess.Popen([sys.executable, MAVPROXY, "--master", f"udpin:127.0.0.1:{run.gcs_port}",
                               "--out", f"tcpin:127.0.0.1:{tcp_port}", "--non-interactive",
                               "--default-modules", "log", "--state-basedir", str(tmp_path)],
                              stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                              cwd=tmp_path)
    env = {**os.environ, "OPENBLAS_NUM_THREADS": "1"}
    try:
        deadline = time.monotonic() + 30
        while True:                                # until the router listens and the vehicle answers
            r = subprocess.run([sys.executable, "-m", "gcs_tools", "param", "get", "MAV_SYS_ID",
                                "--master", f"tcp:127.0.0.1:{tcp_port}", "--timeout", "5"],
                               capture_output=True, text=True, timeout=60, env=env)
            if r.returncode == 0 or time.monotonic() > deadline:
                break
            time.sleep(1.0)
        assert r.returncode == 0, r.stderr
        assert r.stdout.split() == ["MAV_SYS_ID", str(run.instance + 1)]
    finally:
        router.terminate()
        try:
            router.wait(timeout=10)
        except subprocess.TimeoutExpired:
            router.kill()
        run.stop()


def test_mavproxy_ftp_lists_gets_checks_and_puts_the_gain_table(tmp_path):
    """MAVProxy's own MAVFTP client, non-interactive (`repeat add`): `ftp list /` shows /gains.bin
    with its size, `ftp get /gains.bin FILE` writes the bytes gcs_tools' client reads (on the API
    link), `ftp crc /gains.bin` is our CRC32 of them, and `ftp put FILE /gains.bin` of that table is
    installed (the vehicle says so in a STATUSTEXT)."""
    from gcs_tools import ftp_client
    run = Sitl(tmp_path, firmware_args=["--wipe"], speed="1")
    api = Api(run.api_port, target_system=run.instance + 1)
    local, up = tmp_path / "gains-from-mavproxy.bin", tmp_path / "gains-to-upload.bin"
    # MAVProxy starts while the vehicle boots; `put` fails ("Failed to open") until the file exists
    script = ";".join(f"repeat add {period} ftp {c}" for period, c in (
        (1, "list /"), (1.5, f"get /gains.bin {local}"), (2, "crc /gains.bin"), (2.5, f"put {up} /gains.bin")))
    proc = subprocess.Popen([sys.executable, MAVPROXY, "--master", f"udpin:127.0.0.1:{run.gcs_port}",
                             "--non-interactive", "--default-modules", MODULES, "--state-basedir", str(tmp_path),
                             "--cmd", script],
                            stdin=subprocess.DEVNULL, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
                            cwd=tmp_path, env={**os.environ, "PYTHONUNBUFFERED": "1"})
    out: list[str] = []
    threading.Thread(target=lambda: out.extend(proc.stdout), daemon=True).start()
    try:
        api.wait_heartbeat(timeout_s=30)
        ours = ftp_client.read_file(api, "/gains.bin", timeout_s=20)
        up.write_bytes(ours)
        wanted = [re.compile(rf"^\s+gains\.bin\t{len(ours)}$", re.M),
                  re.compile(re.escape(f"Wrote {len(ours)} bytes to {local}")),
                  re.compile(rf"crc: /gains\.bin 0x{ftp_client.local_crc32(ours):08x}"),
                  re.compile(re.escape(f"AP: FTP: /gains.bin written ({len(ours)} bytes)"))]
        deadline = time.monotonic() + 40
        while time.monotonic() < deadline and not all(w.search("".join(out)) for w in wanted):
            time.sleep(0.2)
    finally:
        proc.send_signal(2)
        try:
            proc.wait(timeout=15)
        except subprocess.TimeoutExpired:
            proc.kill()
        api.close()
        run.stop()
    text = "".join(out)
    for w in wanted:
        assert w.search(text), (w.pattern, text[-3000:])
    assert local.read_bytes() == ours
