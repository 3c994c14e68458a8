"""MAVLink services on the GCS/API links (PX4 dialect), composed of rooms like PX4's mavlink
module: router.py (receive, addressing, the dispatch table), commands.py (COMMAND_LONG/INT),
streams/ (telemetry), parameters.py, missions.py, probes.py (HEARTBEAT, PING, TIMESYNC, MAVFTP).

The services know the vehicle only through the views of views.py (commander, vehicle,
parameters); they never touch sockets (the HAL links do) or the clock directly.
`update` runs every tick: receive and answer (a client waits on every request), then send
what is due, each part costing a comparison or two on a tick where it has nothing to do.
"""
from __future__ import annotations

from quadsitl_common.mavlink_udp import mavlink

from .commands import CommandService, VehicleCommands
from .ftp import FtpServer
from .follow_target import FollowTargetHandler
from .manual_control import ManualControlHandler
from .offboard import OffboardInput
from .parameters import ParameterService
from .probes import Probes
from .router import Router
from .signing import Signing
from .streams.home import home
from .streams.rates import default_intervals
from .streams.service import StreamService
from .streams.sources import StreamSources
from .views import CommanderView, ParamStoreView, VehicleView


class GcsServices:
    """The rooms on `links`, each reading the vehicle through its typed view (gcs/views.py)."""

    def __init__(self, links, *, system_id: int, params: ParamStoreView, commander: CommanderView,
                 view: VehicleView, clock, component_id: int = mavlink.MAV_COMP_ID_AUTOPILOT1,
                 missions=None, files=(), signing=None):
        self.clock = clock
        self.router = Router(links, system_id=system_id, component_id=component_id,
                             intervals_us=default_intervals())
        self.links = self.router.links
        self.sources = StreamSources(commander, view, params, system_id, self.router.comm_errors,
                                     self.router.drop_rate_cpct)
        self.streams = StreamService(self.router, self.sources)
        self.parameters = ParameterService(self.router, params, commander)
        self.vehicle_commands = VehicleCommands(commander, view, params, self.router, missions)
        self.commands = CommandService(self.router)
        for table in (self.vehicle_commands.table(), self.streams.commands(), self.parameters.commands()):
            self.commands.add(table)
        self.probes = Probes(self.router, commander, FtpServer(files))
        self.missions = missions                # MissionService (gcs/missions.py) or None
        # MAVLink 2 signing (gcs/signing.py): `signing` is (SigningStore, the record it held at boot)
        self.signing = None if signing is None else Signing(self.router, *signing, commander)
        if self.signing is not None:
            self.router.signing = self.signing
            self.router.add_handlers(self.signing.handlers())
        self.manual_control = ManualControlHandler(self.router, commander, params)   # joystick sticks
        self.offboard = OffboardInput(self.router, commander, view)      # OFFBOARD setpoints
        self.follow_target = FollowTargetHandler(self.router, commander)  # FOLLOW_TARGET fixes
        for room in (self.probes, self.commands, self.parameters, missions, self.manual_control, self.offboard,
                     self.follow_target):
            if room is not None:
                self.router.add_handlers(room.handlers())

    @property
    def bad(self) -> dict[str, int]:
        """Bad input counted on the links, by kind, and per link what the input budget dropped
        or limited (the firmware's last words list it)."""
        return {**self.router.bad, **self.router.input_report()}

    @property
    def reboot_requested(self) -> bool:
        """MAV_CMD_PREFLIGHT_REBOOT_SHUTDOWN was accepted: the main loop restarts after this tick."""
        return self.vehicle_commands.reboot_requested

    def statustext(self, severity: int, text: str) -> None:
        """Queue a STATUSTEXT for every link (sent on the next update)."""
        self.router.statustext(severity, text)

    def home(self):
        """((lat deg, lon deg, alt m AMSL), home NED) or None while there is no home."""
        return home(self.sources)

    def update(self) -> None:
        now = self.clock.now_us()
        self.router.receive(now)
        if self.signing is not None:
            self.signing.update()               # the timestamp saved at disarm
        self.commands.update(now)               # final ACKs of deferred commands
        self.streams.send_camera_triggers()
        self.router.send_texts()
        self.parameters.update(now)
        if self.missions is not None:           # mission protocol: retries, MISSION_CURRENT 1 Hz
            self.missions.update(self.links, now)
        self.streams.broadcast_home(now)
        self.streams.send_streams(now)
