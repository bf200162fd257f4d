"""`ros2 run ballistic_sim record`: subscribe to the eruption topics and write a rosbag2-style MCAP.

Messages are taken serialised (no decoding) and filed under their own sim-time stamps, so the file
equals the offline `ballistic-sim simulate --mcap` one message for message. A short reorder window
puts messages that arrive on different topics back into time order before they are written.
Ctrl-C / SIGTERM / --stop-when-finished: everything received is written and the file is closed with
its index and summary, and a completion record that says whether the eruption finished (from
/eruption/status) or how far it got. The file is written beside the target and renamed into place at
that clean close; a failure (a full disk) leaves whatever was at the target untouched.
"""
from __future__ import annotations

import argparse
import heapq
import itertools
import signal
import sys
import time
from pathlib import Path

import rclpy
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from rclpy.serialization import deserialize_message

from ballistic_sim_msgs.msg import EruptionStatus
from std_msgs.msg import String

from ..errors import UserError
from ..io.outputs import Outputs
from ..recording import COMPRESSIONS, RUN_METADATA, run_metadata
from ..recording.bag import BagWriter
from ..recording.cdr import stamp_ns
from . import topics, wire
from .lifecycle import StopRequest, init_ros, node_session, ros_errors, strip_ros_args


DRAINED_AFTER_S = 0.5  # no callback for this long: the subscription queues are empty


def _request_qos(topic: topics.Topic) -> QoSProfile:
    """Lossless as far as the publisher allows: reliable, keep everything, latched where offered."""
    durability = topic.qos.durability if topic.qos.durability == DurabilityPolicy.TRANSIENT_LOCAL \
        else DurabilityPolicy.VOLATILE
    return QoSProfile(history=HistoryPolicy.KEEP_ALL, reliability=ReliabilityPolicy.RELIABLE, durability=durability)


class RecorderNode(Node):
    def __init__(self, output, compression: str, selected: list[topics.Topic], window_s: float,
                 stop_when_finished: bool):
        super().__init__("recorder")  # first: a parameter rclpy refuses fails before the MCAP is begun
        # (``output``: the OutputFile that the recorder commits at a clean close)
        self.bag = BagWriter(output, compression)
        self.window_s = window_s
        self.stop_when_finished = stop_when_finished
        self.done = False
        self.received = {t.name: 0 for t in selected}  # messages per topic
        self.events_in = {t.name: 0 for t in (topics.BURSTS, topics.COLLISIONS, topics.DEPOSITS)}  # events per kind
        # the kinds of event this recorder receives (on their own topic or in batches): the completion checks these
        self._event_kinds = {t.name for t in selected if t.name in self.events_in} | \
            {topics.BATCHES[t.name].name for t in selected if t.name in topics.BATCHES}
        self._pending: list = []  # heap of (log_ns, arrival, topic, data, wall)
        self._unstamped: list = []  # waiting for the first stamp (latched messages at start-up)
        self._latest_ns: int | None = None
        self._seq = itertools.count()
        self._final_status: EruptionStatus | None = None
        self._last_status: EruptionStatus | None = None
        self._last_arrival = time.monotonic()
        self._topics = {t.name: t for t in selected}
        for t in selected:
            self.create_subscription(t.type, t.name, self._callback(t), _request_qos(t), raw=True)
        self.create_timer(0.05, self._flush_ready)

    def _callback(self, topic: topics.Topic):
        def on_message(data: bytes) -> None:
            now = self._last_arrival = time.monotonic()
            self.received[topic.name] += 1
            if topic.name in topics.BATCHES:  # the events it holds count as the per-event topic's
                self.events_in[topics.BATCHES[topic.name].name] += wire.batch_length(data)
            elif topic.name in self.events_in:
                self.events_in[topic.name] += 1
            if not self.bag.has_topic(topic.name):
                offered = [i.qos_profile for i in self.get_publishers_info_by_topic(topic.name)] or [topic.qos]
                self.bag.add_topic(topic.name, topic.type_name, offered)
            if topic is topics.SCENE:
                self._on_scene(deserialize_message(data, String).data)
            elif topic is topics.STATUS:
                status = self._last_status = deserialize_message(data, EruptionStatus)
                if status.finished:
                    self._final_status = status
            t = stamp_ns(topic.type_name, data)
            if t is None:  # no stamp (the latched scene): the earliest time still waiting to be written
                t = self._pending[0][0] if self._pending else self._latest_ns
            if t is None:
                self._unstamped.append((topic.name, data, now))
                return
            self._latest_ns = t if self._latest_ns is None else max(self._latest_ns, t)
            for name, held, wall in self._unstamped:
                heapq.heappush(self._pending, (t, next(self._seq), name, held, wall))
            self._unstamped.clear()
            heapq.heappush(self._pending, (t, next(self._seq), topic.name, data, now))
        return on_message

    def _on_scene(self, text: str) -> None:
        self.bag.add_metadata(RUN_METADATA, run_metadata(text, "recorder"))

    def _flush_ready(self, everything: bool = False) -> None:
        horizon = time.monotonic() - self.window_s
        wrote = bool(self._pending) and (everything or self._pending[0][4] <= horizon)
        while self._pending and (everything or self._pending[0][4] <= horizon):
            log_ns, _, name, data, _ = heapq.heappop(self._pending)
            self.bag.write(name, log_ns, data)
        if wrote:  # nothing was taken from the queues meanwhile: quiet is counted from here
            self._last_arrival = time.monotonic()
        if self.stop_when_finished and self._final_status is not None and self._all_events_in():
            # the eruption node exits only once every reliable subscriber acknowledged all it sent:
            # once its publishers are gone everything is in our queues; stop when those ran dry
            if not any(self.count_publishers(name) for name in self._topics) and \
                    time.monotonic() - self._last_arrival > DRAINED_AFTER_S:
                self.done = True

    def _all_events_in(self) -> bool:
        s, got = self._final_status, self.events_in
        want = {topics.BURSTS.name: s.bursts_done, topics.COLLISIONS.name: s.collisions,
                topics.DEPOSITS.name: s.deposited}
        return all(got[name] >= n for name, n in want.items() if name in self._event_kinds)

    def completion(self, signum: int | None) -> tuple[bool, str]:
        """(complete, why): the eruption finished and every event it reported arrived, or how far it got."""
        status = self._final_status or self._last_status
        reached = f"sim time {status.sim_time:.3f} s" if status is not None else "no status received"
        if self._final_status is not None and self._all_events_in():
            return True, f"the eruption finished ({reached})"
        if self._final_status is not None:
            return False, f"the eruption finished ({reached}) but not every event it reported arrived"
        stopped = f"stopped by {signal.Signals(signum).name}" if signum else "stopped"
        return False, f"{stopped} before the eruption finished ({reached})"

    def finish(self) -> None:
        for name, data, _ in self._unstamped:
            self._pending.append((self._latest_ns or 0, next(self._seq), name, data, 0.0))
        self._unstamped.clear()
        heapq.heapify(self._pending)
        self._flush_ready(everything=True)


def parse_args(argv: list[str]) -> argparse.Namespace:
    from ..cli import OneLineParser

    p = OneLineParser(prog="record", description=__doc__.split("\n")[0])
    p.add_argument("-o", "--output", default=None,
                   help="MCAP file to write (default: eruption_YYYYmmdd-HHMMSS.mcap here)")
    p.add_argument("--topics", nargs="+", metavar="TOPIC", default=None,
                   help=f"topics to record (default: all of {', '.join(t.name for t in topics.ERUPTION_TOPICS)})")
    p.add_argument("--compression", choices=COMPRESSIONS, default="zstd", help="chunk compression")
    p.add_argument("--rrd", default=None, metavar="FILE.rrd", help="also convert the recording to a Rerun file")
    p.add_argument("--stop-when-finished", action="store_true",
                   help="stop once the eruption node reported the end and has left (it leaves only after "
                        "every reliable subscriber acknowledged all it published)")
    p.add_argument("--reorder-window", type=float, default=0.5, metavar="S",
                   help="wall seconds a message may wait for earlier-stamped ones on other topics")
    args = p.parse_args(argv)
    if args.topics:
        unknown = [name for name in args.topics if name not in topics.BY_NAME]
        if unknown:
            p.error(f"unknown topic(s) {', '.join(unknown)}: choose from "
                    f"{', '.join(t.name for t in topics.ERUPTION_TOPICS)}")
    if not args.reorder_window >= 0:
        p.error("--reorder-window must be >= 0")
    return args


def main(argv: list[str], stop: StopRequest) -> int:
    """The recorder's process (started by ``lifecycle.record``, which installed ``stop``). The MCAP is a
    temporary beside the target until a clean close renames it into place, so a refused ROS argument
    or a failure while recording leaves the previous file, if any, untouched and nothing else behind."""
    args = parse_args(strip_ros_args(argv)[1:])
    output = Path(args.output or time.strftime("eruption_%Y%m%d-%H%M%S.mcap"))
    selected = [topics.BY_NAME[n] for n in args.topics] if args.topics else list(topics.ERUPTION_TOPICS)
    outs = Outputs()
    try:
        mcap = outs.file(output, "-o")
        rrd = outs.file(args.rrd, "--rrd") if args.rrd else None
        stats = _record(mcap, selected, args, argv, output, stop)
        outs.commit()
        per_topic = ", ".join(f"{k} {v}" for k, v in stats.per_topic.items())
        print(f"record: wrote {stats.messages} messages to {output}" + (f" ({per_topic})" if per_topic else ""),
              file=sys.stderr)
        if rrd is not None:
            from ..recording.rerun_export import export_rrd

            export_rrd(output, rrd, allow_damaged=True)  # an interrupted recording converts as it is
            outs.commit()
    except KeyboardInterrupt:  # a second Ctrl-C while closing: the user insists, nothing is kept
        print(f"record: interrupted while closing; {output} not written", file=sys.stderr)
        return 130
    finally:
        outs.discard()
    return 0


def _record(mcap, selected, args, argv, output, stop: StopRequest):
    """Spin until stopped; everything received is written and the file closed, marked complete when
    the eruption node reported the end and every event arrived."""
    init_ros(argv)
    try:
        with ros_errors():
            node = RecorderNode(mcap, args.compression, selected, args.reorder_window, args.stop_when_finished)
    except UserError:  # reported by lifecycle.run_process
        rclpy.try_shutdown()
        raise
    bag = node.bag
    node.get_logger().info(f"recording {len(selected)} topics to {output}")
    with node_session(node):
        try:
            while rclpy.ok() and not node.done and not stop:
                rclpy.spin_once(node, timeout_sec=0.1)
        except BaseException:
            bag.abort()
            raise
        node.finish()  # before the node goes: everything received is written
        return bag.close(*node.completion(stop.signal))


if __name__ == "__main__":
    from .lifecycle import record

    sys.exit(record())
