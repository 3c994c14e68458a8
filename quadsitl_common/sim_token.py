"""The sim link's session token and the heartbeat tag that proves it (both ends share this).

The handshake (docs/notes/sim_link_trust.md has the reasoning):

* The launcher (gcs_tools/sitl.py) makes one random token per vehicle and gives it to the
  plant and the firmware in the environment (``QUADSITL_SIM_TOKEN``), which only the same
  user can read; a hand start can name a file instead (``--sim-token-file``). Never the
  command line: ``ps`` shows that to everyone.
* The firmware's HEARTBEAT to the plant carries ``tag(token, sysid, its UDP source port,
  the wall-clock second)`` in ``custom_mode`` (PX4's simulator link leaves it 0, and the
  simulators do not read it). The tag is the first 32 bits of HMAC-SHA256.
* The plant checks the tag against the sender's real source port and the seconds near its
  own clock (``ACCEPT_SLOTS``; both ends share the host's clock), and accepts a slot only if
  it is later than the last one it accepted. So a heartbeat sniffed on loopback cannot be
  replayed from another port (the port is in the tag), nor later from the old port (its
  second has passed), and without the token no tag can be made. Guessing is bounded by the
  plant's verification budget (sitl_plant/sim_partner.py): 2^32 tags at 20 tries a second.
"""
from __future__ import annotations

import hashlib
import hmac
import os
import secrets
import struct

TOKEN_ENV = "QUADSITL_SIM_TOKEN"
ACCEPT_SLOTS = (-2, -1, 0, 1)          # wall-clock seconds around the plant's own one
_LABEL = b"quadsitl sim link v1"
_FIELDS = struct.Struct("<BHq")         # system id, UDP source port, wall-clock second


class TokenError(ValueError):
    """A token file that cannot be used; the message says why."""


def new_token() -> str:
    """A fresh session token: 128 random bits as hex."""
    return secrets.token_hex(16)


def token_from(path: str | None, environ=os.environ) -> str | None:
    """The token of ``path`` (a file, first line) or else of the environment; None: no token."""
    if path is not None:
        try:
            with open(path, encoding="utf-8") as f:
                text = f.readline(4096).strip()
        except OSError as exc:
            raise TokenError(f"sim token file {path}: {exc.strerror}") from None
        if not text:
            raise TokenError(f"sim token file {path} is empty")
        return text
    return environ.get(TOKEN_ENV) or None


def tag(token: str, system_id: int, source_port: int, slot_s: int) -> int:
    """The 32-bit proof of ``token`` a HEARTBEAT from ``source_port`` carries in second ``slot_s``."""
    mac = hmac.new(token.encode(), _LABEL + _FIELDS.pack(system_id & 0xFF, source_port & 0xFFFF, slot_s),
                   hashlib.sha256).digest()
    return int.from_bytes(mac[:4], "little")


def verified_slot(token: str, system_id: int, source_port: int, custom_mode: int, now_s: float) -> int | None:
    """The second a heartbeat's tag was made in, if it proves ``token``; None if it does not."""
    base = int(now_s)
    for d in ACCEPT_SLOTS:
        if hmac.compare_digest(tag(token, system_id, source_port, base + d).to_bytes(4, "little"),
                               (custom_mode & 0xFFFFFFFF).to_bytes(4, "little")):
            return base + d
    return None
