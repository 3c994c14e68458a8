"""``quadsitl mission`` against the real firmware: WPL and .plan files upload, verify and download
back equal; clear empties the vehicle; a bad file and an oversized mission leave the previous
mission in force, with an error a user can act on."""
import argparse
import shutil
from pathlib import Path

from gcs_tools import mission_files as mf
from gcs_tools.mission_cli import register
from gcs_tools.mission_model import diff_missions
from tests.e2e.sitl_run import Sitl

DATA = Path(__file__).parents[1] / "gcs_tools" / "data" / "missions"


def quadsitl(master, *argv):
    ap = argparse.ArgumentParser(prog="quadsitl")
    sub = ap.add_subparsers(dest="cmd", required=True)
    register(sub)
    args = ap.parse_args(["mission", *argv, "--master", master, "--timeout", "90"])
    return args.func(args)


def test_wpl_and_plan_upload_verify_download_and_clear(tmp_path, capsys):
    run = Sitl(tmp_path, firmware_args=["--wipe"])
    master = f"udpin:127.0.0.1:{run.gcs_port}"
    try:
        wpl = DATA / "inspection.waypoints"
        assert quadsitl(master, "upload", str(wpl)) == 0
        assert "uploaded 8 items" in capsys.readouterr().out
        assert quadsitl(master, "verify", str(wpl)) == 0
        assert quadsitl(master, "download", str(tmp_path / "back.waypoints")) == 0
        back = mf.read_mission(tmp_path / "back.waypoints")
        assert diff_missions(mf.read_mission(wpl), back) == []
        assert back.home is not None and abs(back.home[0] - -15.7939) < 1e-4    # the vehicle's own home

        plan = DATA / "square.plan"
        assert quadsitl(master, "upload", str(plan)) == 0
        assert quadsitl(master, "verify", str(wpl)) == 1                      # the WPL is gone
        assert "differs" in capsys.readouterr().err
        assert quadsitl(master, "verify", str(plan)) == 0
        assert quadsitl(master, "download", str(tmp_path / "back.plan")) == 0
        assert diff_missions(mf.read_mission(plan), mf.read_mission(tmp_path / "back.plan")) == []
        capsys.readouterr()
        assert quadsitl(master, "download", "-", "--format", "plan") == 0     # pipeable: data on stdout only
        out = capsys.readouterr()
        (tmp_path / "piped.plan").write_text(out.out)
        assert diff_missions(mf.read_mission(plan), mf.read_mission(tmp_path / "piped.plan")) == []
        assert "downloaded" in out.err and not (tmp_path / "-").exists()

        bad = tmp_path / "bad.waypoints"
        bad.write_text(wpl.read_text().replace("-15.7936300", "95.2"))
        assert quadsitl(master, "upload", str(bad)) == 1
        err = capsys.readouterr().err
        assert err.startswith(f"quadsitl mission upload: error: {bad}:7: latitude: 95.2 is outside [-90, 90]")
        assert quadsitl(master, "verify", str(plan)) == 0                     # still the .plan

        # lat and lon swapped: valid numbers, 4000 km away; stored, but the vehicle says it will not fly it
        rows = [r.split("\t") for r in wpl.read_text().splitlines()]
        for r in rows[2:]:
            if float(r[8]) != 0.0:
                r[8], r[9] = r[9], r[8]
        swapped = tmp_path / "swapped.waypoints"
        swapped.write_text("\n".join("\t".join(r) for r in rows) + "\n")
        assert quadsitl(master, "upload", str(swapped)) == 0
        err = capsys.readouterr().err
        assert "quadsitl mission upload: vehicle: Mission rejected: first waypoint too far away" in err, err

        assert quadsitl(master, "clear") == 0
        assert quadsitl(master, "download", str(tmp_path / "empty.waypoints")) == 0
        assert mf.read_mission(tmp_path / "empty.waypoints").items == []
    finally:
        run.stop()


def test_mission_too_big_for_the_board_is_refused_and_the_old_one_kept(tmp_path, capsys):
    run = Sitl(tmp_path, firmware_args=["--wipe", "--board", "mega2560"])
    master = f"udpin:127.0.0.1:{run.gcs_port}"
    try:
        small = tmp_path / "small.waypoints"
        shutil.copy(DATA / "inspection.waypoints", small)
        assert quadsitl(master, "upload", str(small)) == 0
        lines = ["lat,lon"] + [f"{-15.7939 + 1e-5 * k:.7f},-47.8828" for k in range(28)]
        (tmp_path / "long.csv").write_text("\n".join(lines) + "\n")          # 28 points: 30 items
        capsys.readouterr()
        assert quadsitl(master, "upload", str(tmp_path / "long.csv"), "--alt", "5") == 1
        err = capsys.readouterr().err.strip().splitlines()[-1]
        assert err.startswith("quadsitl mission upload: error: vehicle refused the mission: MAV_MISSION_NO_SPACE")
        assert "15" in err                                                     # the firmware says what fits
        assert quadsitl(master, "verify", str(small)) == 0
    finally:
        run.stop()


def test_upload_and_verify_survive_a_lossy_link(tmp_path, capsys):
    from tests.conftest import free_udp_port
    from tests.e2e.test_mission_protocol import LossyProxy

    run = Sitl(tmp_path, firmware_args=["--wipe"])
    client_port = free_udp_port()
    proxy = LossyProxy(run.gcs_port, client_port, drop=0.2, duplicate=0.1, reorder=0.1, seed=7)
    proxy.start()
    master = f"udpin:127.0.0.1:{client_port}"
    try:
        assert quadsitl(master, "upload", str(DATA / "square.plan")) == 0
        assert quadsitl(master, "verify", str(DATA / "square.plan")) == 0
        assert proxy.stats["dropped"] > 0
    finally:
        proxy.stop()
        run.stop()
