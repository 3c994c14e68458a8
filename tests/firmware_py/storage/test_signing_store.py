"""The signing area: the key and its timestamp survive reboots, a wipe clears them, and a
power cut at any byte of a write reopens to exactly the old or exactly the new key."""
import pytest

from firmware_py.hal.storage import MemoryStorage, PowerCut
from firmware_py.storage.boards import BOARDS
from firmware_py.storage.eeprom import Eeprom, layout
from firmware_py.storage.signing_store import SigningRecord, SigningStore, SigningStoreError, decode

from .helpers import boot, boot_memory, raise_power_cut
from .test_power_cuts import outcomes, sweep

OLD, NEW = bytes(range(32)), bytes(range(100, 132))


def saver(key, ts):
    def write(ee):
        SigningStore(ee).save(key, ts)
    write.area = "signing"
    return write


@pytest.mark.parametrize("board", sorted(BOARDS))
def test_the_key_and_timestamp_come_back_after_a_reboot(tmp_path, board):
    _, ee, _ = boot(tmp_path / "e.bin", board)
    assert SigningStore(ee).load() is None                      # a new vehicle: signing off
    SigningStore(ee).save(OLD, 123_456_789)
    _, ee, report = boot(tmp_path / "e.bin", board)
    assert report.areas["signing"] == "ok"
    assert SigningStore(ee).load() == SigningRecord(OLD, 123_456_789)


def test_a_zero_key_switches_signing_off_for_good():
    # written as a record, not erased: a cut later cannot bring the old key back from slot A
    _, ee, _ = boot_memory()
    store = SigningStore(ee)
    store.save(OLD, 5)
    store.save(None, 99)
    assert store.load() is None and ee.read_area("signing") is not None


def test_an_unknown_record_format_is_refused_by_name():
    with pytest.raises(SigningStoreError, match="format 7"):
        decode(bytes([7]) + bytes(40))


def test_the_area_is_one_line_per_copy_on_every_board():
    for board in BOARDS:
        area = layout(board)["signing"]
        assert area.slot_bytes == 64 and all(off % 64 == 0 for off in area.slots)


@pytest.mark.parametrize("board", sorted(BOARDS))
@pytest.mark.parametrize("history", [[OLD], [OLD, bytes(32), OLD]], ids=["one copy", "both copies"])
def test_a_key_write_cut_at_any_byte_reopens_to_the_old_or_the_new_key(board, history):
    def prepare(ee):
        for k in history:
            SigningStore(ee).save(k, 1000)

    def read(ee):
        rec = SigningStore(ee).load()
        return None if rec is None else rec.key

    results = sweep(board, prepare, saver(NEW, 2000), read)
    seen = outcomes(results, OLD, NEW, lambda a, b: a == b)
    assert seen[0] == "old" and seen[-1] == "new" and len(results) > 48
    assert seen == ["old"] * seen.index("new") + ["new"] * (len(seen) - seen.index("new"))


def test_switching_off_cut_at_any_byte_leaves_the_key_or_nothing(tmp_path):
    results = sweep("mega2560", lambda ee: SigningStore(ee).save(OLD, 1), saver(None, 0),
                    lambda ee: SigningStore(ee).load(), tmp_path)
    assert {r.key if r else None for r in results} == {OLD, None}
    assert results[0].key == OLD and results[-1] is None


def test_a_cut_does_not_touch_the_other_areas():
    storage, ee, _ = boot_memory("pixhawk")
    ee.write_area("params", b"p" * 100)
    ee.write_area("gains", b"g" * 200)
    image = bytes(storage.durable)
    cut = MemoryStorage(BOARDS["pixhawk"].storage_bytes, image, fault_after_bytes=10,
                        on_fault=raise_power_cut)
    ee = Eeprom(cut, "pixhawk")
    with pytest.raises(PowerCut):
        SigningStore(ee).save(NEW, 1)
    ee = Eeprom(cut.reboot(), "pixhawk")
    assert ee.read_area("params") == b"p" * 100 and ee.read_area("gains") == b"g" * 200
