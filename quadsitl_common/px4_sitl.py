"""PX4 SITL's port plan and the words a ready vehicle says: what the launcher, the firmware's CLI
and the plant's CLI must agree on, written once.

Instance i adds i to every port (PX4 SITL's ``-i``): the firmware binds the sim link on
``SIM_PORT + i`` (the plant sends there), sends its GCS stream to ``GCS_PORT + i`` from
``GCS_LOCAL_PORT + i`` and its API stream to ``API_PORT + i`` from ``API_LOCAL_PORT + i``.
"""
from __future__ import annotations

from dataclasses import dataclass

SIM_PORT = 4560          # PX4 simulator_mavlink: the plant <-> firmware lockstep link
GCS_PORT = 14550         # QGroundControl's port: where the GCS link sends
GCS_LOCAL_PORT = 18570   # the firmware's own end of the GCS link
API_PORT = 14540         # MAVSDK's default: where the offboard/API link sends
API_LOCAL_PORT = 14580   # the firmware's own end of the API link

READY_TEXT = "Ready for takeoff!"   # PX4 commander's words when the prearm checks first pass


@dataclass(frozen=True)
class Ports:
    sim: int
    gcs: int
    gcs_local: int
    api: int
    api_local: int


def ports(instance: int = 0) -> Ports:
    """The ports of SITL instance ``instance`` (0-based)."""
    if instance < 0:
        raise ValueError(f"instance {instance} is negative")
    return Ports(SIM_PORT + instance, GCS_PORT + instance, GCS_LOCAL_PORT + instance,
                 API_PORT + instance, API_LOCAL_PORT + instance)
