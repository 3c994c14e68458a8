"""What a sender sent, quoted in a STATUSTEXT: escaped (\\xNN), cut to fit 50 bytes."""
from firmware_py.gcs.texts import STATUSTEXT_BYTES, escape, fitted, quote
from quadsitl_common.mavlink_udp import mavlink as M
from tests.firmware_py.gcs.fakes import Bench, of_type


def test_non_printable_and_invalid_utf8_are_escaped():
    assert escape(b"AB\xff\x00\x1b[2J\\") == "AB\\xff\\x00\\x1b[2J\\\\"
    assert escape("é") == "\\xc3\\xa9"


def test_a_long_quote_is_cut_whole_escapes_only():
    q = quote(b"\xff" * 16, 10)
    assert q == "\\xff..." and len(q) <= 10
    assert quote(b"short", 10) == "short"


def test_the_whole_text_fits_one_statustext():
    text = fitted("[pm] unknown param: ", b"\x01\xfe" * 8)
    assert len(text.encode()) <= STATUSTEXT_BYTES and text.startswith("[pm] unknown param: \\x01")


def test_an_unknown_parameter_name_is_quoted_escaped_in_one_statustext():
    b = Bench()
    b.send(b.client.param_set_encode(1, 1, b"\xff\xfeBAD\x1b[2J\x07NAME", 1.0, M.MAV_PARAM_TYPE_REAL32))
    (t,) = of_type(b.tick(), "STATUSTEXT")
    assert t.text.startswith("[pm] unknown param: \\xff\\xfeBAD\\x1b[2J")
    assert len(t.text.encode()) <= STATUSTEXT_BYTES and t.id == 0       # one text, not chunks
    b.send(b.client.param_request_read_encode(1, 1, b"NO_SUCH", -1))
    (t,) = of_type(b.tick(), "STATUSTEXT")
    assert t.text == "[pm] unknown param: NO_SUCH"
