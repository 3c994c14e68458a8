"""Mission stores: the mega2560 EEPROM area and the pixhawk dataman file, across reboots and damage."""
import math

import pytest

from firmware_py.hal.storage import FileStorage, MemoryStorage, PowerCut
from firmware_py.storage.boards import BOARDS
from firmware_py.storage.eeprom import Eeprom
from firmware_py.storage.mission_store import (DATAMAN_ITEMS, DatamanStore, EepromMissionStore,
                                               MissionStoreError, dataman_bytes)

from .helpers import boot, mission, raise_power_cut


def same(a, b):
    return len(a) == len(b) and all(x.same_as(y) for x, y in zip(a, b))


def test_the_mega2560_eeprom_holds_15_items_and_the_pixhawk_dataman_2000():
    assert EepromMissionStore(Eeprom(MemoryStorage(BOARDS["mega2560"].storage_bytes), "mega2560")).capacity == 15
    assert DatamanStore(MemoryStorage(dataman_bytes())).capacity == DATAMAN_ITEMS == 2000


def test_an_eeprom_mission_reads_back_after_a_reboot(tmp_path):
    _, ee, _ = boot(tmp_path / "ee.bin", "mega2560")
    EepromMissionStore(ee).save(mission(15))
    _, ee, _ = boot(tmp_path / "ee.bin", "mega2560")
    report = EepromMissionStore(ee).load()
    assert report.status == "ok" and same(report.items, mission(15))
    assert math.isnan(report.items[0].params[3])                # NaN yaw kept as NaN


def test_a_dataman_mission_reads_back_after_a_reboot_and_empty_is_empty(tmp_path):
    path = tmp_path / "ee.bin.dataman"
    assert DatamanStore(FileStorage(path, dataman_bytes())).load().status == "empty"
    DatamanStore(FileStorage(path, dataman_bytes())).save(mission(1000))
    report = DatamanStore(FileStorage(path, dataman_bytes())).load()
    assert report.status == "ok" and same(report.items, mission(1000))
    assert report.items[3].x == pytest.approx(-15.7936) and report.items[3].z == 13.0


def test_more_items_than_the_board_holds_are_refused_naming_both_numbers():
    store = EepromMissionStore(Eeprom(MemoryStorage(BOARDS["mega2560"].storage_bytes), "mega2560"))
    store.eeprom.format()
    with pytest.raises(MissionStoreError, match="16 items, the mega2560 holds 15"):
        store.save(mission(16))


def test_a_damaged_newest_dataman_slot_falls_back_to_the_previous_mission():
    storage = MemoryStorage(dataman_bytes())
    store = DatamanStore(storage)
    store.save(mission(3))
    store.save(mission(5, lat0=10.0))                 # goes to the second slot
    slot_b = dataman_bytes() // 2
    storage.write_block(slot_b + 40, b"\x00\x01\x02")
    report = DatamanStore(storage).load()
    assert report.status == "recovered" and same(report.items, mission(3))


def test_a_corrupt_dataman_store_is_reported_and_read_as_no_mission():
    storage = MemoryStorage(dataman_bytes())
    store = DatamanStore(storage)
    store.save(mission(3))
    store.save(mission(4))
    for off in (0, dataman_bytes() // 2):
        storage.write_block(off + 30, b"garbage")
    report = DatamanStore(storage).load()
    assert report.status == "corrupt" and report.items == () and "CRC" in report.detail
    store.save(mission(2))                            # and it can be written again
    assert same(DatamanStore(storage).load().items, mission(2))


def test_a_corrupt_eeprom_mission_area_is_reported_and_read_as_no_mission(tmp_path):
    storage, ee, _ = boot(tmp_path / "ee.bin", "mega2560")
    EepromMissionStore(ee).save(mission(4))
    for off in ee.areas["mission"].slots:
        storage.write_block(off + 20, b"garbage")
    report = EepromMissionStore(ee).load()
    assert report.status == "corrupt" and report.items == ()


@pytest.mark.parametrize("cut", [0, 1, 63, 64, 200, 407, 408, 447])
def test_a_dataman_write_cut_off_leaves_the_old_mission_or_the_whole_new_one(cut):
    storage = MemoryStorage(dataman_bytes())
    DatamanStore(storage).save(mission(10))
    storage = MemoryStorage(dataman_bytes(), bytes(storage.durable), fault_after_bytes=cut,
                            on_fault=raise_power_cut)
    with pytest.raises(PowerCut):                       # the write is 7 lines, 408 bytes of them new (format 2 header: 8 bytes)
        DatamanStore(storage).save(mission(12, lat0=20.0))
    report = DatamanStore(storage.reboot()).load()
    expected = mission(10) if cut < 16 + 8 + 12 * 32 else mission(12, lat0=20.0)
    assert same(report.items, expected)
