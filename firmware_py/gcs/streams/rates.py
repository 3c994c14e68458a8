"""The stream table: which messages are streamed by default and at what rate, which can be
streamed or asked for once, and their MAVLink ids."""
from __future__ import annotations

from quadsitl_common.mavlink_udp import mavlink

M = mavlink
# default streams per link [Hz] (PX4's "normal" mode rates, fewer where the data is slow)
DEFAULT_STREAMS = {"HEARTBEAT": 1.0, "SYS_STATUS": 1.0, "ATTITUDE": 20.0, "ATTITUDE_QUATERNION": 5.0,
                   "LOCAL_POSITION_NED": 10.0, "GLOBAL_POSITION_INT": 10.0, "GPS_RAW_INT": 1.0,
                   "VFR_HUD": 4.0, "BATTERY_STATUS": 0.5, "EXTENDED_SYS_STATE": 1.0,
                   "ESTIMATOR_STATUS": 1.0, "SERVO_OUTPUT_RAW": 5.0, "POSITION_TARGET_LOCAL_NED": 10.0,
                   "ATTITUDE_TARGET": 10.0}
# what can be streamed or requested; HOME_POSITION and AUTOPILOT_VERSION are on request (and
# HOME_POSITION on change), like PX4. HIL_STATE_QUATERNION relays the plant's truth from the sim
# link, off unless a GCS asks (SET_MESSAGE_INTERVAL 115): a flight report compares it with the estimate
STREAMABLE = (*DEFAULT_STREAMS, "HOME_POSITION", "AUTOPILOT_VERSION", "HIL_STATE_QUATERNION")
ON_REQUEST_ONLY = ("AUTOPILOT_VERSION",)
MSG_IDS = {name: getattr(M, f"MAVLINK_MSG_ID_{name}") for name in STREAMABLE}
MSG_NAMES = {msgid: name for name, msgid in MSG_IDS.items()}
HOME_PERIOD_US = 2_000_000      # HOME_POSITION re-broadcast (and when home changes, checked at 10 Hz)
MIN_INTERVAL_US = 1000          # at most 1 kHz (the loop is slower)
MAX_INTERVAL_US = 2**31 - 1     # what MESSAGE_INTERVAL.interval_us can report


def default_intervals() -> dict[str, int]:
    """Message name -> interval [us] of the default streams."""
    return {k: round(1e6 / v) for k, v in DEFAULT_STREAMS.items()}
