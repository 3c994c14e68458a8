"""Helpers shared by the storage tests: boot an image the way the firmware does, and gain
entries of every shape."""
import math

import numpy as np

from firmware_py.control.design.entry import INPUTS, MODELS, GainEntry
from firmware_py.hal.storage import FileStorage, MemoryStorage, PowerCut
from firmware_py.model import DEFAULT_MODEL
from firmware_py.storage.boards import BOARDS
from firmware_py.storage.eeprom import Eeprom
from firmware_py.storage.mission_store import MissionItem

SEED_XYZ = ((0.0, 0.0, -1.0), (1.0, 0.0, -1.0), (1.0, 1.0, -1.0), (1.0, 1.0, -3.0))
SEED_U_EQ_V = 2.852


def raise_power_cut():
    raise PowerCut("test power cut")


def boot(path, board="mega2560", **storage_kw):
    """(storage, eeprom, mount report) for the image file at `path`."""
    storage = FileStorage(path, BOARDS[board].storage_bytes, **storage_kw)
    eeprom = Eeprom(storage, board)
    return storage, eeprom, eeprom.mount(storage.set_aside)


def boot_memory(board="mega2560", image=None, **storage_kw):
    """(storage, eeprom, mount report) over a RAM image (`image`: what survived, or erased)."""
    storage = MemoryStorage(BOARDS[board].storage_bytes, image, **storage_kw)
    eeprom = Eeprom(storage, board)
    return storage, eeprom, eeprom.mount(storage.set_aside)


def mission(n, lat0=-15.7939):
    """`n` waypoints of 32-byte records, NaN yaw (kept as NaN)."""
    return tuple(MissionItem(i, 6, 16, (0.0, 1.5, 0.0, math.nan), round((lat0 + i * 1e-4) * 1e7),
                             round(-47.8828e7), 10.0 + i, True) for i in range(n))


def hover_entry(seed=0, method="lqr"):
    """A 12-state hover reference with a plausible 4x12 gain matrix."""
    rng = np.random.default_rng(seed)
    return GainEntry(method, "full12", np.zeros(12), np.array(DEFAULT_MODEL.hover_volts()),
                     rng.normal(0.0, 2.0, (4, 12)))


def random_entry(model, method="lqr", seed=0, sched=()):
    """An entry of `model` whose values are float64 that float32 has to round."""
    rng = np.random.default_rng(seed)
    n, m = len(MODELS[model]), len(INPUTS)
    return GainEntry(method, model, rng.normal(0.0, 3.0, n), 2.852 + rng.normal(0.0, 0.1, m),
                     rng.normal(0.0, 5.0, (m, n)), sched)


def seed_table(seed=0):
    """The seed's four 12-state references: hover at X, Y, Z of SEED_XYZ, scheduled on X, Y, Z."""
    rng = np.random.default_rng(seed)
    entries = []
    for xyz in SEED_XYZ:
        x_eq = np.zeros(12)
        x_eq[:3] = xyz
        entries.append(GainEntry("lqr", "full12", x_eq, np.full(4, SEED_U_EQ_V),
                                 rng.normal(0.0, 2.0, (4, 12)), (0, 1, 2)))
    return entries


def assert_same_table(got, expected):
    """`got` (decoded) holds exactly the float32 values of `expected`, field by field."""
    assert got is not None and len(got) == len(expected)
    for g, e in zip(got, expected):
        assert (g.method, g.model, g.sched) == (e.method, e.model, tuple(sorted(e.sched)))
        for name in ("x_eq", "u_eq", "K"):
            a, b = getattr(g, name), np.asarray(getattr(e, name)).astype(np.float32)
            assert a.dtype == np.float32 and a.shape == b.shape, name
            assert a.tobytes() == b.tobytes(), name                  # bit-exact
