"""The GCS links: receive, addressing, the dispatch table and what goes out on every link.

As PX4's mavlink_receiver: each message type has one handler, found in a table (message
name -> ``handler(link_state, msg, now_us)``) that the service rooms fill. A message with no
handler is ignored, as PX4 does. Input from the network never stops the loop: a handler that
raises is counted in ``bad`` and reported once by STATUSTEXT (the one broad guard).

Input is handled within the budget of input_budget.py: per link and tick a bounded number of
messages and bytes (the rest waits in a short backlog or is dropped, counted), and a request
that is answered only while its sender and its link have reply tokens (``REPLY_COST``).
"""
from __future__ import annotations

from typing import Callable

from quadsitl_common.mavlink_udp import mavlink, new_codec, parse_datagram

from .input_budget import MAX_DATAGRAM_BYTES, LinkInput, ReplyLimiter

M = mavlink
STATUSTEXT_BYTES = 50               # MAVLink STATUSTEXT.text; longer texts go in MAVLink 2 chunks

Handler = Callable[["LinkState", object, int], None]
# requests answered with a reply (an ACK, a value, a count): the replies each costs the sender's
# and the link's tokens. PARAM_REQUEST_LIST costs the whole list (gcs/parameters.py); requests a
# transfer in progress drives (MISSION_REQUEST_INT, MISSION_ITEM_INT, FTP) are paced by it, not here
REPLY_COST = {"COMMAND_LONG": 1, "COMMAND_INT": 1, "SET_MODE": 1, "PARAM_REQUEST_READ": 1,
              "PARAM_SET": 1, "MISSION_REQUEST_LIST": 1, "MISSION_COUNT": 1, "MISSION_CLEAR_ALL": 1,
              "MISSION_SET_CURRENT": 1, "PING": 1, "TIMESYNC": 1}


class LinkState:
    """One GCS link: the HAL link, its MAVLink codec and its telemetry streams.

    ``intervals_us`` maps a stream's message name to its interval (-1: off), ``next_due_us`` to
    the firmware time it is due next. ``next_stream_us`` is the earliest of those due times, so
    a tick with no stream due costs one comparison (most ticks: the fastest default stream is
    20 Hz, the loop 400 Hz). Replacing ``intervals_us``, or `set_interval`, looks again at once."""

    def __init__(self, link, mav: mavlink.MAVLink, intervals_us: dict[str, int] | None = None):
        self.link, self.mav = link, mav
        self.last_gcs_heartbeat_us: int | None = None
        self.input = LinkInput(link.name)
        self._intervals_us: dict[str, int] = dict(intervals_us or {})
        self.next_due_us: dict[str, int] = {}
        self.next_stream_us = 0

    @property
    def intervals_us(self) -> dict[str, int]:
        return self._intervals_us

    @intervals_us.setter
    def intervals_us(self, intervals: dict[str, int]) -> None:
        self._intervals_us, self.next_stream_us = intervals, 0

    def set_interval(self, name: str, interval_us: int | None, *, now: bool = False) -> None:
        """Stream `name` every `interval_us` (-1: off; None: not a stream on this link), the
        next one at once when `now`, else on its old schedule."""
        if interval_us is None:
            self._intervals_us.pop(name, None)
        else:
            self._intervals_us[name] = interval_us
        if now:
            self.next_due_us[name] = 0
        self.next_stream_us = 0

    def send(self, msg) -> None:
        """Pack `msg` with this link's sequence number and send it. ``pack`` alone does not
        advance the number (pymavlink's ``send`` does): every frame went out as seq 0, so a ground
        station could not count losses (MAVProxy's link stats, QGroundControl's loss rate)."""
        mav = self.mav
        buf = msg.pack(mav)
        mav.seq = (mav.seq + 1) % 256
        self.link.send(buf)


class Router:
    """The links of one vehicle (system `sysid`, component `compid`) and the dispatch table."""

    def __init__(self, links, *, system_id: int, component_id: int, intervals_us: dict[str, int]):
        self.sysid, self.compid = system_id, component_id
        self.links = [LinkState(l, new_codec(system_id, component_id), intervals_us) for l in links]
        self.handlers: dict[str, Handler] = {}
        self.bad: dict[str, int] = {}               # kind of bad input -> how many
        self._statustext: list[tuple[int, str]] = []
        self._text_id = 0                           # STATUSTEXT.id of the last chunked text
        self.limiter = ReplyLimiter()
        self._flood_said: set[str] = set()          # links whose first drop was reported
        self.signing = None                         # gcs/signing.Signing: the gate of signed input

    def add_handlers(self, handlers: dict[str, Handler]) -> None:
        self.handlers.update(handlers)

    # ------------------------------------------------------------------ incoming
    def receive(self, now: int) -> None:
        """The datagrams of every link that fit this tick's budget, decoded and dispatched."""
        for ls in self.links:
            inp = ls.input
            inp.fill(ls.link, now)
            inp.begin_tick()
            while (data := inp.next_datagram()) is not None:
                msgs, nbad = parse_datagram(ls.mav, data)
                inp.spent(len(msgs) + nbad)
                if nbad:
                    self.count_bad("malformed MAVLink")
                for msg in msgs:
                    self.dispatch(ls, msg, now)
            if inp.dropped and inp.name not in self._flood_said:
                self._flood_said.add(inp.name)
                self.statustext(M.MAV_SEVERITY_WARNING, f"{inp.name} link: input over budget, dropped"[:50])

    def dispatch(self, ls: LinkState, msg, now: int) -> None:
        if self.signing is not None and not self.signing.accept(ls, msg):
            return                  # unsigned or badly signed while a key is set: counted, not answered
        name = msg.get_type()
        handler = self.handlers.get(name)
        if handler is None:
            return                  # messages we have no service for are ignored, as PX4 does
        cost = REPLY_COST.get(name)
        if cost is not None and self.for_us(msg) and not self.allow(ls, msg, now, cost):
            return
        try:
            handler(ls, msg, now)
        except Exception as exc:   # noqa: BLE001 - input from the network never stops the loop
            self.count_bad(f"bad {name}: {type(exc).__name__}"[:40])

    def allow(self, ls: LinkState, msg, now: int, cost: float) -> bool:
        """Whether the sender of `msg` and the link `ls` still have `cost` reply tokens (taken if
        so); a request without them is ignored and counted (input_budget.py)."""
        if self.limiter.allow(id(ls), (msg.get_srcSystem(), msg.get_srcComponent()), now, cost):
            return True
        ls.input.limited += 1
        return False

    def input_report(self) -> dict[str, int]:
        """Per link, what the budget dropped or limited (RADIO_STATUS-like; the exit line lists it)."""
        out = {}
        for ls in self.links:
            i = ls.input
            for what, n in ((f"{i.name}: datagrams dropped over the input budget", i.dropped),
                            (f"{i.name}: of them over {MAX_DATAGRAM_BYTES} bytes", i.oversized),
                            (f"{i.name}: requests over the reply limit", i.limited)):
                if n:
                    out[what] = n
        return out

    def comm_errors(self) -> int:
        """SYS_STATUS.errors_comm: bad input, dropped datagrams and limited requests."""
        return self.bad_total() + sum(ls.input.dropped + ls.input.limited for ls in self.links)

    def drop_rate_cpct(self) -> int:
        """SYS_STATUS.drop_rate_comm [c%]: the worst link's share dropped over the last second."""
        return min(10000, round(max((ls.input.drop_rate for ls in self.links), default=0.0) * 10000))

    def for_us(self, msg) -> bool:
        """Addressed to our system or to all. Another vehicle's traffic is normal behind a router
        (MAVProxy, mavlink-router): ignored silently, as PX4 does, not counted as an error.
        Messages without a target_system (HEARTBEAT) are for everyone."""
        return getattr(msg, "target_system", 0) in (0, self.sysid)

    def for_our_component(self, msg) -> bool:
        """Addressed to our system (or all) and to our component (or all). Other components of
        our system (a camera, a gimbal) would answer for themselves: not an error."""
        return self.for_us(msg) and getattr(msg, "target_component", 0) in (0, self.compid)

    # ------------------------------------------------------------------ bad input
    def count(self, kind: str) -> int:
        """Count one more bad input of `kind` (no STATUSTEXT); how many so far."""
        self.bad[kind] = self.bad.get(kind, 0) + 1
        return self.bad[kind]

    def count_bad(self, kind: str) -> None:
        """Count bad input of `kind`; the first of each kind is reported by STATUSTEXT."""
        if self.count(kind) == 1:
            self.statustext(M.MAV_SEVERITY_WARNING, f"ignored {kind}"[:50])

    def bad_total(self) -> int:
        return sum(self.bad.values())

    # ------------------------------------------------------------------ outgoing
    def send_all(self, msg) -> None:
        """`msg` on every link (each packs it with its own sequence number)."""
        for ls in self.links:
            ls.send(msg)

    def statustext(self, severity: int, text: str) -> None:
        """Queue a STATUSTEXT for every link (sent on the next `send_texts`)."""
        self._statustext.append((severity, text))

    def text_queued(self, text: str) -> bool:
        return any(t == text for _, t in self._statustext)

    def send_texts(self) -> None:
        while self._statustext:
            sev, text = self._statustext.pop(0)
            for chunk in self._statustext_chunks(sev, text):
                self.send_all(chunk)

    def _statustext_chunks(self, severity: int, text: str) -> list:
        """One STATUSTEXT, or for a text over 50 bytes MAVLink 2 chunks sharing a non-zero id
        (the last one shorter than 50 bytes, so a receiver knows it is complete)."""
        data = text.encode("utf-8", "replace")
        if len(data) <= STATUSTEXT_BYTES:
            return [mavlink.MAVLink_statustext_message(severity, data, 0, 0)]
        self._text_id = self._text_id % 65535 + 1
        pieces = [data[i:i + STATUSTEXT_BYTES] for i in range(0, len(data), STATUSTEXT_BYTES)]
        if len(pieces[-1]) == STATUSTEXT_BYTES:
            pieces.append(b"")
        return [mavlink.MAVLink_statustext_message(severity, p, self._text_id, k) for k, p in enumerate(pieces)]
