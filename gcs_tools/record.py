"""``quadsitl record OUT.tlog``: record everything the vehicle sends into a standard .tlog.

    quadsitl record flight.tlog --duration 60
    quadsitl record flight.tlog --until-disarmed --master udpin:0.0.0.0:14550
    quadsitl record flight.tlog --no-truth          # only the default streams

Each record is an 8-byte big-endian microsecond wall-clock stamp and the raw MAVLink frame,
as MAVProxy and QGroundControl write it, so pymavlink, MAVExplorer and ``quadsitl inspect``
read it back. With ``--truth`` (the default) the vehicle is asked with
MAV_CMD_SET_MESSAGE_INTERVAL for the plant's truth (HIL_STATE_QUATERNION, relayed by the
firmware) and the controller's reference (POSITION_TARGET_LOCAL_NED) at 50 Hz, so reports can
compare estimate, truth and reference; a vehicle that refuses is warned about, not an error.
Stops after ``--duration`` seconds (wall), on Ctrl-C or SIGTERM (the file is flushed and
closed either way), or with ``--until-disarmed`` once the vehicle has armed and disarmed.

:class:`Recorder` is the same machinery for other commands (``quadsitl fly`` records while it
drives the vehicle).
"""
from __future__ import annotations

import argparse
import signal
import sys
import threading
import time
from dataclasses import dataclass
from pathlib import Path

from gcs_tools import telemetry as tm
from gcs_tools.link import Link, LinkError, add_connection_args, result_name

M = tm.M

# what --truth asks for: message id -> interval [us] (50 Hz of vehicle time)
# what a flight report needs at 50 Hz: truth, the reference, and the motor outputs (IADu is
# rate-dependent, and the default 5 Hz SERVO_OUTPUT_RAW understates it)
TRUTH_STREAMS_US = {M.MAVLINK_MSG_ID_HIL_STATE_QUATERNION: 20_000,
                    M.MAVLINK_MSG_ID_POSITION_TARGET_LOCAL_NED: 20_000,
                    M.MAVLINK_MSG_ID_SERVO_OUTPUT_RAW: 20_000,
                    M.MAVLINK_MSG_ID_ATTITUDE_TARGET: 20_000}
FLUSH_PERIOD_S = 1.0        # a killed recorder loses at most this much (and leaves a readable file)


@dataclass
class RecordSummary:
    path: Path
    messages: int
    bytes: int
    bad_data: int
    duration_s: float


def message_name(msgid: int) -> str:
    cls = M.mavlink_map.get(msgid)
    return cls.msgname if cls is not None else str(msgid)


def request_streams(link: Link, intervals_us: dict[int, int], timeout_s: float = 2.0) -> dict[str, str]:
    """MAV_CMD_SET_MESSAGE_INTERVAL for each message; {message name: ACK result name or 'NO_ACK'}."""
    results = {}
    for msgid, interval in intervals_us.items():
        try:
            ack = link.command(M.MAV_CMD_SET_MESSAGE_INTERVAL, msgid, interval, timeout_s=timeout_s, retries=2)
            results[message_name(msgid)] = result_name(ack.result)
        except LinkError:
            results[message_name(msgid)] = "NO_ACK"
    return results


class Recorder:
    """Write every frame one :class:`~gcs_tools.link.Link` receives to a .tlog.

    A hook on the pymavlink connection sees each frame parsed, whoever reads the link, so
    there are two ways to use it:

    * the caller keeps reading the link (``link.recv``, ``link.command``) and the recorder
      writes what passes; :meth:`poll` reads one message when nobody else does;
    * ``start(thread=True)``: a thread of the recorder reads the link until :meth:`stop`.
      Use this only on a link no one else reads (e.g. ``quadsitl fly`` drives the vehicle on
      the API port and records the GCS port): a pymavlink connection is not thread-safe.

    >>> rec = Recorder(Link.open("udpin:0.0.0.0:14550"), "flight.tlog").start(thread=True)
    >>> ...                                   # fly
    >>> print(rec.stop().messages)
    """

    def __init__(self, link: Link, path: str | Path, *, overwrite: bool = False):
        self.link = link
        self.path = Path(path)
        self.overwrite = overwrite
        self.messages = 0
        self.bytes = 0
        self.bad_data = 0
        self.stream_results: dict[str, str] = {}
        self._restored = False
        self._prev_send = (None, (), {})
        self._f = None
        self._lock = threading.Lock()
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None
        self._started_s = 0.0
        self._flushed_s = 0.0
        self.error: BaseException | None = None

    # -- life cycle ------------------------------------------------------------------------
    def start(self, *, thread: bool = False, truth: bool = False) -> "Recorder":
        """Open the file and start recording; ``truth``: ask for :data:`TRUTH_STREAMS_US` first."""
        if self.path.exists() and not self.overwrite:
            raise FileExistsError(f"{self.path} exists (not overwritten)")
        self._f = open(self.path, "wb")
        self._started_s = self._flushed_s = time.monotonic()
        self.link.conn.message_hooks.append(self._on_message)
        # what we send is logged too, as MAVProxy and QGC do (a mission upload reads back from the log)
        mav = self.link.conn.mav
        self._prev_send = (mav.send_callback, mav.send_callback_args, mav.send_callback_kwargs)
        mav.set_send_callback(self._on_sent)
        if truth:
            self.stream_results = request_streams(self.link, TRUTH_STREAMS_US)
        if thread:
            self._thread = threading.Thread(target=self._run, name=f"record {self.path.name}", daemon=True)
            self._thread.start()
        return self

    def poll(self, timeout_s: float = 0.2):
        """Read (and so record) the next message of the link, or None after ``timeout_s``."""
        return self.link.recv(None, timeout_s=timeout_s)

    def stop(self) -> RecordSummary:
        """Stop, flush and close; safe to call twice."""
        self._stop.set()
        if self._thread is not None and self._thread is not threading.current_thread():
            self._thread.join(timeout=5.0)
        if self.stream_results and not self._restored:
            self._restored = True           # leave the vehicle's stream rates as we found them
            for msgid in TRUTH_STREAMS_US:
                try:
                    self.link.mav.command_long_send(self.link.target_system, self.link.target_component,
                                                    M.MAV_CMD_SET_MESSAGE_INTERVAL, 0, msgid, 0, 0, 0, 0, 0, 0)
                except OSError:
                    pass
        hooks = self.link.conn.message_hooks
        if self._on_message in hooks:
            hooks.remove(self._on_message)
        mav = self.link.conn.mav
        if mav.send_callback == self._on_sent:
            cb, cb_args, cb_kwargs = self._prev_send
            mav.send_callback, mav.send_callback_args, mav.send_callback_kwargs = cb, cb_args, cb_kwargs
        with self._lock:
            if self._f is not None:
                self._f.close()
                self._f = None
        return RecordSummary(self.path, self.messages, self.bytes, self.bad_data,
                             time.monotonic() - self._started_s)

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.stop()

    # -- internals -------------------------------------------------------------------------
    def _run(self) -> None:
        try:
            while not self._stop.is_set():
                self.poll(0.2)
        except BaseException as exc:       # reported to the owner through .error, not lost in a thread
            self.error = exc

    def _on_sent(self, msg, *_args, **_kwargs) -> None:
        self._on_message(None, msg)

    def _on_message(self, _conn, msg) -> None:
        if msg.get_type() == "BAD_DATA":     # MAVProxy does not log unparsable bytes either
            self.bad_data += 1
            return
        with self._lock:
            if self._f is None:
                return
            buf = msg.get_msgbuf()
            tm.write_tlog_record(self._f, msg, time.time())    # a tlog stamps wall time (UNIX us)
            self.messages += 1
            self.bytes += 8 + len(buf)
            now = time.monotonic()
            if now - self._flushed_s >= FLUSH_PERIOD_S:
                self._f.flush()
                self._flushed_s = now


class TlogRecorder:
    """Record what a bare pymavlink connection receives into a .tlog, as MAVProxy does (pymavlink's
    own ``setup_logfile`` only records on serial/TCP links, not on ``udpin``: ``mavudp.recv_msg``
    never writes it); :class:`Recorder` is the same for a :class:`~gcs_tools.link.Link`.

    Each record is the 8-byte big-endian wall-clock time in microseconds then the message
    bytes. Use as a context manager, or call :meth:`close`::

        with TlogRecorder(gcs.conn, "flight.tlog"):
            ...fly...
    """

    def __init__(self, conn, path):
        self.conn = conn
        self.file = open(path, "wb")
        conn.message_hooks.append(self._hook)

    def _hook(self, conn, msg) -> None:
        if msg.get_type() == "BAD_DATA" or self.file.closed:
            return
        tm.write_tlog_record(self.file, msg, time.time())     # a tlog stamps wall time (UNIX us)

    def close(self) -> None:
        if self._hook in self.conn.message_hooks:
            self.conn.message_hooks.remove(self._hook)
        self.file.close()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()


class DisarmWatch:
    """True once the target vehicle has been seen armed and then disarmed."""

    def __init__(self, sysid: int):
        self.sysid = sysid
        self.was_armed = False
        self.done = False

    def update(self, msg) -> bool:
        if msg is not None and tm.is_autopilot_heartbeat(msg) and msg.get_srcSystem() == self.sysid:
            if tm.is_armed(msg):
                self.was_armed = True
            elif self.was_armed:
                self.done = True
        return self.done


# -- command line --------------------------------------------------------------------------
def add_arguments(ap: argparse.ArgumentParser) -> None:
    ap.add_argument("out", help="the .tlog to write")
    add_connection_args(ap, reads_logs=False)
    ap.add_argument("--duration", type=float, default=None, help="stop after this many seconds (wall)")
    ap.add_argument("--until-disarmed", action="store_true",
                    help="stop once the vehicle has armed and disarmed again")
    ap.add_argument("--truth", action=argparse.BooleanOptionalAction, default=True,
                    help="ask for HIL_STATE_QUATERNION (truth) and POSITION_TARGET_LOCAL_NED at 50 Hz (default on)")
    ap.add_argument("--force", action="store_true", help="overwrite OUT if it exists")


def run(args, prog: str = "quadsitl record") -> int:
    out = Path(args.out)
    if out.suffix.lower() != ".tlog":
        print(f"{prog}: error: {out} should end in .tlog (the format written)", file=sys.stderr)
        return 2
    if args.duration is not None and args.duration <= 0:
        print(f"{prog}: error: --duration must be > 0 s, not {args.duration:g}", file=sys.stderr)
        return 2
    if out.exists() and not args.force:
        print(f"{prog}: error: {out} exists; use --force to overwrite it", file=sys.stderr)
        return 1
    if not out.parent.is_dir():
        print(f"{prog}: error: no such directory: {out.parent}", file=sys.stderr)
        return 1
    if tm.is_tlog_path(args.master):
        print(f"{prog}: error: --master {args.master} is a file; record needs a live link", file=sys.stderr)
        return 1
    stopping = threading.Event()
    old_term = signal.signal(signal.SIGTERM, lambda *_: stopping.set())
    try:
        link = Link.from_args(args)
    except LinkError as exc:
        signal.signal(signal.SIGTERM, old_term)
        print(f"{prog}: error: {exc}", file=sys.stderr)
        return 1
    rec = Recorder(link, out, overwrite=args.force)
    try:
        rec.start()                     # before the heartbeat wait, so that heartbeat is in the log too
    except OSError as exc:
        signal.signal(signal.SIGTERM, old_term)
        link.close()
        print(f"{prog}: error: cannot write {out}: {exc.strerror or exc}", file=sys.stderr)
        return 1
    try:
        hb = _wait_vehicle(link, args.timeout, stopping)
        if hb is not None:
            print(f"recording system {hb.get_srcSystem()} from {args.master} to {out}", flush=True)
            if args.truth:
                _ask_truth(rec, link, prog)
            _record_until(rec, link, args, stopping)
    except KeyboardInterrupt:
        pass
    except LinkError as exc:
        summary = rec.stop()
        if summary.messages == 0:
            out.unlink(missing_ok=True)        # an empty log is no record of anything
            print(f"{prog}: error: {exc} (nothing recorded)", file=sys.stderr)
        else:
            print(f"{prog}: error: {exc} ({summary.messages} messages kept in {out})", file=sys.stderr)
        return 1
    finally:
        signal.signal(signal.SIGTERM, old_term)
        summary = rec.stop()
        link.close()
    if summary.messages == 0:
        out.unlink(missing_ok=True)
        print("stopped before the vehicle was heard: nothing recorded")
        return 0
    print(f"recorded {summary.messages} messages ({summary.bytes} bytes) in {summary.duration_s:.1f} s to {out}"
          + (f"; {summary.bad_data} unparsable frames dropped" if summary.bad_data else ""))
    return 0


def _wait_vehicle(link: Link, timeout_s: float, stopping: threading.Event):
    """The vehicle's first HEARTBEAT, in short waits so SIGTERM is honoured; None if stopped first."""
    deadline = time.monotonic() + timeout_s
    while not stopping.is_set():
        try:
            return link.wait_heartbeat(timeout_s=max(min(0.5, deadline - time.monotonic()), 0.01))
        except LinkError:
            if time.monotonic() >= deadline:
                who = f"system {link.target_system}" if link.target_system else "any autopilot"
                raise LinkError(f"no heartbeat from {who} within {timeout_s:g} s") from None
    return None


def _ask_truth(rec: Recorder, link: Link, prog: str) -> None:
    """Ask for truth and reference; report each ACK, warn (not fail) on a refusal."""
    rec.stream_results = request_streams(link, TRUTH_STREAMS_US)
    print("streams asked for at 50 Hz: " + ", ".join(f"{name} {result.removeprefix('MAV_RESULT_')}"
                                                      for name, result in rec.stream_results.items()), flush=True)
    for name, result in rec.stream_results.items():
        if result != "MAV_RESULT_ACCEPTED":     # an older firmware, or another autopilot: not fatal
            print(f"{prog}: warning: vehicle did not stream {name}: {result}", file=sys.stderr)


def _record_until(rec: Recorder, link: Link, args, stopping: threading.Event) -> None:
    deadline = None if args.duration is None else time.monotonic() + args.duration
    disarm = DisarmWatch(link.target_system) if args.until_disarmed else None
    while not stopping.is_set():
        left = 0.2 if deadline is None else min(0.2, deadline - time.monotonic())
        if left <= 0:
            return
        msg = rec.poll(left)
        if disarm is not None and disarm.update(msg):
            print("vehicle armed and disarmed: stopping", flush=True)
            return


def register(sub) -> None:
    ap = sub.add_parser("record", help="record the vehicle's telemetry to a .tlog",
                        description=__doc__.replace("``", ""), formatter_class=argparse.RawDescriptionHelpFormatter)
    add_arguments(ap)
    ap.set_defaults(func=run)
