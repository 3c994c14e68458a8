"""Every ground-tool file reader refuses a file over its stated size before reading it, with its
own error naming the file, the size and the limit, and without the file's size in memory."""
import os
import subprocess
import sys
import tracemalloc

import pytest

from gcs_tools import file_limits as fl
from gcs_tools import gains_format, mission_files, param_files, polyline, tlog_reader
from gcs_tools.campaign import spec
from gcs_tools.campaign.spec import CampaignError
from gcs_tools.flightlog import FlightLogError
from gcs_tools.gains_format import TableFileError
from gcs_tools.mission_model import MissionFileError
from gcs_tools.param_files import ParamFileError
from gcs_tools.polyline import PolylineError

BIG_BYTES = 100 * 1024 * 1024          # the 100 MB file of the issue
PEAK_BYTES = 2 * 1024 * 1024           # what refusing may cost in Python allocations

READERS = {
    # name: (reader, its error, its limit, what the message calls the file)
    "mission": (mission_files.read_mission, MissionFileError, fl.MISSION_FILE_MAX_BYTES, "mission file"),
    "polyline": (polyline.read_polyline, PolylineError, fl.MISSION_FILE_MAX_BYTES, "path file"),
    "params": (param_files.read_params_file, ParamFileError, fl.PARAMS_FILE_MAX_BYTES, "parameter file"),
    "gains": (gains_format.read_table_bytes, TableFileError, fl.GAINS_FILE_MAX_BYTES, "gain table file"),
    "campaign": (spec.load, CampaignError, fl.CAMPAIGN_FILE_MAX_BYTES, "campaign file"),
}


def sparse_file(path, size, head=b""):
    """A file of `size` bytes that costs no disk: `head`, then a hole (zeros)."""
    path.write_bytes(head)
    os.truncate(path, size)
    return path


@pytest.mark.parametrize("name", list(READERS))
def test_an_oversized_file_is_refused_by_its_reader_without_reading_it(tmp_path, name):
    reader, error, limit, what = READERS[name]
    path = sparse_file(tmp_path / f"big-{name}", BIG_BYTES, b"QGC WPL 110\n")
    tracemalloc.start()
    try:
        with pytest.raises(error) as caught:
            reader(path)
        peak = tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()
    text = str(caught.value)
    assert str(path) in text and what in text
    assert f"{BIG_BYTES} bytes" in text and f"{limit} bytes" in text
    assert peak < PEAK_BYTES, f"{name}: refusing cost {peak} bytes"


@pytest.mark.parametrize("name", list(READERS))
def test_a_file_at_the_limit_is_read(tmp_path, name, monkeypatch):
    """The limit is the largest size read, not one byte less (checked on a small limit)."""
    reader, error, _, _ = READERS[name]
    path = tmp_path / f"small-{name}"
    path.write_bytes(b"x" * 100)
    attr = {"mission": "MISSION_FILE_MAX_BYTES", "polyline": "MISSION_FILE_MAX_BYTES",
            "params": "PARAMS_FILE_MAX_BYTES", "gains": "GAINS_FILE_MAX_BYTES",
            "campaign": "CAMPAIGN_FILE_MAX_BYTES"}[name]
    module = {"mission": mission_files, "polyline": polyline, "params": param_files,
              "gains": gains_format, "campaign": spec}[name]
    monkeypatch.setattr(module, attr, 100)
    try:
        reader(path)
    except error as exc:                     # refused for its content, never for its size
        assert "the limit is" not in str(exc)
    monkeypatch.setattr(module, attr, 99)
    with pytest.raises(error, match="100 bytes; the limit is 99 bytes"):
        reader(path)


def test_a_tlog_over_the_cap_is_refused_before_it_is_opened(tmp_path, monkeypatch):
    path = sparse_file(tmp_path / "big.tlog", BIG_BYTES)
    monkeypatch.setattr(tlog_reader, "TLOG_MAX_BYTES", BIG_BYTES - 1)
    tracemalloc.start()
    try:
        with pytest.raises(FlightLogError, match=f"{path}: tlog is {BIG_BYTES} bytes"):
            tlog_reader.load(path)
        peak = tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()
    assert peak < PEAK_BYTES


def tlog_load_peak_bytes(path) -> int:
    tracemalloc.start()
    try:
        with pytest.raises(FlightLogError, match="no MAVLink messages"):
            tlog_reader.load(path)
        return tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()


def test_a_tlog_under_the_cap_is_streamed_not_read_whole(tmp_path):
    """Four times the bytes (of zeros: no MAVLink in them) cost no more memory to read through."""
    tlog_load_peak_bytes(sparse_file(tmp_path / "warm.tlog", 16))        # the dialect is imported
    small = tlog_load_peak_bytes(sparse_file(tmp_path / "small.tlog", 256 * 1024))
    large = tlog_load_peak_bytes(sparse_file(tmp_path / "large.tlog", 1024 * 1024))
    assert large - small < 128 * 1024, (small, large)


def upload_peak_rss_mb(path) -> tuple[float, str]:
    """`quadsitl mission upload PATH` in a child that reports its own peak RSS (RUSAGE_CHILDREN
    would be the largest of every child this test process ever waited for)."""
    probe = ("import resource, sys\nfrom gcs_tools.cli import main\ntry:\n    code = main(sys.argv[1:])\n"
             "finally:\n    print('maxrss_kb', resource.getrusage(resource.RUSAGE_SELF).ru_maxrss, file=sys.stderr)\n"
             "sys.exit(code)\n")
    r = subprocess.run([sys.executable, "-c", probe, "mission", "upload", str(path),
                        "--master", "udpout:127.0.0.1:9"], capture_output=True, text=True, timeout=120)
    assert r.returncode != 0
    return int(r.stderr.split("maxrss_kb")[1].split()[0]) / 1024, r.stderr


def test_quadsitl_mission_upload_of_a_100_mb_file_refuses_it_in_little_memory(tmp_path):
    """The issue's case: the CLI read the whole file (550 MB RSS) before refusing it. Against the
    same command on a small bad file (the imports alone), the 100 MB file costs almost nothing."""
    path = sparse_file(tmp_path / "huge.plan", BIG_BYTES, b'{"fileType": "Plan", ')
    small = tmp_path / "small.plan"
    small.write_text('{"fileType": "Plan", ')
    base_mb, _ = upload_peak_rss_mb(small)
    big_mb, err = upload_peak_rss_mb(path)
    assert "the limit is" in err and "nothing sent to the vehicle" in err
    assert big_mb - base_mb < 40, f"{big_mb:.0f} MB against {base_mb:.0f} MB for a small file"


def test_read_bytes_limited_refuses_a_pipe_that_outgrows_the_limit(tmp_path):
    fifo = tmp_path / "fifo"
    os.mkfifo(fifo)
    writer = subprocess.Popen([sys.executable, "-c",
                               f"open({str(fifo)!r}, 'wb').write(b'x' * 5000)"])
    try:
        with pytest.raises(fl.FileTooLarge, match="is larger than that; the limit is 4096 bytes"):
            fl.read_bytes_limited(fifo, 4096, "test file")
    finally:
        writer.kill()
        writer.wait(10)
