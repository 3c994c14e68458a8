"""The virtual file system MAVFTP serves: paths, the tree, and what the read-only tree refuses."""
import errno

import pytest

from firmware_py.gcs.ftp_files import FileTree, FsError, canonical_path, commit
from tests.firmware_py.gcs.test_ftp import FakeFile


def refused(call, *args):
    with pytest.raises(FsError) as err:
        call(*args)
    return err.value.errno


def test_paths_are_normalised_and_the_sd_card_root_is_the_root():
    assert canonical_path("/fs/microsd/etc//extras/") == "/etc/extras"
    assert canonical_path("gains.bin") == canonical_path("/fs/microsd/gains.bin") == "/gains.bin"
    assert canonical_path("/a/../b/./c") == "/b/c"


def test_bad_served_paths_are_refused_at_construction():
    with pytest.raises(ValueError):
        FileTree({"/": FakeFile("/")})
    with pytest.raises(ValueError):
        FileTree([FakeFile("/a.bin"), FakeFile("/fs/microsd/a.bin")])
    with pytest.raises(ValueError):
        FileTree([FakeFile("/a"), FakeFile("/a/b")])


def test_directories_come_from_the_served_paths_and_list_sorted():
    tree = FileTree([FakeFile("/etc/b.txt", b"12"), FakeFile("/a.bin", b"xyz")])
    assert tree.dirs == {"/", "/etc"}
    assert tree.names("/") == ["a.bin", "etc"] and tree.names("/etc") == ["b.txt"]
    assert tree.names("/nope") is None
    assert tree.entry("/a.bin") == "Fa.bin\t3" and tree.entry("/etc") == "Detc"


def test_only_the_writable_files_can_be_replaced_and_nothing_else_changes():
    tree = FileTree([FakeFile("/w.bin"), FakeFile("/r.bin", writable=False), FakeFile("/d/x")])
    assert tree.writable_file("/fs/microsd/w.bin").path == "/w.bin"
    assert refused(tree.writable_file, "/r.bin") == errno.EROFS
    assert refused(tree.writable_file, "/new.bin") == errno.EROFS      # the root cannot take it
    assert refused(tree.writable_file, "/no/new.bin") == errno.ENOENT
    assert refused(tree.writable_file, "/d") == errno.EISDIR
    assert refused(tree.file, "/d") == errno.EISDIR
    assert refused(tree.remove_file, "/w.bin") == errno.EROFS
    assert refused(tree.make_dir, "/d") == errno.EEXIST
    assert refused(tree.remove_dir, "/w.bin") == errno.ENOTDIR
    assert refused(tree.rename, "/w.bin", None) == errno.EINVAL
    assert refused(tree.rename, "/w.bin", "/v.bin") == errno.EROFS


def test_a_commit_that_raises_is_a_refusal_with_the_reason():
    assert commit(FakeFile("/g.bin", explode=True), b"x") == "/g.bin not written: OSError: EEPROM write failed"
    assert commit(FakeFile("/g.bin", refuse=lambda d: ""), b"x") == "refused"
    assert commit(FakeFile("/g.bin"), b"x") is None
