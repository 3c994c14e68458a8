"""The in-process sim link: the plant and the firmware in one Python process, no sockets.

The runner (gcs_tools/inprocess.py) hands each period's datagram to ``on_datagram`` and takes
the reply from ``outbox``. The bytes and their decoding are the UDP link's (hal/sim_link.py),
so a run here is the lockstep run over UDP, bit for bit, without the kernel in between.
"""
from __future__ import annotations

from typing import Sequence

from .sim_link import SimEndpoint


class InProcessSimLink(SimEndpoint):
    """SensorInput + PwmOut whose transport is the caller: it drives the ticks itself."""

    def __init__(self, *, system_id: int = 1):
        super().__init__(system_id=system_id)
        self.outbox: bytes | None = None

    def wait_frame(self):
        raise RuntimeError("the in-process runner delivers frames itself (on_datagram)")

    def write(self, pwm_us: Sequence[float], armed: bool) -> None:
        self.outbox = self.reply(pwm_us, armed)

    def close(self) -> None:
        pass
