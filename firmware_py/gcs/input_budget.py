"""The GCS input budget: how much of what arrives on a link is handled per tick, and how many
replies one sender may cause.

A flood of valid requests (20,000 PARAM_REQUEST_LIST / MISSION_REQUEST_LIST / COMMAND_LONG a
second) once slowed the lockstep to 0.18x real time: parsing costs ~12 us a message and ~0.2 ms
a kB of junk in pymavlink, and every request was answered. So, per link and per tick, at most
`MESSAGES_PER_TICK` messages and `BYTES_PER_TICK` bytes are parsed; what arrives beyond that
waits in a short backlog (a burst, such as MAVProxy's ``param load``, is handled a few ticks
later) and what does not fit the backlog is dropped unparsed and counted. The backlog is shared
fairly: a sender (the system and component id read from the frame header, without parsing)
holds at most `SENDER_BACKLOG` places, so one flooding client cannot crowd out the ground
station's HEARTBEAT (its loss would trigger the data-link-loss failsafe). Requests that are
answered (commands, parameter and mission requests) take tokens from a bucket per sender
(link, system id, component id) and one per link, one token per reply they cause, so the
replies stay a small, set share of the link whoever floods it; a request without tokens is
ignored and counted. Time is the firmware clock (sim time in lockstep), so a run with the
same input is still the same run.
"""
from __future__ import annotations

from collections import deque

MESSAGES_PER_TICK = 8      # x ~25 us (parse + handler) ~ 0.2 ms of the 2.5 ms tick; 3200 a second at 400 Hz
BYTES_PER_TICK = 2048      # junk parses at ~0.2 ms a kB: at most ~0.45 ms a link a tick
MAX_DATAGRAM_BYTES = BYTES_PER_TICK   # a bigger datagram never fits a tick: dropped unparsed
BACKLOG_DATAGRAMS = 192    # 24 ticks of budget: bursts wait, floods are cut (60 ms latency at most)
SENDER_BACKLOG = 144       # places one sender may hold: a `param load` burst (109) fits, a quarter stays for others
READ_PER_TICK = 256        # datagrams taken from the socket a tick, so the reads are bounded too
SENDER_REPLIES_PER_S = 100.0   # a client's request replies, sustained; PX4 streams ~50 messages/s
SENDER_BURST = 256.0       # a parameter list (109) and a re-read of every one fit in one burst
LINK_REPLIES_PER_S = 400.0     # all senders of a link together (spoofed system ids included)
LINK_BURST = 400.0
MAX_SENDERS = 64           # buckets kept per link; beyond, the fullest (idle) ones are forgotten
RATE_WINDOW_US = 1_000_000     # SYS_STATUS.drop_rate_comm: the share dropped over the last second


class LinkInput:
    """One link's input: the backlog of datagrams not yet parsed and what was dropped."""

    def __init__(self, name: str):
        self.name = name
        self.backlog: deque[tuple[bytes, int]] = deque()   # (datagram, sender key)
        self._held: dict[int, int] = {}     # sender key -> places it holds in the backlog
        self.received = 0                   # datagrams read from the link
        self.dropped = 0                    # datagrams dropped unparsed (backlog full or too big)
        self.dropped_bytes = 0
        self.oversized = 0                  # of those, datagrams over MAX_DATAGRAM_BYTES
        self.limited = 0                    # requests ignored by the reply limiter
        self._window = (0, 0, 0)            # (start us, received, dropped) of the current window
        self.drop_rate = 0.0                # dropped / received over the last complete window
        self._messages_left, self._bytes_left = MESSAGES_PER_TICK, BYTES_PER_TICK

    def fill(self, link, now_us: int) -> None:
        """Read what the link has (at most READ_PER_TICK datagrams) into the backlog."""
        for data in link.receive(READ_PER_TICK):
            self.received += 1
            if len(data) > MAX_DATAGRAM_BYTES:
                self.oversized += 1
                self._drop(data)
            else:
                key = sender_key(data)
                held = self._held.get(key, 0)
                if len(self.backlog) >= BACKLOG_DATAGRAMS or held >= SENDER_BACKLOG:
                    self._drop(data)
                else:
                    self._held[key] = held + 1
                    self.backlog.append((data, key))
        start, rx0, drop0 = self._window
        if now_us - start >= RATE_WINDOW_US:
            rx = self.received - rx0
            self.drop_rate = (self.dropped - drop0) / rx if rx else 0.0
            self._window = (now_us, self.received, self.dropped)

    def begin_tick(self) -> None:
        """A new tick's budget: MESSAGES_PER_TICK messages, BYTES_PER_TICK bytes."""
        self._messages_left, self._bytes_left = MESSAGES_PER_TICK, BYTES_PER_TICK

    def next_datagram(self) -> bytes | None:
        """The next datagram to parse within this tick's budget, or None (the rest waits)."""
        backlog = self.backlog
        if not backlog or self._messages_left <= 0 or len(backlog[0][0]) > self._bytes_left:
            return None
        data, key = backlog.popleft()
        left = self._held[key] - 1
        if left:
            self._held[key] = left
        else:
            del self._held[key]
        self._bytes_left -= len(data)
        return data

    def spent(self, n_messages: int) -> None:
        """The last datagram held `n_messages` messages (junk counts as one)."""
        self._messages_left -= max(n_messages, 1)

    def _drop(self, data: bytes) -> None:
        self.dropped += 1
        self.dropped_bytes += len(data)


def sender_key(data: bytes) -> int:
    """(system id << 8 | component id) from a MAVLink 2 or 1 header, read without parsing;
    -1 for anything else (junk shares one sender's places)."""
    if len(data) >= 7 and data[0] == 0xFD:
        return data[5] << 8 | data[6]
    if len(data) >= 5 and data[0] == 0xFE:
        return data[3] << 8 | data[4]
    return -1


class _Bucket:
    __slots__ = ("tokens", "t_us")

    def __init__(self, tokens: float, t_us: int):
        self.tokens, self.t_us = tokens, t_us

    def refill(self, now_us: int, rate_per_s: float, burst: float) -> None:
        if now_us > self.t_us:
            self.tokens = min(burst, self.tokens + (now_us - self.t_us) * 1e-6 * rate_per_s)
        self.t_us = now_us


class ReplyLimiter:
    """Token buckets: one per (link, sender), one per link. `allow` takes `cost` tokens (the
    replies a request causes) from both, or none when either is short."""

    def __init__(self):
        self._senders: dict[tuple, _Bucket] = {}
        self._links: dict[int, _Bucket] = {}

    def allow(self, link_key: int, sender: tuple[int, int], now_us: int, cost: float = 1.0) -> bool:
        link = self._links.get(link_key)
        if link is None:
            link = self._links[link_key] = _Bucket(LINK_BURST, now_us)
        link.refill(now_us, LINK_REPLIES_PER_S, LINK_BURST)
        key = (link_key, *sender)
        mine = self._senders.get(key)
        if mine is None:
            self._forget_idle(now_us)
            mine = self._senders[key] = _Bucket(SENDER_BURST, now_us)
        mine.refill(now_us, SENDER_REPLIES_PER_S, SENDER_BURST)
        cost = min(cost, SENDER_BURST, LINK_BURST)         # a request bigger than a burst still runs, rarely
        if mine.tokens < cost or link.tokens < cost:
            return False
        mine.tokens -= cost
        link.tokens -= cost
        return True

    def _forget_idle(self, now_us: int) -> None:
        """Keep at most MAX_SENDERS buckets: forget full ones first (a new bucket starts full,
        so that changes nothing), then the oldest; a flood of made-up system ids still meets
        the link's bucket."""
        if len(self._senders) < MAX_SENDERS:
            return
        for key, b in list(self._senders.items()):
            b.refill(now_us, SENDER_REPLIES_PER_S, SENDER_BURST)
            if b.tokens >= SENDER_BURST:
                del self._senders[key]
        while len(self._senders) >= MAX_SENDERS:
            del self._senders[next(iter(self._senders))]
