"""Commands at given sim times, for batch runs (``--commands '1:arm;1.5:takeoff 2;20:land'``).

They go through the same commander calls as the GCS commands, at the tick
whose time first reaches them, so a lockstep run with a schedule is
deterministic.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

# verb -> how many arguments it takes at most
VERBS = {"arm": 0, "disarm": 0, "takeoff": 1, "land": 0, "hold": 0, "mission": 1, "rtl": 0,
         "attitude": 3,   # attitude ROLL PITCH YAW, degrees: hold it (ALTCTL, the attitude6 entries)
         "circle": 3}     # circle [RADIUS_M [PERIOD_S [RISE_M]]]: seed 000's test circle (ORBIT) around
                          # where the reference holds; omitted ones: 3 m, 18.85 s, 1 m up


@dataclass(frozen=True)
class ScheduledCommand:
    time_us: int
    verb: str
    args: tuple[float, ...]


def parse_schedule(text: str) -> list[ScheduledCommand]:
    out = []
    for part in filter(None, (p.strip() for p in text.split(";"))):
        t, sep, cmd = part.partition(":")
        words = cmd.split()
        try:
            time_s = float(t)
        except ValueError:
            time_s = math.nan
        if not sep or not words or not math.isfinite(time_s) or time_s < 0:
            raise ValueError(f"bad command {part!r}: expected TIME_S:VERB [ARGS], e.g. 1.5:takeoff 2")
        verb = words[0].lower()
        if verb not in VERBS:
            raise ValueError(f"bad command {part!r}: unknown verb {verb!r}; known: {', '.join(VERBS)}")
        try:
            args = tuple(float(a) for a in words[1:])
        except ValueError:
            raise ValueError(f"bad command {part!r}: arguments must be numbers") from None
        if len(args) > VERBS[verb]:
            raise ValueError(f"bad command {part!r}: {verb} takes at most {VERBS[verb]} argument(s)")
        out.append(ScheduledCommand(round(time_s * 1e6), verb, args))
    return sorted(out, key=lambda c: c.time_us)


class CommandSchedule:
    def __init__(self, commands: list[ScheduledCommand], vehicle):
        self.pending = list(commands)
        self.vehicle = vehicle

    def run_due(self, now_us: int) -> None:
        while self.pending and self.pending[0].time_us <= now_us:
            c = self.pending.pop(0)
            cmd = self.vehicle.commander
            result = {"arm": lambda: cmd.arm(), "disarm": lambda: cmd.disarm(),
                      "takeoff": lambda: cmd.takeoff(c.args[0] if c.args else None),
                      "land": lambda: cmd.land(), "hold": lambda: cmd.hold(),
                      "mission": lambda: cmd.mission_start(int(c.args[0]) if c.args else None),
                      "rtl": lambda: cmd.rtl(), "circle": lambda: cmd.circle(*c.args),
                      "attitude": lambda: cmd.attitude_hold(*(math.radians(a) for a in
                                                              (c.args + (0.0, 0.0, 0.0))[:3]))}[c.verb]()
            self.vehicle.notify("info", f"scheduled {c.verb}: {result.outcome.name.lower()}"
                                        f"{' (' + result.reason + ')' if result.reason else ''}")
