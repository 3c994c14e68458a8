"""Boot sequence: mount the EEPROM image, load parameters and the gain table, build the modules.

Every problem found on the way (a corrupt or foreign image, a bad area, a gain
table that cannot be read or does not fit) is reported in one line and the
firmware carries on with defaults, so a wiped or damaged EEPROM still flies.
"""
from __future__ import annotations

import math
from functools import lru_cache

from quadsitl_common.controllers import (CTRL_ISMC, CTRL_LEAD, CTRL_LQR, CTRL_PD, CTRL_PID, CTRL_PID_OPT,
                                         CTRL_SMC, controller_name)

from .control.design.entry import MODELS, GainEntry
from .control.pwm import PwmMapper
from .hal import StorageError
from .model import VehicleModel
from .storage.boards import Board
from .storage.eeprom import AreaTooSmall, Eeprom
from .storage.gains import GainTableError, decode_table, encode_table, load_table, store_table
from .storage.mission_store import DatamanStore, EepromMissionStore
from .storage.param_table import TABLE
from .storage.params import ParamStore, parse_setting
from .storage.signing_store import SigningRecord, SigningStore, SigningStoreError


def mount_storage(storage, board: Board, set_aside, say) -> Eeprom:
    eeprom = Eeprom(storage, board.name)
    report = eeprom.mount(set_aside)
    if report.image == "foreign":
        say(f"EEPROM image rejected ({report.reason}); kept aside as {report.set_aside_to}; "
            f"starting on defaults")
    elif report.image == "blank":
        say("EEPROM blank: formatted, starting on defaults")
    for name in report.bad_areas:
        say(f"EEPROM area '{name}' is corrupt in both copies: using defaults for it")
    for name in report.recovered_areas:
        say(f"EEPROM area '{name}': newest copy damaged, recovered the previous one")
    return eeprom


def load_params(eeprom: Eeprom, say, defaults: dict | None = None) -> ParamStore:
    """The parameters: table defaults (with this boot's `defaults`), then what the EEPROM holds."""
    params = ParamStore(TABLE, eeprom)
    for name, value in (defaults or {}).items():
        params.set_default(name, value)
    empty = eeprom.read_area("params") is None
    rep = params.load()
    if rep.problem and not empty:
        say(f"parameters: {rep.problem}; using defaults")
    for name, reason in rep.rejected:
        say(f"parameter {name} in EEPROM refused ({reason}); using its default")
    if rep.unknown_keys:
        say(f"parameters: ignored {len(rep.unknown_keys)} unknown key(s) {list(rep.unknown_keys)}")
    return params


def apply_boot_params(params: ParamStore, items) -> None:
    """``NAME=VALUE`` settings from the command line (``--param``); ValueError naming the first
    that is malformed, unknown or out of range (nothing is half-applied: it stops the boot)."""
    for item in items:
        name, number = parse_setting(item, params.table)
        ok, why = params.set(name, number)
        if not ok:
            raise ValueError(f"--param {item}: {why}")


def vehicle_model(params: ParamStore) -> VehicleModel:
    g = params.get
    return VehicleModel(g("VEH_MASS"), (g("VEH_IXX"), g("VEH_IYY"), g("VEH_IZZ")), g("VEH_ARM"),
                        g("VEH_KMF"), tuple(g(f"MOT_C{i}") for i in range(1, 5)),
                        tuple(g(f"MOT_V0{i}") for i in range(1, 5)))


def bryson_maxima(params: ParamStore):
    """The physical Bryson maxima of the default design, from the LQR_MAX_* parameters (SI)."""
    from .control.design.table import Maxima
    g = params.get
    return Maxima(pos_m=g("LQR_MAX_POS"), alt_m=g("LQR_MAX_ALT"), ang_rad=math.radians(g("LQR_MAX_ANG")),
                  yaw_rad=math.radians(g("LQR_MAX_YAW")), vel_m_s=g("LQR_MAX_VEL"),
                  vz_m_s=g("LQR_MAX_VZ"), rate_rad_s=math.radians(g("LQR_MAX_RATE")),
                  yaw_rate_rad_s=math.radians(g("LQR_MAX_YRATE")), int_pos_m_s=g("LQR_MAX_IPOS"),
                  int_alt_m_s=g("LQR_MAX_IALT"), int_yaw_rad_s=math.radians(g("LQR_MAX_IYAW")),
                  volt_v=g("LQR_MAX_VOLT"))


def default_gain_table(params: ParamStore, model: VehicleModel, loop_hz: int) -> list[GainEntry]:
    """The table of a wiped EEPROM: one hover LQI entry (full12i), ``control.dlqr`` on the model
    discretised at this loop's period, Bryson weights from the LQR_MAX_* physical maxima.
    Returned as the EEPROM holds it (float32), so the first boot flies what later boots read.

    Raises ValueError when the model cannot be designed for (e.g. motors that cannot hover)."""
    from .control.design.table import design_table
    entries = [t.entry for t in design_table("full12", "lqi", ["hover"], model, dt=1.0 / loop_hz,
                                             maxima=bryson_maxima(params))]
    return decode_table(encode_table(entries))


def validate_gain_table(entries: list[GainEntry], model: VehicleModel, loop_hz: int) -> str | None:
    """Why the firmware would not fly this table, or None.

    The table must hold a position entry (full12 or full12i) for the modes that hold
    position; every entry must be one the law can fly as stored (scheduled on states a
    reference names, position entries level at psi = 0: ``gain_schedule.entry_problem``) and be
    closed-loop stable on the firmware's own model at its x_eq as the loop samples it (ZOH at
    1/loop_hz, |z| < 1).
    """
    from .control.design.table import stability_margin
    from .control.gain_schedule import POSITION_MODELS, entry_problem
    if not any(e.model in POSITION_MODELS for e in entries):
        return "no full12/full12i entry: the vehicle could not hold position"
    for i, e in enumerate(entries):
        if e.model not in MODELS:
            return f"entry {i}: unknown model {e.model!r}"
        why = entry_problem(i, e)
        if why:
            return why
        try:
            z = stability_margin(e, model, 1.0 / loop_hz)
        except ValueError as exc:
            return f"entry {i} ({e.method} {e.model}): {exc}"
        if not z < 1.0:
            return (f"entry {i} ({e.method} {e.model}) is unstable at {loop_hz} Hz on this "
                    f"vehicle's model (|z| = {z:.3f})")
    return None


class GainTable:
    """The table the controller is built from; replaced whole by an upload (next arming)."""

    def __init__(self, entries: list[GainEntry]):
        self.entries = list(entries)

    def replace_all(self, entries: list[GainEntry]) -> None:
        self.entries = list(entries)


def load_gains(eeprom: Eeprom, params: ParamStore, model: VehicleModel, say,
               loop_hz: int = 400) -> GainTable:
    """The stored table if this vehicle can fly it, else the default design.

    The default is stored only into an empty or unreadable gains area: a stored table that is
    refused (say after a change of VEH_* or SCHED_LOOP_RATE) is left in the EEPROM, so putting
    the parameter back brings it back. A model the default cannot be designed for leaves no
    table: the state-feedback controller then refuses to arm, saying why.
    """
    try:
        table = load_table(eeprom)
    except GainTableError as exc:
        say(f"gain table in EEPROM unreadable ({exc}); designing the default")
        table = None
    refused = False
    if table:
        why = validate_gain_table(table, model, loop_hz)
        if why is None:
            return GainTable(table)
        say(f"gain table in EEPROM not flown ({why}); flying the default, the stored table kept")
        refused = True
    try:
        table = default_gain_table(params, model, loop_hz)
    except ValueError as exc:
        say(f"gain table: the default cannot be designed for this vehicle's parameters ({exc}); "
            f"the state-feedback controller will not arm")
        return GainTable([])
    if refused:
        return GainTable(table)
    try:
        store_table(eeprom, table)
        say("gain table: designed the default hover LQI (dlqr at the loop period) and stored it")
    except (AreaTooSmall, GainTableError) as exc:
        say(f"gain table not stored: {exc}")
    return GainTable(table)


# --- the controller (CTRL_TYPE, quadsitl_common/controllers.py) ---
LINEAR_KINDS = {CTRL_PD: "pd", CTRL_LEAD: "lead", CTRL_PID: "pid", CTRL_PID_OPT: "pid-opt"}


def _linear_inputs(params: ParamStore) -> tuple:
    """(kind, LoopSpec fields, PID pole multiple, PID-opt tuning): what the cascade's design reads."""
    g = params.get
    return (LINEAR_KINDS[g("CTRL_TYPE")],
            (g("LIN_RATE_MAX"), g("LIN_ATT_STEP"), g("LIN_OVERSHOOT"), g("LIN_SLOW")),
            g("PID_POLE_MUL"), (g("PIDO_K"), g("PIDO_Z1"), g("PIDO_Z2"), g("PIDO_P")))


@lru_cache(maxsize=16)
def _linear_design(kind: str, spec: tuple, pole_mult: float, pid_opt: tuple, loop_hz: int):
    """(design, None) or (None, why): seed 000 sec. 5.1 by pole placement, checked as the loop
    samples it. Cached by value: the prearm check runs at every SYS_STATUS, and an eigenvalue
    check costs milliseconds."""
    from .control.design.seed000 import LABELS, LoopSpec, cascade_problem, design_cascade
    try:
        design = design_cascade(kind, LoopSpec(*spec), pid_pole_mult=pole_mult, pid_opt=pid_opt)
    except ValueError as exc:
        label, number = LABELS[kind]
        return None, f"{label} (CTRL_TYPE {number}) cannot be designed from its parameters: {exc}"
    why = cascade_problem(design, 1.0 / loop_hz)
    return (None, why) if why else (design, None)


def controller_problem(params: ParamStore, gains: GainTable, *, loop_hz: int = 400) -> str | None:
    """Why the controller CTRL_TYPE asks for cannot fly (a prearm check), or None."""
    from .control.gain_schedule import POSITION_MODELS
    ctrl = params.get("CTRL_TYPE")
    if params.get("CTRL_DOB") == 1 and ctrl not in LINEAR_KINDS:
        # the state feedback has its LQI integral action and the ISMC its integral surface
        return (f"Preflight Fail: the disturbance observer (CTRL_DOB 1) is for PD/lead/PID "
                f"(CTRL_TYPE 3..6), not {controller_name(ctrl)} (CTRL_TYPE {ctrl})")
    if ctrl in LINEAR_KINDS:
        _, why = _linear_design(*_linear_inputs(params), int(loop_hz))
        return f"Preflight Fail: {why}" if why else None
    if ctrl == CTRL_LQR and not any(e.model in POSITION_MODELS for e in gains.entries):
        return "Preflight Fail: no gain table for the state-feedback controller (CTRL_TYPE 0)"
    return None


def build_controller(params: ParamStore, model: VehicleModel, gains: GainTable, loop_hz: int = 400):
    """The law CTRL_TYPE selects, designed from the parameters now (at every arming);
    ValueError naming why it cannot be built (the vehicle then keeps the law it has)."""
    g = params.get
    ctrl = g("CTRL_TYPE")
    drag = g("VEH_DRAG")
    if ctrl in (CTRL_ISMC, CTRL_SMC):
        from .control.ismc import Ismc
        return Ismc(model, lambda_pos=g("ISMC_LAM_POS"), lambda_alt=g("ISMC_LAM_ALT"),
                    lambda_att=g("ISMC_LAM_ATT"), lambda_yaw=g("ISMC_LAM_YAW"),
                    k_pos=g("ISMC_K_POS"), phi_pos=g("ISMC_PHI_POS"), k_alt=g("ISMC_K_ALT"),
                    phi_alt=g("ISMC_PHI_POS"), k_att=g("ISMC_K_ATT"), phi_att=g("ISMC_PHI"),
                    k_yaw=g("ISMC_K_YAW"), phi_yaw=g("ISMC_PHI"),
                    switching=("sgn", "sat", "tanh")[g("ISMC_SWITCH")],
                    integral=ctrl == CTRL_ISMC, drag_n_s_m=drag, dt_nominal_s=1.0 / loop_hz)
    if ctrl in LINEAR_KINDS:
        from .control.linear_cascade import LinearCascade
        design, why = _linear_design(*_linear_inputs(params), int(loop_hz))
        if design is None:
            raise ValueError(why)
        return LinearCascade(model, design, tracking=g("CTRL_TRACK") == 1,
                             observer_rad_s=g("CTRL_DOB_W") if g("CTRL_DOB") == 1 else None,
                             drag_n_s_m=drag, dt_nominal_s=1.0 / loop_hz)
    from .control.gain_schedule import POSITION_MODELS
    from .control.scheduled import ScheduledStateFeedback
    if not any(e.model in POSITION_MODELS for e in gains.entries):
        raise ValueError("the gain table has no full12 entry for the state-feedback controller")
    return ScheduledStateFeedback(gains.entries, model, dt_s=1.0 / loop_hz,
                                  blend_s=params.get("GT_BLEND_T"),
                                  battery_weighting=params.get("GT_BS_PACKS") == 1,
                                  gramian_s=params.get("GT_GRAM_T"), drag_n_s_m=drag)
# --- end controller ---


def build_estimator(params: ParamStore, model: VehicleModel, loop_hz: int):
    from .estimation.design import EstimatorConfig
    from .estimation.estimator import Estimator
    g = params.get
    cfg = EstimatorConfig(accel_noise_m_s2=g("EST_ACC_NOISE"), gyro_noise_rad_s=g("EST_GYR_NOISE"),
                          mag_noise_gauss=g("EST_MAG_NOISE"), baro_noise_pa=g("EST_BARO_NOISE"),
                          gps_pos_noise_m=g("EST_GPS_P_NOISE"), gps_vel_noise_m_s=g("EST_GPS_V_NOISE"),
                          accel_bias_walk_m_s2_sqrt_s=g("EST_ABIAS_PNOISE"),
                          gyro_bias_walk_rad_s_sqrt_s=g("EST_GBIAS_PNOISE"),
                          gps_delay_s=g("EKF2_GPS_DELAY") / 1000.0,
                          mag_declination_rad=math.radians(g("EKF2_MAG_DECL")))
    return Estimator(model, cfg, loop_hz)


def build_pwm(params: ParamStore) -> PwmMapper:
    return PwmMapper(params.get("PWM_MIN"), params.get("PWM_MAX"), params.get("PWM_DISARMED"))


# --- mission store (storage/mission_store.py, gcs/missions.py) ---
def build_missions(eeprom: Eeprom, dataman_storage, *, navigator, system_id: int, notify, say):
    """The mission service over the board's store (`dataman_storage` unused when the EEPROM has it),
    handing the stored mission and every upload to `navigator` (the Commander).

    A corrupt store leaves `load_problem` set (the caller announces it) and no mission.
    """
    from .gcs.missions import MissionService
    store = EepromMissionStore(eeprom) if eeprom.profile.missions_in_eeprom else \
        DatamanStore(dataman_storage, eeprom.board)
    missions = MissionService(store, navigator, system_id=system_id, notify=notify)
    if missions.mission:
        say(f"mission: {len(missions.mission)} items loaded ({store.capacity} fit the {eeprom.board})")
    return missions
# --- end mission store ---


# --- MAVLink 2 signing (storage/signing_store.py, gcs/signing.py) ---
def load_signing(eeprom: Eeprom, boot_key: bytes | None, boot_timestamp: int, say):
    """(store, record) for the GCS services: the key in the EEPROM, or `boot_key`
    (``--signing-key-file``) stored as SETUP_SIGNING would store it. The same key again (every
    reboot re-reads the option) keeps the stored timestamp if it is newer."""
    store = SigningStore(eeprom)
    try:
        record = store.load()
    except SigningStoreError as exc:
        say(f"signing key in EEPROM unreadable ({exc}); signing off")
        record = None
    if boot_key is not None:
        timestamp = max(boot_timestamp, record.timestamp if record and record.key == boot_key else 0)
        try:
            store.save(boot_key, timestamp)
        except (AreaTooSmall, StorageError) as exc:
            say(f"--signing-key-file: key not stored ({exc}); signing with it until shutdown")
        record = SigningRecord(bytes(boot_key), timestamp)
    if record is not None:
        say("MAVLink 2 signing on: unsigned messages are refused")
    return store, record
# --- end MAVLink 2 signing ---
