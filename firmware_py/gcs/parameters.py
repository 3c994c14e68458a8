"""The parameter protocol (PX4's mavlink_parameters): list, read, set, and PREFLIGHT_STORAGE.

A list is paced over several ticks so telemetry keeps flowing; a set is answered with the
row's value on every link (as PX4 broadcasts it), also when refused; a parameter we do not
have gets no PARAM_VALUE but a STATUSTEXT in PX4's words every time. Values travel in
bytewise encoding (quadsitl_common.param_encoding), what AUTOPILOT_VERSION advertises.
"""
from __future__ import annotations

import math
import struct
from collections import deque

from quadsitl_common import param_encoding
from quadsitl_common.mavlink_udp import mavlink

from ..navigation.commander import CommandResult, Outcome
from ..storage.eeprom import EepromError
from .commands import Command, CommandHandler, Deferred, unsupported
from .router import Handler, LinkState, Router
from .texts import fitted
from .views import CommanderView, ParamStoreView

M = mavlink
PARAMS_PER_TICK = 20            # PARAM_VALUEs of a list sent per update
WIRE_TYPE = {"INT32": param_encoding.INT32, "REAL32": param_encoding.REAL32}   # row type -> MAV_PARAM_TYPE
STORAGE_TEXT = {0.0: "Parameters loaded", 1.0: "Parameters saved", 2.0: "Parameters reset to defaults"}


def param_name(msg) -> str:
    """param_id of a PARAM_REQUEST_READ / PARAM_SET (pymavlink gives str or bytes)."""
    raw = param_id_bytes(msg)
    return raw.decode("utf-8", "replace")


def param_id_bytes(msg) -> bytes:
    """The param_id bytes as sent, without the padding: pymavlink keeps them beside its
    decoded str (``_param_id_raw``), which has lost invalid UTF-8 to U+FFFD."""
    raw = getattr(msg, "_param_id_raw", None)       # pymavlink's own field, not a neighbour's
    if not isinstance(raw, (bytes, bytearray)):
        raw = msg.param_id.encode("utf-8", "replace") if isinstance(msg.param_id, str) else bytes(msg.param_id)
    return bytes(raw).split(b"\x00", 1)[0]


class ParameterService:
    def __init__(self, router: Router, params: ParamStoreView, commander: CommanderView):
        self.router, self.params, self.commander = router, params, commander
        self._queue: deque[tuple[LinkState, int]] = deque()     # (link, index) still to send
        self._listing: set[LinkState] = set()                   # links with a list in the queue

    def handlers(self) -> dict[str, Handler]:
        return {"PARAM_REQUEST_LIST": self.handle_param_request_list,
                "PARAM_REQUEST_READ": self.handle_param_request_read,
                "PARAM_SET": self.handle_param_set}

    def commands(self) -> dict[int, CommandHandler]:
        return {M.MAV_CMD_PREFLIGHT_STORAGE: self.preflight_storage}

    def param_value(self, index: int):
        row, value = self.params.by_index(index)
        ptype = WIRE_TYPE[row.type]
        wire = param_encoding.encode_value(value, ptype)
        return mavlink.MAVLink_param_value_message(row.name.encode(), wire, ptype, self.params.count, index)

    # ------------------------------------------------------------------ handlers
    def handle_param_request_list(self, ls: LinkState, msg, now: int) -> None:
        """The whole list on the link that asked. A repeat while that link's list is still
        going is ignored (PX4 restarts it: a flood of repeats would never let it end), and a
        new list costs the sender one reply token per parameter (input_budget.py)."""
        if not self.router.for_our_component(msg):
            return
        if ls in self._listing:
            ls.input.limited += 1
            return
        if not self.router.allow(ls, msg, now, self.params.count):
            return
        self._start_list(ls)

    def _start_list(self, ls: LinkState) -> None:
        if ls not in self._listing:
            self._listing.add(ls)
            self._queue.extend((ls, i) for i in range(self.params.count))

    def handle_param_request_read(self, ls: LinkState, msg, now: int) -> None:
        if not self.router.for_our_component(msg):
            return
        index = msg.param_index
        if index < 0:
            name = param_name(msg)
            if name not in self.params.names():
                self._unknown_param(fitted("[pm] unknown param: ", param_id_bytes(msg)), M.MAV_SEVERITY_INFO)
                return
            index = self.params.index_of(name)
        if not 0 <= index < self.params.count:
            self._unknown_param(f"[pm] unknown param ID: {index}", M.MAV_SEVERITY_INFO)
            return
        ls.send(self.param_value(index))

    def handle_param_set(self, ls: LinkState, msg, now: int) -> None:
        if not self.router.for_our_component(msg):
            return
        name = param_name(msg)
        if name not in self.params.names():
            self._unknown_param(fitted("[pm] unknown param: ", param_id_bytes(msg)), M.MAV_SEVERITY_WARNING)
            return
        index = self.params.index_of(name)
        row = self.params.row(name)
        if msg.param_type in param_encoding.INT_FORMATS:   # bytewise: the integer in the float's low bytes
            value = param_encoding.decode_value(msg.param_value, msg.param_type)
        else:
            value = msg.param_value
        if row.type == "INT32" and msg.param_type == M.MAV_PARAM_TYPE_REAL32:
            value = msg.param_value            # a client that sends ints as floats (MAVProxy without bytewise)
            if math.isfinite(value) and value == int(value):
                value = int(value)
        ok, reason = self.params.set(name, value)
        if not ok:
            self.router.statustext(M.MAV_SEVERITY_WARNING, reason)     # the reason names the parameter
        self.router.send_all(self.param_value(index))          # PX4 broadcasts the new value on every link

    def _unknown_param(self, text: str, severity: int) -> None:
        """No PARAM_VALUE for a parameter we do not have (as PX4), but say so every time, in
        PX4's words ("[pm] unknown param: NAME", the name escaped and cut to one STATUSTEXT,
        gcs/texts.py): a typo in a script must not pass unseen."""
        self.router.count("request for an unknown parameter")
        self.router.statustext(severity, text)

    # ------------------------------------------------------------------ every tick
    def update(self, now: int) -> None:
        """The next PARAMS_PER_TICK values of a list being sent."""
        if not self._queue:
            return
        for _ in range(min(PARAMS_PER_TICK, len(self._queue))):
            ls, i = self._queue.popleft()
            ls.send(self.param_value(i))
            if i == self.params.count - 1:
                self._listing.discard(ls)                       # that link's list is complete

    # ------------------------------------------------------------------ MAV_CMD_PREFLIGHT_STORAGE
    def preflight_storage(self, c: Command, ls, now: int) -> CommandResult:
        """param1: 0 read the parameters from the EEPROM, 1 write them, 2 reset to defaults (and
        write). Read and reset change gains and limits, so not while armed."""
        action = c.p[0]
        if action not in STORAGE_TEXT:
            return unsupported("param1 must be 0, 1 or 2")
        if action != 1.0 and self.commander.armed:
            return CommandResult(Outcome.TEMPORARILY_REJECTED, "Parameter load/reset denied: armed")
        try:
            if action == 0.0:
                report = self.params.load()
                if report.problem:
                    self.router.statustext(M.MAV_SEVERITY_WARNING, f"params: {report.problem}")
            elif action == 2.0:
                self.params.reset_to_defaults()
                self.params.save()
            else:
                # an EEPROM write takes time (ATmega2560: 3.3 ms a byte); FRAM is instant
                write_us = self.params.eeprom.write_time_us(self.params.save())
                if write_us > 0:
                    return Deferred(Outcome.IN_PROGRESS, after_us=write_us,
                                    final=CommandResult(Outcome.ACCEPTED, STORAGE_TEXT[1.0]))
        except (EepromError, OSError, ValueError, struct.error) as exc:
            return CommandResult(Outcome.FAILED, f"Parameter storage failed: {exc}")   # full or failing
        self.router.statustext(M.MAV_SEVERITY_INFO, STORAGE_TEXT[action])
        if action != 1.0:
            # every value may have changed: every link gets the list, as PX4 sends the changed
            # ones to all, so no GCS keeps a stale cache
            for link in self.router.links:
                self._start_list(link)
        return CommandResult(Outcome.ACCEPTED)
