import os

import pytest

from gcs_tools.sitl import free_udp_port  # re-exported for the tests

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")


@pytest.fixture
def udp_port():
    return free_udp_port()


def pytest_collection_modifyitems(config, items):
    """Everything under tests/e2e is an e2e test (whole vehicles, processes, UDP)."""
    for item in items:
        if "/tests/e2e/" in str(item.fspath):
            item.add_marker(pytest.mark.e2e)
