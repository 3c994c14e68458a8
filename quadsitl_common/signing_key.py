"""MAVLink 2 signing keys as users give them: one file, read the same way by the firmware's
``--signing-key-file`` and the ground tools' ``--signing-key``.

A key file holds either the 32-byte key as 64 hexadecimal characters or a passphrase, which
becomes the key as MAVProxy's ``signing setup PASSPHRASE`` makes it (SHA-256 of the ASCII
passphrase, mavproxy_signing.passphrase_to_key), so the same passphrase gives the same key in
MAVProxy, in ``quadsitl`` tools and in the vehicle. Timestamps are in the spec's unit: 10 us
since 2015-01-01 00:00 UTC (mavutil.setup_signing).
"""
from __future__ import annotations

import hashlib
import string

KEY_BYTES = 32
MAX_KEY_FILE_BYTES = 4096         # a key or a passphrase; anything bigger is not a key file
EPOCH_2015_UNIX_S = 1420070400     # the signing timestamp's epoch


class SigningKeyError(ValueError):
    """The key file cannot be used; the message says why."""


def key_from_text(text: str) -> bytes:
    """The 32-byte key a key file's `text` stands for (surrounding whitespace ignored)."""
    text = text.strip()
    if not text:
        raise SigningKeyError("empty: write the key as 64 hex characters or a passphrase")
    if len(text) == 2 * KEY_BYTES and all(c in string.hexdigits for c in text):
        return bytes.fromhex(text)
    if not text.isascii() or any(c.isspace() for c in text):
        # MAVProxy takes the passphrase as one ASCII word and encodes it as ASCII
        raise SigningKeyError("a passphrase must be one word of ASCII characters, as MAVProxy's "
                              "`signing setup` takes it")
    return hashlib.sha256(text.encode("ascii")).digest()


def read_key_file(path) -> bytes:
    """The key in file `path`; SigningKeyError naming the file and the problem."""
    try:
        with open(path, "rb") as f:
            data = f.read(MAX_KEY_FILE_BYTES + 1)
    except OSError as exc:
        raise SigningKeyError(f"signing key file {path}: {exc.strerror or exc}") from None
    if len(data) > MAX_KEY_FILE_BYTES:
        raise SigningKeyError(f"signing key file {path} is over {MAX_KEY_FILE_BYTES} bytes: not a key file")
    try:
        return key_from_text(data.decode("utf-8"))
    except (UnicodeDecodeError, SigningKeyError) as exc:
        raise SigningKeyError(f"signing key file {path}: {exc}") from None


def timestamp_from_unix_s(unix_s: float) -> int:
    """The signing timestamp [10 us since 2015] of a wall-clock time [s since 1970]."""
    return int((max(unix_s, EPOCH_2015_UNIX_S) - EPOCH_2015_UNIX_S) * 100_000)
