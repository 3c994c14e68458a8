"""quadsitl record, inspect and watch against the real plant + firmware over UDP."""
import argparse
import subprocess
import sys
import time

import pytest

from gcs_tools import inspect as insp
from gcs_tools import watch
from gcs_tools import telemetry as tm
from gcs_tools.link import Link, M
from tests.e2e.sitl_run import Sitl
from tests.ground_station import GroundStation

RECORD_S = 5.0


def cli(module, *argv):
    ap = argparse.ArgumentParser()
    sub = ap.add_subparsers(dest="cmd", required=True)
    module.register(sub)
    args = ap.parse_args(list(argv))
    return args.func(args)


@pytest.fixture(scope="module")
def vehicle(tmp_path_factory):
    run = Sitl(tmp_path_factory.mktemp("gcs_tools_telemetry"), firmware_args=["--wipe"])
    gcs = GroundStation(run.gcs_port, target_system=run.instance + 1)
    try:
        gcs.wait_heartbeat()            # up and talking before a 2 s `inspect` listens to it
        gcs.close()
        yield run
    finally:
        run.stop()


@pytest.fixture(scope="module")
def recording(vehicle, tmp_path_factory):
    """5 s of the vehicle's GCS link, with the truth streams asked for; (path, stdout, stderr)."""
    path = tmp_path_factory.mktemp("rec") / "sortie.tlog"
    r = subprocess.run([sys.executable, "-c", CLI_CODE, "record", str(path), "--master",
                        f"udpin:127.0.0.1:{vehicle.gcs_port}", "--duration", str(RECORD_S)],
                       capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stderr
    return path, r.stdout, r.stderr


CLI_CODE = ("import argparse, sys; from gcs_tools import record; ap = argparse.ArgumentParser(); "
            "record.register(ap.add_subparsers(dest='c')); a = ap.parse_args(sys.argv[1:]); sys.exit(a.func(a))")


def summary_of(path):
    reader = tm.TlogReader(path)
    s = insp.summarise(reader, None, reader)
    return s, reader.totals


def test_record_writes_a_clean_log_of_the_vehicle(recording, vehicle):
    path, out, _ = recording
    s, totals = summary_of(path)
    n = int(out.split("recorded ")[1].split()[0])
    assert totals.records == n and totals.bad_bytes == 0 and totals.truncated_bytes == 0
    assert RECORD_S - 0.5 <= totals.last_stamp_s - totals.first_stamp_s <= RECORD_S + 1.0   # wall stamps
    assert {k[0] for k in s.types} == {vehicle.instance + 1, 255}       # the vehicle, and what we sent (as MAVProxy logs)
    assert {k[2] for k in s.types if k[0] == 255} <= {"HEARTBEAT", "COMMAND_LONG"}


def test_inspect_gives_stream_rates_in_vehicle_time(recording, vehicle):
    path, _, _ = recording
    s, _ = summary_of(path)
    sysid = vehicle.instance + 1
    hb, att = s.types[(sysid, 1, "HEARTBEAT")], s.types[(sysid, 1, "ATTITUDE")]
    assert hb.base == att.base == "vehicle"
    assert hb.series.rate_hz == pytest.approx(1.0, rel=0.05)         # lockstep runs faster than wall time:
    assert att.series.rate_hz == pytest.approx(20.0, rel=0.02)       # wall-clock rates would be several x
    assert att.series.max_gap_s < 0.2
    assert hb.count < att.count / 10


def test_truth_is_recorded_or_its_refusal_warned(recording, vehicle):
    path, _, err = recording
    s, _ = summary_of(path)
    truth = s.types.get((vehicle.instance + 1, 1, "HIL_STATE_QUATERNION"))
    if "did not stream HIL_STATE_QUATERNION" in err:
        assert truth is None
    else:
        assert truth is not None and truth.series.rate_hz == pytest.approx(50.0, rel=0.05)


def test_inspect_cli_table(recording, vehicle, capsys):
    path, _, _ = recording
    assert cli(insp, "inspect", str(path), "--types", "HEARTBEAT,ATTITUDE") == 0
    out = capsys.readouterr().out
    rates = {line.split()[1]: float(line.split()[3]) for line in out.splitlines()
             if line.split()[1:2] in (["HEARTBEAT"], ["ATTITUDE"]) and line.split()[0] == f"{vehicle.instance + 1}/1"}
    assert rates == {"HEARTBEAT": pytest.approx(1.0, rel=0.05), "ATTITUDE": pytest.approx(20.0, rel=0.02)}
    assert "LOITER, disarmed" in out


def test_inspect_a_live_link(vehicle, capsys):
    assert cli(insp, "inspect", "--master", f"udpin:127.0.0.1:{vehicle.gcs_port}", "--duration", "2") == 0
    out = capsys.readouterr().out
    hb = next(line.split() for line in out.splitlines() if " HEARTBEAT " in line)
    assert hb[0] == f"{vehicle.instance + 1}/1" and hb[4] == "vehicle"
    assert float(hb[3]) == pytest.approx(1.0, rel=0.15)       # few heartbeats in 2 s of wall time


def test_watch_once_shows_mode_and_sysid(vehicle, capsys):
    assert cli(watch, "watch", "--master", f"udpin:127.0.0.1:{vehicle.gcs_port}", "--once", "--duration", "2") == 0
    rows = dict(line.split(None, 1) for line in capsys.readouterr().out.splitlines()[1:] if " " in line)
    assert rows["vehicle"].startswith(f"sysid {vehicle.instance + 1}  QUADROTOR  PX4")
    assert rows["mode"].startswith("LOITER  disarmed")
    assert rows["landed"] == "ON_GROUND"
    assert rows["gps"].startswith("3D_FIX")
    link = rows["link"]
    rate = float(link.split()[0])
    assert rate > 50 and "heartbeat" in link and "loss 0.0 %" in link


def test_watch_prints_one_line_per_refresh_into_a_pipe(vehicle, capsys):
    assert cli(watch, "watch", "--master", f"udpin:127.0.0.1:{vehicle.gcs_port}", "--duration", "2.2") == 0
    lines = capsys.readouterr().out.splitlines()
    assert 3 <= len(lines) <= 5                                      # ~2 Hz
    assert all(f"vehicle sysid {vehicle.instance + 1}" in line and "mode LOITER" in line for line in lines)


def test_watch_replays_the_recording(recording, vehicle, capsys):
    path, _, _ = recording
    assert cli(watch, "watch", "--master", str(path)) == 0
    out = capsys.readouterr().out
    assert "at end" in out and f"sysid {vehicle.instance + 1}" in out and "LOITER" in out


def test_record_until_disarmed_while_another_link_drives(vehicle, tmp_path):
    """What `quadsitl fly` does: record the GCS port while commands go over the API port."""
    path = tmp_path / "armed.tlog"
    rec = subprocess.Popen([sys.executable, "-c", CLI_CODE, "record", str(path), "--no-truth", "--until-disarmed",
                            "--duration", "120", "--master", f"udpin:127.0.0.1:{vehicle.gcs_port}"],
                           stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        assert rec.stdout.readline().startswith("recording system")
        with Link.open(f"udpin:127.0.0.1:{vehicle.api_port}", target_system=vehicle.instance + 1) as api:
            api.wait_heartbeat()
            deadline = time.monotonic() + 60
            while api.command(M.MAV_CMD_COMPONENT_ARM_DISARM, 1).result != M.MAV_RESULT_ACCEPTED:
                assert time.monotonic() < deadline, "vehicle never accepted arming"
                time.sleep(0.5)
            for _ in range(2):      # armed for two heartbeats (the recorder sees the same ones)
                api.wait(lambda m: tm.is_autopilot_heartbeat(m) and tm.is_armed(m), "HEARTBEAT", 30, "armed")
            api.command_ok(M.MAV_CMD_COMPONENT_ARM_DISARM, 0, what="disarm")
        out, err = rec.communicate(timeout=60)
    finally:
        if rec.poll() is None:
            rec.kill()
    assert rec.returncode == 0, err
    assert "vehicle armed and disarmed: stopping" in out
    s, _ = summary_of(path)
    assert [e.text.split(",")[0] for e in s.modes][1:] == ["ARMED", "DISARMED"]      # ", status ..." follows
