"""MANUAL_CONTROL (a joystick: QGroundControl's, MAVSDK's manual_control plugin, a pymavlink script)
as PX4's mavlink_receiver handle_message_manual_control reads it: x pitch, y roll, r yaw in
-1000..1000 -> -1..1, z throttle in 0..1000 -> 0..1 (PX4's reading: 500 holds the altitude), the
buttons kept; ``target`` 0 or this system, another system's ignored (normal behind a router).

Bad input never flies: an axis outside its range makes the whole message ignored (counted, the
first of each kind said by STATUSTEXT), so a joystick sending garbage is, to the vehicle, a
joystick that stopped (the RC-loss failsafe in navigation/manual.py). An axis at INT16_MAX is
"not sent" (MAVLink): centred. COM_RC_IN_MODE 0 (RC only: there is no RC receiver here) and
4 (off) ignore the joystick. The sticks go to the commander, which flies them at the navigator
rate; nothing is answered.
"""
from __future__ import annotations

from typing import Protocol

from ..navigation.manual import Sticks
from .router import Handler, LinkState, Router
from .views import ParamStoreView

AXIS_UNSET = 32767                  # INT16_MAX: "this axis is invalid" (MAVLink MANUAL_CONTROL)
IGNORING_MODES = (0, 4)             # COM_RC_IN_MODE: RC only, off


class ManualInput(Protocol):
    def manual_control(self, sticks: Sticks, now_us: int) -> None: ...


def decode(msg) -> tuple[Sticks | None, str | None]:
    """(Sticks, None), or (None, why the message is refused) for an axis out of its range."""
    values = []
    for name, lo, hi, centre in (("x", -1000, 1000, 0), ("y", -1000, 1000, 0),
                                 ("z", 0, 1000, 500), ("r", -1000, 1000, 0)):
        v = int(getattr(msg, name))
        if v == AXIS_UNSET:
            v = centre
        elif not lo <= v <= hi:
            return None, f"MANUAL_CONTROL {name} outside {lo}..{hi}"
        values.append(v)
    x, y, z, r = values
    return Sticks(pitch=x / 1000.0, roll=y / 1000.0, throttle=z / 1000.0, yaw=r / 1000.0,
                  buttons=int(msg.buttons) & 0xFFFF), None


class ManualControlHandler:
    def __init__(self, router: Router, commander: ManualInput, params: ParamStoreView):
        self.router, self.commander, self.params = router, commander, params

    def handlers(self) -> dict[str, Handler]:
        return {"MANUAL_CONTROL": self.handle_manual_control}

    def handle_manual_control(self, ls: LinkState, msg, now: int) -> None:
        if msg.target not in (0, self.router.sysid):
            return                          # another vehicle's joystick
        if int(self.params.get("COM_RC_IN_MODE")) in IGNORING_MODES:
            return
        sticks, why = decode(msg)
        if why:
            self.router.count_bad(why)
            return
        self.commander.manual_control(sticks, now)
