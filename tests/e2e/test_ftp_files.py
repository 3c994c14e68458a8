"""Issue 14, MAVFTP beyond the gain table, against the real processes (plant + firmware on free
ports): @PARAM/param.pck holds every parameter PARAM_REQUEST_LIST gives (decoded by MAVProxy's
own reader), "/" lists the gain table, the pixhawk's dataman file and @PARAM with their sizes,
the dataman file reads back and cannot be removed, and missing paths are FileNotFound; then the
real clients: MAVProxy downloads its parameters by FTP at connect ("Received N parameters
(ftp)"), `ftp list /` and `ftp get`; MAVSDK's ftp plugin lists "/" and downloads /gains.bin."""
import asyncio
import errno
import time

import pytest

from gcs_tools import ftp_client as fc
from gcs_tools.param_client import fetch_all
from quadsitl_common.mavftp import Err
from tests.e2e.sitl_run import Sitl
from tests.ground_station import GroundStation

param_ftp = pytest.importorskip("MAVProxy.modules.lib.param_ftp")


@pytest.fixture(scope="module")
def run(tmp_path_factory):
    run = Sitl(tmp_path_factory.mktemp("ftp_files"), firmware_args=["--wipe"])
    try:
        yield run
    finally:
        run.stop()


@pytest.fixture(scope="module")
def vehicle(run):
    gcs = GroundStation(run.gcs_port, target_system=run.instance + 1)
    try:
        gcs.wait_heartbeat()
        yield gcs
    finally:
        gcs.close()


def test_param_pck_is_every_parameter_of_the_parameter_protocol(vehicle):
    listed = fetch_all(vehicle)
    pdata = param_ftp.ftp_param_decode(fc.read_file(vehicle, "@PARAM/param.pck?withdefaults=1", timeout_s=20))
    assert pdata is not None and pdata.defaults is not None
    got = {name.decode(): value for name, value, _ in pdata.params}
    assert set(got) == set(listed) and len(got) > 50
    for name, p in listed.items():
        assert got[name] == pytest.approx(p.value, rel=1e-7), name
    assert fc.read_file(vehicle, "@PARAM/param.pck", burst=False)[:2] == b"\x1b\x67"     # magic 0x671B


def test_root_lists_what_is_served_with_sizes(vehicle):
    entries = {e.name: e for e in fc.list_dir(vehicle, "/")}
    assert entries["@PARAM"].is_dir and not entries["gains.bin"].is_dir
    dataman = fc.read_file(vehicle, "/fs/microsd/dataman", timeout_s=60)
    assert entries["dataman"] == fc.DirEntry("dataman", False, len(dataman)) and len(dataman) > 1000
    assert fc.crc32(vehicle, "/dataman") == fc.local_crc32(dataman)
    (pck,) = fc.list_dir(vehicle, "@PARAM")
    assert pck.name == "param.pck" and pck.size == len(fc.read_file(vehicle, "@PARAM/param.pck"))


def test_read_only_files_refuse_changes_and_missing_paths_are_not_found(vehicle):
    for path in ("/dataman", "@PARAM/param.pck"):
        with pytest.raises(fc.FtpError) as e:
            fc.write_file(vehicle, path, b"x")
        assert (e.value.code, e.value.errno) == (Err.FAIL_ERRNO, errno.EROFS), path
    for path in ("/fs/microsd/log", "/log/2026-01-01/00_00_00.ulg", "@PARAM/param.pckx"):
        with pytest.raises(fc.FtpError) as e:
            fc.read_file(vehicle, path)
        assert e.value.code == Err.FILE_NOT_FOUND, path
    with pytest.raises(fc.FtpError) as e:
        fc.read_file(vehicle, "@PARAM/param.pck?withdefaults=2")
    assert (e.value.code, e.value.errno) == (Err.FAIL_ERRNO, errno.EINVAL)


# ---- MAVProxy -------------------------------------------------------------------------------

def test_mavproxy_gets_parameters_by_ftp_lists_and_gets(run, vehicle, tmp_path):
    from tests.e2e.test_gcs_mavproxy import MAVPROXY, MavProxy
    if MAVPROXY is None:
        pytest.skip("mavproxy.py not installed")
    gains = fc.read_file(vehicle, "/gains.bin")
    count = len(fetch_all(vehicle))
    mp = MavProxy(tmp_path, run.api_port)
    try:
        got = mp.expect("parameters (ftp)", timeout_s=60)
        assert got.strip() == f"Received {count} parameters (ftp)", got
        mp.send("ftp list /")
        mp.expect("Total size", timeout_s=30)
        listing = "\n".join(mp.lines)
        assert " D @PARAM" in listing and f"   gains.bin\t{len(gains)}" in listing, listing
        assert "   dataman\t" in listing, listing
        mp.send(f"ftp get /gains.bin {tmp_path / 'gains.bin'}")
        mp.expect(f"Wrote {len(gains)} bytes", timeout_s=30)
        deadline = time.monotonic() + 5          # MAVProxy prints "Wrote" before it closes the file
        while (tmp_path / "gains.bin").read_bytes() != gains and time.monotonic() < deadline:
            time.sleep(0.1)
        assert (tmp_path / "gains.bin").read_bytes() == gains
        mp.send("ftp rm /dataman")
        mp.expect("Remove failed", timeout_s=30)
    finally:
        mp.close()


# ---- MAVSDK ---------------------------------------------------------------------------------

async def _mavsdk_ftp(api_port, local_dir):
    from mavsdk.asyncio import ComponentType, Configuration, Mavsdk
    from mavsdk.asyncio.plugins.ftp import FtpAsync
    cfg = Configuration.create_with_component_type(ComponentType.GROUND_STATION)
    async with Mavsdk(cfg) as m:
        await m.add_any_connection(f"udpin://0.0.0.0:{api_port}")
        system = await m.first_autopilot(timeout_s=30.0)
        assert system is not None, "no autopilot discovered"
        ftp = FtpAsync(system)
        listing = await ftp.list_directory("/")
        for use_burst in (True, False):
            (local_dir / str(use_burst)).mkdir()     # MAVSDK does not create it ("Could not open it!")
            async for _result, _progress in ftp.download("/gains.bin", str(local_dir / str(use_burst)), use_burst):
                pass
        removed = None
        try:
            await ftp.remove_file("/dataman")
        except Exception as exc:  # noqa: BLE001 - MAVSDK's FtpError: what it says is checked below
            removed = exc
        return listing, removed


def test_mavsdk_ftp_lists_and_downloads(run, vehicle, tmp_path):
    pytest.importorskip("mavsdk.asyncio.plugins.ftp", reason="pip install mavsdk (the 4.x native binding)")
    gains = fc.read_file(vehicle, "/gains.bin")
    listing, removed = asyncio.run(asyncio.wait_for(_mavsdk_ftp(run.api_port, tmp_path), 120))
    sizes = {e.name: e.size_bytes for e in listing.entries}
    assert sizes["gains.bin"] == len(gains) and sizes["dataman"] > 1000 and "@PARAM" in sizes, sizes
    for sub in ("True", "False"):
        assert (tmp_path / sub / "gains.bin").read_bytes() == gains
    assert removed is not None, "MAVSDK removed a read-only file"
