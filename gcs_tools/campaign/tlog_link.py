"""A firmware GCS link that records what the vehicle sends as a .tlog, stamped with sim time.

The format MAVProxy and QGroundControl write (and ``quadsitl report`` reads): each datagram
preceded by its time as a big-endian uint64 of microseconds since the Unix epoch. Sim time is
put on a fixed epoch so the same run writes the same bytes. Nothing is ever received: a
recorded run has no ground station, as in a campaign.
"""
from __future__ import annotations

import struct
from pathlib import Path
from typing import Callable

EPOCH_US = 1_767_225_600_000_000     # 2026-01-01T00:00:00Z: sim time 0 of every recorded run


class TlogLink:
    name = "tlog"

    def __init__(self, path: str | Path, sim_time_us: Callable[[], int]):
        self.path = Path(path)
        self._file = open(self.path, "wb")       # noqa: SIM115 - closed by close()
        self._now = sim_time_us

    def send(self, data: bytes) -> None:
        if self._file is not None:
            self._file.write(struct.pack(">Q", EPOCH_US + int(self._now())) + data)

    def receive(self, max_datagrams: int = 1 << 16) -> list[bytes]:
        return []

    def close(self) -> None:
        if self._file is not None:
            self._file.close()
            self._file = None
