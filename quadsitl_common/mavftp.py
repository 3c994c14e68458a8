"""The MAVLink FTP wire format (mavlink.io/en/services/ftp.html): the payload header, opcodes,
NAK codes and their names, and PX4's CRC32. One home for the vehicle's server
(firmware_py/gcs/ftp.py) and the ground client (gcs_tools/ftp_client.py)."""
from __future__ import annotations

import struct
import zlib
from enum import IntEnum

HEADER = struct.Struct("<HBBBBBBI")     # seq, session, opcode, size, req_opcode, burst_complete, padding, offset
PAYLOAD_LEN = 251                       # FILE_TRANSFER_PROTOCOL.payload
MAX_DATA = PAYLOAD_LEN - HEADER.size    # 239


class Op(IntEnum):
    NONE = 0
    TERMINATE_SESSION = 1
    RESET_SESSIONS = 2
    LIST_DIRECTORY = 3
    OPEN_FILE_RO = 4
    READ_FILE = 5
    CREATE_FILE = 6
    WRITE_FILE = 7
    REMOVE_FILE = 8
    CREATE_DIRECTORY = 9
    REMOVE_DIRECTORY = 10
    OPEN_FILE_WO = 11
    TRUNCATE_FILE = 12
    RENAME = 13
    CALC_FILE_CRC32 = 14
    BURST_READ_FILE = 15
    ACK = 128
    NAK = 129


class Err(IntEnum):
    NONE = 0
    FAIL = 1
    FAIL_ERRNO = 2
    INVALID_DATA_SIZE = 3
    INVALID_SESSION = 4
    NO_SESSIONS_AVAILABLE = 5
    EOF = 6
    UNKNOWN_COMMAND = 7
    FILE_EXISTS = 8
    FILE_PROTECTED = 9
    FILE_NOT_FOUND = 10


# the names the MAVLink FTP page gives the NAK codes (what clients print)
ERROR_NAMES = {Err.NONE: "None", Err.FAIL: "Fail", Err.FAIL_ERRNO: "FailErrno",
               Err.INVALID_DATA_SIZE: "InvalidDataSize", Err.INVALID_SESSION: "InvalidSession",
               Err.NO_SESSIONS_AVAILABLE: "NoSessionsAvailable", Err.EOF: "EOF",
               Err.UNKNOWN_COMMAND: "UnknownCommand", Err.FILE_EXISTS: "FileExists",
               Err.FILE_PROTECTED: "FileProtected", Err.FILE_NOT_FOUND: "FileNotFound"}
OP_NAMES = {op.value: "".join(w.capitalize() for w in op.name.split("_")) for op in Op}
OP_NAMES[Op.CALC_FILE_CRC32] = "CalcFileCRC32"
OP_NAMES[Op.OPEN_FILE_RO], OP_NAMES[Op.OPEN_FILE_WO] = "OpenFileRO", "OpenFileWO"


def crc32(data: bytes) -> int:
    """PX4's (NuttX) crc32part(data, len, 0): reflected CRC-32, zero seed, no final inversion."""
    return zlib.crc32(data, 0xFFFFFFFF) ^ 0xFFFFFFFF
