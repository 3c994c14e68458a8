"""One ground-side MAVLink connection, opened from a pymavlink/MAVProxy connection string.

Every ``quadsitl`` subcommand talks to a vehicle through a :class:`Link`:

    udpin:0.0.0.0:14550     listen where the vehicle sends (QGroundControl's port)
    udpout:127.0.0.1:18570  send first to the vehicle's own port
    tcp:host:port           a TCP server (MAVProxy --out tcpin:..., a serial bridge)
    flight.tlog             a telemetry log: reading tools replay it, writing tools refuse

The link heartbeats as a GCS while it is read (so the vehicle's COM_DL_LOSS_T sees a ground
station), picks the first autopilot it hears unless ``--target-system`` names one, and times
out on a monotonic clock. With ``--signing-key FILE`` (64 hex characters or a passphrase, the
same key MAVProxy's ``signing setup PASSPHRASE`` makes: quadsitl_common/signing_key.py) every
frame it sends is MAVLink 2 signed and unsigned frames from the vehicle are ignored but
RADIO_STATUS (MAVProxy's rule).
"""
from __future__ import annotations

import argparse
import contextlib
import io
import math
import sys
import time
from pathlib import Path

from pymavlink import mavutil

from quadsitl_common.signing_key import SigningKeyError, read_key_file

M = mavutil.mavlink

DEFAULT_MASTER = "udpin:0.0.0.0:14550"
# a GCS heartbeats at 1 Hz of its own time; lockstep at --speed max runs sim time (where the
# vehicle's link-loss timer counts) several times faster, so heartbeat at 5 Hz of wall time
HEARTBEAT_PERIOD_S = 0.2


class LinkError(Exception):
    """The vehicle could not be reached, or refused what was asked; the message says which."""


class LinkTimeout(LinkError, TimeoutError):
    """Nothing (or not the awaited reply) came in time."""


def mavlink_id(lo: int):
    """argparse type: a MAVLink system/component id (one byte)."""
    def parse(text: str) -> int:
        try:
            v = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{text!r} is not an integer") from None
        if not lo <= v <= 255:
            raise argparse.ArgumentTypeError(f"{v} is outside {lo}..255")
        return v
    return parse


def add_connection_args(ap: argparse.ArgumentParser, *, reads_logs: bool = True) -> None:
    """The options every subcommand that talks to a vehicle takes (names as in MAVProxy)."""
    ap.add_argument("--master", default=DEFAULT_MASTER,
                    help=f"connection string{' or .tlog' if reads_logs else ''} (default {DEFAULT_MASTER})")
    ap.add_argument("--source-system", type=mavlink_id(1), default=255, help="our MAVLink system id (default 255)")
    ap.add_argument("--source-component", type=mavlink_id(0), default=190,
                    help="our component id (default 190, MissionPlanner/QGC)")
    ap.add_argument("--target-system", type=mavlink_id(0), default=0, help="vehicle system id (default: the first heard)")
    ap.add_argument("--timeout", type=float, default=30.0, help="seconds to wait for the vehicle (default 30)")
    ap.add_argument("--signing-key", metavar="FILE", default=None,
                    help="sign with the MAVLink 2 key in FILE (64 hex characters, or a passphrase as "
                         "MAVProxy's `signing setup` takes it); unsigned vehicle messages are ignored")


def result_name(result: int) -> str:
    enum = M.enums.get("MAV_RESULT", {})
    return enum[result].name if result in enum else str(result)


def _allow_unsigned(_mav, msg_id: int) -> bool:
    """What a signing link still hears unsigned: radio modems' reports, as MAVProxy allows."""
    return msg_id in (M.MAVLINK_MSG_ID_RADIO_STATUS, M.MAVLINK_MSG_ID_RADIO)


def is_autopilot_heartbeat(msg) -> bool:
    """A vehicle's HEARTBEAT (not another ground station's or a companion computer's)."""
    return (msg.get_type() == "HEARTBEAT" and msg.autopilot != M.MAV_AUTOPILOT_INVALID
            and msg.type not in (M.MAV_TYPE_GCS, M.MAV_TYPE_ONBOARD_CONTROLLER))


class Link:
    def __init__(self, conn, *, target_system: int = 0, target_component: int = 1, timeout_s: float = 30.0):
        self.conn = conn
        self.target_system = target_system
        self.target_component = target_component
        self.timeout_s = timeout_s
        self.is_log = isinstance(conn, mavutil.mavlogfile)
        self.last: dict[str, object] = {}
        self.send_heartbeats = not self.is_log
        self._last_hb = 0.0
        self.last_text = ""                 # the last whole STATUSTEXT (MAVLink 2 chunks joined)
        self._chunks: dict[int, list[str]] = {}
        self.signed = False                 # MAVLink 2 signing on (`sign_with`)
        self.heard_signed = False           # the vehicle signs: it ignores us unless we sign too

    def sign_with(self, key: bytes) -> None:
        """Sign every frame sent with `key` (32 bytes) and hear the vehicle only signed."""
        self.conn.setup_signing(bytes(key), sign_outgoing=True, allow_unsigned_callback=_allow_unsigned)
        self.signed = True

    @classmethod
    def open(cls, master: str = DEFAULT_MASTER, *, source_system: int = 255, source_component: int = 190,
             target_system: int = 0, timeout_s: float = 30.0, signing_key: bytes | None = None) -> "Link":
        kinds = ("udpin:", "udpout:", "udp:", "udpbcast:", "tcp:", "tcpin:", "serial:", "/dev/")
        if not master.startswith(kinds) and ":" not in master and not Path(master).exists():
            raise LinkError(f"cannot open {master!r}: no such file (a log), and not a connection string "
                            f"(udpin:HOST:PORT, udpout:HOST:PORT, tcp:HOST:PORT)")
        scheme = master.split(":", 1)[0] + ":"
        if master.count(":") >= 2 and scheme not in kinds and not Path(master).exists():
            raise LinkError(f"cannot open {master!r}: unknown connection type {scheme!r} "
                            f"(udpin:, udpout:, tcp:, tcpin:, serial: or a .tlog)")
        try:
            # the first connect's retries ("[Errno 111] Connection refused sleeping") are noise
            # before the one-line error that says the same
            with contextlib.redirect_stdout(io.StringIO()):
                conn = mavutil.mavlink_connection(master, source_system=source_system,
                                                  source_component=source_component, dialect="common",
                                                  autoreconnect=True)
        except Exception as exc:  # pymavlink raises OSError, ValueError, ... for a bad string
            raise LinkError(f"cannot open {master!r}: {exc}") from exc
        link = cls(conn, target_system=target_system, timeout_s=timeout_s)
        if signing_key is not None:
            link.sign_with(signing_key)
        return link

    @classmethod
    def from_args(cls, args: argparse.Namespace) -> "Link":
        key = None
        if args.signing_key:
            try:
                key = read_key_file(args.signing_key)
            except SigningKeyError as exc:
                raise LinkError(str(exc)) from None
        return cls.open(args.master, source_system=args.source_system, source_component=args.source_component,
                        target_system=args.target_system, timeout_s=args.timeout, signing_key=key)

    def close(self) -> None:
        self.conn.close()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()

    @property
    def mav(self):
        return self.conn.mav

    # -- receiving -------------------------------------------------------------------------
    def heartbeat(self) -> None:
        self._last_hb = time.monotonic()
        self.conn.mav.heartbeat_send(M.MAV_TYPE_GCS, M.MAV_AUTOPILOT_INVALID, 0, 0, M.MAV_STATE_ACTIVE)

    def _maybe_heartbeat(self) -> None:
        if not self.send_heartbeats or time.monotonic() - self._last_hb < HEARTBEAT_PERIOD_S:
            return
        # udpin learns the vehicle's address from its first datagram; until then there is no one to send to
        if getattr(self.conn, "udp_server", False) and not (getattr(self.conn, "clients", None)
                                                             or getattr(self.conn, "last_address", None)):
            return
        try:
            self.heartbeat()
        except OSError:
            pass

    def recv(self, types=None, timeout_s: float = 1.0):
        """The next message of ``types`` from the target vehicle (any sender until one is known), or None."""
        deadline = time.monotonic() + timeout_s
        while True:
            self._maybe_heartbeat()
            left = deadline - time.monotonic()
            if left <= 0 and not self.is_log:
                return None
            msg = self._recv_match(type=types, blocking=not self.is_log, timeout=max(min(left, 0.2), 0.0))
            if msg is None:
                if self.is_log:
                    return None
                continue
            if msg.get_type() == "BAD_DATA":
                continue
            if self.target_system and msg.get_srcSystem() != self.target_system:
                continue
            if not self.signed and msg.get_header().incompat_flags & M.MAVLINK_IFLAG_SIGNED:
                self.heard_signed = True
            self.last[msg.get_type()] = msg
            if msg.get_type() == "STATUSTEXT":
                self._join_text(msg)
            return msg

    def _recv_match(self, **kw):
        if isinstance(self.conn, mavutil.mavtcp):
            # autoreconnect prints "Connection reset or closed by peer" on stdout; a tool's stdout
            # is its answer (``param get X > file``): stderr
            with contextlib.redirect_stdout(sys.stderr):
                return self.conn.recv_match(**kw)
        return self.conn.recv_match(**kw)

    def _join_text(self, msg) -> None:
        """A long STATUSTEXT comes in 50-byte chunks sharing an id, the last one shorter. The
        message of the last chunk is given the whole text, the others an empty one, so every
        reader of ``msg.text`` sees each text once and whole (the raw bytes are untouched)."""
        text = msg.text.rstrip("\x00") if isinstance(msg.text, str) else msg.text
        chunk_id = getattr(msg, "id", 0)
        if not chunk_id:
            self.last_text = text
            return
        parts = self._chunks.setdefault(chunk_id, [])
        parts.append(text)
        if len(text.encode("utf-8", "replace")) < 50:
            msg.text = self.last_text = "".join(self._chunks.pop(chunk_id))
        else:
            msg.text = ""

    def wait(self, predicate, types=None, timeout_s: float | None = None, what: str = "a reply"):
        timeout_s = self.timeout_s if timeout_s is None else timeout_s
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline:
            msg = self.recv(types, timeout_s=min(1.0, max(deadline - time.monotonic(), 0.01)))
            if msg is not None and predicate(msg):
                return msg
            if msg is None and self.is_log and self.conn_exhausted():
                break
        raise LinkTimeout(f"timed out after {timeout_s:g} s waiting for {what}{self.signing_hint()}")

    def signing_hint(self) -> str:
        """Why a signing vehicle may not have answered (empty when that is not the reason)."""
        if self.heard_signed and not self.signed:
            return " (the vehicle signs its messages and ignores unsigned ones: give --signing-key FILE)"
        return ""

    def conn_exhausted(self) -> bool:
        f = getattr(self.conn, "f", None)
        try:
            return f is not None and f.tell() >= getattr(self.conn, "data_len", float("inf"))
        except (OSError, ValueError):
            return True

    def wait_heartbeat(self, timeout_s: float | None = None):
        """Wait for an autopilot; adopt its system id if none was given."""
        timeout_s = self.timeout_s if timeout_s is None else timeout_s
        deadline = time.monotonic() + timeout_s
        if isinstance(self.conn, mavutil.mavudp) and not self.conn.udp_server:
            self.heartbeat()     # udpout/tcp: the vehicle learns of us from our first datagram
        while time.monotonic() < deadline:
            msg = self._recv_match(type="HEARTBEAT", blocking=not self.is_log,
                                   timeout=min(0.5, max(deadline - time.monotonic(), 0.01)))
            self._maybe_heartbeat()
            if msg is None:
                if self.is_log:
                    break
                continue
            if not is_autopilot_heartbeat(msg):
                continue
            if self.target_system and msg.get_srcSystem() != self.target_system:
                continue
            self.target_system = msg.get_srcSystem()
            self.target_component = msg.get_srcComponent()
            self.last["HEARTBEAT"] = msg
            return msg
        who = f"system {self.target_system}" if self.target_system else "any autopilot"
        hint = " (signing on: a vehicle without this key, or signing off, is not heard)" if self.signed else ""
        raise LinkTimeout(f"no heartbeat from {who} within {timeout_s:g} s{hint}")

    # -- commands --------------------------------------------------------------------------
    def command(self, command: int, *params: float, timeout_s: float = 5.0, retries: int = 3,
                use_int: bool = False, frame: int = M.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT, final: bool = True):
        """Send COMMAND_LONG (or COMMAND_INT) and return the final COMMAND_ACK.

        Retries with the confirmation field counting up, as MAVSDK does; IN_PROGRESS acks extend
        the wait until the final result arrives (``final=False``: return the first ack, whatever it says).
        """
        p = [float(x) for x in params] + [0.0] * (7 - len(params))
        for attempt in range(retries):
            if use_int:
                x = 0 if math.isnan(p[4]) else int(round(p[4] * 1e7))
                y = 0 if math.isnan(p[5]) else int(round(p[5] * 1e7))
                self.conn.mav.command_int_send(self.target_system, self.target_component, frame, command, 0, 0,
                                               p[0], p[1], p[2], p[3], x, y, p[6])
            else:
                self.conn.mav.command_long_send(self.target_system, self.target_component, command, attempt, *p)
            deadline = time.monotonic() + timeout_s
            while time.monotonic() < deadline:
                ack = self.recv("COMMAND_ACK", timeout_s=max(deadline - time.monotonic(), 0.01))
                if ack is None or ack.command != command:
                    continue
                if ack.result == M.MAV_RESULT_IN_PROGRESS and final:
                    deadline = time.monotonic() + timeout_s
                    continue
                return ack
        raise LinkTimeout(f"no COMMAND_ACK for command {command} after {retries} tries{self.signing_hint()}")

    def command_ok(self, command: int, *params: float, what: str = "", **kw):
        """:meth:`command`, raising LinkError with the vehicle's reason when it is not ACCEPTED."""
        ack = self.command(command, *params, **kw)
        if ack.result != M.MAV_RESULT_ACCEPTED:
            reason = self.recent_statustext()
            raise LinkError(f"{what or command} refused: {result_name(ack.result)}" + (f" ({reason})" if reason else ""))
        return ack

    def recent_statustext(self, window_s: float = 0.5) -> str:
        """A STATUSTEXT that came with (or just after) a refusal, which says why (chunks joined)."""
        text = self.last_text
        deadline = time.monotonic() + window_s
        while time.monotonic() < deadline:
            msg = self.recv("STATUSTEXT", timeout_s=max(deadline - time.monotonic(), 0.01))
            if msg is not None and msg.text:
                text = msg.text
                break
        return text
