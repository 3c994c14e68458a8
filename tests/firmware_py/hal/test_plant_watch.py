"""The UDP sim links prove the session token in their heartbeats and notice a plant that stops."""
import socket
import threading
import time

import pytest

from firmware_py.hal.sitl import UdpRealtimeSimLink, UdpSimLink
from quadsitl_common import sim_codec as sc
from quadsitl_common import sim_token

TOKEN = "feedfacefeedfacefeedfacefeedface"


def sensor(time_us: int) -> bytes:
    return sc.SimCodec(1, 1).pack(sc.HIL_SENSOR, time_us, 0.0, 0.0, -9.81, 0.0, 0.0, 0.0, 0.2, 0.0, 0.4,
                                  1013.25, 0.0, 0.0, 20.0, 0b111 | 1 << 9)


@pytest.fixture
def plant():
    s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    s.bind(("127.0.0.1", 0))
    s.settimeout(2.0)
    yield s
    s.close()


def first_frame(link, plant_sock):
    """Let ``link`` announce itself and answer with one sample: the firmware's address."""
    got = []
    t = threading.Thread(target=lambda: got.append(link.wait_frame()), daemon=True)
    t.start()
    fw_addr = heartbeats_at(plant_sock, 0.7)[0][2]
    plant_sock.sendto(sensor(2500), fw_addr)
    t.join(2.0)
    assert got and got[0] is not None and link.connected
    return fw_addr


def heartbeats_at(plant_sock, seconds):
    """The HEARTBEATs the fake plant receives within ``seconds``, with their source address."""
    out, deadline = [], time.monotonic() + seconds
    plant_sock.settimeout(0.05)
    while time.monotonic() < deadline:
        try:
            data, addr = plant_sock.recvfrom(65535)
        except socket.timeout:
            continue
        out += [(m, sysid, addr) for m, sysid in sc.SimCodec.parse(data)[0] if m.get_type() == "HEARTBEAT"]
    return out


def test_the_heartbeat_proves_the_token_for_its_own_port_and_second(plant):
    link = UdpSimLink(plant.getsockname(), system_id=3, token=TOKEN)
    try:
        (msg, sysid), = sc.SimCodec.parse(link.heartbeat())[0]
        port = link.sock.getsockname()[1]
        assert sysid == 3
        assert sim_token.verified_slot(TOKEN, 3, port, msg.custom_mode, time.time()) is not None
        assert sim_token.verified_slot(TOKEN, 3, port + 1, msg.custom_mode, time.time()) is None
    finally:
        link.close()


def test_without_a_token_the_heartbeat_is_plain():
    link = UdpSimLink(("127.0.0.1", 9))
    try:
        (msg, _), = sc.SimCodec.parse(link.heartbeat())[0]
        assert msg.custom_mode == 0
    finally:
        link.close()


def test_lockstep_says_the_plant_is_lost_resumes_heartbeats_and_says_when_it_is_back(plant):
    said = []
    link = UdpSimLink(plant.getsockname(), token=TOKEN, say=said.append, silence_s=0.3)
    frames = []
    worker = threading.Thread(target=lambda: frames.append(link.wait_frame()), daemon=True)
    try:
        fw_addr = first_frame(link, plant)                # announcing itself until samples come
        worker.start()                                     # the next wait: the plant stays quiet
        resumed = heartbeats_at(plant, 1.2)
        assert said == ["sim link: no sensor data from the plant for 0.3 s (at t=0.003 s); heartbeats to it resume"]
        assert resumed and not link.connected               # so a restarted plant can find us
        plant.sendto(sensor(5000), fw_addr)
        worker.join(2.0)
        assert frames and frames[0].imu.time_us == 5000
        back, = link.stats.take_events()                    # a STATUSTEXT at the next tick
        assert back.startswith("sim link: sensor data from the plant again after ")
    finally:
        link.stop_requested = True
        worker.join(2.0)
        link.close()


def test_a_restarted_plant_whose_time_starts_over_is_named(plant):
    said = []
    link = UdpSimLink(plant.getsockname(), say=said.append, silence_s=0.2)
    worker = threading.Thread(target=link.wait_frame, daemon=True)
    try:
        fw_addr = first_frame(link, plant)
        plant.sendto(sensor(9_000_000), fw_addr)
        assert link.wait_frame() is not None
        worker.start()
        time.sleep(0.5)                                     # lost...
        plant.sendto(sensor(0), fw_addr)                    # ...and a new plant from t=0
        time.sleep(0.3)
        assert any("restarted plant?" in line and "restart the firmware too" in line for line in said)
    finally:
        link.stop_requested = True
        worker.join(2.0)
        link.close()


def test_real_time_reports_the_lost_plant_as_statustext_news_and_keeps_ticking(plant):
    said = []
    link = UdpRealtimeSimLink(plant.getsockname(), loop_rate_hz=100.0, say=said.append, silence_s=0.2)
    try:
        fw_addr = first_frame(link, plant)
        deadline = time.monotonic() + 5.0
        while not link.stats.events and time.monotonic() < deadline:
            assert link.wait_frame() is not None            # ticks go on without the plant
        lost, = link.stats.take_events()
        assert lost.startswith("sim link: no sensor data from the plant for 0.2 s")
        assert said == []                                   # the tick says it (STATUSTEXT + log)
        end = time.monotonic() + 0.7
        while time.monotonic() < end:
            link.wait_frame()
        assert heartbeats_at(plant, 0.2)                    # announcing itself again
        plant.sendto(sensor(5000), fw_addr)
        for _ in range(20):
            link.wait_frame()
        assert any(e.startswith("sim link: sensor data from the plant again") for e in link.stats.take_events())
    finally:
        link.close()
