"""The sim links: one protocol (hal.SimLink), lockstep and real time as two implementations."""
import pytest

from firmware_py.hal import SimLink, StorageError
from firmware_py.hal.inprocess import InProcessSimLink
from firmware_py.hal.sim_link import LOCKSTEP_FLAG
from firmware_py.hal.sitl import UdpRealtimeSimLink, UdpSimLink
from firmware_py.hal.storage import PowerCut
from firmware_py.storage.eeprom import AreaTooSmall
from quadsitl_common import sim_codec as sc

PLANT = ("127.0.0.1", 9)        # never sent to in these tests


def sensor(time_us: int) -> bytes:
    plant = sc.SimCodec(1, 1)
    return plant.pack(sc.HIL_SENSOR, time_us, 0.0, 0.0, -9.81, 0.0, 0.0, 0.0, 0.2, 0.0, 0.4,
                      1013.25, 0.0, 0.0, 20.0, 0b111 | 1 << 9)


def reply_of(data: bytes):
    (msg, _), = sc.SimCodec.parse(data)[0]
    return msg


@pytest.fixture(params=["inprocess", "udp", "udp_realtime"])
def link(request):
    made = {"inprocess": lambda: InProcessSimLink(),
            "udp": lambda: UdpSimLink(PLANT),
            "udp_realtime": lambda: UdpRealtimeSimLink(PLANT, loop_rate_hz=400.0)}[request.param]()
    yield made
    made.close()


def test_every_sim_link_declares_what_the_vehicle_reads(link):
    for name in SimLink.__annotations__.keys() | {"truth", "stats", "pacer"}:
        assert hasattr(link, name), name
    assert link.truth is None and link.stats.counts == {}
    report = link.timing_report()
    assert (report is None) == (link.pacer is None)
    assert link.on_datagram(sensor(5000)) is not None


def test_lockstep_replies_carry_the_sample_time_and_the_lockstep_flag():
    link = InProcessSimLink()
    link.on_datagram(sensor(12_500))
    assert link.clock.now_us() == 12_500            # the plant's time is the firmware's
    msg = reply_of(link.reply((1500.0,) * 4, armed=True))
    assert msg.time_usec == 12_500 and msg.flags == LOCKSTEP_FLAG
    assert msg.controls[:4] == pytest.approx([0.5] * 4)


def test_a_lockstep_reply_before_any_sample_is_at_time_zero():
    assert reply_of(InProcessSimLink().reply((1000.0,) * 4, armed=False)).time_usec == 0


def test_real_time_replies_on_its_own_clock_without_the_lockstep_flag():
    link = UdpRealtimeSimLink(PLANT, loop_rate_hz=400.0)
    try:
        link.on_datagram(sensor(10**12))                # far ahead of the wall clock
        msg = reply_of(link.reply((1000.0,) * 4, armed=False))
        assert msg.flags == 0 and msg.time_usec < 10**12
    finally:
        link.close()


def test_storage_failures_share_one_base_the_loop_can_catch():
    assert issubclass(PowerCut, StorageError) and issubclass(PowerCut, RuntimeError)
    assert issubclass(AreaTooSmall, StorageError)
