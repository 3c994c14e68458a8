"""Home like PX4 SITL, over the real processes: `quadsitl sitl` started with PX4_HOME_LAT /
PX4_HOME_LON / PX4_HOME_ALT in its environment flies from there (GLOBAL_POSITION_INT and
HOME_POSITION, asked for with REQUEST_MESSAGE), and `--home` wins over the environment."""
import os
import signal
import subprocess
import sys
import time

import pytest

from tests.conftest import free_udp_port
from tests.e2e.sitl_run import next_instance
from tests.ground_station import M, GroundStation

ZURICH = (47.397742, 8.545594, 488.0)          # PX4 SITL's own default home


def _launch(tmp_path, env_home, argv=()):
    instance = next_instance()
    gcs = free_udp_port()
    env = {k: v for k, v in os.environ.items() if not k.startswith("PX4_HOME_")}
    env.update({name: str(v) for name, v in zip(("PX4_HOME_LAT", "PX4_HOME_LON", "PX4_HOME_ALT"), env_home)})
    cmd = [sys.executable, "-m", "gcs_tools", "sitl", "--speed", "max", "--wipe", "--no-pin",
           "--instance", str(instance), "--workdir", str(tmp_path), "--gcs-port-base", str(gcs),
           "--api-port-base", str(free_udp_port()), "--sim-port-base", str(free_udp_port()), *argv]
    proc = subprocess.Popen(cmd, env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    return proc, instance, gcs


def _stop(proc):
    if proc.poll() is None:
        proc.send_signal(signal.SIGINT)
    try:
        proc.wait(timeout=20)
    except subprocess.TimeoutExpired:
        proc.kill()
        proc.wait()


def _where(gcs_port, sysid):
    gs = GroundStation(gcs_port, target_system=sysid)
    try:
        gs.wait_heartbeat(timeout_s=90)
        deadline = time.monotonic() + 60
        while True:          # the estimate settles on the GPS: take a fix once it reports one
            pos = gs.recv("GLOBAL_POSITION_INT", timeout_s=10)
            if pos is not None and pos.lat != 0:
                break
            assert time.monotonic() < deadline, "no GLOBAL_POSITION_INT"
        ack = gs.command(M.MAV_CMD_REQUEST_MESSAGE, M.MAVLINK_MSG_ID_HOME_POSITION)
        home = None
        while home is None and time.monotonic() < deadline + 30:
            if ack.result != M.MAV_RESULT_ACCEPTED:          # no home yet: ask again shortly
                time.sleep(0.5)
                ack = gs.command(M.MAV_CMD_REQUEST_MESSAGE, M.MAVLINK_MSG_ID_HOME_POSITION)
                continue
            home = gs.recv("HOME_POSITION", timeout_s=5)
        return pos, home
    finally:
        gs.close()


def _check(pos, home, expected):
    lat, lon, alt = expected
    assert pos.lat / 1e7 == pytest.approx(lat, abs=2e-5) and pos.lon / 1e7 == pytest.approx(lon, abs=2e-5)
    assert pos.alt / 1e3 == pytest.approx(alt, abs=3.0)
    assert home is not None
    assert home.latitude / 1e7 == pytest.approx(lat, abs=2e-5) and home.longitude / 1e7 == pytest.approx(lon, abs=2e-5)
    assert home.altitude / 1e3 == pytest.approx(alt, abs=3.0)


def test_px4_home_environment_puts_the_vehicle_there(tmp_path):
    proc, instance, gcs = _launch(tmp_path, ZURICH)
    try:
        pos, home = _where(gcs, instance + 1)
    finally:
        _stop(proc)
    _check(pos, home, ZURICH)


def test_the_home_option_wins_over_the_environment(tmp_path):
    where = (-22.951916, -43.210487, 700.0)
    proc, instance, gcs = _launch(tmp_path, ZURICH, ["--home=%r,%r,%r" % where])
    try:
        pos, home = _where(gcs, instance + 1)
    finally:
        _stop(proc)
    _check(pos, home, where)
