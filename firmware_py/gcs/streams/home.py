"""HOME_POSITION: where home is, the message, and its re-broadcast on every link when home
moves (checked at 10 Hz) and every HOME_PERIOD_US, as PX4 does."""
from __future__ import annotations

import math

from quadsitl_common.geodesy import geodetic_to_ned, ned_to_geodetic

from ..router import Router
from .rates import HOME_PERIOD_US
from .sources import StreamSources

HOME_CHECK_US = 100_000
HOME_MOVED_M = 0.5

Home = tuple[tuple[float, float, float], tuple[float, float, float]]


def home(src: StreamSources) -> Home | None:
    """((lat deg, lon deg, alt m AMSL), home NED) or None while there is no home.

    The commander's `home_geodetic` when it has one; otherwise home_ned (or, before the
    first arming, the estimator origin, which is home until then) placed by the origin."""
    c, est = src.commander, src.view.estimate
    home_ned = c.home_ned
    ned = tuple(home_ned) if home_ned else (0.0, 0.0, 0.0)
    geo = c.home_geodetic
    if geo is not None:
        return tuple(geo), ned
    if est is None or est.origin is None:
        return None
    return ned_to_geodetic(*ned, est.origin), ned


def home_position(src: StreamSources, mav, now: int) -> list:
    h = home(src)
    if h is None:
        return []
    (lat, lon, alt), (n, e, d) = h
    return [mav.home_position_encode(int(round(lat * 1e7)), int(round(lon * 1e7)), int(round(alt * 1000)),
                                     n, e, d, [1.0, 0.0, 0.0, 0.0], 0.0, 0.0, 0.0, now)]


def moved(h: Home, before: Home | None) -> bool:
    """More than HOME_MOVED_M from `before` (before arming, home follows the estimate: its
    noise is not a new home)."""
    if before is None:
        return True
    north, east, down = geodetic_to_ned(*h[0], before[0])
    return math.hypot(north, east) > HOME_MOVED_M or abs(down) > HOME_MOVED_M


class HomeBroadcast:
    """When HOME_POSITION goes out unasked: `sent` is the home last broadcast, `next_us` when
    it is due again even if unchanged."""

    def __init__(self):
        self.sent: Home | None = None
        self.next_us = 0
        self._next_check_us = 0

    def update(self, src: StreamSources, router: Router, now: int) -> None:
        if now < self._next_check_us:
            return
        self._next_check_us = now + HOME_CHECK_US
        h = home(src)
        if h is None or (not moved(h, self.sent) and now < self.next_us):
            return
        self.sent, self.next_us = h, now + HOME_PERIOD_US
        for ls in router.links:
            if ls.intervals_us.get("HOME_POSITION", 0) >= 0:     # -1 via SET_MESSAGE_INTERVAL: silent
                for msg in home_position(src, ls.mav, now):
                    ls.send(msg)
