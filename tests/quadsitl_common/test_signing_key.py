"""Signing key files: 64 hex characters, or a passphrase that gives the key MAVProxy's
`signing setup PASSPHRASE` gives; anything else refused by name."""
import pytest

from quadsitl_common.signing_key import (MAX_KEY_FILE_BYTES, SigningKeyError, key_from_text,
                                         read_key_file, timestamp_from_unix_s)


def test_a_passphrase_gives_the_same_key_as_mavproxy():
    from MAVProxy.modules.mavproxy_signing import SigningModule
    assert key_from_text("correct-horse\n") == SigningModule.passphrase_to_key(None, "correct-horse")


def test_64_hex_characters_are_the_key_itself():
    assert key_from_text(" " + "0a" * 32 + "\n") == bytes([10]) * 32


@pytest.mark.parametrize("text, why", [("", "empty"), ("two words", "one word"), ("clé", "ASCII")])
def test_what_is_not_a_key_is_refused_saying_why(text, why):
    with pytest.raises(SigningKeyError, match=why):
        key_from_text(text)


def test_a_big_or_missing_file_is_refused_before_reading_it(tmp_path):
    big = tmp_path / "big"
    big.write_bytes(b"a" * (MAX_KEY_FILE_BYTES + 1))
    with pytest.raises(SigningKeyError, match="over 4096 bytes"):
        read_key_file(big)
    with pytest.raises(SigningKeyError, match="nope"):
        read_key_file(tmp_path / "nope")


def test_timestamps_count_10_us_since_2015():
    assert timestamp_from_unix_s(1420070400 + 1.5) == 150_000
    assert timestamp_from_unix_s(0) == 0
