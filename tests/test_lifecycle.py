"""Ctrl-C and SIGTERM reach the ROS processes as a flag their loops poll, never as an exception raised
in the middle of a message callback (the recorder once died of a KeyboardInterrupt that pybind11 turned
into a TypeError inside deserialize_message)."""
from __future__ import annotations

import os
import signal
import threading
import time

import pytest

pytest.importorskip("rclpy")
pytest.importorskip("ballistic_sim_msgs.msg")

from rclpy.serialization import deserialize_message, serialize_message  # noqa: E402

from ballistic_sim_msgs.msg import EruptionStatus  # noqa: E402
from ballistic_sim.ros.lifecycle import StopRequest, sleep_unless  # noqa: E402


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM])
def test_a_signal_during_message_conversion_only_sets_the_flag(sig):
    data = serialize_message(EruptionStatus(deposited=7))
    before = signal.getsignal(sig)
    with StopRequest() as stop:
        threading.Timer(0.05, os.kill, (os.getpid(), sig)).start()
        deadline = time.monotonic() + 10
        while not stop and time.monotonic() < deadline:
            assert deserialize_message(data, EruptionStatus).deposited == 7  # where the recorder was hit
        assert stop and stop.signal == sig
    assert signal.getsignal(sig) is before, "the previous handler is back"


def test_a_second_signal_insists():
    with pytest.raises(KeyboardInterrupt):
        with StopRequest() as stop:
            os.kill(os.getpid(), signal.SIGTERM)
            sleep_unless(stop, 10)
            assert stop
            os.kill(os.getpid(), signal.SIGINT)
            time.sleep(1)


def test_sleep_unless_wakes_on_a_stop_request():
    with StopRequest() as stop:
        threading.Timer(0.1, os.kill, (os.getpid(), signal.SIGINT)).start()
        started = time.monotonic()
        sleep_unless(stop, 30)
        assert stop and time.monotonic() - started < 5


def test_outside_the_main_thread_it_installs_nothing():
    seen = []

    def worker():
        with StopRequest() as stop:
            seen.append((bool(stop), signal.getsignal(signal.SIGINT)))

    before = signal.getsignal(signal.SIGINT)
    t = threading.Thread(target=worker)
    t.start()
    t.join()
    assert seen == [(False, before)]
