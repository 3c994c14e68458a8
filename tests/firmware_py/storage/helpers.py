"""Helpers shared by the storage tests: boot an image the way the firmware does."""
import numpy as np

from firmware_py.hal.storage import FileStorage, PowerCut
from firmware_py.model import DEFAULT_MODEL
from firmware_py.storage.eeprom import BOARDS, Eeprom
from firmware_py.storage.gains import GainEntry


def raise_power_cut():
    raise PowerCut("test power cut")


def boot(path, board="mega2560", **storage_kw):
    """(storage, eeprom, mount report) for the image file at `path`."""
    storage = FileStorage(path, BOARDS[board], **storage_kw)
    eeprom = Eeprom(storage, board)
    return storage, eeprom, eeprom.mount(storage.set_aside)


def hover_entry(seed=0, method="lqr"):
    """A 12-state hover reference with a plausible 4x12 gain matrix."""
    rng = np.random.default_rng(seed)
    return GainEntry(method, "full12", np.zeros(12), np.array(DEFAULT_MODEL.hover_volts()),
                     rng.normal(0.0, 2.0, (4, 12)))
