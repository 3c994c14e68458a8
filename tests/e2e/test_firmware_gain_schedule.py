"""A scheduled gain table flown by the firmware in the plant (in-process lockstep, same trajectory as UDP).

Seed 001 sec. 6.2: the attitude references x_eq,1..4 (eq. 6.16-6.19), 5 s each from
x0 = 1.10 x_eq,1, with the table's attitude6 entries (Elkrief, lambda* of sec. 6.2.5) written
into the EEPROM image offline, beside the hover LQI entry that takes off and lands.
"""
import math

import numpy as np

from firmware_py import boot
from firmware_py.control.design.presets import ATTITUDE_REFS
from firmware_py.control.design.table import design_table
from firmware_py.hal.storage import FileStorage
from firmware_py.model import DEFAULT_MODEL
from firmware_py.storage.eeprom import Eeprom
from firmware_py.storage.gains import load_table, store_table
from sitl_plant import truth_log
from tests.e2e.sitl_run import InProcessSitl as Sitl

T0 = 12.0                     # the attitude run starts here (after take-off to 5 m)
SEG = 5.0


def write_table(path, entries):
    st = FileStorage(str(path), 16384)
    eeprom = Eeprom(st, "pixhawk")
    eeprom.mount(st.set_aside)
    store_table(eeprom, entries)
    st.flush()
    return eeprom


def deg(x):
    return " ".join(f"{math.degrees(v):.4f}" for v in x)


def test_the_seed_attitude_schedule_flies_from_the_eeprom_table(tmp_path):
    att = [t.entry for t in design_table("attitude6", "elkrief", ["1", "2", "3", "4"], DEFAULT_MODEL)]
    hover = boot.default_gain_table(boot.load_params(_blank(tmp_path), print), DEFAULT_MODEL, 400)
    image = tmp_path / "eeprom.bin"
    write_table(image, hover + att)
    refs = [ATTITUDE_REFS[k][:3] for k in "1234"]
    x0 = tuple(1.1 * v for v in refs[0])
    cmds = [f"1:arm", "1.5:takeoff 5", f"{T0 - 1}:attitude {deg(x0)}"]
    cmds += [f"{T0 + i * SEG}:attitude {deg(r)}" for i, r in enumerate(refs)]
    cmds += [f"{T0 + 4 * SEG}:hold", f"{T0 + 4 * SEG + 6}:land"]
    run = Sitl(tmp_path, seed=3, plant_args=["--duration", str(T0 + 4 * SEG + 24)],
               firmware_args=["--eeprom", str(image), "--commands", ";".join(cmds)])
    run.procs.plant.wait(timeout=240)
    run.stop()
    log = run.log_text()
    assert "gain table: designed" not in log                 # the table written offline was flown
    assert log.count("scheduled attitude: accepted") == 5, log[-2000:]
    t = truth_log.load(run.truth_path)
    ts = t["time_s"]
    for i, ref in enumerate(refs):
        w = (ts > T0 + i * SEG + 3.0) & (ts < T0 + (i + 1) * SEG)      # the last 2 s of each segment
        err = np.degrees([np.abs(math.remainder(a - r, 2 * math.pi) if j == 2 else a - r).max()
                          for j, (a, r) in enumerate(zip((t["roll_rad"][w].mean(), t["pitch_rad"][w].mean(),
                                                          t["yaw_rad"][w].mean()), ref))])
        print(f"segment {i + 1}: mean attitude error over its last 2 s {np.round(err, 3)} deg")
        assert err.max() < 1.0, (i + 1, err)
    air = (ts > T0) & (ts < T0 + 4 * SEG)
    assert np.abs(t["d_m"][air] + 5.0).max() < 0.5           # the collective kept the height
    assert np.degrees(np.abs(t["roll_rad"][air]).max()) < 10.0
    # back in position hold, it landed: the 12-state entry took over bumplessly
    assert t["on_ground"][-1] == 1.0
    reread = Eeprom(FileStorage(str(image), 16384), "pixhawk")
    assert len(load_table(reread)) == 5


def _blank(tmp_path):
    st = FileStorage(str(tmp_path / "params.bin"), 16384)
    e = Eeprom(st, "pixhawk")
    e.mount(st.set_aside)
    return e
