"""One mission transfer (upload or download) with one client, and how a client is named: the
mission service's bookkeeping (missions.py)."""
from __future__ import annotations

from dataclasses import dataclass, field

from quadsitl_common.mavlink_udp import mavlink as M


@dataclass
class Transfer:
    ls: object                        # LinkState of the client (link + codec)
    ids: tuple[int, int]              # client sysid, compid
    count: int
    mission_type: int = M.MAV_MISSION_TYPE_MISSION
    next_seq: int = 0                 # upload: the item we wait for
    items: list = field(default_factory=list)
    snapshot: tuple = ()              # download: the mission as it was at MISSION_REQUEST_LIST
    current_seq: int = 0
    tries: int = 0
    last_us: int = 0                  # upload: last request sent; download: last request received


def client_ids(msg) -> tuple[int, int]:
    return msg.get_srcSystem(), msg.get_srcComponent()


def client_key(ls, ids: tuple[int, int]) -> tuple:
    """A client: its link and its (sysid, compid)."""
    return (id(ls), *ids)
