"""gcs_tools.link: connection strings, id options, and long STATUSTEXTs joined from their chunks."""
import argparse

import pytest

from gcs_tools.link import Link, LinkError, add_connection_args
from quadsitl_common.mavlink_udp import mavlink


def test_a_bad_source_system_is_a_usage_error_not_a_traceback():
    ap = argparse.ArgumentParser()
    add_connection_args(ap)
    with pytest.raises(SystemExit) as exc:
        ap.parse_args(["--source-system", "300"])
    assert exc.value.code == 2
    assert ap.parse_args(["--source-system", "254"]).source_system == 254


def test_a_missing_log_or_a_bad_string_says_so(tmp_path):
    with pytest.raises(LinkError, match="no such file"):
        Link.open(str(tmp_path / "nonexistent.tlog"))


def test_long_statustext_chunks_reach_readers_as_one_text():
    link = Link.__new__(Link)
    link.last_text, link._chunks = "", {}
    full = "Mission rejected: item 4 altitude 1e+09 m outside -1000..10000 m"
    data = full.encode()
    chunks = [mavlink.MAVLink_statustext_message(4, data[:50], 7, 0),
              mavlink.MAVLink_statustext_message(4, data[50:], 7, 1)]
    for c in chunks:
        link._join_text(c)
    assert [c.text for c in chunks] == ["", full] and link.last_text == full


def test_tcp_connect_retries_print_nothing(capsys):
    """pymavlink prints "[Errno 111] Connection refused sleeping" on stdout while a TCP server is
    not up yet; `quadsitl param get X > file` must not find that in the file, and an error that
    follows is one line."""
    import socket
    import threading
    probe = socket.socket()
    probe.bind(("127.0.0.1", 0))
    port = probe.getsockname()[1]
    probe.close()                                   # nothing listens there: the first tries are refused
    server = socket.socket()
    server.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)

    def listen_later():
        server.bind(("127.0.0.1", port))
        server.listen(1)
    timer = threading.Timer(1.5, listen_later)
    timer.start()
    try:
        link = Link.open(f"tcp:127.0.0.1:{port}")
        link.close()
    finally:
        timer.join()
        server.close()
    out = capsys.readouterr()
    assert out.out == "" and out.err == ""


def test_an_unknown_connection_type_is_named():
    with pytest.raises(LinkError, match="unknown connection type 'bogus:'"):
        Link.open("bogus:1:2")


def test_a_signing_key_file_signs_what_the_link_sends(tmp_path):
    key_file = tmp_path / "key"
    key_file.write_text("passphrase\n")
    ap = argparse.ArgumentParser()
    add_connection_args(ap)
    args = ap.parse_args(["--master", "udpout:127.0.0.1:9", "--signing-key", str(key_file)])
    with Link.from_args(args) as link:
        assert link.signed and link.mav.signing.sign_outgoing
        assert link.mav.heartbeat_encode(6, 8, 0, 0, 4).pack(link.mav)[2] & 1      # the signed flag
    args = ap.parse_args(["--master", "udpout:127.0.0.1:9", "--signing-key", str(tmp_path / "none")])
    with pytest.raises(LinkError, match="signing key file"):
        Link.from_args(args)
