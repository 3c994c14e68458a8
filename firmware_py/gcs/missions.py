"""The MAVLink mission protocol (mavlink.io/en/services/mission.html), as PX4's MavlinkMissionManager.

    upload    GCS MISSION_COUNT(n) -> vehicle MISSION_REQUEST_INT(0) -> GCS MISSION_ITEM_INT(0) -> ...
              -> MISSION_REQUEST_INT(n-1) -> MISSION_ITEM_INT(n-1) -> vehicle MISSION_ACK(ACCEPTED)
    download  GCS MISSION_REQUEST_LIST -> vehicle MISSION_COUNT(n); GCS MISSION_REQUEST_INT(i)
              (or legacy MISSION_REQUEST) -> vehicle MISSION_ITEM_INT(i) ...; GCS MISSION_ACK
    clear     MISSION_CLEAR_ALL -> MISSION_ACK;  set current  MISSION_SET_CURRENT -> MISSION_CURRENT

The vehicle drives an upload: a request not answered within `RETRY_TIMEOUT_US` of the firmware
clock (sim time) is sent again, `MAX_TRIES` times in all, then the upload ends with MISSION_ACK
ERROR. Items are checked as they arrive (mission_checks.py); the first bad one ends the upload
with an ACK code that says what is wrong, plus a STATUSTEXT. The mission in force changes only
when the last item is accepted and stored. The three mission types are served alike (PX4):
MISSION, FENCE and RALLY, each uploaded, downloaded and cleared on its own, stored together
(mission_store.py) and handed to navigation (mission_geo.py: fence and rally checks).

Partners: one upload at a time (PX4: another client's MISSION_COUNT meanwhile gets MISSION_ACK
ERROR), but a download per client (link, sysid, compid), of the mission as it was when asked: no
other transfer blocks it (PX4 ignores it while busy). A stored mission is announced on every link
by MISSION_CURRENT (its new total).

Where PX4 is stricter, lossy links win (each deviation is marked "PX4:"): a download answers a
request for any seq (PX4 aborts on one that is neither the next nor the last), a repeated
MISSION_COUNT from the uploading client re-sends the current request whatever item the
upload is at, and stale items arriving after an upload are ignored.

This room speaks only the protocol and keeps the store. A mission that passes the checks is
stored and handed to navigation (``navigator.load_mission``; boot's stored mission too), a
MISSION_SET_CURRENT becomes ``navigator.set_mission_current``; the mission being flown, its
current item, the items reached and the state and mode MISSION_CURRENT carries are navigation's
(``navigator.mission``, navigation/mission.py), read here and never written. Which commands an
upload may hold is the navigator's table (``navigation.mission_commands.COMMANDS``).
"""
from __future__ import annotations

from typing import Callable, Protocol

from quadsitl_common import mission_items as mi
from quadsitl_common.mavlink_udp import mavlink

from ..navigation.mission import Mission
from ..storage.mission_store import LoadReport, MissionItem, MissionStoreError
from .mission_checks import check_item, item_from_message
from .mission_geo import LABELS, NAMES, check_geo_plan, geo_item_from_message, hand_over
from .mission_transfer import Transfer as _Transfer, client_ids as _ids, client_key as _key

__all__ = ["MissionItem", "MissionNavigator", "MissionService"]

M = mavlink
FLOAT_FRAME = mi.TO_FLOAT_FRAME     # the float frames a legacy MISSION_ITEM carries for our _INT frames
RETRY_TIMEOUT_US = 250_000            # per request, firmware clock
MAX_TRIES = 5                         # requests of one item before the upload is given up
DOWNLOAD_TIMEOUT_US = 5_000_000       # PX4's MAVLINK_MISSION_PROTOCOL_TIMEOUT_DEFAULT: client gone
CURRENT_PERIOD_US = 1_000_000         # MISSION_CURRENT broadcast, 1 Hz
REACHED_REPEATS = 10                  # PX4 repeats the last MISSION_ITEM_REACHED 10 times at 1 Hz
UINT16_MAX = 65535
MAX_DOWNLOADS = 8                     # downloads kept at once; beyond, the one idle longest ends

_CURRENT_FIELDS = set(M.MAVLink_mission_current_message.fieldnames)
MISSION, FENCE, RALLY = M.MAV_MISSION_TYPE_MISSION, M.MAV_MISSION_TYPE_FENCE, M.MAV_MISSION_TYPE_RALLY


class MissionNavigator(Protocol):
    """What the mission service hands to and reads of navigation (navigation.commander.Commander)."""
    mission: Mission                  # read only: items, current, state, mode, last_reached, reached_serial

    def load_mission(self, items, current_seq: int = 0) -> None: ...
    def set_mission_current(self, seq: int, reset: bool = False) -> object: ...


class MissionService:
    """Mission upload/download/clear/set-current on the GCS links, backed by a mission store.

    Time is the `now` [us] GcsServices passes in from the HAL clock (sim time in lockstep).

    Parameters
    ----------
    store : EepromMissionStore or DatamanStore
        Has `board`, `capacity` (items), `load()` and `save(items)`.
    navigator : MissionNavigator
        Flies the mission: given the stored one at once, every accepted upload after.
    system_id, component_id : int
        Ours; messages for other targets are ignored.
    notify : callable(severity, text)
        STATUSTEXT to the ground (e.g. `Vehicle.notify`).
    """

    def __init__(self, store, navigator: MissionNavigator, *, system_id: int,
                 component_id: int = M.MAV_COMP_ID_AUTOPILOT1,
                 notify: Callable[[int, str], None] = lambda severity, text: None) -> None:
        self.store = store
        self.navigator = navigator
        self.sysid, self.compid = system_id, component_id
        self.notify = notify
        self._upload: _Transfer | None = None
        self._downloads: dict[tuple, _Transfer] = {}     # (id(link), sysid, compid) -> download
        self._last_upload: _Transfer | None = None
        self._current_sent: int | None = None     # the seq of the last MISSION_CURRENT
        self._reached_serial = navigator.mission.reached_serial   # reaches already announced
        self._reached: int | None = None
        self._reached_left = 0
        self._announce = True             # send MISSION_CURRENT (and ITEM_REACHED) at the next update
        self._next_current_us = 0
        self._geo_ok = hasattr(store, "free")     # a store that keeps fence and rally points
        self.geo: dict[int, tuple] = {FENCE: (), RALLY: ()}   # in force; navigation has a copy
        self.load_report, self.load_problem = self._load()

    # ------------------------------------------------------------------ navigation's mission, read
    @property
    def mission(self) -> tuple[MissionItem, ...]:
        return self.navigator.mission.items

    @property
    def current(self) -> int:
        return self.navigator.mission.current

    def items_of(self, mission_type: int) -> tuple:
        return self.mission if mission_type == MISSION else self.geo.get(mission_type, ())

    def handlers(self) -> dict[str, Callable]:
        """MAVLink message name -> handler(link_state, msg, now_us), for GcsServices."""
        return {"MISSION_COUNT": self.handle_mission_count,
                "MISSION_ITEM_INT": self.handle_mission_item,
                "MISSION_ITEM": self.handle_mission_item,
                "MISSION_REQUEST_LIST": self.handle_mission_request_list,
                "MISSION_REQUEST_INT": self.handle_mission_request,
                "MISSION_REQUEST": self.handle_mission_request,
                "MISSION_ACK": self.handle_mission_ack,
                "MISSION_CLEAR_ALL": self.handle_mission_clear_all,
                "MISSION_SET_CURRENT": self.handle_mission_set_current}

    # ------------------------------------------------------------------ every tick
    def update(self, links, now: int) -> None:
        """Retries and timeouts of a transfer; MISSION_CURRENT at 1 Hz and on change."""
        up = self._upload
        if up is not None and now - up.last_us >= RETRY_TIMEOUT_US:
            if up.tries >= MAX_TRIES:
                self._upload = None
                self._ack(up.ls, up.ids, M.MAV_MISSION_ERROR, up.mission_type)
                self.notify(M.MAV_SEVERITY_WARNING, f"Mission upload timed out at item {up.next_seq}; "
                                                    f"old mission kept")
            else:
                self._request(up, now)
        for key, dl in list(self._downloads.items()):
            if now - dl.last_us >= DOWNLOAD_TIMEOUT_US:
                del self._downloads[key]      # the client went away (it drives a download)
        progress = self.navigator.mission
        if progress.reached_serial != self._reached_serial:
            # an item reached: MISSION_ITEM_REACHED now and with the next ten MISSION_CURRENTs
            self._reached_serial = progress.reached_serial
            self._reached, self._reached_left = progress.last_reached, REACHED_REPEATS + 1
            self._announce = True
        if self._announce or now >= self._next_current_us or progress.current != self._current_sent:
            self._announce = False
            self._current_sent = progress.current
            self._next_current_us = now + CURRENT_PERIOD_US
            for ls in links:
                ls.link.send(self._mission_current(ls.mav).pack(ls.mav))
                if self._reached is not None and self._reached_left > 0:
                    ls.link.send(ls.mav.mission_item_reached_encode(self._reached).pack(ls.mav))
            self._reached_left = max(0, self._reached_left - 1)

    # ------------------------------------------------------------------ handlers
    def handle_mission_count(self, ls, msg, now: int) -> None:
        if not self._for_us(msg):
            return
        ids = _ids(msg)
        up = self._upload
        if up is not None:
            if not self._same(up, ls, ids):
                self._busy(ls, ids, msg.mission_type, "upload")
                return
            if (msg.count, msg.mission_type) == (up.count, up.mission_type):
                up.tries = 0                  # our request was lost, or the COUNT was repeated
                self._request(up, now)
                return
            self._upload = None               # the client started over with another mission
        self._downloads.pop(_key(ls, ids), None)   # others' downloads go on with their snapshot
        kind = msg.mission_type
        if kind not in (MISSION, FENCE, RALLY) or (kind != MISSION and not self._geo_ok):
            if msg.count:
                self.notify(M.MAV_SEVERITY_WARNING, f"Mission type {kind} not supported")
            self._ack(ls, ids, M.MAV_MISSION_UNSUPPORTED if msg.count else M.MAV_MISSION_ACCEPTED, kind)
            return
        free = self.store.free(kind) if self._geo_ok else self.store.capacity
        if msg.count > free:
            beside = "" if free == self.store.capacity else " beside what is stored"
            self.notify(M.MAV_SEVERITY_WARNING, f"{LABELS[kind]} rejected: {msg.count} {NAMES[kind]}, "
                                                f"the {self.store.board} holds {free}{beside}")
            self._ack(ls, ids, M.MAV_MISSION_NO_SPACE, kind)
            return
        if msg.count == 0:
            self._ack(ls, ids, M.MAV_MISSION_ACCEPTED if self._replace([], 0, kind) else M.MAV_MISSION_ERROR,
                      kind)
            return
        self._upload = _Transfer(ls, ids, msg.count, kind)
        self._request(self._upload, now)

    def handle_mission_item(self, ls, msg, now: int) -> None:
        """MISSION_ITEM_INT, or a legacy MISSION_ITEM (float x/y) from an older client."""
        if not self._for_us(msg):
            return
        ids, up = _ids(msg), self._upload
        if up is None or not self._same(up, ls, ids):
            last = self._last_upload
            if up is None and last is not None and self._same(last, ls, ids) and msg.seq < last.count:
                if msg.seq == last.count - 1:    # our final ACK was lost: say it again
                    self._ack(ls, ids, M.MAV_MISSION_ACCEPTED, last.mission_type)
                return                           # PX4: ERROR; a stale duplicate is harmless here
            self._ack(ls, ids, M.MAV_MISSION_ERROR, msg.mission_type)
            if up is None:
                self.notify(M.MAV_SEVERITY_WARNING, "Mission item ignored: no upload in progress")
            return
        if msg.mission_type != up.mission_type:
            return self._abort(up, M.MAV_MISSION_ERROR, f"item {msg.seq} of mission type {msg.mission_type}")
        if msg.seq >= up.count:
            return self._abort(up, M.MAV_MISSION_INVALID_SEQUENCE,
                               f"item {msg.seq} beyond the announced {up.count}")
        if msg.seq < up.next_seq:
            return                               # a duplicate of an item we have
        if msg.seq > up.next_seq:
            self._request(up, now)               # out of sequence: ask again for the one we need
            return
        item, code, reason = item_from_message(msg, up.count) if up.mission_type == MISSION else \
            geo_item_from_message(msg, up.mission_type)
        if item is None:
            return self._abort(up, code, f"item {msg.seq} {reason}")
        up.items.append(item)
        if msg.current:
            up.current_seq = msg.seq
        up.next_seq += 1
        up.tries = 0
        if up.next_seq < up.count:
            self._request(up, now)
            return
        code, reason = check_geo_plan(up.items, up.mission_type)
        if code != M.MAV_MISSION_ACCEPTED:
            return self._abort(up, code, reason)
        self._upload, self._last_upload = None, up
        ok = self._replace(up.items, up.current_seq, up.mission_type)
        self._ack(ls, ids, M.MAV_MISSION_ACCEPTED if ok else M.MAV_MISSION_ERROR, up.mission_type)

    def handle_mission_request_list(self, ls, msg, now: int) -> None:
        if not self._for_us(msg):
            return
        ids, kind = _ids(msg), msg.mission_type
        if kind not in (MISSION, FENCE, RALLY):
            ls.link.send(ls.mav.mission_count_encode(*ids, 0, kind).pack(ls.mav))
            return
        if self._upload is not None and self._same(self._upload, ls, ids):
            self.notify(M.MAV_SEVERITY_INFO, "Mission download request ignored, transfer active")
            return
        key = _key(ls, ids)
        self._downloads.pop(key, None)
        items = self.items_of(kind)
        if items:
            if len(self._downloads) >= MAX_DOWNLOADS:
                idle = min(self._downloads, key=lambda k: self._downloads[k].last_us)
                del self._downloads[idle]
            self._downloads[key] = _Transfer(ls, ids, len(items), kind, snapshot=items, last_us=now)
        ls.link.send(ls.mav.mission_count_encode(*ids, len(items), kind).pack(ls.mav))

    def handle_mission_request(self, ls, msg, now: int) -> None:
        """MISSION_REQUEST_INT is answered with MISSION_ITEM_INT; the legacy MISSION_REQUEST with
        a float MISSION_ITEM in degrees and the float frame, as PX4 does (its _int_mode)."""
        if not self._for_us(msg):
            return
        ids = _ids(msg)
        dl = self._downloads.get(_key(ls, ids))
        if dl is None or msg.mission_type != dl.mission_type:
            return                      # no download from this client: ignored, as PX4 does
        if msg.seq >= dl.count:
            del self._downloads[_key(ls, ids)]
            self._ack(ls, ids, M.MAV_MISSION_INVALID_SEQUENCE, dl.mission_type)
            return
        dl.last_us = now
        it = dl.snapshot[msg.seq]
        current = int(it.seq == self.current and dl.mission_type == MISSION)
        if msg.get_type() == "MISSION_REQUEST":
            frame = FLOAT_FRAME.get(it.frame, it.frame)
            ls.link.send(ls.mav.mission_item_encode(
                *ids, it.seq, frame, it.command, current, int(it.autocontinue), *it.params, it.x, it.y,
                it.z, dl.mission_type).pack(ls.mav))
            return
        ls.link.send(ls.mav.mission_item_int_encode(
            *ids, it.seq, it.frame, it.command, current, int(it.autocontinue),
            *it.params, it.x_wire, it.y_wire, it.z, dl.mission_type).pack(ls.mav))

    def handle_mission_ack(self, ls, msg, now: int) -> None:
        if not self._for_us(msg):
            return
        ids = _ids(msg)
        if self._downloads.pop(_key(ls, ids), None) is not None:
            return                      # download finished (or given up by the client)
        up = self._upload
        if up is not None and self._same(up, ls, ids) and msg.type == M.MAV_MISSION_OPERATION_CANCELLED:
            self._upload = None
            self.notify(M.MAV_SEVERITY_INFO, "Mission upload cancelled; old mission kept")

    def handle_mission_clear_all(self, ls, msg, now: int) -> None:
        if not self._for_us(msg):
            return
        ids = _ids(msg)
        if self._upload is not None and not self._same(self._upload, ls, ids):
            self._busy(ls, ids, msg.mission_type, "upload")
            return
        self._upload = None
        self._downloads.pop(_key(ls, ids), None)
        ok = True
        for kind in (MISSION, FENCE, RALLY):
            if msg.mission_type in (kind, M.MAV_MISSION_TYPE_ALL) and (kind == MISSION or self._geo_ok):
                ok = self._replace([], 0, kind) and ok
        self._ack(ls, ids, M.MAV_MISSION_ACCEPTED if ok else M.MAV_MISSION_ERROR, msg.mission_type)

    def handle_mission_set_current(self, ls, msg, now: int) -> None:
        if not self._for_us(msg):
            return
        if 0 <= msg.seq < len(self.mission):
            self.navigator.set_mission_current(msg.seq)
        else:
            self.notify(M.MAV_SEVERITY_WARNING, f"Mission item {msg.seq} not in list "
                                                f"({len(self.mission)} items)")
        self._announce = True           # MISSION_CURRENT answers, changed or not

    # ------------------------------------------------------------------ internals
    def _load(self) -> tuple[LoadReport, str]:
        report = self.store.load()
        items, problem = report.items, ""
        for it in items:
            code, reason = check_item(it.frame, it.command, it.params, it.x, it.y, it.z, len(items))
            if code != M.MAV_MISSION_ACCEPTED:
                items, problem = (), f"Stored mission refused: item {it.seq} {reason}; no mission"
                break
        if report.status == "corrupt":
            problem = f"Stored mission corrupt ({report.detail}); no mission"
        elif report.status == "recovered" and not problem:
            problem = f"Stored mission: newest copy damaged, previous mission of {len(items)} items used"
        self.navigator.load_mission(tuple(items))
        for kind, stored in ((FENCE, getattr(report, "fence", ())), (RALLY, getattr(report, "rally", ()))):
            if check_geo_plan(stored, kind)[0] != M.MAV_MISSION_ACCEPTED:
                stored, problem = (), problem or f"Stored {NAMES[kind]} refused; none in force"
            self.geo[kind] = tuple(stored)
            hand_over(self.navigator, kind, stored)
        return report, problem

    def _replace(self, items, current_seq: int, kind: int = MISSION) -> bool:
        """Store `items` as the plan's `kind` and put them in force; False (old kept) if storing fails."""
        try:
            self.store.save(items, kind) if kind != MISSION else self.store.save(items)
        except MissionStoreError as exc:
            self.notify(M.MAV_SEVERITY_ERROR, f"{LABELS[kind]} not stored: {exc}; old one kept")
            return False
        if kind != MISSION:
            self.geo[kind] = tuple(items)
            hand_over(self.navigator, kind, items)
            return True
        self._reached, self._reached_left = None, 0
        self._reached_serial = self.navigator.mission.reached_serial
        self._announce = True
        self.navigator.load_mission(tuple(items), current_seq)
        return True

    def _request(self, up: _Transfer, now: int) -> None:
        up.tries += 1
        up.last_us = now
        up.ls.link.send(up.ls.mav.mission_request_int_encode(*up.ids, up.next_seq, up.mission_type)
                        .pack(up.ls.mav))

    def _abort(self, up: _Transfer, code: int, reason: str) -> None:
        self._upload = None
        self._ack(up.ls, up.ids, code, up.mission_type)
        self.notify(M.MAV_SEVERITY_WARNING, f"Mission rejected: {reason}")

    def _ack(self, ls, ids, code: int, mission_type: int = M.MAV_MISSION_TYPE_MISSION) -> None:
        ls.link.send(ls.mav.mission_ack_encode(*ids, code, mission_type).pack(ls.mav))

    def _busy(self, ls, ids, mission_type: int, what: str) -> None:
        self.notify(M.MAV_SEVERITY_WARNING, f"Mission {what} by another client in progress")
        self._ack(ls, ids, M.MAV_MISSION_ERROR, mission_type)

    def _mission_current(self, mav):
        progress = self.navigator.mission
        n = len(progress.items)
        fields = {"total": n if n else UINT16_MAX,            # PX4: UINT16_MAX when there is none
                  "mission_state": progress.state if n else M.MISSION_STATE_NO_MISSION,
                  "mission_mode": progress.mode}
        return mav.mission_current_encode(progress.current, **{k: v for k, v in fields.items()
                                                             if k in _CURRENT_FIELDS})

    def _for_us(self, msg) -> bool:
        # PX4's CHECK_SYSID_COMPID_MISSION, also taking broadcasts (0)
        return msg.target_system in (0, self.sysid) and \
            msg.target_component in (0, self.compid, M.MAV_COMP_ID_MISSIONPLANNER)

    @staticmethod
    def _same(t: _Transfer, ls, ids) -> bool:
        return t.ls is ls and t.ids == ids

