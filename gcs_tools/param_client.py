"""The parameter protocol, ground side: fetch every parameter, read one, set one over a Link.

PARAM_VALUE / PARAM_SET carry every value in a float32 field. PX4 (and this firmware,
HEARTBEAT autopilot 12; firmware_py/gcs/parameters.py) uses the BYTEWISE encoding: an
integer's bytes are stored in that float's bytes (INT32 7 travels as the float whose bits are
0x00000007). ArduPilot (autopilot 3) casts instead (7 travels as 7.0). The encoding is chosen
from the vehicle's HEARTBEAT (quadsitl_common.param_encoding does the bytes). A refused
PARAM_SET is echoed with the OLD value and explained in a STATUSTEXT, which
:func:`set_param` returns as the reason.
"""
from __future__ import annotations

import sys
import time
from dataclasses import dataclass

from pymavlink import mavutil

from quadsitl_common.param_encoding import decode_value, encode_value

from .link import Link, LinkError, is_autopilot_heartbeat
from .param_values import ParamValue, same_value

M = mavutil.mavlink

__all__ = ["SetResult", "fetch_all", "get_params", "read_log_params", "read_one", "set_param"]

QUIET_S = 1.0          # a list that has been silent this long is over; missing indices are re-read
READ_TRIES = 3         # PARAM_REQUEST_READ / PARAM_SET attempts before giving up
REPLY_S = 1.5          # wait for one PARAM_VALUE reply
REASON_S = 1.0         # wait for the STATUSTEXT that explains a refusal (sent on the vehicle's next tick)


def _bytewise(link: Link) -> bool:
    """Bytewise unless the vehicle's HEARTBEAT says ArduPilot (which casts)."""
    hb = link.last.get("HEARTBEAT")
    return not (hb is not None and is_autopilot_heartbeat(hb) and hb.autopilot == M.MAV_AUTOPILOT_ARDUPILOTMEGA)


def _from_msg(msg, bytewise: bool) -> ParamValue:
    name = msg.param_id if isinstance(msg.param_id, str) else msg.param_id.decode("ascii", "replace")
    name = name.rstrip("\x00")
    return ParamValue(name, decode_value(msg.param_value, msg.param_type, bytewise=bytewise),
                      msg.param_type, msg.param_index)


def _progress(text: str) -> None:
    if sys.stderr.isatty():
        print(f"\r{text}", end="", file=sys.stderr, flush=True)


def fetch_all(link: Link, *, quiet_s: float = QUIET_S, tries: int = READ_TRIES) -> dict[str, ParamValue]:
    """Every parameter of the vehicle: PARAM_REQUEST_LIST, then PARAM_REQUEST_READ by index for
    the ones that did not arrive. Raises LinkError if some never do."""
    bytewise = _bytewise(link)
    by_index: dict[int, ParamValue] = {}
    count = None
    deadline = time.monotonic() + link.timeout_s

    def collect(wanted) -> None:
        nonlocal count
        last_new = time.monotonic()
        while time.monotonic() < deadline and time.monotonic() - last_new < quiet_s:
            msg = link.recv("PARAM_VALUE", timeout_s=0.2)
            if msg is None:
                continue
            count = msg.param_count
            p = _from_msg(msg, bytewise)
            if 0 <= p.index < count:
                if p.index not in by_index:
                    last_new = time.monotonic()
                by_index[p.index] = p
                _progress(f"parameters: {len(by_index)}/{count}")
            if wanted() == 0:
                return

    link.mav.param_request_list_send(link.target_system, link.target_component)
    collect(lambda: (count - len(by_index)) if count is not None else 1)
    for _ in range(tries):
        if count is None:
            link.mav.param_request_list_send(link.target_system, link.target_component)
        else:
            missing = [i for i in range(count) if i not in by_index]
            if not missing:
                break
            for i in missing:
                link.mav.param_request_read_send(link.target_system, link.target_component, b"", i)
        collect(lambda: (count - len(by_index)) if count is not None else 1)
    if sys.stderr.isatty():
        print(file=sys.stderr)
    if count is None:
        raise LinkError("the vehicle sent no PARAM_VALUE for PARAM_REQUEST_LIST")
    missing = [i for i in range(count) if i not in by_index]
    if missing:
        raise LinkError(f"{len(missing)} of {count} parameters never arrived (indices "
                        f"{', '.join(map(str, missing[:10]))}{', ...' if len(missing) > 10 else ''})")
    print(f"{count} parameters from system {link.target_system}", file=sys.stderr)
    return {p.name: p for p in sorted(by_index.values(), key=lambda p: p.index)}


def read_log_params(link: Link) -> dict[str, ParamValue]:
    """The last PARAM_VALUE of each parameter in a .tlog (of ``--target-system`` or the first vehicle)."""
    params: dict[str, ParamValue] = {}
    autopilots: dict[int, int] = {}                      # sysid -> HEARTBEAT.autopilot
    while True:
        msg = link.recv(["PARAM_VALUE", "HEARTBEAT"], timeout_s=0.0)
        if msg is None:
            break
        if msg.get_type() == "HEARTBEAT":
            if is_autopilot_heartbeat(msg):
                autopilots[msg.get_srcSystem()] = msg.autopilot
            continue
        if not link.target_system:
            link.target_system = msg.get_srcSystem()     # the first vehicle with parameters
        bytewise = autopilots.get(link.target_system) != M.MAV_AUTOPILOT_ARDUPILOTMEGA
        p = _from_msg(msg, bytewise)
        params[p.name] = p
    if not params:
        raise LinkError("the log holds no PARAM_VALUE")
    return params


def read_one(link: Link, name: str) -> ParamValue | None:
    """PARAM_REQUEST_READ ``name`` (None: no answer after READ_TRIES, i.e. no such parameter)."""
    bytewise = _bytewise(link)
    for _ in range(READ_TRIES):
        link.mav.param_request_read_send(link.target_system, link.target_component, name.encode(), -1)
        deadline = time.monotonic() + REPLY_S
        while time.monotonic() < deadline:
            msg = link.recv("PARAM_VALUE", timeout_s=max(deadline - time.monotonic(), 0.01))
            if msg is not None and _from_msg(msg, bytewise).name == name:
                return _from_msg(msg, bytewise)
    return None


def get_params(link: Link, names: list[str]) -> dict[str, ParamValue | None]:
    """Read each name (None: the vehicle did not answer, i.e. it has no such parameter)."""
    return {name: read_one(link, name) for name in names}


@dataclass(frozen=True)
class SetResult:
    ok: bool
    value: ParamValue            # what the vehicle holds now (its echo)
    reason: str = ""             # why it refused (its STATUSTEXT), "" when ok


def set_param(link: Link, current: ParamValue, value: int | float) -> SetResult:
    """PARAM_SET ``current.name`` to ``value`` and wait for the echo; a refusal carries the
    vehicle's STATUSTEXT as the reason. Raises LinkError when no echo comes."""
    bytewise = _bytewise(link)
    wire = encode_value(value, current.type, bytewise=bytewise)
    statustexts = []
    for _ in range(READ_TRIES):
        link.mav.param_set_send(link.target_system, link.target_component, current.name.encode(), wire, current.type)
        deadline = time.monotonic() + REPLY_S
        while time.monotonic() < deadline:
            msg = link.recv(["PARAM_VALUE", "STATUSTEXT"], timeout_s=max(deadline - time.monotonic(), 0.01))
            if msg is None:
                continue
            if msg.get_type() == "STATUSTEXT":
                statustexts.append(msg.text)
                continue
            echo = _from_msg(msg, bytewise)
            if echo.name != current.name:
                continue
            if same_value(echo.value, value, current.type):
                return SetResult(True, echo)
            return SetResult(False, echo, _refusal_reason(link, current.name, statustexts))
    raise LinkError(f"no PARAM_VALUE echo for {current.name} after {READ_TRIES} tries")


def _refusal_reason(link: Link, name: str, seen: list[str]) -> str:
    """The STATUSTEXT that names ``name`` (the firmware sends it on its next tick)."""
    def mentions(text):
        return name in text
    for text in seen:
        if mentions(text):
            return text
    deadline = time.monotonic() + REASON_S
    while time.monotonic() < deadline:
        msg = link.recv("STATUSTEXT", timeout_s=max(deadline - time.monotonic(), 0.01))
        if msg is not None and mentions(msg.text):
            return msg.text
    return "the vehicle kept its old value (no reason given)"
