"""The parameter table: one row per parameter, the single source of docs, EEPROM keys and
PARAM_VALUE replies (ArduPilot's AP_GROUPINFO + @Param, in one place).

KEY RULES (the EEPROM stores values by key, not by name or position):
- A key is permanent. A new parameter takes `NEXT_KEY` and `NEXT_KEY` is incremented.
- A removed parameter's key goes to `RETIRED_KEYS` and is never given out again, so an old
  image can never load a value into the wrong parameter. Renaming keeps the key.
- Changing a parameter's type or meaning needs a new key (retire the old one).
- Key 0 is never used.
Names are <= 16 characters (MAVLink param_id). Where PX4 has the parameter (and MAVSDK or
QGroundControl read it) the row uses PX4's name, unit and meaning.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

from quadsitl_common.controllers import CTRL_LQR, CTRL_PID_OPT, CTRL_TYPE_NAMES

INT32, REAL32 = "INT32", "REAL32"
MAV_PARAM_TYPE = {INT32: 6, REAL32: 9}     # MAV_PARAM_TYPE_INT32, MAV_PARAM_TYPE_REAL32
NAME_MAX = 16


@dataclass(frozen=True)
class Param:
    name: str
    key: int            # permanent storage key (uint16), see the rules above
    type: str           # INT32 or REAL32
    default: float | int
    min: float | int
    max: float | int
    unit: str
    description: str


def _r(name, key, default, lo, hi, unit, description):
    return Param(name, key, REAL32, default, lo, hi, unit, description)


def _i(name, key, default, lo, hi, unit, description):
    return Param(name, key, INT32, default, lo, hi, unit, description)


# CTRL_TYPE values (quadsitl_common/controllers.py: the numbers, and the names the ground tools use)
_CTRL_DOC = "Controller: " + ", ".join(f"{k} {v}" for k, v in sorted(CTRL_TYPE_NAMES.items())) + \
    " (seed 000 ch. 5; 3..6 are the linear cascade of sec. 5.1)"

TABLE: tuple[Param, ...] = (
    # Vehicle model the firmware designs and estimates with (seed 001 ch. III; model.py).
    _r("VEH_MASS", 1, 0.540, 0.05, 10.0, "kg", "Take-off mass"),
    _r("VEH_IXX", 2, 0.0081, 1e-5, 1.0, "kg m^2", "Roll moment of inertia"),
    _r("VEH_IYY", 3, 0.0081, 1e-5, 1.0, "kg m^2", "Pitch moment of inertia"),
    _r("VEH_IZZ", 4, 0.0162, 1e-5, 2.0, "kg m^2", "Yaw moment of inertia"),
    _r("VEH_ARM", 5, 0.38, 0.05, 2.0, "m", "Centre of gravity to motor axis (d)"),
    _r("VEH_KMF", 6, 0.014, 1e-4, 0.2, "m", "Yaw torque per newton of thrust (K_MF)"),
    _r("MOT_C1", 7, 0.398, 0.01, 5.0, "kgf/V", "Motor 1 (front) bench slope c in F = (c V - V0) g"),
    _r("MOT_C2", 8, 0.398, 0.01, 5.0, "kgf/V", "Motor 2 (right) bench slope"),
    _r("MOT_C3", 9, 0.398, 0.01, 5.0, "kgf/V", "Motor 3 (back) bench slope"),
    _r("MOT_C4", 10, 0.398, 0.01, 5.0, "kgf/V", "Motor 4 (left) bench slope"),
    _r("MOT_V01", 11, 1.00, 0.0, 5.0, "kgf", "Motor 1 bench offset V0 in F = (c V - V0) g"),
    _r("MOT_V02", 12, 1.00, 0.0, 5.0, "kgf", "Motor 2 bench offset"),
    _r("MOT_V03", 13, 1.00, 0.0, 5.0, "kgf", "Motor 3 bench offset"),
    _r("MOT_V04", 14, 1.00, 0.0, 5.0, "kgf", "Motor 4 bench offset"),
    # Loop and outputs.
    _i("SCHED_LOOP_RATE", 15, 400, 50, 1000, "Hz", "Main loop rate; every task rate must divide it"),
    _i("PWM_MIN", 16, 1000, 800, 1400, "us", "Pulse width at zero ESC input"),
    _i("PWM_MAX", 17, 2000, 1600, 2200, "us", "Pulse width at full ESC input"),
    _i("PWM_DISARMED", 18, 1000, 0, 1400, "us", "Pulse width while disarmed (0: no pulses)"),
    # Controller choice and ISMC.
    _i("CTRL_TYPE", 19, CTRL_LQR, CTRL_LQR, CTRL_PID_OPT, "", _CTRL_DOC),
    _r("ISMC_LAM_ATT", 20, 5.0, 0.01, 100.0, "1/s", "ISMC sliding-surface slope, attitude"),
    _r("ISMC_LAM_POS", 21, 0.5, 0.01, 100.0, "1/s", "ISMC sliding-surface slope, horizontal position"),
    _r("ISMC_LAM_ALT", 22, 1.0, 0.01, 100.0, "1/s", "ISMC sliding-surface slope, altitude"),
    _r("ISMC_K_ATT", 23, 5.0, 0.0, 100.0, "rad/s^2", "ISMC switching gain, roll/pitch"),
    _r("ISMC_K_POS", 24, 1.0, 0.0, 50.0, "m/s^2", "ISMC switching gain, horizontal (above the disturbance)"),
    _r("ISMC_K_ALT", 25, 2.0, 0.0, 50.0, "m/s^2", "ISMC switching gain, altitude"),
    _r("ISMC_PHI", 26, 0.1, 1e-3, 10.0, "rad/s", "ISMC boundary-layer width, attitude and yaw (seed 000: 0.1)"),
    _i("ISMC_SWITCH", 27, 2, 0, 2, "", "ISMC and SMC switching function: 0 sgn, 1 sat, 2 tanh (seed 000 eq. 5.79-5.81)"),
    # Estimator.
    _r("EKF2_GPS_DELAY", 35, 100.0, 0.0, 300.0, "ms", "GPS measurement delay relative to IMU"),
    _r("EKF2_MAG_DECL", 36, -21.9, -180.0, 180.0, "deg", "Magnetic declination (Brasilia: -21.9)"),
    _r("EST_ACC_NOISE", 37, 0.04, 1e-4, 10.0, "m/s^2", "Accelerometer noise (1 sigma)"),
    _r("EST_GYR_NOISE", 38, 0.004, 1e-5, 1.0, "rad/s", "Gyro noise (1 sigma)"),
    _r("EST_MAG_NOISE", 39, 0.002, 1e-5, 1.0, "gauss", "Magnetometer noise (1 sigma)"),
    _r("EST_BARO_NOISE", 40, 1.2, 0.01, 100.0, "Pa", "Barometer noise (1 sigma)"),
    _r("EST_GPS_P_NOISE", 41, 0.05, 0.01, 50.0, "m", "GPS position noise (1 sigma)"),
    _r("EST_GPS_V_NOISE", 42, 0.05, 0.001, 10.0, "m/s", "GPS velocity noise (1 sigma)"),
    _r("EST_ABIAS_PNOISE", 43, 0.006, 0.0, 1.0, "m/s^3", "Accelerometer bias process noise"),
    _r("EST_GBIAS_PNOISE", 44, 4e-5, 0.0, 1.0, "rad/s^2", "Gyro bias process noise"),
    # Commander and navigation (PX4 names: MAVSDK and QGroundControl read these).
    _r("MIS_TAKEOFF_ALT", 45, 2.5, 0.0, 80.0, "m", "Take-off altitude above home"),
    _r("MPC_XY_VEL_MAX", 46, 4.0, 0.0, 20.0, "m/s", "Maximum horizontal speed"),
    _r("MPC_Z_VEL_MAX_UP", 47, 2.0, 0.5, 8.0, "m/s", "Maximum climb rate"),
    _r("MPC_Z_VEL_MAX_DN", 48, 1.0, 0.5, 4.0, "m/s", "Maximum descent rate"),
    _r("MPC_LAND_SPEED", 49, 0.5, 0.1, 4.0, "m/s", "Descent rate of the final landing phase"),
    _r("MPC_ACC_HOR", 50, 2.0, 0.1, 15.0, "m/s^2", "Horizontal acceleration of the trajectory"),
    _r("MC_ROLLRATE_MAX", 51, 75.0, 0.0, 1800.0, "deg/s", "Maximum roll rate"),
    _r("MC_PITCHRATE_MAX", 52, 75.0, 0.0, 1800.0, "deg/s", "Maximum pitch rate"),
    _r("MC_YAWRATE_MAX", 53, 60.0, 0.0, 1800.0, "deg/s", "Maximum yaw rate"),
    _r("NAV_ACC_RAD", 54, 2.0, 0.05, 200.0, "m", "Waypoint acceptance radius"),
    _i("COM_DL_LOSS_T", 55, 10, 5, 300, "s", "Data-link loss time before the failsafe"),
    _r("RTL_RETURN_ALT", 56, 30.0, 0.0, 150.0, "m", "Return-to-launch altitude above home"),
    _r("BAT_LOW_THR", 57, 0.15, 0.12, 0.5, "norm", "Low battery: remaining fraction"),
    _r("BAT_CRIT_THR", 58, 0.07, 0.05, 0.25, "norm", "Critical battery: remaining fraction"),
    _i("BAT_N_CELLS", 59, 3, 1, 16, "", "Cells in series per pack"),
    _i("MAV_SYS_ID", 60, 1, 1, 250, "", "MAVLink system id of this vehicle"),
    _r("ISMC_PHI_POS", 61, 0.2, 1e-3, 10.0, "m/s", "ISMC boundary-layer width, position and altitude"),
    _r("ISMC_LAM_YAW", 62, 5.0, 0.01, 100.0, "1/s", "ISMC sliding-surface slope, yaw"),
    _r("ISMC_K_YAW", 63, 2.0, 0.0, 100.0, "rad/s^2", "ISMC switching gain, yaw"),
    # Geofence (PX4 names): a breach starts RTL.
    _r("GF_MAX_HOR_DIST", 64, 0.0, 0.0, 10000.0, "m", "Geofence: maximum distance from home (0: off)"),
    _r("GF_MAX_VER_DIST", 65, 0.0, 0.0, 10000.0, "m", "Geofence: maximum height above home (0: off)"),
    # failsafe actions, PX4 numbering (defaults RTL, where PX4's are off / hold)
    _i("NAV_DLL_ACT", 66, 2, 0, 3, "", "Data-link loss action: 0 off, 1 hold, 2 return, 3 land"),
    _i("GF_ACTION", 67, 3, 0, 3, "", "Geofence action: 0 none, 1 warning, 2 hold, 3 return"),
    # mission feasibility (PX4 name and classic default): a swapped lat/lon must not be flown
    _r("MIS_DIST_1WP", 68, 900.0, 0.0, 10000.0, "m", "Maximum distance from the vehicle to the first waypoint (0: off)"),
    # QGroundControl's airframe page reads it and reports it missing otherwise; one airframe here
    _i("SYS_AUTOSTART", 69, 4001, 4001, 4001, "", "Airframe (PX4 numbering: 4001 generic quadcopter), fixed"),
    # The default gain table of a wiped EEPROM: LQI (integrators on X, Y, Z, yaw) by
    # control.dlqr at the loop period, Q = diag(1/x_max^2), R = diag(1/u_max^2) (Bryson, seed
    # 001 eq. 4.17) from these physical maxima: how far each deviation may go before it costs
    # as much as the largest voltage change. (Keys 28-34 held inverse weights with the same
    # names until 0.5: retired, a value stored under them never loads as a maximum.)
    _r("LQR_MAX_POS", 70, 0.30, 0.01, 100.0, "m", "Bryson maximum: horizontal position error"),
    _r("LQR_MAX_ALT", 71, 0.15, 0.01, 100.0, "m", "Bryson maximum: altitude error"),
    _r("LQR_MAX_ANG", 72, 12.0, 0.5, 90.0, "deg", "Bryson maximum: roll/pitch deviation"),
    _r("LQR_MAX_YAW", 73, 15.0, 0.5, 180.0, "deg", "Bryson maximum: yaw error"),
    _r("LQR_MAX_VEL", 74, 1.0, 0.01, 50.0, "m/s", "Bryson maximum: horizontal velocity error"),
    _r("LQR_MAX_VZ", 75, 0.5, 0.01, 50.0, "m/s", "Bryson maximum: vertical velocity error"),
    _r("LQR_MAX_RATE", 76, 90.0, 1.0, 2000.0, "deg/s", "Bryson maximum: roll/pitch rate"),
    _r("LQR_MAX_YRATE", 77, 45.0, 1.0, 2000.0, "deg/s", "Bryson maximum: yaw rate"),
    _r("LQR_MAX_IPOS", 78, 0.25, 0.001, 100.0, "m s", "Bryson maximum: integral of the horizontal error"),
    _r("LQR_MAX_IALT", 79, 0.10, 0.001, 100.0, "m s", "Bryson maximum: integral of the altitude error"),
    _r("LQR_MAX_IYAW", 80, 17.0, 0.1, 10000.0, "deg s", "Bryson maximum: integral of the yaw error"),
    _r("LQR_MAX_VOLT", 81, 0.3, 0.01, 5.0, "V", "Bryson maximum: ESC voltage change per motor"),
    # Gain-table scheduling (control/scheduled.py).
    _r("GT_BLEND_T", 82, 0.3, 0.0, 10.0, "s", "Gain switch: time constant of the bumpless offset (0: none)"),
    _r("GT_GRAM_T", 83, 5.0, 0.1, 60.0, "s", "Gramian entries: time to reach a new reference (seed: 5 s)"),
    _i("GT_BS_PACKS", 84, 0, 0, 1, "", "Bar-Shalom entries: 0 M as stored, 1 M from the packs in flight (eq. 6.44)"),
    # The linear cascade of seed 000 sec. 5.1 (CTRL_TYPE 3..6): PD, lead and PID designed at
    # arming by pole placement on the normalised plant 1/s^2 from these limits (SMC, CTRL_TYPE 2,
    # shares the ISMC_* gains and ISMC_SWITCH).
    _i("CTRL_TRACK", 85, 0, 0, 1, "", "PD/lead/PID tracking form: 0 off, 1 reference through the inverse "
       "of the linearised plant added to the compensator output (seed 000 sec. 5.1.4)"),
    _i("CTRL_DOB", 86, 0, 0, 1, "", "PD/lead/PID constant-disturbance observer: 0 off, 1 on "
       "(seed 000 sec. 5.1.4; the state feedback and the ISMC have their own integral action)"),
    _r("CTRL_DOB_W", 87, 1.5, 0.01, 100.0, "rad/s", "Disturbance observer: triple pole at -CTRL_DOB_W"),
    _r("LIN_RATE_MAX", 88, 75.0, 1.0, 1000.0, "deg/s", "Linear design: peak angular speed of the attitude "
       "step (half the camera gimbal's speed, seed 000 eq. 5.21)"),
    _r("LIN_ATT_STEP", 89, 25.0, 1.0, 60.0, "deg", "Linear design: attitude step the speed limit applies to "
       "(seed 000 eq. 5.13-5.21)"),
    _r("LIN_OVERSHOOT", 90, 0.10, 0.001, 0.9, "norm", "Linear design: overshoot of the dominant poles "
       "(fraction; seed 000: 10 %, eq. 5.14)"),
    _r("LIN_SLOW", 91, 10.0, 2.0, 100.0, "", "Linear design: translational poles = rotational / LIN_SLOW "
       "(cascade separation, seed 000 sec. 5.1.3)"),
    _r("PID_POLE_MUL", 92, 10.0, 1.5, 1000.0, "", "PID: realisability pole at PID_POLE_MUL x the double zero "
       "(seed 000 eq. 5.53)"),
    _r("PIDO_K", 93, 153.27, 1e-3, 1e4, "", "Simulation-tuned PID gain, rotational, normalised plant "
       "(seed 000 eq. 5.56); translational: time-scaled by LIN_SLOW"),
    _r("PIDO_Z1", 94, 2.238, 1e-4, 1e3, "rad/s", "Simulation-tuned PID: first zero (seed 000 eq. 5.56)"),
    _r("PIDO_Z2", 95, 0.09211, 1e-4, 1e3, "rad/s", "Simulation-tuned PID: second zero (seed 000 eq. 5.56)"),
    _r("PIDO_P", 96, 10.53, 1e-4, 1e3, "rad/s", "Simulation-tuned PID: realisability pole (seed 000 eq. 5.56)"),
    _r("VEH_DRAG", 97, 0.10, 0.0, 10.0, "N s/m", "Linear drag of the airframe: the controllers feed the drag "
       "at the reference velocity forward"),
    # Manual control (MANUAL_CONTROL from a joystick; PX4 names, defaults and numbering):
    # sticks -> setpoints in POSCTL / ALTCTL, arming by stick, the RC-loss failsafe (navigation/manual.py)
    _r("COM_RC_LOSS_T", 98, 0.5, 0.0, 35.0, "s", "Manual control loss time before the RC-loss failsafe"),
    _i("NAV_RCL_ACT", 99, 2, 0, 3, "", "Manual control (RC) loss action: 0 off, 1 hold, 2 return, 3 land"),
    _i("COM_RCL_EXCEPT", 100, 0, 0, 7, "", "RC loss ignored in (bits): 1 mission, 2 hold and take-off, 4 offboard"),
    _i("COM_RC_ARM_HYST", 101, 1000, 100, 1500, "ms", "Arm/disarm stick gesture held this long"),
    _i("COM_RC_IN_MODE", 102, 3, 0, 4, "", "Manual input: 0 RC only, 1 joystick only, 2 either, 3 either "
       "(first kept), 4 off (0 and 4 ignore MANUAL_CONTROL; no RC receiver here)"),
    _r("MPC_HOLD_DZ", 103, 0.1, 0.0, 1.0, "norm", "Stick deadzone (centred sticks hold)"),
    _r("MPC_VEL_MANUAL", 104, 10.0, 0.0, 20.0, "m/s", "POSCTL: full-stick horizontal speed (at most MPC_XY_VEL_MAX)"),
    _r("MPC_XY_MAN_EXPO", 105, 0.6, 0.0, 1.0, "norm", "Horizontal stick expo (0 linear, 1 cubic)"),
    _r("MPC_Z_MAN_EXPO", 106, 0.6, 0.0, 1.0, "norm", "Throttle stick expo (0 linear, 1 cubic)"),
    _r("MPC_YAW_EXPO", 107, 0.6, 0.0, 1.0, "norm", "Yaw stick expo (0 linear, 1 cubic)"),
    _r("MPC_MAN_TILT_MAX", 108, 35.0, 0.0, 90.0, "deg", "ALTCTL: full-stick tilt (at most the 30 deg of an attitude hold)"),
    # OFFBOARD (PX4 names, defaults and numbering; navigation/offboard.py). PX4's -1 (disabled),
    # 6 (terminate) and 7 (lockdown) are not offered: a vehicle without setpoints always stops
    _r("COM_OF_LOSS_T", 109, 1.0, 0.0, 60.0, "s", "Offboard setpoints lost after this long: COM_OBL_RC_ACT"),
    _i("COM_OBL_RC_ACT", 110, 0, 0, 5, "", "Offboard loss action: 0 position (hold), 1 altitude, 2 manual "
       "(hold here), 3 return, 4 land, 5 hold"),
    # FOLLOW_TARGET (PX4 1.13+ names and defaults, FlightTaskAutoFollowTarget; navigation/follow.py)
    _r("FLW_TGT_DST", 111, 8.0, 1.0, 100.0, "m", "Follow target: horizontal distance from the target"),
    _r("FLW_TGT_HT", 112, 8.0, 8.0, 100.0, "m", "Follow target: height above home (FLW_TGT_ALT_M 0) or the target (2)"),
    _r("FLW_TGT_FA", 113, 180.0, -180.0, 180.0, "deg", "Follow target: angle from the target's course, "
       "clockwise (0 front, 90 right, 180 behind)"),
    _i("FLW_TGT_ALT_M", 114, 0, 0, 2, "", "Follow target altitude: 0 constant above home, 1 as 0 (no range "
       "finder), 2 track the target's altitude"),
    _r("FLW_TGT_RS", 115, 0.1, 0.0, 1.0, "norm", "Follow target: smoothing of the fixes (0 the fix as it is, "
       "higher less noise, more lag)"),
    _r("FLW_TGT_MAX_VEL", 116, 5.0, 0.0, 20.0, "m/s", "Follow target: top speed round the target when its "
       "course or FLW_TGT_FA changes"),
    # SET_ATTITUDE_TARGET's thrust field (PX4 name and default; navigation/offboard.py)
    _r("MPC_THR_HOVER", 117, 0.5, 0.1, 0.8, "norm", "Normalised thrust that hovers: an offboard thrust t "
       "asks t / MPC_THR_HOVER times the weight"),
)
NEXT_KEY = 118
RETIRED_KEYS: frozenset[int] = frozenset({28, 29, 30, 31, 32, 33, 34})


def validate_table(table: tuple[Param, ...], next_key: int = NEXT_KEY,
                   retired: frozenset[int] = RETIRED_KEYS) -> None:
    """Raise ValueError on a malformed table (TABLE is checked at import: a bad row never flies)."""
    names, keys = set(), set()
    for p in table:
        where = f"parameter {p.name!r}"
        if not p.name or len(p.name) > NAME_MAX or not p.name.isascii():
            raise ValueError(f"{where}: name must be 1..{NAME_MAX} ASCII characters")
        if p.name in names:
            raise ValueError(f"{where}: duplicate name")
        if not 0 < p.key < min(next_key, 65536):
            raise ValueError(f"{where}: key {p.key} outside 1..{next_key - 1} (NEXT_KEY={next_key})")
        if p.key in keys or p.key in retired:
            raise ValueError(f"{where}: key {p.key} already used or retired")
        if p.type not in MAV_PARAM_TYPE:
            raise ValueError(f"{where}: type {p.type!r} is not INT32 or REAL32")
        values = (p.default, p.min, p.max)
        if p.type == INT32 and not all(isinstance(v, int) and -2**31 <= v < 2**31 for v in values):
            raise ValueError(f"{where}: INT32 default/min/max must be int32")
        if not all(math.isfinite(v) for v in values) or not p.min <= p.default <= p.max:
            raise ValueError(f"{where}: default {p.default} outside [{p.min}, {p.max}]")
        names.add(p.name)
        keys.add(p.key)


validate_table(TABLE)
