import os
import socket

import pytest

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")


def free_udp_port() -> int:
    s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    s.bind(("127.0.0.1", 0))
    port = s.getsockname()[1]
    s.close()
    return port


@pytest.fixture
def udp_port():
    return free_udp_port()
