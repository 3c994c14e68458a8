"""The MAVLink mission protocol from the ground side (mavlink.io/en/services/mission.html).

    upload    MISSION_COUNT(n) -> vehicle MISSION_REQUEST_INT(i) (or legacy MISSION_REQUEST)
              -> MISSION_ITEM_INT(i) ... -> vehicle MISSION_ACK (ACCEPTED, or why not)
    download  MISSION_REQUEST_LIST -> MISSION_COUNT(n); MISSION_REQUEST_INT(i) -> MISSION_ITEM_INT(i)
              ... -> MISSION_ACK(ACCEPTED)
    clear     MISSION_CLEAR_ALL -> MISSION_ACK;   set current  DO_SET_MISSION_CURRENT (or MISSION_SET_CURRENT)

The vehicle drives an upload (it asks again for what it lost); the ground side resends
after ``RETRY_S`` of silence, ``MAX_RETRIES`` times, as QGroundControl's PlanManager does:
the MISSION_COUNT while nothing has been asked for, else the item last sent (a duplicate
is ignored by PX4 and, when our last item or the vehicle's ACK was lost, answered with the
ACK again). When the vehicle gives an upload up (MISSION_ACK ERROR: its own retries ran
out) the upload starts over, ``UPLOAD_ATTEMPTS`` times in all. A download re-opens the
transfer with MISSION_REQUEST_LIST on every resend, so it outlives the vehicle's download
timeout, and tries ``DOWNLOAD_RETRIES`` times. A refusal raises :class:`MissionTransferError` with the MAV_MISSION_RESULT name,
the item when one is to blame, and the vehicle's STATUSTEXT explaining it.

Waits end on our monotonic clock or on the vehicle's (``VEHICLE_RETRY_S`` of the
time_boot_ms in its telemetry), whichever comes first: the vehicle's own timeouts run on
its clock, which lockstep at --speed max runs several times faster than ours.
"""
from __future__ import annotations

import time

from gcs_tools.link import result_name
from gcs_tools.mission_log import MissionTransferError, mission_from_log, plain_item
from gcs_tools.mission_model import Mission, command_name, validate_mission
from pymavlink.dialects.v20 import common as mavlink
from quadsitl_common.mission_items import TO_INT_FRAME

M = mavlink

__all__ = ["MissionTransferError", "clear", "download", "mission_from_log", "set_current", "upload"]

RETRY_S = 1.5          # silence before the ground side sends again (QGC's ack timeout is of this order)
VEHICLE_RETRY_S = 1.0  # ... or this much of the vehicle's clock, whichever ends first
MIN_WAIT_S = 0.3       # but never less than this of ours
MAX_RETRIES = 5
# a download item needs its request and its answer through: on a link losing 20 % each way, five
# tries fail one item in 170 and a 30-item download one time in six; ten tries, one in 900 downloads
DOWNLOAD_RETRIES = 10
UPLOAD_ATTEMPTS = 3    # whole uploads, when the vehicle gives one up (MAV_MISSION_ERROR)
STATUSTEXT_WAIT_S = 0.3   # a refusal's STATUSTEXT may trail its MISSION_ACK
HOME_WAIT_S = 1.5


def mission_result_name(code: int) -> str:
    e = M.enums["MAV_MISSION_RESULT"].get(code)
    return e.name if e is not None else f"MAV_MISSION_RESULT {code}"


class _Session:
    """One transfer: who we talk to, and what the vehicle said on the side (STATUSTEXT, home)."""

    def __init__(self, link, what: str, verb: str, mission_type: int = M.MAV_MISSION_TYPE_MISSION):
        if link.is_log:
            raise MissionTransferError(f"cannot {verb} over a .tlog (a recording); give a live --master")
        if not link.target_system:
            link.wait_heartbeat()
        self.link, self.what, self.mission_type = link, what, mission_type
        self.ts, self.tc = link.target_system, link.target_component
        self.warnings: list[str] = []
        self.home_msg = link.last.get("HOME_POSITION")
        self.vehicle_ms = None          # the vehicle's clock (time_boot_ms), when it sends one

    def for_us(self, msg) -> bool:
        """Addressed to this ground station (or broadcast) and about this transfer's mission type."""
        mav = self.link.mav
        if getattr(msg, "target_system", 0) not in (0, mav.srcSystem):
            return False
        if getattr(msg, "target_component", 0) not in (0, mav.srcComponent):
            return False
        return getattr(msg, "mission_type", M.MAV_MISSION_TYPE_MISSION) == self.mission_type

    def note_clock(self, msg) -> None:
        ms = getattr(msg, "time_boot_ms", None)
        if ms is not None and msg.get_srcSystem() == self.ts:
            self.vehicle_ms = ms

    def recv(self, types, window: "_Window"):
        """The next mission message of ``types`` for us before ``window`` ends, else None.

        Reads everything the vehicle sends: STATUSTEXT warnings and HOME_POSITION are kept,
        and any time_boot_ms moves the vehicle clock the window also ends on.
        """
        wanted = set(types)
        while not window.expired(self.vehicle_ms):
            msg = self.link.recv(None, timeout_s=max(min(window.left_s(), 0.2), 0.01))
            if msg is None:
                continue
            self.note_clock(msg)
            kind = msg.get_type()
            if kind == "STATUSTEXT" and msg.severity <= M.MAV_SEVERITY_WARNING:
                self.warnings.append(msg.text)
            elif kind == "HOME_POSITION":
                self.home_msg = msg
            if kind in wanted and (kind in ("STATUSTEXT", "HOME_POSITION") or self.for_us(msg)):
                return msg
        return None

    def refused(self, code: int, item=None) -> MissionTransferError:
        if not self.warnings:          # the reason may come just behind the ACK
            self.recv(["STATUSTEXT"], _Window(STATUSTEXT_WAIT_S, STATUSTEXT_WAIT_S))
        at = f" at item {item.seq} ({command_name(item.command)})" if item is not None else ""
        why = f" ({'; '.join(self.warnings)})" if self.warnings else ""
        return MissionTransferError(f"vehicle refused the {self.what}{at}: {mission_result_name(code)}{why}",
                                    item.seq if item is not None else None)

    def exchange(self, send, accept, types, what: str, tries: int = MAX_RETRIES):
        """``send(attempt)``, then wait for a message ``accept`` turns into a value; resend on silence.

        A MISSION_ACK other than ACCEPTED that ``accept`` does not take ends it with a refusal.
        """
        for attempt in range(tries):
            send(attempt)
            window = _Window()
            while True:
                msg = self.recv([*types, "MISSION_ACK"], window)
                if msg is None:
                    break
                value = accept(msg)
                if value is not None:
                    return value
                if msg.get_type() == "MISSION_ACK" and msg.type != M.MAV_MISSION_ACCEPTED:
                    raise self.refused(msg.type)
        raise MissionTransferError(f"no answer from system {self.ts} to {what} after {tries} tries "
                                   f"of {RETRY_S:g} s")


class _Window:
    """How long to wait for an answer: ``wall_s`` of our clock or ``vehicle_s`` of the vehicle's.

    The vehicle's clock (time_boot_ms of its telemetry) matters because its own timeouts run
    on it: in lockstep at --speed max, PX4's 5 s download timeout passes in about a second of
    ours, so a resend after 1.5 s of wall time would come too late to find the transfer.
    """

    def __init__(self, wall_s: float = RETRY_S, vehicle_s: float = VEHICLE_RETRY_S):
        now = time.monotonic()
        self.wall_end = now + wall_s
        # telemetry queued in the socket while we were busy carries older vehicle times: reading
        # that backlog takes milliseconds, so the vehicle clock counts only after MIN_WAIT_S
        self.vehicle_from = now + min(MIN_WAIT_S, wall_s)
        self.vehicle_ms = vehicle_s * 1000.0
        self.start_ms = None

    def left_s(self) -> float:
        return self.wall_end - time.monotonic()

    def expired(self, vehicle_ms) -> bool:
        if time.monotonic() >= self.wall_end:
            return True
        if vehicle_ms is None:
            return False
        if self.start_ms is None or vehicle_ms < self.start_ms:      # first reading, or a reboot
            self.start_ms = vehicle_ms
        return vehicle_ms - self.start_ms >= self.vehicle_ms and time.monotonic() >= self.vehicle_from


def _addressed(item, ts: int, tc: int, current: int, mission_type: int = M.MAV_MISSION_TYPE_MISSION):
    """A copy of ``item`` addressed to the vehicle (the _INT frame for a mission item; fence
    and rally items keep theirs, as QGC and MAVSDK send MAV_FRAME_GLOBAL)."""
    frame = TO_INT_FRAME.get(item.frame, item.frame) if mission_type == M.MAV_MISSION_TYPE_MISSION else item.frame
    return M.MAVLink_mission_item_int_message(
        ts, tc, item.seq, frame, item.command, current,
        item.autocontinue, item.param1, item.param2, item.param3, item.param4, item.x, item.y, item.z,
        mission_type)


GEO_TYPES = ((M.MAV_MISSION_TYPE_FENCE, "fence", "fence"), (M.MAV_MISSION_TYPE_RALLY, "rally", "rally points"))


def upload(link, mission: Mission, progress=None) -> list[str]:
    """Replace the vehicle's mission with ``mission``; return the warnings the vehicle sent
    about it (STATUSTEXT up to WARNING, e.g. PX4's "first waypoint too far away").

    Every item is checked (:func:`gcs_tools.mission_model.validate_mission`) before anything
    is sent. ``progress(done, total)`` is called as items go out. An empty mission clears.

    Raises
    ------
    MissionFileError
        An item is not valid; nothing was sent.
    MissionTransferError
        The vehicle refused the mission (``vehicle refused the mission: MAV_MISSION_NO_SPACE
        (...)``) or stopped answering; its previous mission stays in force.
    """
    validate_mission(mission)
    warnings = _upload_type(link, mission.items, M.MAV_MISSION_TYPE_MISSION, "mission", progress)
    # the fence and rally points the file has (a .plan's sections), each its own transfer, after
    # the mission as QGroundControl uploads a plan; an empty section leaves the vehicle's as it is
    for kind, attr, what in GEO_TYPES:
        if getattr(mission, attr, None):
            warnings += _upload_type(link, getattr(mission, attr), kind, what, None)
    return warnings


def _upload_type(link, items, mission_type: int, what: str, progress) -> list[str]:
    s = _Session(link, what, f"upload a {what}", mission_type)
    # QGC marks the first item current (PlanManager::writeMissionItems)
    wire = [_addressed(it, s.ts, s.tc, int(it.seq == 0), mission_type) for it in items]
    for attempt in range(UPLOAD_ATTEMPTS):
        code, last = _upload_pass(s, wire, progress)
        if code == M.MAV_MISSION_ACCEPTED:
            # the vehicle checks an accepted mission at once and says so just behind the ACK;
            # what it said before (a failsafe, another client's business) is not about this mission
            s.warnings.clear()
            s.recv([], _Window(STATUSTEXT_WAIT_S, STATUSTEXT_WAIT_S))
            return list(s.warnings)
        # MAV_MISSION_ERROR is the vehicle giving up (its own retries ran out on a lossy link, or
        # it was busy): start over, as a client on a lossy link must. Any other code is a verdict.
        if code != M.MAV_MISSION_ERROR or attempt == UPLOAD_ATTEMPTS - 1:
            raise s.refused(code, items[last] if last is not None else None)
        s.warnings.clear()


def _upload_pass(s: _Session, wire, progress) -> tuple[int, int | None]:
    """One MISSION_COUNT .. MISSION_ACK exchange: (the ACK's code, the item last sent)."""
    link, n = s.link, len(wire)
    sent: set[int] = set()
    last = None                              # the item last sent
    silent = 0                               # resends since the vehicle last asked for something
    link.mav.mission_count_send(s.ts, s.tc, n, s.mission_type)
    window = _Window()
    while True:
        msg = s.recv(["MISSION_REQUEST_INT", "MISSION_REQUEST", "MISSION_ACK"], window)
        if msg is None:
            window = _Window()
            silent += 1
            if silent > MAX_RETRIES:
                at = f"item {last}" if last is not None else "the MISSION_COUNT"
                raise MissionTransferError(f"upload to system {s.ts} stopped: no answer to {at} after "
                                           f"{MAX_RETRIES + 1} sends {RETRY_S:g} s apart")
            if last is None:
                link.mav.mission_count_send(s.ts, s.tc, n, s.mission_type)
            else:
                link.mav.send(wire[last])
            continue
        if msg.get_type() == "MISSION_ACK":
            if msg.type != M.MAV_MISSION_ACCEPTED:
                return msg.type, last
            if n == 0 or len(sent) == n:
                if progress:
                    progress(n, n)
                return msg.type, last
            continue                         # a stale ACK of an earlier transfer
        if msg.seq >= n:
            raise MissionTransferError(f"vehicle asked for item {msg.seq} of a {n}-item mission")
        silent = 0
        window = _Window()
        link.mav.send(wire[msg.seq])         # legacy MISSION_REQUEST is answered with _INT too (PX4 takes it)
        last = msg.seq
        if msg.seq not in sent:
            sent.add(msg.seq)
            if progress:
                progress(len(sent), n)


def download(link, progress=None, geo: bool = False) -> Mission:
    """The vehicle's mission, with its home from HOME_POSITION (None if it sends none);
    ``geo``: its fence and rally points too (for a .plan).

    From a .tlog: the last mission the log shows complete (see :func:`mission_from_log`).
    """
    if link.is_log:
        mission = mission_from_log(link)
        if progress:
            progress(len(mission.items), len(mission.items))
        return mission
    mission = _download_type(link, progress, M.MAV_MISSION_TYPE_MISSION, "mission download")
    if geo:
        for kind, attr, what in GEO_TYPES:
            setattr(mission, attr, _download_type(link, None, kind, f"{what} download").items)
    return mission


def _download_type(link, progress, mission_type: int, what: str) -> Mission:
    s = _Session(link, what, f"download a {what.split()[0]}", mission_type)
    mav = link.mav
    def request_list():
        mav.mission_request_list_send(s.ts, s.tc, mission_type)

    count = s.exchange(lambda attempt: request_list(),
                       lambda m: m.count if m.get_type() == "MISSION_COUNT" else None,
                       ["MISSION_COUNT"], "MISSION_REQUEST_LIST", tries=DOWNLOAD_RETRIES)
    items = []
    def request(attempt, seq):
        # a vehicle drops a download after a few seconds of its own clock without a request (PX4:
        # 5 s), which lockstep at --speed max passes in well under our RETRY_S: open it again
        if attempt:
            request_list()
        mav.mission_request_int_send(s.ts, s.tc, seq, mission_type)

    def item_or_change(m, seq):
        if m.get_type() == "MISSION_COUNT":
            if m.count != count:
                raise MissionTransferError(f"the vehicle's mission changed during the download "
                                           f"({count} items, now {m.count}); download again")
            return None
        return m if m.get_type() != "MISSION_ACK" and m.seq == seq else None

    for seq in range(count):
        msg = s.exchange(lambda attempt, seq=seq: request(attempt, seq),
                         lambda m, seq=seq: item_or_change(m, seq),
                         ["MISSION_ITEM_INT", "MISSION_ITEM", "MISSION_COUNT"], f"the request for item {seq}",
                         tries=DOWNLOAD_RETRIES)
        items.append(plain_item(msg))
        if progress:
            progress(seq + 1, count)
    mav.mission_ack_send(s.ts, s.tc, M.MAV_MISSION_ACCEPTED, mission_type)
    if mission_type != M.MAV_MISSION_TYPE_MISSION:
        return Mission(items)
    if count == 0 and progress:
        progress(0, 0)
    if s.home_msg is None:            # PX4 sends HOME_POSITION on change; ask for it once
        mav.command_long_send(s.ts, s.tc, M.MAV_CMD_REQUEST_MESSAGE, 0, M.MAVLINK_MSG_ID_HOME_POSITION,
                              0, 0, 0, 0, 0, 0)
        _wait_home(s)
    home = None
    if s.home_msg is not None and (s.home_msg.latitude or s.home_msg.longitude):
        h = s.home_msg
        home = (h.latitude / 1e7, h.longitude / 1e7, h.altitude / 1000.0)
    return Mission(items, home)


def _wait_home(s: _Session) -> None:
    s.recv(["HOME_POSITION"], _Window(HOME_WAIT_S, HOME_WAIT_S))


def clear(link) -> None:
    """Remove the vehicle's mission (MISSION_CLEAR_ALL)."""
    s = _Session(link, "mission clear", "clear a mission")
    s.exchange(lambda attempt: link.mav.mission_clear_all_send(s.ts, s.tc, M.MAV_MISSION_TYPE_MISSION),
               lambda m: True if m.type == M.MAV_MISSION_ACCEPTED else None, [], "MISSION_CLEAR_ALL")


def set_current(link, seq: int) -> None:
    """Make item ``seq`` the next one flown: MAV_CMD_DO_SET_MISSION_CURRENT, or the older
    MISSION_SET_CURRENT message where the command is unsupported (confirmed by MISSION_CURRENT)."""
    s = _Session(link, "current item", "set the current item")
    ack = link.command(M.MAV_CMD_DO_SET_MISSION_CURRENT, seq)
    if ack.result == M.MAV_RESULT_ACCEPTED:
        return
    if ack.result != M.MAV_RESULT_UNSUPPORTED:
        reason = link.recent_statustext()
        raise MissionTransferError(f"vehicle refused item {seq} as current: {result_name(ack.result)}"
                                   + (f" ({reason})" if reason else ""))
    s.exchange(lambda attempt: link.mav.mission_set_current_send(s.ts, s.tc, seq),
               lambda m: True if m.get_type() == "MISSION_CURRENT" and m.seq == seq else None,
               ["MISSION_CURRENT"], "MISSION_SET_CURRENT")
