"""Session set-up shared by every test module."""
from __future__ import annotations

import pytest


@pytest.fixture(scope="session", autouse=True)
def compiled_engine_cache():
    """Compile (or load from numba's on-disk cache) the compiled engine once, before any test: the
    node and CLI tests start it in subprocesses with timeouts that a first-time compilation (~20 s)
    would eat into, whichever subset of the tests runs."""
    try:
        from ballistic_sim.ensemble.runner import warm_up
    except ImportError:  # numba missing: the tests that need it skip or fail on their own
        return
    warm_up()
