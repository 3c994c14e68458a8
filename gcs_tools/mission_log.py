"""A mission read back from a .tlog, the item form downloads are given in, and the error of a
mission transfer (``quadsitl mission download`` from a log; gcs_tools.mission_client)."""
from __future__ import annotations

from gcs_tools.link import LinkError
from gcs_tools.mission_model import Mission, make_item
from pymavlink.dialects.v20 import common as mavlink
from quadsitl_common.mission_items import TO_INT_FRAME

M = mavlink


class MissionTransferError(LinkError):
    """A mission transfer the vehicle refused or stopped answering; the message says which.
    ``seq`` is the vehicle's item number when one item is to blame."""

    def __init__(self, message: str, seq: int | None = None):
        super().__init__(message)
        self.seq = seq


def plain_item(msg):
    """A downloaded MISSION_ITEM_INT (or float MISSION_ITEM) in the form read_mission gives."""
    kind = getattr(msg, "mission_type", M.MAV_MISSION_TYPE_MISSION)
    if kind != M.MAV_MISSION_TYPE_MISSION:        # fence, rally: as sent, frame and all
        return M.MAVLink_mission_item_int_message(
            0, 0, msg.seq, msg.frame, msg.command, 0, msg.autocontinue, msg.param1, msg.param2,
            msg.param3, msg.param4, msg.x, msg.y, msg.z, kind)
    if msg.get_type() == "MISSION_ITEM":
        return make_item(msg.seq, msg.command, msg.x, msg.y, msg.z,
                         (msg.param1, msg.param2, msg.param3, msg.param4), msg.frame, msg.autocontinue)
    return M.MAVLink_mission_item_int_message(
        0, 0, msg.seq, TO_INT_FRAME.get(msg.frame, msg.frame), msg.command, 0, msg.autocontinue,
        msg.param1, msg.param2, msg.param3, msg.param4, msg.x, msg.y, msg.z, M.MAV_MISSION_TYPE_MISSION)


def mission_from_log(link) -> Mission:
    """The last mission a .tlog shows complete, and the last HOME_POSITION before the end.

    A mission is complete when every MISSION_ITEM_INT (or MISSION_ITEM) of a transfer, seq 0 to
    MISSION_COUNT - 1, is in the log and a MISSION_ACK ACCEPTED follows: a download by any
    ground station (the vehicle's items) or an upload the log saw both sides of. A
    MISSION_CLEAR_ALL that was accepted is the empty mission.
    """
    conn = link.conn
    done, home = None, None
    count, items, clearing = None, {}, False
    while True:
        msg = conn.recv_match(blocking=False)
        if msg is None:                    # the end of the log
            break
        kind = msg.get_type()
        if getattr(msg, "mission_type", M.MAV_MISSION_TYPE_MISSION) != M.MAV_MISSION_TYPE_MISSION:
            continue
        if kind == "HOME_POSITION" and msg.get_srcSystem() == (link.target_system or msg.get_srcSystem()):
            home = msg
        elif kind == "MISSION_COUNT":
            count, items, clearing = msg.count, {}, False
        elif kind == "MISSION_CLEAR_ALL":
            count, items, clearing = None, {}, True
        elif kind in ("MISSION_ITEM_INT", "MISSION_ITEM") and count is not None and msg.seq < count:
            items[msg.seq] = plain_item(msg)
        elif kind == "MISSION_ACK" and msg.type == M.MAV_MISSION_ACCEPTED:
            if clearing:
                done, clearing = [], False
            elif count is not None and len(items) == count:
                done = [items[k] for k in range(count)]
    if done is None:
        raise MissionTransferError("the log holds no complete mission transfer (MISSION_COUNT, every item, "
                                   "MISSION_ACK ACCEPTED)")
    position = None
    if home is not None and (home.latitude or home.longitude):
        position = (home.latitude / 1e7, home.longitude / 1e7, home.altitude / 1000.0)
    return Mission(done, position)
