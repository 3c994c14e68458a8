"""A flown inspection mission, plant + firmware in process, the ground station over UDP: upload
with pymavlink, arm, start, every MISSION_ITEM_REACHED seen, return to launch and land at home; the truth log stays within the
seed 000 inspection limits (speed <= 4 m/s, body rates <= 75 deg/s) the whole time."""
import math
import time

import numpy as np
import pytest

from sitl_plant import truth_log
from tests.ground_station import M, GroundStation
from tests.e2e.sitl_run import InProcessSitl as Sitl
from tests.e2e.test_mission_protocol import upload

HOME = (-15.7939, -47.8828)
ALT_M = 5.0
ARM_AT_S, START_AT_S = 25.0, 25.5      # the --commands fallback, when MISSION_START is not served


def mission(target):
    """Take-off, five waypoints along the bike path (one with a hold and a heading), a speed change,
    then return to launch."""
    wps = [(1.0, 0.8, 0.0, math.nan), (2.0, 1.6, 2.0, 90.0), (3.0, 2.4, 0.0, math.nan),
           (2.0, 3.2, 0.0, math.nan), (1.0, 4.0, 1.0, math.nan)]   # (north 1e-4 deg, east 1e-4 deg, hold s, yaw deg)
    rows = [(M.MAV_CMD_NAV_TAKEOFF, M.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT, (0, 0, 0, math.nan), HOME, ALT_M)]
    for i, (dn, de, hold, yaw) in enumerate(wps):
        rows.append((M.MAV_CMD_NAV_WAYPOINT, M.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT, (hold, 1.5, 0, yaw),
                     (HOME[0] + dn * 1e-4, HOME[1] + de * 1e-4), ALT_M + 0.5 * i))
        if i == 2:
            rows.append((M.MAV_CMD_DO_CHANGE_SPEED, M.MAV_FRAME_MISSION, (1, 3.0, -1, 0), (0.0, 0.0), 0.0))
    rows.append((M.MAV_CMD_NAV_RETURN_TO_LAUNCH, M.MAV_FRAME_MISSION, (0, 0, 0, 0), (0.0, 0.0), 0.0))
    items = []
    for seq, (cmd, frame, p, (lat, lon), z) in enumerate(rows):
        scale = 1e7 if frame != M.MAV_FRAME_MISSION else 1.0
        items.append(M.MAVLink_mission_item_int_message(target, M.MAV_COMP_ID_AUTOPILOT1, seq, frame, cmd,
                                                        int(seq == 0), 1, *p, round(lat * scale),
                                                        round(lon * scale), z))
    return items


def set_param(gcs, name, value):
    gcs.conn.mav.param_set_send(gcs.target, 1, name.encode(), float(value), M.MAV_PARAM_TYPE_REAL32)
    gcs.wait(lambda m: m.param_id == name, "PARAM_VALUE", 10, f"{name} echo")


def mission_start_served(tmp_path) -> bool:
    """Does this firmware's GCS answer MAV_CMD_MISSION_START (the GCS services may not have it yet)?"""
    d = tmp_path / "probe"
    d.mkdir()
    run = Sitl(d, firmware_args=["--wipe"])
    gcs = GroundStation(run.gcs_port, target_system=run.instance + 1)
    try:
        gcs.wait_heartbeat()
        return gcs.command(M.MAV_CMD_MISSION_START, 0, 0).result != M.MAV_RESULT_UNSUPPORTED
    finally:
        gcs.close()
        run.stop()


def fly(tmp_path, link_loss_after_seq=None):
    """Fly the mission; with `link_loss_after_seq`, the ground station goes silent once that item
    is reached (COM_DL_LOSS_T 5 s) and the vehicle must return on its own."""
    served = mission_start_served(tmp_path)
    schedule = [] if served else ["--commands", f"{ARM_AT_S}:arm;{START_AT_S}:mission"]
    run = Sitl(tmp_path, firmware_args=["--wipe", *schedule])
    gcs = GroundStation(run.gcs_port, target_system=run.instance + 1)
    reached, texts, modes = [], [], set()
    try:
        gcs.wait_heartbeat()
        set_param(gcs, "RTL_RETURN_ALT", 8.0)
        set_param(gcs, "COM_DL_LOSS_T", 300 if link_loss_after_seq is None else 5)
        items = mission(gcs.target)
        upload(gcs.conn, gcs.target, items)
        t_up = gcs.recv("ATTITUDE").time_boot_ms / 1000.0
        if served:
            assert gcs.arm().result == M.MAV_RESULT_ACCEPTED
            assert gcs.command(M.MAV_CMD_MISSION_START, 0, 0).result == M.MAV_RESULT_ACCEPTED
        else:
            assert t_up < ARM_AT_S, f"upload finished at sim {t_up:.1f} s, after the scheduled arm"
        deadline = time.monotonic() + 400.0
        armed_seen, disarmed = False, False
        last_hb = 0.0
        while time.monotonic() < deadline and not disarmed:
            silent = link_loss_after_seq is not None and link_loss_after_seq in reached
            gcs.send_heartbeats = not silent          # this loop paces its own heartbeats
            if time.monotonic() - last_hb > 0.1 and not silent:
                gcs.conn.mav.heartbeat_send(M.MAV_TYPE_GCS, M.MAV_AUTOPILOT_INVALID, 0, 0, 0)
                last_hb = time.monotonic()
            msg = gcs.recv(["MISSION_ITEM_REACHED", "HEARTBEAT", "STATUSTEXT"], timeout_s=0.1)
            if msg is None or msg.get_srcSystem() != gcs.target:
                continue
            if msg.get_type() == "MISSION_ITEM_REACHED":
                if not reached or reached[-1] != msg.seq:
                    reached.append(msg.seq)
            elif msg.get_type() == "STATUSTEXT":
                texts.append(msg.text)
            else:
                armed = bool(msg.base_mode & M.MAV_MODE_FLAG_SAFETY_ARMED)
                modes.add(msg.custom_mode)
                armed_seen |= armed
                disarmed = armed_seen and not armed
        assert disarmed, f"not landed and disarmed in time; reached {reached}; texts {texts}"
        # the last REACHED repeats at 1 Hz for a while: collect a few more seconds for stragglers
        end = time.monotonic() + 2.0
        while time.monotonic() < end:
            msg = gcs.recv("MISSION_ITEM_REACHED", timeout_s=0.5)
            if msg is not None and (not reached or reached[-1] != msg.seq):
                reached.append(msg.seq)
    finally:
        gcs.close()
        run.stop()
    return len(items), reached, texts, truth_log.load(run.truth_path), run.log_text()


@pytest.mark.slow
def test_an_inspection_mission_flies_every_item_returns_and_stays_within_the_limits(tmp_path):
    n, reached, texts, t, log = fly(tmp_path)
    assert reached == list(range(n)), f"MISSION_ITEM_REACHED {reached}"
    assert "Landing detected" in log
    # landed at home: truth within 1 m of the take-off spot, on the ground, motors off
    assert t["on_ground"][-1] == 1.0 and t["pwm1_us"][-1] == 1000.0
    airborne = np.nonzero(t["on_ground"] == 0.0)[0]
    i0 = airborne[0]
    home = np.array([t["n_m"][i0], t["e_m"][i0]])
    end = np.array([t["n_m"][-1], t["e_m"][-1]])
    assert np.linalg.norm(end - home) < 1.0, f"landed {np.linalg.norm(end - home):.2f} m from home"
    # it really went: the farthest waypoint is ~45 m out
    far = float(np.max(np.hypot(t["n_m"] - home[0], t["e_m"] - home[1])))
    assert far > 35.0
    # inspection limits on truth, the whole flight
    speed = np.sqrt(t["vn_m_s"] ** 2 + t["ve_m_s"] ** 2 + t["vd_m_s"] ** 2)
    rates = np.degrees(np.abs(np.stack([t["p_rad_s"], t["q_rad_s"], t["r_rad_s"]])))
    print(f"max speed {speed.max():.2f} m/s, max body rate {rates.max():.1f} deg/s "
          f"(p {rates[0].max():.1f}, q {rates[1].max():.1f}, r {rates[2].max():.1f}), "
          f"farthest {far:.1f} m, landed {np.linalg.norm(end - home):.2f} m from home")
    assert speed.max() <= 4.0
    assert rates.max() <= 75.0


def test_gcs_link_loss_during_the_mission_returns_and_lands_at_home(tmp_path):
    n, reached, texts, t, log = fly(tmp_path, link_loss_after_seq=2)
    assert reached[:3] == [0, 1, 2] and n - 1 not in reached       # the RTL item was never flown
    assert any("GCS link lost" in x for x in texts), texts
    assert "Failsafe: GCS link lost, returning to launch" in log
    assert t["on_ground"][-1] == 1.0 and t["pwm1_us"][-1] == 1000.0
    i0 = np.nonzero(t["on_ground"] == 0.0)[0][0]
    home = np.array([t["n_m"][i0], t["e_m"][i0]])
    end = np.array([t["n_m"][-1], t["e_m"][-1]])
    assert np.linalg.norm(end - home) < 1.0, f"landed {np.linalg.norm(end - home):.2f} m from home"
