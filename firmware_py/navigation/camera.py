"""The camera trigger: when the navigator takes a photo, as PX4's camera_trigger does.

Two ways, both may run at once: by distance (DO_SET_CAM_TRIGG_DIST: a photo every
``trigger_dist_m`` of flown 3-D distance, the first at once) and by time (IMAGE_START_CAPTURE:
``count`` photos ``interval_s`` apart, 0 until stopped). Each photo is the estimate time [us] it
was taken at, queued in ``triggers``; the GCS services send one CAMERA_TRIGGER per entry and
empty the queue.

Owns only the trigger state. It reads the estimate it is stepped with and knows nothing of the
flight modes, the mission or the links; refusals come back as a reason, not a MAVLink result.
"""
from __future__ import annotations

import math

from ..messages import StateEstimate
from .trajectory import finite

CAPTURE_MIN_INTERVAL_S = 0.1   # a camera takes at most 10 photos/s (and a CAMERA_TRIGGER each)


class Camera:
    """Photos by distance and by time; ``triggers`` is the queue of photo times [us]."""

    def __init__(self) -> None:
        self.trigger_dist_m = 0.0
        self.triggers: list[int] = []              # time_us of each photo; services send CAMERA_TRIGGER
        self._last_photo_ned: tuple[float, float, float] | None = None
        # by time: period, photos left (None: until stopped), when the next one is due
        self._capture_period_us: int | None = None
        self._captures_left: int | None = None
        self._next_capture_us = 0

    def step(self, est: StateEstimate) -> None:
        """A photo every trigger_dist_m of flown (3-D) distance, as PX4's camera_trigger in distance
        mode; and every capture period while an IMAGE_START_CAPTURE runs."""
        if self._capture_period_us is not None and est.time_us >= self._next_capture_us:
            self.triggers.append(est.time_us)
            self._next_capture_us = est.time_us + self._capture_period_us
            if self._captures_left is not None:
                self._captures_left -= 1
                if self._captures_left <= 0:
                    self._capture_period_us = None
        if self.trigger_dist_m <= 0.0:
            return
        if self._last_photo_ned is None or math.dist(est.pos_ned_m, self._last_photo_ned) >= self.trigger_dist_m:
            self._last_photo_ned = est.pos_ned_m
            self.triggers.append(est.time_us)

    def start_capture(self, interval_s: float, count: float, now_us: int) -> str | None:
        """IMAGE_START_CAPTURE: ``count`` photos (0: until stopped) ``interval_s`` apart, the first
        now; one photo when count is 1 or there is no interval. Returns why it is refused, or None."""
        if not (finite(interval_s) and (interval_s == 0.0 or interval_s >= CAPTURE_MIN_INTERVAL_S)
                and finite(count) and count >= 0):
            return (f"Image capture denied: interval {interval_s} s "
                    f"(0 or >= {CAPTURE_MIN_INTERVAL_S:g}), count {count}")
        if count == 1 or interval_s <= 0.0:
            self.triggers.append(now_us)
            return None
        self._capture_period_us = round(interval_s * 1e6)
        self._captures_left = int(count) or None
        self._next_capture_us = now_us                     # the first at the next tick
        return None

    def stop_capture(self) -> None:
        self._capture_period_us = None

    def stop(self) -> None:
        """Disarmed: no trigger distance, no timed capture."""
        self.set_trigger_distance(0.0)
        self.stop_capture()

    def set_trigger_distance(self, dist_m: float) -> None:
        """0 stops; a positive distance takes the first photo now, like PX4."""
        self.trigger_dist_m = dist_m if finite(dist_m) and dist_m > 0.0 else 0.0
        self._last_photo_ned = None
