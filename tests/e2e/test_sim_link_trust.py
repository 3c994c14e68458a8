"""The sim link over real processes: nobody can hijack the lockstep, a relaunched firmware
reclaims it only with the session token, and the firmware notices a plant that stops."""
import os
import random
import signal
import socket
import subprocess
import threading
import time

import numpy as np
import pytest

from quadsitl_common import sim_codec as sc
from quadsitl_common.lifetime import PARENT_ENV
from quadsitl_common.px4_sitl import READY_TEXT
from quadsitl_common.sim_token import TOKEN_ENV
from sitl_plant import truth_log
from tests.e2e.sitl_run import Sitl
from tests.ground_station import GroundStation

SCHEDULE = "2.5:arm;3:takeoff 2"
LOST = "sim link: no sensor data from the plant for 2 s"


def wait_for(predicate, timeout_s, what):
    deadline = time.monotonic() + timeout_s
    while not predicate():
        if time.monotonic() > deadline:
            raise TimeoutError(what)
        time.sleep(0.05)


class Hijacker:
    """A third process's socket on the plant's sim port: HEARTBEATs (forged tags, and as the
    firmware's system id) and zero-throttle HIL_ACTUATOR_CONTROLS for every likely time_usec."""

    def __init__(self, sim_port: int, sysid: int):
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.sock.bind(("127.0.0.1", 0))
        self.plant = ("127.0.0.1", sim_port)
        self.codec = sc.SimCodec(sysid, 1)
        self.sent = 0
        self.stop = threading.Event()
        self.thread = threading.Thread(target=self._run, daemon=True)

    def _run(self):
        rng = random.Random(5)
        k = 0
        while not self.stop.is_set():
            out = self.codec.pack(sc.HEARTBEAT, 2, 12, 0, rng.getrandbits(32) if k % 2 else 0, 0, 3)
            for j in range(20):                   # sweep the sample times a 400 Hz lockstep has
                out += self.codec.pack(sc.HIL_ACTUATOR_CONTROLS, (k * 20 + j) * 2500, [0.0] * 16, 128, 1)
            self.sock.sendto(out, self.plant)
            self.sent += 1
            k += 1
            time.sleep(0.002)

    def __enter__(self):
        self.thread.start()
        return self

    def __exit__(self, *exc):
        self.stop.set()
        self.thread.join(5)
        self.sock.close()


def hover(tmp_path, name, attack: bool):
    d = tmp_path / name
    d.mkdir()
    run = Sitl(d, speed="max", seed=4, plant_args=["--duration", "8"],
               firmware_args=["--commands", SCHEDULE])
    try:
        wait_for(lambda: "lockstep running" in run.log_text(), 60, "the lockstep to start")
        if attack:
            with Hijacker(run.sim_port, run.instance + 1) as h:
                run.procs.plant.wait(timeout=300)
            assert h.sent > 50
        else:
            run.procs.plant.wait(timeout=300)
    finally:
        run.stop()
    return truth_log.load(run.truth_path), run.log_text()


def test_a_hijacker_on_the_sim_port_changes_nothing_and_is_counted(tmp_path):
    clean, _ = hover(tmp_path, "clean", attack=False)
    attacked, log = hover(tmp_path, "attacked", attack=True)
    assert "scheduled takeoff: accepted" in log
    assert attacked["d_m"].min() < -1.5                       # it flew, and the hover held...
    for col in clean:                                         # ...exactly as without the attack
        assert np.array_equal(clean[col], attacked[col]), col
    assert log.count("ignored a stranger on the sim link") == 1          # said once...
    assert "firmware moved" not in log and "reclaimed" not in log
    summary = next(line for line in log.splitlines() if "sitl_plant: done:" in line)
    assert "strangers ignored: actuator controls" in summary and ", heartbeat " in summary   # ...counted
    assert "claims refused: no proof of the session token" in summary


def relaunch_firmware(run: Sitl, token: str) -> subprocess.Popen:
    """The killed firmware's command line again (a new sim port: the kernel picks it)."""
    env = dict(os.environ, OPENBLAS_NUM_THREADS="1", PYTHONUNBUFFERED="1",
               **{PARENT_ENV: str(os.getpid()), TOKEN_ENV: token})
    return subprocess.Popen(list(run.procs.firmware.args), env=env, stdout=run.plant_log,
                            stderr=run.plant_log, text=True)


def end(proc: subprocess.Popen) -> int:
    if proc.poll() is None:
        proc.send_signal(signal.SIGTERM)
    try:
        return proc.wait(timeout=20)
    except subprocess.TimeoutExpired:
        proc.kill()
        return proc.wait()


@pytest.mark.slow
def test_a_relaunched_firmware_reclaims_the_link_only_with_the_session_token(tmp_path):
    run = Sitl(tmp_path, speed="max", seed=2, plant_args=["--duration", "600"])
    impostor = relaunched = None
    gcs = None
    try:
        wait_for(lambda: READY_TEXT in run.log_text(), 90, "the first firmware to be ready")
        run.procs.firmware.send_signal(signal.SIGKILL)        # a crash
        run.procs.firmware.wait(timeout=10)
        impostor = relaunch_firmware(run, token="not-the-session-token")
        wait_for(lambda: "no proof of the session token" in run.log_text(), 30, "the wrong token refused")
        time.sleep(2.0)
        assert run.log_text().count(READY_TEXT) == 1          # no samples for the impostor
        assert "reclaimed" not in run.log_text()
        end(impostor)
        relaunched = relaunch_firmware(run, token=run.procs.sim_token)
        wait_for(lambda: "reclaimed the link" in run.log_text(), 30, "the reclaim")
        wait_for(lambda: run.log_text().count(READY_TEXT) == 2, 90, "the relaunched firmware to be ready")
        gcs = GroundStation(run.gcs_port, target_system=run.instance + 1)
        gcs.wait_heartbeat(30)
        gcs.arm()                                             # the flight goes on
        gcs.takeoff(2.0)
        gcs.wait_relative_alt(2.0, tol_m=0.3, timeout_s=90)
    finally:
        if gcs is not None:
            gcs.close()
        for p in (impostor, relaunched):
            if p is not None:
                end(p)
        run.stop()
    log = run.log_text()
    assert "session token verified" in log
    assert log.count("firmware reclaimed the link") == 1


@pytest.mark.slow
def test_the_firmware_says_when_the_plant_stops_answering_and_when_it_is_back(tmp_path):
    run = Sitl(tmp_path, speed="max", seed=3, plant_args=["--duration", "600"])
    plant2 = None
    try:
        wait_for(lambda: READY_TEXT in run.log_text(), 90, "the firmware to be ready")
        run.procs.plant.send_signal(signal.SIGSTOP)           # a frozen plant...
        wait_for(lambda: LOST in run.log_text(), 20, "the lost plant said")
        run.procs.plant.send_signal(signal.SIGCONT)           # ...that comes back
        wait_for(lambda: "sensor data from the plant again after" in run.log_text(), 20, "the plant back")
        run.procs.plant.send_signal(signal.SIGKILL)           # a dead one
        run.procs.plant.wait(timeout=10)
        wait_for(lambda: run.log_text().count(LOST) == 2, 20, "the dead plant said")
        # a restarted plant finds the firmware by its resumed heartbeats (and the token)
        env = dict(os.environ, OPENBLAS_NUM_THREADS="1", PYTHONUNBUFFERED="1",
                   **{PARENT_ENV: str(os.getpid()), TOKEN_ENV: run.procs.sim_token})
        plant2 = subprocess.Popen(list(run.procs.plant.args), env=env, stdout=run.plant_log,
                                  stderr=run.plant_log, text=True)
        wait_for(lambda: run.log_text().count("lockstep running") == 2, 60, "the new plant to find the firmware")
        wait_for(lambda: "restarted plant?" in run.log_text(), 20, "the restarted plant named")
    finally:
        if plant2 is not None:
            end(plant2)
        if run.procs.plant.poll() is None:
            run.procs.plant.send_signal(signal.SIGCONT)
        run.stop()
    assert run.procs.firmware.returncode == 0
