"""``quadsitl gains`` against the real plant + firmware over MAVFTP: a designed table uploads,
downloads and verifies byte for byte; an unstable, an oversized and a corrupt table, and any
table while armed, are refused with the vehicle's reason and the old table stays."""
import os
import subprocess
import sys
import time
from pathlib import Path

import pytest

from quadsitl_common.px4_sitl import READY_TEXT
from firmware_py.storage.gains import decode_table, encode_table
from gcs_tools.link import Link, M
from tests.e2e.sitl_run import Sitl

ROOT = Path(__file__).parents[2]


@pytest.fixture(scope="module")
def vehicle(tmp_path_factory):
    run = Sitl(tmp_path_factory.mktemp("gcs_tools_gains"), firmware_args=["--wipe"])
    try:
        deadline = time.monotonic() + 120.0
        while READY_TEXT not in run.log_text():
            assert run.procs.firmware.poll() is None, run.log_text()
            assert time.monotonic() < deadline, f"vehicle not ready:\n{run.log_text()}"
            time.sleep(0.2)
        yield run
    finally:
        run.stop()


@pytest.fixture(scope="module")
def work(tmp_path_factory):
    return tmp_path_factory.mktemp("tables")


def quadsitl(*argv, master=None, timeout_s=120, binary=False):
    """``quadsitl gains ...`` as a user runs it: a process; (exit code, stdout, stderr); stdout
    as bytes when ``binary``."""
    cmd = [sys.executable, "-m", "gcs_tools", "gains", *map(str, argv)]
    if master is not None:
        cmd += ["--master", master, "--timeout", "60"]
    env = dict(os.environ, OPENBLAS_NUM_THREADS="1")
    r = subprocess.run(cmd, capture_output=True, timeout=timeout_s, cwd=ROOT, env=env)
    return r.returncode, r.stdout if binary else r.stdout.decode(), r.stderr.decode()


def gcs(vehicle):
    return f"udpin:127.0.0.1:{vehicle.gcs_port}"


def download(vehicle, path) -> bytes:
    code, out, err = quadsitl("download", path, master=gcs(vehicle))
    assert code == 0, err
    return Path(path).read_bytes()


@pytest.fixture(scope="module")
def good(vehicle, work):
    """A 4-reference full12 dlqr table for the vehicle's airframe, uploaded: (path, bytes)."""
    path = work / "good.bin"
    code, _, err = quadsitl("design", "--model", "full12", "--method", "dlqr", "--at", "1,2,3,4",
                            "--params", "savs", "--out", path)
    assert code == 0, err
    code, out, err = quadsitl("upload", path, master=gcs(vehicle))
    assert code == 0, err
    assert f"uploaded {path} to /gains.bin on system {vehicle.instance + 1}: 4 entries, 1048 bytes" in out
    return path, path.read_bytes()


def test_design_upload_download_verify_identical(vehicle, work, good):
    path, data = good
    assert download(vehicle, work / "back.bin") == data
    code, out, err = quadsitl("verify", path, master=gcs(vehicle))
    assert code == 0, err
    assert f"matches {path} (1048 bytes" in out
    code, out, err = quadsitl("download", "-", master=gcs(vehicle), binary=True)   # pipeable: the bytes alone on stdout
    assert code == 0 and out == data
    assert "downloaded /gains.bin" in err and "to stdout: 4 entries, 1048 bytes" in err


def test_verify_names_the_first_differing_entry(vehicle, work, good):
    other = work / "other.bin"
    entries = decode_table(good[1])
    changed = type(entries[2])(entries[2].method, entries[2].model, entries[2].x_eq, entries[2].u_eq,
                               entries[2].K * 1.01, entries[2].sched)
    other.write_bytes(encode_table(entries[:2] + [changed] + entries[3:]))
    code, out, err = quadsitl("verify", other, master=gcs(vehicle))
    assert code == 1
    assert out.startswith("entry 2 differs: K[V1][X]")
    assert err.startswith(f"quadsitl gains verify: error: system {vehicle.instance + 1}'s gain table differs from {other}")


def _unstable(work, good):
    """The good table plus the seed's attitude LQR (eq. 6.31-6.32): its -1649 rad/s poles are
    beyond a 400 Hz loop (|z| 3.13)."""
    attitude = work / "seed-lqr-attitude.bin"
    code, _, err = quadsitl("design", "--model", "attitude6", "--method", "lqr", "--at", "1", "--params", "seed001",
                            "--out", attitude)
    assert code == 0 and "unstable at 400 Hz" in err
    path = work / "unstable.bin"
    path.write_bytes(encode_table(decode_table(good[1]) + decode_table(attitude.read_bytes())))
    return path, []


def _zero_gain(work, good):
    e = decode_table(good[1])[0]
    path = work / "zero.bin"
    path.write_bytes(encode_table([type(e)(e.method, e.model, e.x_eq, e.u_eq, e.K * 0.0, e.sched)]))
    return path, []


def _oversized(work, good):
    path = work / "big.bin"                         # 28 full12 entries: 7288 bytes, the Pixhawk area holds 7088
    path.write_bytes(encode_table(decode_table(good[1]) * 7))
    return path, ["--force"]


def _corrupt(work, good):
    path = work / "corrupt.bin"
    data = bytearray(good[1])
    data[500] ^= 0x55
    path.write_bytes(bytes(data))
    return path, ["--force"]


@pytest.mark.parametrize("case, reason", [
    ("unstable", "entry 4 (lqr attitude6) is unstable at 400 Hz on this vehicle's model (|z| = 3.1"),
    ("zero_gain", "is unstable at 400 Hz on this vehicle's model (|z| = 1.000)"),
    ("oversized", "gain table needs 7288 bytes, the pixhawk gains area has 7088 bytes free"),
    ("corrupt", "gain table CRC mismatch"),
])
def test_refused_tables_give_the_vehicles_reason_and_keep_the_old_table(vehicle, work, good, case, reason):
    path, extra = {"unstable": lambda: _unstable(work, good), "zero_gain": lambda: _zero_gain(work, good),
                   "oversized": lambda: _oversized(work, good), "corrupt": lambda: _corrupt(work, good)}[case]()
    before = download(vehicle, work / f"before-{case}.bin")
    code, out, err = quadsitl("upload", path, *extra, master=gcs(vehicle))
    assert code == 1, out
    line = err.strip().splitlines()[-1]
    assert line.startswith("quadsitl gains upload: error: vehicle refused /gains.bin: gain table refused: "), err
    assert reason in line and line.endswith("(the vehicle keeps its table)")
    assert download(vehicle, work / f"after-{case}.bin") == before == good[1]


def test_oversized_and_corrupt_tables_are_stopped_here_without_force(vehicle, work, good):
    for path, text in ((_oversized(work, good)[0], "needs 7288 bytes"), (_corrupt(work, good)[0], "CRC mismatch")):
        code, _, err = quadsitl("upload", path, master=gcs(vehicle))
        assert code == 1 and text in err and "nothing sent" in err
    assert download(vehicle, work / "after-local.bin") == good[1]


def test_no_table_is_taken_while_armed(vehicle, work, good):
    other = work / "hover.bin"
    code, _, err = quadsitl("design", "--model", "full12", "--method", "lqi", "--at", "hover", "--params", "savs",
                            "--out", other)
    assert code == 0, err
    with Link.open(f"udpin:127.0.0.1:{vehicle.api_port}", timeout_s=30) as api:
        api.wait_heartbeat()
        api.command_ok(M.MAV_CMD_COMPONENT_ARM_DISARM, 1, what="arm")
        try:
            code, _, err = quadsitl("upload", other, master=gcs(vehicle))
        finally:
            api.command_ok(M.MAV_CMD_COMPONENT_ARM_DISARM, 0, what="disarm")
    assert code == 1 and "gain table refused: vehicle is armed" in err
    assert download(vehicle, work / "after-armed.bin") == good[1]
    code, _, err = quadsitl("upload", other, master=gcs(vehicle))        # disarmed again: taken
    assert code == 0, err
    assert download(vehicle, work / "hover-back.bin") == other.read_bytes()
