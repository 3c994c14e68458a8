"""MAVLink 2 over UDP datagrams: framing and CRC by pymavlink, one datagram at a time."""
from __future__ import annotations

from pymavlink.dialects.v20 import common as mavlink

MAV_MODE_FLAG_SAFETY_ARMED = mavlink.MAV_MODE_FLAG_SAFETY_ARMED
HIL_ACTUATOR_CONTROLS_FLAGS_LOCKSTEP = 1


def new_codec(system_id: int, component_id: int) -> mavlink.MAVLink:
    mav = mavlink.MAVLink(None, srcSystem=system_id, srcComponent=component_id)
    mav.robust_parsing = True
    return mav


def parse_datagram(mav: mavlink.MAVLink, data: bytes) -> tuple[list, int]:
    """Parse one datagram into messages. Returns (messages, number of bad chunks).

    A frame cut off at the end of a datagram is bad: UDP never continues a frame in
    the next datagram, so the parser's buffer is cleared rather than carried over.
    """
    good, bad = [], 0
    try:
        msgs = mav.parse_buffer(data) or []
    except Exception:   # pymavlink raises on some corrupt headers even when robust
        msgs, bad = [], 1
    for m in msgs:
        if m.get_type() == "BAD_DATA":
            bad += 1
        else:
            good.append(m)
    if mav.buf_len() > 0:
        bad += 1
    mav.buf = bytearray()
    mav.buf_index = 0
    mav.expected_length = mavlink.HEADER_LEN_V1 + 2   # the parser's initial value
    return good, bad
