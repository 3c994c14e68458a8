"""Telemetry on the GCS links: each stream sent when it is due on each link, the message
interval commands, REQUEST_MESSAGE, and CAMERA_TRIGGER for each photo the navigator took.

Streams are per link (``LinkState.intervals_us``), changed by MAV_CMD_SET_MESSAGE_INTERVAL
(interval -1 disables, 0 restores the default) and read by MAV_CMD_GET_MESSAGE_INTERVAL.
Any streamable message can also be asked for once with MAV_CMD_REQUEST_MESSAGE, and so can
MISSION_CURRENT (the mission service broadcasts it at 1 Hz) and MESSAGE_INTERVAL (param2: of which
message); an id the vehicle does not send, or one it has no data for yet, is DENIED, as PX4's
``handle_request_message_command`` answers.

A stream is sampled at multiples of its interval on the firmware clock (``next_multiple``), after
a SET_MESSAGE_INTERVAL too: the sample times do not depend on the tick a request arrived at
(wall-clock timing), so two identical lockstep runs log the same samples; after a pause the stream
resumes at its next multiple, with no burst to catch up.
"""
from __future__ import annotations

import math

from quadsitl_common.mavlink_udp import mavlink

from ...navigation.commander import CommandResult, Outcome
from ..commands import Command, CommandHandler, Reply, is_set
from ..router import LinkState, Router
from . import state, status
from .home import HomeBroadcast, home_position
from .rates import (HOME_PERIOD_US, MAX_INTERVAL_US, MIN_INTERVAL_US, MSG_NAMES, ON_REQUEST_ONLY,
                    default_intervals)
from .sources import StreamSources

M = mavlink
STREAMS = {**status.STREAMS, **state.STREAMS, "HOME_POSITION": home_position}   # message name -> builder
UINT16_MAX = 0xFFFF
_CURRENT_FIELDS = set(M.MAVLink_mission_current_message.fieldnames)


def mission_current(src: StreamSources, mav, now: int) -> list:
    """MISSION_CURRENT as gcs/missions.py broadcasts it (PX4: total UINT16_MAX with no mission)."""
    progress = getattr(src.commander, "mission", None)
    if progress is None:
        return []
    n = len(progress.items)
    fields = {"total": n if n else UINT16_MAX,
              "mission_state": progress.state if n else M.MISSION_STATE_NO_MISSION,
              "mission_mode": progress.mode}
    return [mav.mission_current_encode(progress.current, **{k: v for k, v in fields.items() if k in _CURRENT_FIELDS})]


# sent by other rooms on their own schedule, not a stream here, but REQUEST_MESSAGE answers them
REQUEST_ONLY = {M.MAVLINK_MSG_ID_MISSION_CURRENT: ("MISSION_CURRENT", mission_current)}


def next_multiple(now_us: int, interval_us: int, *, inclusive: bool = False) -> int:
    """The first multiple of ``interval_us`` after ``now_us`` (at or after it if ``inclusive``)."""
    k = now_us // interval_us
    return k * interval_us if inclusive and k * interval_us == now_us else (k + 1) * interval_us


def _msgid_ok(x: float) -> bool:
    """A MAVLink 2 message id (24 bits) in a float command parameter."""
    return is_set(x) and 0 <= x < 1 << 24 and x == int(x)


class StreamService:
    def __init__(self, router: Router, sources: StreamSources):
        self.router, self.src = router, sources
        self.home = HomeBroadcast()
        self._photo_seq = 0

    def build(self, name: str, mav, now: int) -> list:
        """The messages of stream `name` now ([] when there is no data for it yet)."""
        return STREAMS[name](self.src, mav, now)

    # ------------------------------------------------------------------ every tick
    def send_camera_triggers(self) -> None:
        """CAMERA_TRIGGER for every photo the navigator took since the last tick (PX4 sends it too)."""
        shots = self.src.commander.camera_triggers
        if not shots:
            return
        for time_us in shots:
            self._photo_seq += 1
            self.router.send_all(mavlink.MAVLink_camera_trigger_message(time_us, self._photo_seq))
        shots.clear()

    def broadcast_home(self, now: int) -> None:
        self.home.update(self.src, self.router, now)

    def send_streams(self, now: int) -> None:
        built: dict[str, list] = {}         # a stream due on several links is built once
        for ls in self.router.links:
            if now >= ls.next_stream_us:
                self.send_due(ls, now, built)

    def send_due(self, ls: LinkState, now: int, built: dict[str, list]) -> None:
        """Every stream of `ls` due at `now`, and when the next one is due."""
        soonest = math.inf
        due_us = ls.next_due_us
        for name, interval in ls.intervals_us.items():
            if interval <= 0:
                continue
            due = due_us.get(name, 0)
            if now >= due:
                due = due_us[name] = next_multiple(now, interval)     # on the grid; no burst after a pause
                msgs = built.get(name)
                if msgs is None:
                    msgs = built[name] = self.build(name, ls.mav, now)
                for msg in msgs:
                    ls.send(msg)                       # this link's sequence number
            if due < soonest:
                soonest = due
        ls.next_stream_us = soonest

    # ------------------------------------------------------------------ commands
    def commands(self) -> dict[int, CommandHandler]:
        return {M.MAV_CMD_REQUEST_MESSAGE: self.request_message,
                M.MAV_CMD_REQUEST_AUTOPILOT_CAPABILITIES: lambda c, ls, now: self.requested(ls, "AUTOPILOT_VERSION", now),
                M.MAV_CMD_GET_HOME_POSITION: lambda c, ls, now: self.requested(ls, "HOME_POSITION", now),
                M.MAV_CMD_SET_MESSAGE_INTERVAL: self.set_message_interval,
                M.MAV_CMD_GET_MESSAGE_INTERVAL: self.get_message_interval}

    def requested(self, ls: LinkState, name: str, now: int) -> CommandResult:
        msgs = self.build(name, ls.mav, now)
        if not msgs:
            return CommandResult(Outcome.DENIED, "")        # e.g. HOME_POSITION before home is set (PX4: DENIED)
        return Reply(Outcome.ACCEPTED, messages=tuple(msgs))

    def request_message(self, c: Command, ls: LinkState, now: int) -> CommandResult:
        msgid = c.p[0]
        if is_set(msgid) and int(msgid) == M.MAVLINK_MSG_ID_MESSAGE_INTERVAL:   # param2: of which message
            return self.get_message_interval(Command(M.MAV_CMD_GET_MESSAGE_INTERVAL, (c.p[1], *c.p[1:])), ls, now)
        if not _msgid_ok(msgid):
            return CommandResult(Outcome.DENIED, "")
        extra = REQUEST_ONLY.get(int(msgid))
        if extra is not None:
            msgs = extra[1](self.src, ls.mav, now)
            return Reply(Outcome.ACCEPTED, messages=tuple(msgs)) if msgs else CommandResult(Outcome.DENIED, "")
        name = MSG_NAMES.get(int(msgid))
        if name is None:
            return CommandResult(Outcome.DENIED, "")         # PX4: a message it cannot send is DENIED
        return self.requested(ls, name, now)

    def set_message_interval(self, c: Command, ls: LinkState, now: int) -> CommandResult:
        msgid, interval = c.p[0], c.p[1]
        name = MSG_NAMES.get(int(msgid)) if _msgid_ok(msgid) else None
        # PX4 refuses to touch the heartbeat: a GCS that turned it off would lose the vehicle
        if name is None or name in ON_REQUEST_ONLY or name == "HEARTBEAT":
            return CommandResult(Outcome.FAILED, "")
        if not is_set(interval):
            return CommandResult(Outcome.DENIED, f"Message interval {interval} not valid")
        if interval < 0:                               # PX4: any negative interval is "off"
            ls.set_interval(name, -1)
            return CommandResult(Outcome.ACCEPTED)
        if interval == 0:                          # back to the default (None: not a default stream)
            interval = default_intervals().get(name)
        else:
            interval = min(max(int(interval), MIN_INTERVAL_US), MAX_INTERVAL_US)
        ls.set_interval(name, interval)
        if interval is not None:                   # the first one at the next multiple, this tick included
            ls.next_due_us[name] = next_multiple(now, interval, inclusive=True)
        return CommandResult(Outcome.ACCEPTED)

    def get_message_interval(self, c: Command, ls: LinkState, now: int) -> CommandResult:
        msgid = c.p[0]
        if not _msgid_ok(msgid):
            return CommandResult(Outcome.DENIED, "")
        name = MSG_NAMES.get(int(msgid))
        interval = 0 if name is None else int(ls.intervals_us.get(name, -1))   # 0: not available here
        if name == "HOME_POSITION" and interval == -1 and ls.intervals_us.get(name) is None:
            interval = HOME_PERIOD_US                  # not streamed, but re-broadcast at this period
        return Reply(Outcome.ACCEPTED, messages=(ls.mav.message_interval_encode(int(msgid), interval),))
