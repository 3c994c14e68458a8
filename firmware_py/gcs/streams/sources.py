"""What every stream reads: the commander, the vehicle, the parameters, and the router's count
of bad, dropped and rate-limited input and the share dropped (SYS_STATUS). A stream is a function ``(sources, mav, now_us) -> [messages]``
that returns [] while it has no data (no estimate yet, no GPS fix, no home)."""
from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

from ..views import CommanderView, ParamStoreView, VehicleView


@dataclass(frozen=True)
class StreamSources:
    commander: CommanderView
    view: VehicleView
    params: ParamStoreView
    system_id: int
    bad_input_total: Callable[[], int]          # bad input the services counted, dropped and limited
    drop_rate_cpct: Callable[[], int] = lambda: 0   # SYS_STATUS.drop_rate_comm [c%] (router)
