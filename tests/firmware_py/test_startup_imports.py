"""Start-up: a boot from an EEPROM image that holds a gain table designs nothing, so it does not
import scipy or python-control (about 1 s of the start-up); a wiped EEPROM still designs its
default table, importing them then. Each boot runs in a fresh interpreter (sys.modules)."""
from __future__ import annotations

import json
import os
import signal
import socket
import subprocess
import sys
from pathlib import Path

import pytest

from firmware_py import boot
from firmware_py.hal.storage import FileStorage
from firmware_py.storage.boards import BOARDS

ROOT = Path(__file__).resolve().parents[2]
DESIGN_ONLY = ("scipy", "control")          # top-level packages only a design needs
INSTANCE = 197                              # fixed local ports; e2e's Sitl instances stay below 190

BOOT = r"""
import hashlib, json, sys
from firmware_py import boot
from firmware_py.hal.storage import FileStorage
from firmware_py.storage.boards import BOARDS
said = []
board = BOARDS["pixhawk"]
storage = FileStorage(sys.argv[1], board.storage_bytes)
eeprom = boot.mount_storage(storage, board, storage.set_aside, said.append)
params = boot.load_params(eeprom, said.append)
model = boot.vehicle_model(params)
gains = boot.load_gains(eeprom, params, model, said.append, 400)
estimator = boot.build_estimator(params, model, 400)
controller = boot.build_controller(params, model, gains, 400)
boot.build_pwm(params)
problem = boot.controller_problem(params, gains)
storage.flush()
flown = json.dumps([estimator.design_report(), [e.K.tolist() for e in gains.entries]], sort_keys=True)
print(json.dumps({"said": said, "problem": problem, "flown": hashlib.sha256(flown.encode()).hexdigest(),
                  "loaded": sorted({m.split(".")[0] for m in sys.modules})}))
"""


def boot_in_fresh_process(image: Path) -> dict:
    env = dict(os.environ, OPENBLAS_NUM_THREADS="1")
    out = subprocess.run([sys.executable, "-c", BOOT, str(image)], cwd=ROOT, env=env, capture_output=True,
                         text=True, timeout=120)
    assert out.returncode == 0, out.stderr
    return json.loads(out.stdout)


@pytest.fixture(scope="module")
def stored_image(tmp_path_factory) -> Path:
    """An EEPROM image holding the default table, written by a boot of a wiped EEPROM."""
    path = tmp_path_factory.mktemp("eeprom") / "eeprom.bin"
    storage = FileStorage(str(path), BOARDS["pixhawk"].storage_bytes)
    said = []
    eeprom = boot.mount_storage(storage, BOARDS["pixhawk"], storage.set_aside, said.append)
    params = boot.load_params(eeprom, said.append)
    boot.load_gains(eeprom, params, boot.vehicle_model(params), said.append, 400)
    storage.flush()
    assert any("designed the default" in s for s in said)
    return path


def test_a_boot_on_a_stored_gain_table_imports_neither_scipy_nor_python_control(stored_image):
    run = boot_in_fresh_process(stored_image)
    assert run["said"] == [] and run["problem"] is None           # the stored table, flown as is
    assert not set(DESIGN_ONLY) & set(run["loaded"]), run["loaded"]


def test_a_wiped_eeprom_still_designs_its_default_table_and_flies_what_later_boots_fly(tmp_path,
                                                                                       stored_image):
    wiped = boot_in_fresh_process(tmp_path / "wiped.bin")
    assert any("designed the default" in s for s in wiped["said"]) and wiped["problem"] is None
    assert set(DESIGN_ONLY) <= set(wiped["loaded"])                # the design imported them
    again = boot_in_fresh_process(tmp_path / "wiped.bin")
    assert again["said"] == [] and not set(DESIGN_ONLY) & set(again["loaded"])
    # the same estimator design and table on every boot, whether it designed or read it
    assert wiped["flown"] == again["flown"] == boot_in_fresh_process(stored_image)["flown"]


def _free_port() -> int:
    s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    s.bind(("127.0.0.1", 0))
    port = s.getsockname()[1]
    s.close()
    return port


def test_the_firmware_process_reaches_its_loop_without_scipy_or_python_control(stored_image, tmp_path):
    """The whole process, up to the first HEARTBEAT it sends the plant (lockstep step 1): the
    imports ``python -m firmware_py`` does on the way, as ``-X importtime`` lists them."""
    image = tmp_path / "eeprom.bin"
    image.write_bytes(stored_image.read_bytes())
    plant = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    plant.bind(("127.0.0.1", 0))
    plant.settimeout(30.0)
    env = dict(os.environ, OPENBLAS_NUM_THREADS="1")
    fw = subprocess.Popen([sys.executable, "-X", "importtime", "-m", "firmware_py", "--instance", str(INSTANCE),
                           "--eeprom", str(image), "--sim-port", str(plant.getsockname()[1]),
                           "--gcs-port", str(_free_port()), "--api-port", str(_free_port())],
                          cwd=ROOT, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    try:
        plant.recv(2048)                         # the firmware is in its loop, waiting for sensors
    finally:
        plant.close()
        fw.send_signal(signal.SIGTERM)
        _, err = fw.communicate(timeout=30)
    imported = {line.split("|")[-1].strip() for line in err.splitlines() if line.startswith("import time:")}
    assert "firmware_py.boot" in imported and "firmware_py.estimation.estimator" in imported
    assert not set(DESIGN_ONLY) & imported, sorted(m for m in imported if m.split(".")[0] in DESIGN_ONLY)
    assert "gain table" not in err              # read, not designed
