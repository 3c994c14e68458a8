"""Who the plant's firmware is: the one partner of the sim link, and every stranger counted.

DESIGN.md "Sim-link partner and trust": the first firmware that says HEARTBEAT (its address
and system id) is the partner for the life of the run; datagrams from anyone else never
reach the lockstep, they are counted per kind (heartbeat, actuator controls, other) and
reported once. The partner can move (a firmware that reboots or is relaunched comes back
from a new UDP port) only by a claim a stranger cannot make:

* with a session token (quadsitl_common/sim_token.py): a HEARTBEAT whose ``custom_mode``
  tag proves the token for the sender's own source port and a wall-clock second later than
  the last accepted one. The first partner must prove it too. Tag checks are budgeted
  (``VERIFY_PER_S``) so a flood cannot brute-force the 32-bit tag.
* without a token (hand starts): the first HEARTBEAT binds; a move is accepted only from
  the same host with the same system id, once the old address has been silent for
  ``silence_s`` (the plant's reply timeout). That keeps a rebooted firmware working and a
  stranger with another system id or host out, but not a local process that copies the
  system id while the firmware is down: use a token for that.
"""
from __future__ import annotations

import time
from dataclasses import dataclass, field

from quadsitl_common import sim_token

VERIFY_PER_S = 20.0          # tag checks a second (and burst): 2^32 guesses take ~7 years


def stranger_kind(msg_type: str | None) -> str:
    if msg_type == "HEARTBEAT":
        return "heartbeat"
    if msg_type == "HIL_ACTUATOR_CONTROLS":
        return "actuator controls"
    return "other"


@dataclass
class StrangerStats:
    counts: dict[str, int] = field(default_factory=dict)     # per kind
    refused_claims: dict[str, int] = field(default_factory=dict)   # per reason
    moves: int = 0                                           # accepted reclaims

    def line(self) -> str:
        if not self.counts:
            return "strangers: none"
        kinds = ", ".join(f"{k} {v}" for k, v in sorted(self.counts.items()))
        refused = ", ".join(f"{k} {v}" for k, v in sorted(self.refused_claims.items()))
        return f"strangers ignored: {kinds}" + (f" (claims refused: {refused})" if refused else "")


class SimPartner:
    """The partner's address and system id, and the rule for who may take or reclaim it."""

    def __init__(self, *, token: str | None, silence_s: float, say, monotonic=time.monotonic,
                 wall_clock=time.time):
        self.token = token
        self.silence_s = silence_s
        self.addr: tuple[str, int] | None = None
        self.system_id: int | None = None
        self.stats = StrangerStats()
        self._say = say
        self._monotonic = monotonic
        self._wall = wall_clock
        self._heard_s = 0.0
        self._last_slot: int | None = None
        self._budget = VERIFY_PER_S
        self._budget_at = monotonic()

    def heard(self) -> None:
        """A datagram from the partner arrived (its silence starts again)."""
        self._heard_s = self._monotonic()

    def consider(self, msgs, addr) -> bool:
        """A datagram from ``addr`` (not the partner): True if it made ``addr`` the partner;
        else it is counted as a stranger's. ``msgs`` are (message, system id) pairs."""
        for msg, sysid in msgs:
            if msg.get_type() == "HEARTBEAT":
                why = self._refusal(msg, sysid, addr)
                if why is None:
                    self._take(addr, sysid)
                    return True
                self._refused(why, addr)
                break
        for msg, _sysid in msgs or [(None, None)]:
            kind = stranger_kind(msg.get_type() if msg is not None else None)
            n = self.stats.counts.get(kind, 0) + 1
            self.stats.counts[kind] = n
            if sum(self.stats.counts.values()) == 1:
                partner = f"{self.addr[0]}:{self.addr[1]} sysid {self.system_id}" if self.addr else "not found yet"
                self._say(f"ignored a stranger on the sim link: {kind} from {addr[0]}:{addr[1]} "
                          f"(the firmware: {partner}); further ones are counted, not printed")
        return False

    # ------------------------------------------------------------------ the rule
    def _refusal(self, msg, sysid: int, addr) -> str | None:
        """None if this HEARTBEAT may take the link, else why not (a short reason)."""
        if self.token is not None:
            if not self._spend():
                return "over the check budget"
            slot = sim_token.verified_slot(self.token, sysid, addr[1], msg.custom_mode, self._wall())
            if slot is None:
                return "no proof of the session token"
            if self._last_slot is not None and slot <= self._last_slot:
                return "a replayed proof"
            self._last_slot = slot
            return None
        if self.addr is None:
            return None
        if addr[0] != self.addr[0]:
            return "another host"
        if sysid != self.system_id:
            return "another system id"
        silent_s = self._monotonic() - self._heard_s
        if silent_s < self.silence_s:
            return "the firmware is still answering"
        return None

    def _spend(self) -> bool:
        now = self._monotonic()
        self._budget = min(VERIFY_PER_S, self._budget + (now - self._budget_at) * VERIFY_PER_S)
        self._budget_at = now
        if self._budget < 1.0:
            return False
        self._budget -= 1.0
        return True

    def _refused(self, why: str, addr) -> None:
        n = self.stats.refused_claims.get(why, 0) + 1
        self.stats.refused_claims[why] = n
        if n == 1:
            self._say(f"refused a HEARTBEAT from {addr[0]}:{addr[1]} as the firmware: {why}"
                      + (" (started without the launcher's QUADSITL_SIM_TOKEN?)"
                         if why == "no proof of the session token" else ""))

    def _take(self, addr, sysid: int) -> None:
        old = self.addr
        self.addr, self.system_id = addr, sysid
        self.heard()
        if old is not None:
            self.stats.moves += 1
            how = "session token verified" if self.token is not None else \
                "same host and system id, the old address silent"
            self._say(f"firmware reclaimed the link from {old[0]}:{old[1]} at {addr[0]}:{addr[1]}, "
                      f"sysid {sysid} ({how})")
