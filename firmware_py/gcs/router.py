"""The GCS links: receive, addressing, the dispatch table and what goes out on every link.

As PX4's mavlink_receiver: each message type has one handler, found in a table (message
name -> ``handler(link_state, msg, now_us)``) that the service rooms fill. A message with no
handler is ignored, as PX4 does. Input from the network never stops the loop: a handler that
raises is counted in ``bad`` and reported once by STATUSTEXT (the one broad guard).
"""
from __future__ import annotations

from typing import Callable

from quadsitl_common.mavlink_udp import mavlink, new_codec, parse_datagram

M = mavlink
STATUSTEXT_BYTES = 50               # MAVLink STATUSTEXT.text; longer texts go in MAVLink 2 chunks

Handler = Callable[["LinkState", object, int], None]


class LinkState:
    """One GCS link: the HAL link, its MAVLink codec and its telemetry streams.

    ``intervals_us`` maps a stream's message name to its interval (-1: off), ``next_due_us`` to
    the firmware time it is due next. ``next_stream_us`` is the earliest of those due times, so
    a tick with no stream due costs one comparison (most ticks: the fastest default stream is
    20 Hz, the loop 400 Hz). Replacing ``intervals_us``, or `set_interval`, looks again at once."""

    def __init__(self, link, mav: mavlink.MAVLink, intervals_us: dict[str, int] | None = None):
        self.link, self.mav = link, mav
        self.last_gcs_heartbeat_us: int | None = None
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
        """Pack `msg` with this link's sequence numbers and send it."""
        self.link.send(msg.pack(self.mav))


class Router:
    """The links of one vehicle (system `sysid`, component `compid`) and the dispatch table."""

    def __init__(self, links, *, system_id: int, component_id: int, intervals_us: dict[str, int]):
        self.sysid, self.compid = system_id, component_id
        self.links = [LinkState(l, new_codec(system_id, component_id), intervals_us) for l in links]
        self.handlers: dict[str, Handler] = {}
        self.bad: dict[str, int] = {}               # kind of bad input -> how many
        self._statustext: list[tuple[int, str]] = []
        self._text_id = 0                           # STATUSTEXT.id of the last chunked text

    def add_handlers(self, handlers: dict[str, Handler]) -> None:
        self.handlers.update(handlers)

    # ------------------------------------------------------------------ incoming
    def receive(self, now: int) -> None:
        """Every datagram that arrived on every link, decoded and dispatched."""
        for ls in self.links:
            for data in ls.link.receive():
                msgs, nbad = parse_datagram(ls.mav, data)
                if nbad:
                    self.count_bad("malformed MAVLink")
                for msg in msgs:
                    self.dispatch(ls, msg, now)

    def dispatch(self, ls: LinkState, msg, now: int) -> None:
        handler = self.handlers.get(msg.get_type())
        if handler is None:
            return                  # messages we have no service for are ignored, as PX4 does
        try:
            handler(ls, msg, now)
        except Exception as exc:   # noqa: BLE001 - input from the network never stops the loop
            self.count_bad(f"bad {msg.get_type()}: {type(exc).__name__}"[:40])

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
