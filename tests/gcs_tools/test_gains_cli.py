"""``quadsitl gains`` without a vehicle: design (JSON and readable), show, write into EEPROM
images of both boards, and the errors a user gets for bad arguments and tables that do not fit."""
import json

import numpy as np
import pytest

from firmware_py.control.design.entry import INPUTS
from firmware_py.control.design.presets import PRESETS
from firmware_py.control.design.table import design_table
from firmware_py.hal.storage import FileStorage
from firmware_py.storage.boards import BOARDS
from firmware_py.storage.eeprom import Eeprom
from firmware_py.storage.gains import decode_table, encode_table
from gcs_tools import gains
from gcs_tools.cli import main

REQUIRED_TOP = ("model", "method", "params", "entries")
REQUIRED_ENTRY = ("at", "states", "inputs", "x_eq", "u_eq", "K", "poles")


@pytest.fixture
def cli(capsys):
    """Run ``quadsitl gains ...`` in-process; (exit code, stdout, stderr)."""
    def run(*argv):
        try:
            code = main(["gains", *map(str, argv)])
        except SystemExit as exc:             # argparse usage errors
            code = exc.code
        out = capsys.readouterr()
        return code, out.out, out.err
    return run


def design(cli, tmp_path, model, method, at="1,2,3,4", params="savs", *extra):
    out = tmp_path / f"{model}-{method}-{params}.bin"
    code, stdout, err = cli("design", "--model", model, "--method", method, "--at", at, "--params", params,
                            "--out", out, *extra)
    assert code == 0, err
    return out


# --------------------------------------------------------------------------- design --json
def test_design_json_is_exactly_one_object_with_the_required_keys(cli):
    code, out, err = cli("design", "--model", "attitude6", "--method", "elkrief", "--at", "1,2,3,4",
                         "--params", "seed001", "--json")
    assert code == 0, err
    doc = json.loads(out)                                      # the whole stdout is one JSON object
    assert out.strip().startswith("{") and out.count("\n") == 1
    assert list(doc)[:4] == list(REQUIRED_TOP)
    assert (doc["model"], doc["method"], doc["params"]) == ("attitude6", "elkrief", "seed001")
    assert [e["at"] for e in doc["entries"]] == ["1", "2", "3", "4"]
    for e in doc["entries"]:
        assert list(e)[:7] == list(REQUIRED_ENTRY)
        assert e["states"] == ["phi", "theta", "psi", "P", "Q", "R"]
        assert e["inputs"] == ["V1", "V2", "V3", "V4"]
        assert len(e["x_eq"]) == 6 and len(e["u_eq"]) == 4
        assert np.array(e["K"]).shape == (4, 6)
        assert len(e["poles"]) == 6 and all(len(p) == 2 and all(isinstance(v, float) for v in p) for p in e["poles"])
        assert e["lambda_star"] > e["mu_bound"]                # eq. 4.33 and what it solved
        assert "Lyapunov" in e["solved"] and e["residual"] < 1e-9
        assert max(p[0] for p in e["poles"]) < -e["lambda_star"]   # Elkrief: Re < -lambda*
    assert doc["entries"][0]["x_eq"] == [0.0, -0.1, 0.0, 0.0, 0.0, 0.0]   # eq. 6.16
    assert "c = 0.398" in doc["preset_note"] and "g = 9.81" in doc["preset_note"]


def test_design_json_k_and_poles_follow_the_law_u_eq_minus_k(cli):
    code, out, _ = cli("design", "--model", "full12", "--method", "gramian", "--at", "hover", "--params", "seed001",
                       "--tau", "0.8", "--json")
    assert code == 0
    e = json.loads(out)["entries"][0]
    t = design_table("full12", "gramian", ["hover"], PRESETS["seed001"], tau=0.8)[0]
    K = np.array(e["K"])
    assert np.allclose(K, t.entry.K, rtol=0, atol=1e-12)
    eig = np.linalg.eigvals(t.lin.A - t.lin.B @ K)              # u = u_eq - K (x - x_eq)
    got = np.array([complex(*p) for p in e["poles"]])
    assert np.allclose(np.sort_complex(got), np.sort_complex(eig), atol=1e-6)
    assert e["states"] == ["X", "Y", "Z", "phi", "theta", "psi", "U", "V", "W", "P", "Q", "R"]
    assert e["T_s"] == 0.8 and e["sched"] == []


def test_lqi_designs_full12i_with_the_integral_states(cli, tmp_path):
    out = tmp_path / "lqi.bin"
    code, stdout, err = cli("design", "--model", "full12", "--method", "lqi", "--at", "1,2", "--params", "savs",
                            "--json", "--out", out)
    assert code == 0, err
    doc = json.loads(stdout)                                   # --out says so on stderr, not stdout
    assert doc["model"] == "full12i" and f"wrote {out}" in err
    e = doc["entries"][0]
    assert e["states"][-4:] == ["iX", "iY", "iZ", "ipsi"] and np.array(e["K"]).shape == (4, 16)
    assert e["dt_s"] == 0.0025 and len(e["z_poles"]) == 16
    stored = decode_table(out.read_bytes())
    assert [s.model for s in stored] == ["full12i", "full12i"]
    assert np.allclose(stored[1].K, e["K"], rtol=1e-6)        # the file holds the same gains, float32


# --------------------------------------------------------------------------- readable
def test_readable_design_has_poles_damping_margins_and_the_loop_rate_check(cli):
    code, out, err = cli("design", "--model", "full12", "--method", "dlqr", "--at", "1", "--params", "savs")
    assert code == 0, err
    assert "entry 0: at 1  (full12 dlqr, scheduled by X, Y, Z)" in out
    assert "zeta" in out and "wn [rad/s]" in out and "|z|" in out        # discrete: its z poles too
    assert "margins, each input loop broken at the plant input with the others closed, discrete" in out
    for name in INPUTS:
        assert f"\n    {name}  " in out
    assert "400 Hz max |z| = 0.99" in out and "stable" in out and "UNSTABLE" not in out
    assert "firmware check at 400 Hz (pixhawk" in out and "accepted" in out
    assert err == ""


def test_seed_lqr_attitude_design_is_flagged_unstable_at_400_hz(cli):
    code, out, err = cli("design", "--model", "attitude6", "--method", "lqr", "--at", "1", "--params", "seed001")
    assert code == 0                                           # a design, reported; not a crash
    assert "400 Hz max |z| = 3.1" in out and "UNSTABLE" in out
    assert "-1649.1" in out                                    # eq. 6.32's fast poles
    assert "GM up [dB]" in out and "inf" in out                # LQR: infinite gain margin up
    warn = [line for line in err.splitlines() if "unstable at 400 Hz" in line]
    assert len(warn) == 1 and warn[0].startswith("quadsitl gains design: warning:")
    assert "Nyquist frequency 1257 rad/s" in warn[0]


def test_margins_of_a_continuous_lqr_loop_have_the_lqr_guarantees():
    t = design_table("full12", "lqr", ["hover"], PRESETS["seed001"])[0]
    margins, about = gains.fmt.entry_margins(t.design, t.lin, "lqr")
    assert about == "continuous"
    for m in margins:                                          # Safonov-Athans: GM up inf, PM >= 60 deg
        assert m.gm_up_db is None and abs(m.pm_deg) >= 60.0


# --------------------------------------------------------------------------- show / write
@pytest.mark.parametrize("board", sorted(BOARDS))
def test_write_then_show_round_trip_on_each_board(cli, tmp_path, board):
    table = design(cli, tmp_path, "full12", "dlqr")
    image = tmp_path / f"eeprom-{board}.bin"
    code, out, err = cli("write", table, "--eeprom", image, "--board", board)
    assert code == 0, err
    assert f"created {image} and formatted it as a {board} image" in out
    assert "read back identical to the file" in out
    assert image.stat().st_size == BOARDS[board].storage_bytes
    stored = Eeprom(FileStorage(image, BOARDS[board].storage_bytes), board).read_area("gains")
    assert stored == table.read_bytes()                       # the firmware reads the same bytes
    crc = f"0x{int.from_bytes(stored[-4:], 'little'):08x}"
    code, shown_image, _ = cli("show", image)
    code2, shown_file, _ = cli("show", table)
    assert code == code2 == 0
    assert f"{board} EEPROM image" in shown_image and f"CRC32 {crc}" in shown_image
    assert shown_image.splitlines()[1:] == shown_file.splitlines()[1:]       # same entries, same fit line
    assert "gain table of 4 entries, 1048 bytes" in shown_file
    assert "mega2560 yes (1048 of 1072 bytes)" in shown_file and "entry 3: full12 dlqr, sched X Y Z" in shown_file
    code, out, _ = cli("write", table, "--eeprom", image, "--board", board)
    assert code == 0 and "replaced the previous table" in out


def test_a_table_too_big_for_mega2560_is_refused_naming_sizes_and_the_old_one_kept(cli, tmp_path):
    small = design(cli, tmp_path, "full12", "dlqr", "1,2")
    big = design(cli, tmp_path, "full12", "lqi")               # 4 x 340 + 8 = 1368 bytes
    image = tmp_path / "mega.bin"
    assert cli("write", small, "--eeprom", image, "--board", "mega2560")[0] == 0
    before = image.read_bytes()
    code, out, err = cli("write", big, "--eeprom", image, "--board", "mega2560")
    assert code == 1 and out == ""
    assert err == (f"quadsitl gains write: error: {big} does not fit {image}: gain table needs 1368 bytes, "
                   f"the mega2560 gains area has 1072 bytes free; the image's table is unchanged\n")
    assert image.read_bytes() == before
    code, out, _ = cli("show", image)
    assert code == 0 and "gain table of 2 entries, 528 bytes" in out
    assert cli("write", big, "--eeprom", tmp_path / "px.bin", "--board", "pixhawk")[0] == 0   # fits a Pixhawk


def test_write_refuses_what_the_firmware_would_not_fly_unless_forced(cli, tmp_path):
    attitude = design(cli, tmp_path, "attitude6", "elkrief", "1", "seed001")
    image = tmp_path / "e.bin"
    code, _, err = cli("write", attitude, "--eeprom", image, "--board", "pixhawk")
    assert code == 1 and "no full12/full12i entry" in err and "--force" in err
    assert not image.exists()
    code, out, _ = cli("write", attitude, "--eeprom", image, "--board", "pixhawk", "--force")
    assert code == 0 and "wrote 1 entry" in out


def test_write_keeps_a_foreign_image_aside(cli, tmp_path):
    table = design(cli, tmp_path, "full12", "dlqr", "hover")
    image = tmp_path / "e.bin"
    image.write_bytes(b"\x00" * BOARDS["mega2560"].storage_bytes)
    code, out, err = cli("write", table, "--eeprom", image, "--board", "mega2560")
    assert code == 0, err
    assert "was not a mega2560 image" in out and "kept aside as" in out
    assert (tmp_path / "e.bin.bad-1").read_bytes() == b"\x00" * BOARDS["mega2560"].storage_bytes


def test_first_difference_names_the_entry_and_the_value():
    ts = [t.entry for t in design_table("full12", "dlqr", ["1", "2"], PRESETS["seed001"])]
    a = encode_table(ts)
    K = np.array(ts[1].K)
    K[2, 4] += 0.5
    b = encode_table([ts[0], type(ts[1])(ts[1].method, ts[1].model, ts[1].x_eq, ts[1].u_eq, K, ts[1].sched)])
    text = gains.fmt.first_difference(a, b, "file", "vehicle")
    assert text.startswith("entry 1 differs: K[V3][theta] file ") and "first differing byte at offset" in text
    assert gains.fmt.first_difference(a, encode_table(ts[:1]), "file", "vehicle").startswith("file has 2 entries")


# --------------------------------------------------------------------------- errors
BASE = ["design", "--model", "attitude6", "--method", "lqr", "--at", "1", "--params", "seed001"]


@pytest.mark.parametrize("argv, code, text", [
    (["design", "--model", "attitude6", "--method", "lqr", "--at", "1,5", "--params", "seed001"], 2,
     "unknown reference '5' (known: 1, 2, 3, 4, hover)"),
    (["design", "--model", "attitude6", "--method", "lqr", "--at", "1,1", "--params", "seed001"], 2, "twice"),
    (BASE + ["--q-diag", "1,x"], 2, "'1,x' is not a comma list of numbers"),
    (BASE + ["--q-diag", "1,2,3"], 2, "--q-diag needs 6 values (attitude6 has 6 states), got 3"),
    (BASE + ["--r-diag", "1,2,3"], 2, "--r-diag needs 4 values (there are 4 inputs), got 3"),
    (BASE + ["--tau", "0.3"], 2, "--tau is not used by lqr (only by batz-kleinman, gramian)"),
    (["design", "--model", "attitude6", "--method", "nope", "--at", "1", "--params", "seed001"], 2, "invalid choice"),
    (["design", "--model", "attitude6", "--method", "lqr", "--at", "1", "--params", "seed002"], 2,
     "--params 'seed002' is neither a preset (seed001, seed001-annexb) nor an airframe (savs"),
    (["design", "--model", "attitude6", "--method", "lqi", "--at", "1", "--params", "seed001"], 2, "use --model full12"),
    (["design", "--model", "attitude6", "--method", "elkrief", "--at", "1", "--params", "seed001", "--lambda", "0.5"],
     1, "attitude6 elkrief design failed: lambda* = 0.5 must exceed"),
    (["design", "--model", "attitude6", "--method", "bar-shalom", "--at", "1", "--params", "seed001",
      "--m-diag", "1,1,1,2"], 1, "M needs 4 values in (0, 1]"),
    (["design", "--model", "full12", "--method", "batz-kleinman", "--at", "1", "--params", "seed001", "--tau", "-1"],
     1, "tau must be > 0"),
    (["show", "/nonexistent/t.bin"], 1, "/nonexistent/t.bin: no such file"),
])
def test_bad_arguments_are_one_line_errors(cli, argv, code, text):
    got, out, err = cli(*argv)
    assert got == code and out == ""
    assert text in err
    lines = err.splitlines()
    if lines[0].startswith("usage:"):          # argparse's own (a malformed option): the usage, then one error line
        assert code == 2 and lines[-1].startswith(f"quadsitl gains {argv[0]}: error: ") and text in lines[-1]
    else:
        assert len(lines) == 1 and lines[0].startswith(f"quadsitl gains {argv[0]}: error: ")


def test_show_of_a_file_that_is_no_table_says_what_it_is(cli, tmp_path):
    junk = tmp_path / "junk.bin"
    junk.write_bytes(b"hello world, not a table")
    code, _, err = cli("show", junk)
    assert code == 1 and err.startswith(f"quadsitl gains show: error: {junk}: not a gain table") and err.count("\n") == 1
    blank = tmp_path / "blank.bin"
    blank.write_bytes(b"\xff" * BOARDS["pixhawk"].storage_bytes)
    code, _, err = cli("show", blank)
    assert code == 1 and "a blank pixhawk EEPROM image: no gain table" in err


def test_write_into_an_image_of_another_board_is_refused(cli, tmp_path):
    table = design(cli, tmp_path, "full12", "dlqr", "hover")
    image = tmp_path / "mega.bin"
    assert cli("write", table, "--eeprom", image, "--board", "mega2560")[0] == 0
    before = image.read_bytes()
    code, _, err = cli("write", table, "--eeprom", image, "--board", "pixhawk")
    assert code == 1 and "image file has 4096 bytes, the board expects 16384" in err
    assert image.read_bytes() == before


def test_upload_checks_the_file_before_contacting_anyone(cli, tmp_path):
    table = design(cli, tmp_path, "full12", "dlqr", "1,2")
    corrupt = tmp_path / "corrupt.bin"
    data = bytearray(table.read_bytes())
    data[100] ^= 0xFF
    corrupt.write_bytes(bytes(data))
    # a port nothing listens on: a local refusal must come before any connection attempt
    conn = ["--master", "udpout:127.0.0.1:9", "--timeout", "1"]
    code, _, err = cli("upload", corrupt, *conn)
    assert code == 1 and "CRC mismatch" in err and "nothing sent" in err
    big_entries = decode_table(table.read_bytes()) * 14                 # 28 full12 entries, 7288 bytes
    big = tmp_path / "big.bin"
    big.write_bytes(encode_table(big_entries))
    code, _, err = cli("upload", big, *conn)
    assert code == 1 and "needs 7288 bytes" in err and "pixhawk (7088 bytes)" in err and "nothing sent" in err
    code, _, err = cli("upload", design(cli, tmp_path, "full12", "lqi"), "--board", "mega2560", *conn)
    assert code == 1 and "mega2560 (1072 bytes)" in err


def test_design_append_builds_one_table_from_two_designs(cli, tmp_path):
    from firmware_py.storage.gains import decode_table
    hover, both = tmp_path / "hover.bin", tmp_path / "both.bin"
    code, _, err = cli("design", "--model", "full12", "--method", "lqi", "--at", "hover",
                       "--params", "savs", "--out", hover)
    assert code == 0, err
    code, out, err = cli("design", "--model", "attitude6", "--method", "elkrief", "--at", "1,2,3,4",
                         "--params", "savs", "--append", hover, "--out", both)
    assert code == 0, err
    assert "table: 5 entries" in out and "entry 4: at 4" in out
    entries = decode_table(both.read_bytes())
    assert [e.model for e in entries] == ["full12i"] + ["attitude6"] * 4
    code, _, err = cli("design", "--model", "attitude6", "--method", "elkrief", "--at", "1",
                       "--params", "savs", "--append", tmp_path / "missing.bin")
    assert code == 1 and "--append" in err and "missing.bin" in err
