"""Fence and rally points beside the mission in both stores (storage/mission_store.py): across
reboots, sharing the board's room, a power cut mid-write, and format 1 images read still."""
import struct

import pytest

from firmware_py.hal.storage import FileStorage, MemoryStorage, PowerCut
from firmware_py.storage.mission_store import (FENCE, FENCE_MAX, RALLY, RALLY_MAX, DatamanStore,
                                               EepromMissionStore, MissionItem, MissionStoreError,
                                               dataman_bytes)

from .helpers import boot, boot_memory, mission, raise_power_cut


def same(a, b):
    return len(a) == len(b) and all(x.same_as(y) for x, y in zip(a, b))


def fence(n=4):
    return tuple(MissionItem(i, 0, 5001, (float(n), 0.0, 0.0, 0.0), -157939000 + 1000 * i, -478828000, 0.0)
                 for i in range(n))


def rally(n=2):
    return tuple(MissionItem(i, 6, 5100, (0.0, 0.0, 0.0, 0.0), -157930000, -478820000 + 1000 * i, 12.0)
                 for i in range(n))


def test_mission_fence_and_rally_read_back_after_a_reboot_each_kept_when_another_changes(tmp_path):
    _, ee, _ = boot(tmp_path / "ee.bin", "mega2560")
    store = EepromMissionStore(ee)
    store.save(mission(5))
    store.save(fence(4), FENCE)
    store.save(rally(2), RALLY)
    store.save(mission(3))
    _, ee, _ = boot(tmp_path / "ee.bin", "mega2560")
    report = EepromMissionStore(ee).load()
    assert report.status == "ok" and same(report.items, mission(3))
    assert same(report.fence, fence(4)) and same(report.rally, rally(2))
    path = tmp_path / "dm"
    DatamanStore(FileStorage(path, dataman_bytes())).save(fence(5), FENCE)
    DatamanStore(FileStorage(path, dataman_bytes())).save(rally(3), RALLY)
    report = DatamanStore(FileStorage(path, dataman_bytes())).load()
    assert report.items == () and same(report.fence, fence(5)) and same(report.rally, rally(3))


def test_the_mega2560_shares_its_15_items_and_a_type_that_does_not_fit_names_the_room():
    _, ee, _ = boot_memory("mega2560")
    store = EepromMissionStore(ee)
    store.save(mission(10))
    assert store.free(FENCE) == 5 and store.free(RALLY) == 5 and store.free() == 15
    with pytest.raises(MissionStoreError, match="6 fence items, the mega2560 holds 15 items in all, "
                                                "10 of the other types stored: 5 free"):
        store.save(fence(6), FENCE)
    store.save(fence(5), FENCE)
    with pytest.raises(MissionStoreError, match="11 items, the mega2560 holds 15 items in all, 5 of"):
        store.save(mission(11))
    assert same(store.load().items, mission(10))          # a refusal writes nothing


def test_the_pixhawk_holds_px4s_64_fence_items_and_32_rally_points():
    store = DatamanStore(MemoryStorage(dataman_bytes()))
    assert (store.free(FENCE), store.free(RALLY)) == (FENCE_MAX, RALLY_MAX) == (64, 32)
    with pytest.raises(MissionStoreError, match="65 fence items, the pixhawk holds 64"):
        store.save(fence(65), FENCE)
    with pytest.raises(MissionStoreError, match="33 rally points, the pixhawk holds 32"):
        store.save(rally(33), RALLY)


@pytest.mark.parametrize("cut", [0, 30, 64, 100, 200])
def test_a_fence_write_cut_off_leaves_the_old_plan_or_the_whole_new_one(cut):
    storage = MemoryStorage(dataman_bytes())
    DatamanStore(storage).save(mission(2))
    storage = MemoryStorage(dataman_bytes(), bytes(storage.durable), fault_after_bytes=cut,
                            on_fault=raise_power_cut)
    with pytest.raises(PowerCut):
        DatamanStore(storage).save(fence(4), FENCE)
    report = DatamanStore(storage.reboot()).load()
    assert same(report.items, mission(2))
    assert report.fence == () or same(report.fence, fence(4))


def test_a_format_1_mission_payload_is_read_with_no_fence_and_no_rally():
    from firmware_py.storage.mission_store import RECORD_BYTES, unpack_plan
    items = mission(2)
    body = b"".join(struct.pack("<BBH4f2if", it.frame, 1, it.command, *it.params, it.x_wire, it.y_wire, it.z)
                    for it in items)
    m, f, r = unpack_plan(struct.pack("<BBH", 1, RECORD_BYTES, 2) + body)
    assert same(m, items) and f == () and r == ()
