"""The small answers clients probe for: a ground station's HEARTBEAT (to the commander, whose
data-link-loss failsafe watches it), PING, TIMESYNC, and MAVFTP handed to gcs/ftp.py."""
from __future__ import annotations

from quadsitl_common.mavlink_udp import mavlink

from .ftp import FtpServer
from .router import Handler, LinkState, Router
from .views import CommanderView

M = mavlink


class Probes:
    def __init__(self, router: Router, commander: CommanderView, ftp: FtpServer):
        self.router, self.commander = router, commander
        self.ftp = ftp                          # MAVFTP over its VirtualFiles (none: all FileNotFound)

    def handlers(self) -> dict[str, Handler]:
        return {"HEARTBEAT": self.handle_heartbeat, "PING": self.handle_ping,
                "TIMESYNC": self.handle_timesync, "FILE_TRANSFER_PROTOCOL": self.handle_file_transfer_protocol}

    def handle_heartbeat(self, ls: LinkState, msg, now: int) -> None:
        if msg.type == M.MAV_TYPE_GCS:
            ls.last_gcs_heartbeat_us = now
            self.commander.gcs_heartbeat(now)

    def handle_ping(self, ls: LinkState, msg, now: int) -> None:
        # a request has target 0/0; a PING addressed to us is someone's answer: nothing to do
        if msg.target_system == 0:
            ls.send(ls.mav.ping_encode(msg.time_usec, msg.seq, msg.get_srcSystem(), msg.get_srcComponent()))

    def handle_timesync(self, ls: LinkState, msg, now: int) -> None:
        # tc1 == 0 is a request: answer with our clock (sim time) in ns, echoing ts1
        if msg.tc1 == 0:
            ls.send(ls.mav.timesync_encode(now * 1000, msg.ts1))

    def handle_file_transfer_protocol(self, ls: LinkState, msg, now: int) -> None:
        """MAVFTP (gcs/ftp.py): every reply goes back on this link to the sender, and what the
        server has to say (an upload refused, and why) as STATUSTEXT. Files that are not served,
        MAVProxy's @PARAM/param.pck among them, are NAKed FileNotFound, so MAVProxy falls back
        to PARAM_REQUEST_LIST at once."""
        r = self.router
        if not r.for_our_component(msg):
            return
        src = (msg.get_srcSystem(), msg.get_srcComponent())
        result = self.ftp.handle(bytes(msg.payload), client=src, now_us=now)
        if result.bad_input:
            r.count_bad(result.bad_input)
        for reply in result.replies:
            ls.send(ls.mav.file_transfer_protocol_encode(0, *src, list(reply)))
        for notice in result.notices:
            r.statustext(notice.severity, notice.text)
