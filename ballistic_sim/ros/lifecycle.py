"""Start-up and shut-down chores shared by the package's ROS 2 processes."""
from __future__ import annotations

import os
import tempfile
import time

import rclpy
from rclpy.duration import Duration


def ensure_log_dir() -> None:
    """rcl needs somewhere to log, even when started with `env -i` (no HOME)."""
    if not any(os.environ.get(k) for k in ("ROS_LOG_DIR", "ROS_HOME", "HOME")):
        os.environ["ROS_LOG_DIR"] = tempfile.gettempdir()


def drain(publishers, timeout_s: float = 10.0) -> None:
    """Wait until reliable subscribers acknowledged everything published (bounded), before exiting."""
    deadline = time.monotonic() + timeout_s
    for pub in publishers:
        while rclpy.ok() and time.monotonic() < deadline and not pub.wait_for_all_acked(Duration(seconds=0.1)):
            pass
