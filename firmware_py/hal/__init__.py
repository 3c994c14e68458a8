"""The firmware's hardware abstraction: the only way firmware logic touches the world.

Small, narrow interfaces in the spirit of ArduPilot's AP_HAL. Lockstep SITL, real
time SITL and the test fakes are implementations of the same protocols, so the
firmware has one code path.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, Protocol, Sequence

from ..messages import BatterySample, SensorFrame

if TYPE_CHECKING:
    from .pacing import TickPacer
    from .sim_link import InputStats


class Clock(Protocol):
    def now_us(self) -> int:
        """Microseconds since boot on the firmware's clock (sim time in lockstep)."""


class StorageError(Exception):
    """Non-volatile memory that cannot take a write: an area too small, an image not
    formatted, power lost mid-write. What ``storage/`` raises derives from it; a file-backed
    medium can raise OSError as well, so callers that keep going catch both."""


class Storage(Protocol):
    """Byte-addressed non-volatile memory (an EEPROM or FRAM chip)."""
    size: int

    def read_block(self, offset: int, n: int) -> bytes: ...
    def write_block(self, offset: int, data: bytes) -> None: ...
    def flush(self) -> None:
        """Make every write so far durable (SITL: write dirty lines to the file)."""


class Link(Protocol):
    """A datagram link to a ground station (MAVLink bytes in and out)."""
    name: str

    def send(self, data: bytes) -> None: ...
    def receive(self, max_datagrams: int = 1 << 16) -> list[bytes]:
        """Datagrams that arrived since the last call, at most `max_datagrams` (never blocks)."""


class PwmOut(Protocol):
    def write(self, pwm_us: Sequence[float], armed: bool) -> None:
        """Output one pulse width per motor (1000-2000 us) for this tick."""


class SensorInput(Protocol):
    truth: object | None        # the plant's last HIL_STATE_QUATERNION (logs, tests); None before
    stats: InputStats           # bad input counted per kind
    pacer: TickPacer | None     # real time: the tick pacer and its lateness; None in lockstep

    def wait_frame(self) -> SensorFrame | None:
        """Block until the next tick's sensors are available (lockstep: the next HIL_SENSOR;
        real time: the next timer tick with the latest samples). None means stop."""

    def batteries(self) -> list[BatterySample]:
        """Latest battery readings, one per pack."""

    def timing_report(self) -> str | None:
        """One line on the loop's tick timing for the shutdown report; None in lockstep."""


class SimLink(SensorInput, PwmOut, Protocol):
    """The sim link as the firmware's builder sees it: sensors in, PWM out, and its clock."""
    clock: Clock


@dataclass
class Hal:
    clock: Clock
    storage: Storage
    sensors: SensorInput
    pwm: PwmOut
    links: list[Link]
