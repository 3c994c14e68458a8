"""The sim link's struct codec writes and reads exactly what pymavlink writes and reads."""
import random

import pytest

from quadsitl_common import sim_codec as sc
from quadsitl_common.mavlink_udp import new_codec, parse_datagram


def _pymavlink_frames(mav, rng):
    """(pymavlink message, our layout, definition-order values) for every sim-link message."""
    f = lambda: rng.uniform(-1e3, 1e3)        # noqa: E731
    t = rng.randrange(1, 1 << 50)
    cases = [
        (sc.HIL_SENSOR, (t, *[f() for _ in range(13)], rng.randrange(1 << 31), 0)),
        (sc.HIL_GPS, (t, 3, rng.randrange(-900_000_000, 900_000_000), rng.randrange(-1 << 31, 1 << 31),
                      rng.randrange(-1 << 20, 1 << 20), rng.randrange(65535), rng.randrange(65535),
                      rng.randrange(65535), rng.randrange(-32768, 32767), rng.randrange(-32768, 32767),
                      0, rng.randrange(65535), 12, 0, 0)),
        (sc.HIL_STATE_QUATERNION, (t, [f(), f(), 0.0, f()], f(), f(), f(), rng.randrange(-1 << 31, 1 << 31),
                                   5, -7, 100, -100, 0, 0, 0, 10, -20, 0)),
        (sc.HIL_ACTUATOR_CONTROLS, (t, [rng.random() for _ in range(4)] + [0.0] * 12, 128, 1)),
        (sc.HIL_ACTUATOR_CONTROLS, (t, [0.0] * 16, 0, 0)),                # all zeros: 1-byte payload
        (sc.BATTERY_STATUS, (1, 0, 1, 32767, [3700, 3701, 3702] + [65535] * 7, 120, 55, -1, 87,
                             0, 0, [0, 0, 0, 0], 0, 0)),
        (sc.HEARTBEAT, (2, 12, 0, 0, 0, 3)),
    ]
    for lay, values in cases:
        fn = getattr(mav, f"{lay.name.lower()}_encode")
        yield fn(*values), lay, values


@pytest.mark.parametrize("seed", range(20))
def test_packed_bytes_equal_pymavlink_and_parse_back(seed):
    rng = random.Random(seed)
    mav, ours = new_codec(7, 1), sc.SimCodec(7, 1)
    mav.seq = ours.seq = rng.randrange(256)
    rx = new_codec(1, 1)
    for pm, lay, values in _pymavlink_frames(mav, rng):
        mav.seq = ours.seq                 # pymavlink's pack() leaves counting to send()
        theirs = pm.pack(mav)
        mine = ours.pack(lay, *values)
        assert mine == theirs, lay.name
        (got, sysid), = sc.SimCodec.parse(mine)[0]
        assert sysid == 7 and got.get_type() == lay.name
        (ref,), nbad = parse_datagram(rx, mine)
        assert nbad == 0
        for name in lay.fieldnames:
            assert getattr(got, name) == getattr(ref, name), (lay.name, name)


def test_a_datagram_of_several_frames_and_mavlink1():
    ours, v1 = sc.SimCodec(1, 1), new_codec(1, 1)
    v1_hb = v1.heartbeat_encode(2, 12, 0, 0, 0).pack(v1, force_mavlink1=True)
    data = ours.pack(sc.HEARTBEAT, 2, 12, 0, 0, 0, 3) + v1_hb + ours.pack(sc.HIL_SENSOR, 5, *[0.5] * 13, 7)
    msgs, bad = sc.SimCodec.parse(data)
    assert bad == 0
    assert [m.get_type() for m, _ in msgs] == ["HEARTBEAT", "HEARTBEAT", "HIL_SENSOR"]
    assert msgs[2][0].time_usec == 5 and msgs[2][0].id == 0      # extension field defaults to 0


def test_damaged_frames_are_counted_never_raised():
    ours = sc.SimCodec(1, 1)
    good = ours.pack(sc.HIL_SENSOR, 5, *[0.5] * 13, 7)
    flipped = bytearray(good)
    flipped[20] ^= 0x10
    assert sc.SimCodec.parse(bytes(flipped)) == ([], 1)
    assert sc.SimCodec.parse(good[:-3])[1] == 1                      # cut off
    msgs, bad = sc.SimCodec.parse(b"\x00\x01garbage" + good)
    assert len(msgs) == 1 and bad == 1
    rng = random.Random(3)
    for _ in range(3000):                                            # fuzz: never an exception
        n = rng.randrange(0, 120)
        blob = bytes(rng.randrange(256) for _ in range(n))
        if rng.random() < 0.5:
            blob = bytes([0xFD]) + blob
        sc.SimCodec.parse(blob)


def test_crc_matches_pymavlink():
    from pymavlink.generator.mavcrc import x25crc_slow
    rng = random.Random(0)
    for n in (0, 1, 2, 63, 255):
        data = bytes(rng.randrange(256) for _ in range(n))
        assert sc.x25crc(data) == x25crc_slow(data).crc
