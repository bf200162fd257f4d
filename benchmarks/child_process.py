"""Spinning a subscriber while the ROS process it measures (the node, a replay) runs, for node_rtf.py and
replay_rtf.py: the child is reaped with ``os.wait4`` for its resource usage (``proc.poll()`` would lose it)."""
from __future__ import annotations

import os
import time


def spin_while_running(executor, proc, done, deadline: float, grace: float):
    """Spin ``executor`` until ``done()``, the ``deadline`` (monotonic), or ``grace`` s after the child
    exited (what it sent before exiting has had that long to arrive). The child's ``(status, rusage)``
    if it has exited, else None."""
    exited = gone = None
    while not done() and time.monotonic() < deadline:
        executor.spin_once(timeout_sec=0.05)
        if exited is None:
            pid, status, usage = os.wait4(proc.pid, os.WNOHANG)
            exited, gone = ((status, usage), time.monotonic()) if pid else (None, None)
        elif time.monotonic() - gone > grace:
            break
    return exited
