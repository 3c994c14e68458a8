"""The plant process over real UDP, played against by a minimal pymavlink 'firmware'."""
import math
import socket
import subprocess
import sys

import numpy as np
import pytest

from tests.conftest import free_udp_port
from tests.e2e.fake_firmware import FakeFirmware
from sitl_plant import truth_log


def pulse_pwm(time_us):
    """A scripted open-loop sequence: spin up, climb, roll pulse, pitch pulse."""
    t = time_us * 1e-6
    base = 1000 if t < 0.5 else (1560 if t < 3.0 else 1463)
    pwm = [base] * 4
    if 4.0 <= t < 4.2:
        pwm[3] += 20; pwm[1] -= 20
    if 6.0 <= t < 6.2:
        pwm[0] += 20; pwm[2] -= 20
    return pwm


def start_plant(port, tmp_path, name, *extra, duration="10", reply_timeout="0.02"):
    log = tmp_path / f"{name}.npz"
    proc = subprocess.Popen([sys.executable, "-m", "sitl_plant", "--sim-port", str(port),
                             "--duration", duration, "--truth-log", str(log), "--seed", "7",
                             "--reply-timeout", reply_timeout, *extra],
                            stderr=subprocess.PIPE, text=True)
    return proc, log


def fly(port, *, drop_every=0, misbehave=None):
    """Answer every sample; optionally drop some replies or send junk first. Returns stats."""
    ff = FakeFirmware(port)
    ff.connect()
    seen_times, sensors_per_time, gps, truth = [], {}, 0, 0
    answered = set()
    k = 0
    try:
        while True:
            try:
                msgs = ff.receive(timeout_s=1.0)
            except socket.timeout:
                break
            for m in msgs:
                kind = m.get_type()
                if kind == "HIL_GPS":
                    gps += 1
                elif kind == "HIL_STATE_QUATERNION":
                    truth += 1
                elif kind == "HIL_SENSOR":
                    t = m.time_usec
                    sensors_per_time[t] = sensors_per_time.get(t, 0) + 1
                    if t not in answered:
                        seen_times.append(t)
                    k += 1
                    if drop_every and k % drop_every == 0:
                        continue               # lose this reply: the plant must resend
                    if misbehave is not None and misbehave(ff, t, k):
                        continue
                    answered.add(t)
                    ff.send_controls(t, pulse_pwm(t))
    finally:
        ff.close()
    return seen_times, sensors_per_time, gps, truth


def test_ten_seconds_of_lockstep_one_sample_per_reply(tmp_path):
    port = free_udp_port()
    # a generous timeout: on a loaded machine a slow (not lost) reply must not count as a loss
    proc, log = start_plant(port, tmp_path, "clean", reply_timeout="1.0")
    times, per_time, gps, truth = fly(port)
    _, err = proc.communicate(timeout=30)
    assert proc.returncode == 0, err
    assert len(times) == 4000                     # 10 s at 400 Hz
    assert all(b > a for a, b in zip(times, times[1:]))
    assert set(per_time.values()) == {1}          # no resends when nothing is lost
    assert 95 <= gps <= 100                       # 10 Hz
    assert truth == 4000
    tr = truth_log.load(log)
    assert tr["d_m"].min() < -1.0                 # it climbed
    assert abs(tr["roll_rad"]).max() > 0.01       # and rolled on the pulse
    assert "bad input: none" in err


@pytest.mark.slow
def test_dropped_replies_are_resent_and_the_trajectory_is_unchanged(tmp_path):
    port = free_udp_port()
    proc, clean_log = start_plant(port, tmp_path, "clean")
    fly(port)
    proc.communicate(timeout=30)
    port = free_udp_port()
    proc, lossy_log = start_plant(port, tmp_path, "lossy")
    times, per_time, _, _ = fly(port, drop_every=9)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == 0, err
    resent = [t for t, n in per_time.items() if n > 1]
    assert len(resent) > 400                      # every 9th reply was lost...
    assert len(per_time) == 4000                  # ...and every sample time still came once in order
    assert sorted(per_time) == list(per_time)
    a, b = truth_log.load(clean_log), truth_log.load(lossy_log)
    for col in a:
        assert np.array_equal(a[col], b[col]), col


def bad_inputs(ff, t, k):
    """Before some replies, send junk of every kind; the real reply still follows."""
    mav = ff.mav
    if k == 10:
        ff.send_raw(b"\xfd\x09garbage-not-mavlink")
    elif k == 20:
        good = mav.hil_actuator_controls_encode(t, [0.5] * 16, 128, 1).pack(mav)
        ff.send_raw(good[:-2] + bytes([good[-2] ^ 0xFF, good[-1]]))      # bad CRC
    elif k == 30:
        ff.send_raw(mav.command_long_encode(1, 1, 400, 0, 1, 0, 0, 0, 0, 0, 0).pack(mav))
    elif k == 40:
        ff.send_raw(mav.hil_actuator_controls_encode(t, [math.nan] * 16, 128, 1).pack(mav))
    elif k == 50:
        ff.send_raw(mav.hil_actuator_controls_encode(t, [7.0] * 16, 128, 1).pack(mav))
    elif k == 60:
        ff.send_raw(mav.hil_actuator_controls_encode(t, [-1.0] * 16, 128, 1).pack(mav))
    elif k == 70:
        good = mav.hil_actuator_controls_encode(t, [0.9] * 16, 128, 1).pack(mav)
        ff.send_raw(good[:12])                                            # truncated
    elif 100 <= k < 110:
        ff.send_raw(mav.hil_actuator_controls_encode(t, [math.inf] * 16, 128, 1).pack(mav))
    return False


def test_bad_input_is_counted_reported_once_and_never_moves_the_vehicle(tmp_path):
    port = free_udp_port()
    proc, clean_log = start_plant(port, tmp_path, "clean", duration="2")
    fly(port)
    proc.communicate(timeout=30)
    port = free_udp_port()
    proc, bad_log = start_plant(port, tmp_path, "bad", duration="2")
    fly(port, misbehave=bad_inputs)
    _, err = proc.communicate(timeout=30)
    assert proc.returncode == 0, err
    assert err.count("ignored non-finite controls") == 1          # reported once...
    assert "non-finite controls 11" in err                       # ...counted always
    assert "out-of-range controls 2" in err
    assert "unexpected message 1" in err
    assert "malformed datagram 3" in err
    a, b = truth_log.load(clean_log), truth_log.load(bad_log)
    for col in a:
        assert np.array_equal(a[col], b[col]), col


@pytest.mark.parametrize("args, message", [
    (["--airframe", "nope"], "unknown airframe 'nope'"),
    (["--speed", "fast"], "'fast' is neither a number nor 'max'"),
    (["--seed", "x"], "'x' is not an integer"),
    (["--wind", "1,2"], "expected 3 finite comma-separated numbers"),
    (["--set", "body.nope=1"], "unknown airframe key 'body.nope'"),
    (["--truth-log", "x.txt"], "use a .csv or .npz file name"),
])
def test_bad_options_get_one_clear_line(args, message):
    r = subprocess.run([sys.executable, "-m", "sitl_plant", *args], capture_output=True, text=True,
                       timeout=30)
    assert r.returncode == 2
    assert message in r.stderr
    assert len(r.stderr.strip().splitlines()) == 1


def test_port_in_use_is_one_clear_line():
    s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    s.bind(("127.0.0.1", 0))
    port = s.getsockname()[1]
    try:
        r = subprocess.run([sys.executable, "-m", "sitl_plant", "--sim-port", str(port)],
                           capture_output=True, text=True, timeout=30)
    finally:
        s.close()
    assert r.returncode == 2
    assert f"sim port 127.0.0.1:{port} is in use" in r.stderr
    assert len(r.stderr.strip().splitlines()) == 1


def test_instance_offsets_the_port(tmp_path):
    base = free_udp_port()
    # find a base whose +3 is free too
    proc = subprocess.Popen([sys.executable, "-m", "sitl_plant", "--instance", "3", "--sim-port",
                             str(base + 3), "--duration", "0.1"], stderr=subprocess.PIPE, text=True)
    ff = FakeFirmware(base + 3)
    ff.connect()
    ff.close()
    proc.kill()
    _, err = proc.communicate(timeout=10)
    assert f"127.0.0.1:{base + 3}" in err
