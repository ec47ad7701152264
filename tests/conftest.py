import os
import threading

import matplotlib
import pytest

matplotlib.use("Agg")

# CI sets MSSLAM_REQUIRE_ALL=1: a test that needs an external tool must fail, not skip.
REQUIRE_ALL = os.environ.get("MSSLAM_REQUIRE_ALL") == "1"


def _our_threads():
    # tqdm keeps one monitor thread per process by design; every other thread must be gone
    return {t for t in threading.enumerate() if t.name != "tqdm_monitor"}


@pytest.fixture
def no_leftover_threads():
    """Fail a test that leaves a thread running (virtual robots, serial links)."""
    before = _our_threads()
    yield
    assert _our_threads() == before
