import os

import pytest

from gcs_tools.sitl import free_udp_port  # re-exported for the tests

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")


@pytest.fixture
def udp_port():
    return free_udp_port()
