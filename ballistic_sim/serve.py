"""`ballistic-sim serve [SCENE]`: an eruption streamed live to Foxglove over its WebSocket protocol,
without DDS or a ROS workspace.

The same ``EruptionStream`` as the eruption node and ``simulate --mcap`` (same messages, same CDR
bytes), paced by sim time like the node (``--rate`` x real time, 0 = as fast as possible), through a
``foxglove-sdk`` WebSocket server: one channel per topic, created at its first message, message
encoding ``cdr`` and a ``ros2msg`` schema holding the full definition text the MCAP files carry
(``recording.msgdefs``), log times = the messages' sim-time stamps. Latched topics (the scene) are sent
again to each new subscriber, as a transient-local publisher would. ``--loop`` restarts with the
next seed and clears the markers (DELETEALL), as the node's ``loop``. SIGINT/SIGTERM stop it between
messages (exit status 0).

Delivery. The SDK queues up to ``backlog`` messages per client and, when a client reads slower than the
stream, drops the oldest (a live view shows the latest); the protocol has no acknowledgements, so
nothing tells the server what a client has read. Stopping the server drops what is still queued, so at
the end of the stream (without ``--loop``) the server stays up until every client has unsubscribed or
disconnected, or ``linger`` seconds have passed: a client that keeps up gets the stream's tail.
"""
from __future__ import annotations

import argparse
import threading
import time

from .errors import CliError

__all__ = ["add_command", "serve"]

DEFAULT_PORT = 8765
DEFAULT_BACKLOG = 1024  # messages queued per client (the SDK's default)
DEFAULT_LINGER_S = 5.0


class _Channels:
    """One Foxglove channel per ROS topic; latched topics keep their last message and send it again to
    every client that subscribes (the server listener's callback)."""

    def __init__(self):
        self._by_topic: dict = {}
        self._latched: dict[int, tuple] = {}  # channel id -> (channel, payload, log time)
        self._subscriptions = 0  # (client, channel) subscriptions open now
        self._lock = threading.Lock()

    def channel(self, topic):
        import foxglove

        from .recording.msgdefs import full_text

        channel = self._by_topic.get(topic.name)
        if channel is None:
            schema = foxglove.Schema(name=topic.type_name, encoding="ros2msg", data=full_text(topic.type_name).encode())
            channel = self._by_topic[topic.name] = foxglove.Channel(topic.name, schema=schema, message_encoding="cdr")
        return channel

    def log(self, topic, payload: bytes, log_time: int) -> None:
        from rclpy.qos import DurabilityPolicy  # here, not at import: the CLI's parser imports this module

        channel = self.channel(topic)
        if topic.qos.durability == DurabilityPolicy.TRANSIENT_LOCAL:
            with self._lock:
                self._latched[channel.id()] = (channel, payload, log_time)
        channel.log(payload, log_time=log_time)

    def on_subscribe(self, client, channel_view) -> None:
        with self._lock:
            latched = self._latched.get(channel_view.id)
            self._subscriptions += 1
        if latched is not None:
            channel, payload, log_time = latched
            channel.log(payload, log_time=log_time)

    def on_unsubscribe(self, client, channel_view) -> None:  # also called for a client that disconnects
        with self._lock:
            self._subscriptions -= 1

    @property
    def subscribed(self) -> bool:
        with self._lock:
            return self._subscriptions > 0


def _listener(channels: _Channels):
    from foxglove.websocket import ServerListener

    class Listener(ServerListener):
        def on_subscribe(self, client, channel) -> None:
            channels.on_subscribe(client, channel)

        def on_unsubscribe(self, client, channel) -> None:
            channels.on_unsubscribe(client, channel)

    return Listener()


def _stream_topics(stream) -> list:
    """The topics a stream publishes (the node's, less its status)."""
    from .ros import topics

    c = stream.config
    return [topics.SCENE, *topics.data_topics(stream.thermal is not None, c.publish_clock, c.events)]


def serve(config, host: str = "127.0.0.1", port: int = DEFAULT_PORT, rate: float = 1.0, loop: bool = False,
          ready=None, log=print, stop=None, backlog: int = DEFAULT_BACKLOG, linger: float = DEFAULT_LINGER_S) -> dict:
    """Stream eruptions of ``config`` (a ``StreamConfig``) until the end (or a stop signal with ``loop``).

    ``ready(port)`` is called once the server listens with every channel advertised, before the first
    message. ``stop``: the caller's StopRequest (else one of its own). ``backlog``: messages queued per
    client; ``linger``: seconds the server waits at the end for its clients to read the tail (see the
    module doc). Returns counts of what was sent."""
    import contextlib
    import dataclasses

    import foxglove

    from .ros import markers, topics, wire
    from .ros.conversions import to_ns
    from .ros.lifecycle import StopRequest, sleep_unless
    from .ros.stream import EruptionStream

    channels = _Channels()
    try:
        server = foxglove.start_server(name="ballistic_sim", host=host, port=port,
                                       server_listener=_listener(channels), message_backlog_size=backlog)
    except RuntimeError as e:
        raise CliError(f"cannot serve on {host}:{port}: {str(e).removeprefix('FoxgloveError: ')}") from None
    sent = {"messages": 0, "eruptions": 0}
    try:
        with StopRequest() if stop is None else contextlib.nullcontext(stop) as stop:
            log(f"serving on ws://{host}:{server.port} (open it in Foxglove: Open connection, Foxglove WebSocket)")
            seed = config.seed
            stream = EruptionStream(config)
            for topic in _stream_topics(stream):  # advertised before the first message
                channels.channel(topic)
            if ready is not None:
                ready(server.port)
            while not stop:
                wall0, sim0 = time.monotonic(), stream.engine.origin
                for t, topic, data in stream.messages():  # the CDR bytes the node publishes
                    if rate > 0.0:
                        sleep_unless(stop, (t - sim0) / rate - (time.monotonic() - wall0))
                    if stop:
                        break
                    channels.log(topic, data, to_ns(t))
                    sent["messages"] += 1
                else:
                    sent["eruptions"] += 1
                    log(f"eruption done (seed {seed}): {stream.counts['bursts']} bursts, "
                        f"{stream.counts['collisions']} collisions, {stream.counts['deposits']} deposits")
                    if not loop:
                        _linger(channels, stop, linger)
                        break
                    clear = wire.marker_array(stream.timeline.last_time, config.frame_id, markers.delete_all())
                    channels.log(topics.MARKERS, clear, to_ns(stream.timeline.last_time))
                    seed += 1
                    stream = EruptionStream(dataclasses.replace(config, seed=seed))
    except KeyboardInterrupt:  # a second signal while stopping
        pass
    finally:
        server.stop()
    return sent


def _linger(channels: _Channels, stop, seconds: float) -> None:
    """Keep the server up until no client is subscribed, ``seconds`` pass or a stop is requested."""
    end = time.monotonic() + seconds
    while channels.subscribed and not stop and time.monotonic() < end:
        time.sleep(0.05)


def _run(args: argparse.Namespace) -> None:
    from .ros.lifecycle import StopRequest

    with StopRequest() as stop:  # before the heavy imports: a signal while they load is a stop as well
        from .config_files import resolve_scene_path
        from .physics.scene import load_scene
        from .ros.stream import StreamConfig

        scene = load_scene(resolve_scene_path(args.scene), args.set or ())
        seed = scene.seed if args.seed is None else args.seed
        config = StreamConfig(scene=scene, seed=seed, collisions=not args.no_collisions and scene.collisions.enabled,
                              state_rate=args.state_rate, marker_rate=min(args.marker_rate, args.state_rate),
                              events=args.events)
        sent = serve(config, args.host, args.port, args.rate, args.loop, stop=stop, backlog=args.backlog,
                     linger=args.linger)
    print(f"stopped: {sent['messages']} messages, {sent['eruptions']} eruptions served")


def add_command(sub) -> None:
    from .argtypes import non_negative_float, non_negative_int, port_number, positive_int, rate_hz
    from .config_files import DEFAULT_SCENE
    from .recording import EVENTS

    p = sub.add_parser(
        "serve", help="stream an eruption live to Foxglove (WebSocket, ws://localhost:8765) without ROS",
        description="Runs the eruption node's message stream (same CDR bytes, ros2msg schemas) through a "
                    "Foxglove WebSocket server, paced by sim time. In Foxglove: Open connection -> Foxglove "
                    "WebSocket -> ws://localhost:8765. Ctrl-C stops it.")
    p.add_argument("scene", nargs="?", default=str(DEFAULT_SCENE),
                   help="scene YAML (a path, or a name in config/ such as stromboli_thermal); default Table 2")
    p.add_argument("--seed", type=non_negative_int, help="random seed (default: the scene's)")
    p.add_argument("--set", action="append", metavar="KEY.PATH=VALUE", help="override one scene value (repeatable)")
    p.add_argument("--no-collisions", action="store_true", help="particles pass through each other")
    p.add_argument("--rate", type=non_negative_float, default=1.0, metavar="R",
                   help="sim seconds per wall second (default 1: real time; 0: as fast as possible)")
    p.add_argument("--loop", action="store_true", help="restart with the next seed at the end, until stopped")
    p.add_argument("--backlog", type=positive_int, default=DEFAULT_BACKLOG, metavar="N",
                   help=f"messages queued per client; a slower client loses the oldest (default {DEFAULT_BACKLOG})")
    p.add_argument("--linger", type=non_negative_float, default=DEFAULT_LINGER_S, metavar="S",
                   help="at the end of the stream, seconds to wait for clients to read what is queued before "
                        f"closing (ends early once none is subscribed; default {DEFAULT_LINGER_S:g})")
    p.add_argument("--host", default="127.0.0.1",
                   help="address to listen on (default 127.0.0.1: this machine only; 0.0.0.0 serves the "
                        "network, without authentication)")
    p.add_argument("--port", type=port_number, default=DEFAULT_PORT, help=f"TCP port (default {DEFAULT_PORT}; 0: any free one)")
    p.add_argument("--state-rate", type=rate_hz, default=50.0, metavar="HZ", help="sim-time rate of particle states")
    p.add_argument("--marker-rate", type=rate_hz, default=10.0, metavar="HZ", help="sim-time rate of markers")
    p.add_argument("--events", choices=EVENTS, default="each",
                   help="collisions and deposits one message each, or batched: one message per state tick")
    p.set_defaults(run=_run, stops_cleanly=True)
