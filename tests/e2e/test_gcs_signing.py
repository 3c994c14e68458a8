"""Issue 12 "Must show", MAVLink 2 signing: with a key set, an unsigned arm is refused and a
signed one accepted, a captured signed COMMAND_LONG replayed is refused, the key set by
SETUP_SIGNING survives a reboot; pymavlink (with ``quadsitl mission upload --signing-key``) and
MAVProxy (``signing setup PASSPHRASE``) fly a mission with the key."""
import argparse
import socket
import time

import pytest

from gcs_tools.link import LinkTimeout
from gcs_tools.mission_cli import register
from quadsitl_common.px4_sitl import GCS_LOCAL_PORT
from quadsitl_common.signing_key import key_from_text, timestamp_from_unix_s
from tests.e2e.sitl_run import Sitl
from tests.ground_station import M, GroundStation

PASSPHRASE = "issue12-signing"
KEY = key_from_text(PASSPHRASE)
ARM = M.MAV_CMD_COMPONENT_ARM_DISARM
# take off to 3 m, 5 m north, land there: short, and it ends disarmed
MISSION = [
    (0, 1, 3, 22, 0, 0, 0, 0, -15.793900, -47.882800, 3.0, 1),      # NAV_TAKEOFF
    (1, 0, 3, 16, 0, 1, 0, 0, -15.793855, -47.882800, 3.0, 1),      # NAV_WAYPOINT
    (2, 0, 3, 21, 0, 0, 0, 0, -15.793855, -47.882800, 0.0, 1),      # NAV_LAND
]


def write_wpl(path, home_line=False):
    """QGC WPL 110; `home_line`: ArduPilot's planned home first (`quadsitl mission` wants it),
    else seq 0 is the first item (as MAVProxy sends it to PX4)."""
    rows = [(0, 0, 0, 16, 0, 0, 0, 0, -15.7939, -47.8828, 1172.0, 1)] if home_line else []
    rows += [(seq + home_line, *r[1:]) for seq, r in enumerate(MISSION)]
    text = ["QGC WPL 110"] + ["\t".join(f"{v:.6f}" if isinstance(v, float) else str(v) for v in r)
                              for r in rows]
    path.write_text("\n".join(text) + "\n")


def armed(gcs):
    return lambda m: m.get_srcSystem() == gcs.target and bool(m.base_mode & M.MAV_MODE_FLAG_SAFETY_ARMED)


def refused(client, *params) -> bool:
    """No COMMAND_ACK at all for an arm/disarm from `client`: the vehicle did not answer."""
    try:
        client.command(ARM, *params, timeout_s=3.0)
    except LinkTimeout:
        return True
    return False


def signed_arm(gcs, timeout_s=60.0) -> bytes:
    """Arm with a signed COMMAND_LONG, retrying past the prearm checks; the frame that armed."""
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        frame = gcs.mav.command_long_encode(gcs.target, 1, ARM, 0, 1, 0, 0, 0, 0, 0, 0).pack(gcs.mav)
        gcs.conn.write(frame)
        try:
            ack = gcs.wait(lambda m: m.command == ARM, "COMMAND_ACK", 2.0, "arm ack")
        except LinkTimeout:
            continue
        if ack.result == M.MAV_RESULT_ACCEPTED:
            return frame
        time.sleep(0.2)
    raise LinkTimeout("vehicle never accepted the signed arm")


def no_armed_heartbeat(gcs, seconds) -> bool:
    try:
        gcs.wait(armed(gcs), "HEARTBEAT", seconds, "armed")
    except LinkTimeout:
        return True
    return False


def reboot(gcs, run):
    assert gcs.command(M.MAV_CMD_PREFLIGHT_REBOOT_SHUTDOWN, 1).result == M.MAV_RESULT_ACCEPTED
    deadline = time.monotonic() + 30
    while "rebooting" not in run.log_text() and time.monotonic() < deadline:
        time.sleep(0.1)
    gcs.wait_heartbeat(30)


def test_signing_refuses_unsigned_and_replayed_commands_and_the_key_survives_a_reboot(tmp_path):
    run = Sitl(tmp_path, firmware_args=["--wipe"])
    gcs = GroundStation(run.gcs_port, target_system=run.instance + 1)
    stranger = GroundStation(run.api_port, target_system=run.instance + 1)     # no key
    try:
        gcs.wait_heartbeat()
        stranger.wait_heartbeat()
        # no key yet: the first local GCS sets one (PX4 would want USB; our links are loopback)
        gcs.mav.setup_signing_send(gcs.target, 1, list(KEY), timestamp_from_unix_s(time.time()))
        gcs.sign_with(KEY)
        gcs.wait(lambda m: "signing on" in m.text, "STATUSTEXT", 10, "signing on")

        assert refused(stranger, 1), "an unsigned arm was answered"
        assert no_armed_heartbeat(gcs, 1.0)
        frame = signed_arm(gcs)
        gcs.wait(armed(gcs), "HEARTBEAT", 10, "armed")
        assert gcs.command(ARM, 0).result == M.MAV_RESULT_ACCEPTED
        gcs.wait_disarmed(10)

        # the captured frame that armed, replayed from another socket and from the GCS's own
        with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
            s.sendto(frame, ("127.0.0.1", GCS_LOCAL_PORT + run.instance))
        gcs.conn.write(frame)
        assert no_armed_heartbeat(gcs, 2.0), "a replayed arm armed the vehicle"

        reboot(gcs, run)                      # the key is in the EEPROM now, not on the command line
        assert refused(stranger, 1)
        signed_arm(gcs)
        assert gcs.command(ARM, 0).result == M.MAV_RESULT_ACCEPTED
    finally:
        gcs.close()
        stranger.close()
        run.stop()
    log = run.log_text()
    first, second = log.split("firmware_py: rebooting")
    assert "'replayed signature': 2" in first and "'unsigned message'" in first, first[-600:]
    assert "MAVLink 2 signing on" in second and "'unsigned message'" in second


def quadsitl_mission(master, *argv, timeout_s=60):
    ap = argparse.ArgumentParser(prog="quadsitl")
    register(ap.add_subparsers(dest="cmd", required=True))
    args = ap.parse_args(["mission", *argv, "--master", master, "--timeout", str(timeout_s)])
    return args.func(args)


def fly_mission(gcs):
    """Arm, MISSION_START, and wait for the landing's disarm; the items reached."""
    signed_arm(gcs)
    assert gcs.command(M.MAV_CMD_MISSION_START, 0, 0).result == M.MAV_RESULT_ACCEPTED
    reached = set()
    deadline = time.monotonic() + 180
    while time.monotonic() < deadline:
        msg = gcs.recv(["MISSION_ITEM_REACHED", "HEARTBEAT"], timeout_s=0.5)
        if msg is None or msg.get_srcSystem() != gcs.target:
            continue
        if msg.get_type() == "MISSION_ITEM_REACHED":
            reached.add(msg.seq)
        elif not msg.base_mode & M.MAV_MODE_FLAG_SAFETY_ARMED and reached:
            return reached
    raise AssertionError(f"mission not completed in time; reached {sorted(reached)}")


def test_pymavlink_and_the_quadsitl_tools_fly_a_mission_with_the_key(tmp_path, capsys):
    key_file = tmp_path / "key.txt"
    key_file.write_text(PASSPHRASE + "\n")
    wpl = tmp_path / "mission.waypoints"
    write_wpl(wpl, home_line=True)
    run = Sitl(tmp_path, firmware_args=["--wipe", "--signing-key-file", str(key_file)])
    master = f"udpin:127.0.0.1:{run.gcs_port}"
    try:
        # without the key the vehicle ignores the tool
        assert quadsitl_mission(master, "upload", str(wpl), timeout_s=5) != 0
        assert "no answer" in capsys.readouterr().err
        assert quadsitl_mission(master, "upload", str(wpl), "--signing-key", str(key_file)) == 0
        gcs = GroundStation(run.gcs_port, target_system=run.instance + 1)
        gcs.sign_with(KEY)
        try:
            gcs.wait_heartbeat()
            assert fly_mission(gcs) >= {0, 1}
        finally:
            gcs.close()
    finally:
        run.stop()
    assert "MAVLink 2 signing on" in run.log_text()


def test_quadsitl_sitl_signing_key_becomes_the_firmwares_option(tmp_path):
    from gcs_tools.sitl_cli import add_fleet_args, fleet_options
    key_file = tmp_path / "key.txt"
    key_file.write_text("ab" * 32)
    ap = argparse.ArgumentParser()
    add_fleet_args(ap)
    opts = fleet_options(ap.parse_args(["--signing-key", str(key_file)]), default_speed="1")
    assert opts.firmware_args[-2:] == ["--signing-key-file", str(key_file.resolve())]
    assert fleet_options(ap.parse_args([]), default_speed="1").firmware_args == []
    key_file.write_text("two words")
    with pytest.raises(SystemExit):
        ap.parse_args(["--signing-key", str(key_file)])


@pytest.mark.slow
def test_mavproxy_signing_setup_then_flies_a_mission_signed(tmp_path):
    pytest.importorskip("MAVProxy")
    pytest.importorskip("serial")
    from tests.e2e import test_gcs_mavproxy as mavproxy
    if mavproxy.MAVPROXY is None:
        pytest.skip("mavproxy.py not installed")
    wpl = tmp_path / "mission.txt"
    write_wpl(wpl)
    run = Sitl(tmp_path, firmware_args=["--wipe"], speed="1")
    api = GroundStation(run.api_port, target_system=run.instance + 1)
    api.sign_with(KEY)                                    # hears the vehicle only once it signs
    mp = mavproxy.MavProxy(tmp_path, run.gcs_port)
    try:
        mp.expect("parameters", timeout_s=60)             # the link is up (unsigned so far)
        mp.send("module load signing")                    # not among the test's headless modules
        mp.expect("Loaded module signing", timeout_s=10)
        mp.send(f"signing setup {PASSPHRASE}")
        mp.expect("Setup signing key", timeout_s=10)
        api.wait_heartbeat(30)                            # signed with the passphrase's key
        mp.send(f"wp load {wpl}")
        mp.expect("Got MISSION_ACK: TYPE_MISSION: ACCEPTED", timeout_s=30)
        mp.arm(within_s=60)
        mp.send("long DO_SET_MODE 1 4 4")                 # AUTO.MISSION (`mode MISSION` is broken for PX4)
        mp.expect("Got COMMAND_ACK: DO_SET_MODE: ACCEPTED", timeout_s=10)
        api.wait(lambda m: m.seq == len(MISSION) - 1, "MISSION_ITEM_REACHED", 120, "the last item")
        api.wait_disarmed(120)
    finally:
        mp.close()
        api.close()
        run.stop()


@pytest.mark.slow
def test_the_key_survives_a_relaunch_and_a_wipe_clears_it(tmp_path):
    eeprom = tmp_path / "eeprom.bin"

    def vehicle(*args):
        run = Sitl(tmp_path, firmware_args=list(args), eeprom=eeprom)
        gcs = GroundStation(run.gcs_port, target_system=run.instance + 1)
        gcs.wait_heartbeat()
        return run, gcs

    run, gcs = vehicle("--wipe")
    try:
        gcs.mav.setup_signing_send(gcs.target, 1, list(KEY), timestamp_from_unix_s(time.time()))
        gcs.wait(lambda m: "signing on" in m.text, "STATUSTEXT", 10, "signing on")
    finally:
        gcs.close()
        run.stop()
    run, gcs = vehicle()                                   # a new process on the same EEPROM
    try:
        assert refused(gcs, 0)
    finally:
        gcs.close()
        run.stop()
    assert "MAVLink 2 signing on" in run.log_text()
    run, gcs = vehicle("--wipe")
    try:
        assert not refused(gcs, 0)                         # answered: no key any more
    finally:
        gcs.close()
        run.stop()
