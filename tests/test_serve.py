"""`ballistic-sim serve`: the eruption stream over the Foxglove WebSocket protocol, checked with a
client written from the protocol spec (the `websockets` package) that subscribes to every channel and
decodes what it receives with the advertised ros2msg schemas (mcap_ros2, independent of rclpy) and with
rclpy, against the messages of an independent EruptionStream."""
from __future__ import annotations

import dataclasses

import json
import signal
import socket
import struct
import subprocess
import sys
import threading
import time
from collections import defaultdict
from pathlib import Path

import pytest
from websockets.exceptions import ConnectionClosed
from websockets.sync.client import connect

from ballistic_sim.physics.scene import apply_overrides, load_scene
from ballistic_sim.ros import topics
from ballistic_sim.ros.conversions import to_ns
from ballistic_sim.ros.stream import EruptionStream, StreamConfig
from ballistic_sim.serve import serve

CONFIG = Path(__file__).resolve().parents[1] / "config"
SUBPROTOCOLS = ["foxglove.sdk.v1", "foxglove.websocket.v1"]
MESSAGE_DATA = 0x01  # binary opcode: uint32 subscription id, uint64 timestamp (ns), payload


def small_config(scene="stromboli_thermal.yaml", **kwargs) -> StreamConfig:
    scene = apply_overrides(load_scene(CONFIG / scene), ["bursts.last_burst_time=0.3",
                                                         "bursts.particles_per_burst.mean=4"])
    return StreamConfig(scene=scene, seed=3, state_rate=10.0, marker_rate=5.0, **kwargs)


class Client:
    """Connects, reads serverInfo and the advertised channels, subscribes to all of them."""

    def __init__(self, port: int):
        self.ws = connect(f"ws://127.0.0.1:{port}", subprotocols=SUBPROTOCOLS, open_timeout=20).__enter__()
        self.server_info = None
        self.channels = {}
        self.early = []  # binary messages read before subscribing (none expected)
        deadline = time.monotonic() + 20
        while (self.server_info is None or not self.channels) and time.monotonic() < deadline:
            self._handle(self.ws.recv(timeout=20))

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.ws.close()

    def _handle(self, frame):
        if isinstance(frame, bytes):
            self.early.append(frame)
            return
        msg = json.loads(frame)
        if msg["op"] == "serverInfo":
            self.server_info = msg
        elif msg["op"] == "advertise":
            self.channels.update({c["id"]: c for c in msg["channels"]})

    def subscribe_all(self) -> dict:
        by_sub = {k: c for k, c in enumerate(self.channels.values())}
        self.ws.send(json.dumps({"op": "subscribe", "subscriptions": [{"id": k, "channelId": c["id"]}
                                                                       for k, c in by_sub.items()]}))
        return by_sub

    def receive(self, by_sub: dict, until, timeout_s: float = 120) -> dict:
        """topic -> [(timestamp ns, payload)] until ``until(received)`` holds."""
        got = defaultdict(list)
        deadline = time.monotonic() + timeout_s
        while not until(got) and time.monotonic() < deadline:
            try:
                frame = self.ws.recv(timeout=timeout_s)
            except ConnectionClosed:  # the server stopped at the end of the stream: all it sent is here
                break
            if isinstance(frame, bytes) and frame[0] == MESSAGE_DATA:
                sub, stamp = struct.unpack_from("<IQ", frame, 1)
                got[by_sub[sub]["topic"]].append((stamp, frame[13:]))
        return got


def run_server(config, **kwargs):
    """serve() in a thread; returns (port, the thread, an event the test sets to start the stream)."""
    go, port = threading.Event(), []

    def ready(p):
        port.append(p)
        assert go.wait(60)

    thread = threading.Thread(target=serve, args=(config,), kwargs=dict(port=0, ready=ready, log=lambda _: None,
                                                                          **kwargs), daemon=True)
    thread.start()
    deadline = time.monotonic() + 120  # the first stream may compile the engine
    while not port and time.monotonic() < deadline:
        time.sleep(0.05)
    assert port, "server did not start"
    return port[0], thread, go


def expected(config) -> dict:
    """topic -> [(stamp ns, message)], decoded from the stream's CDR bytes."""
    from rclpy.serialization import deserialize_message

    out = defaultdict(list)
    for t, topic, data in EruptionStream(config).messages():
        out[topic.name].append((to_ns(t), deserialize_message(data, topic.type)))
    return out


def receive_everything(client, want, thread, go):
    from ballistic_sim.recording.msgdefs import full_text

    assert client.server_info["name"] == "ballistic_sim"
    advertised = {c["topic"]: c for c in client.channels.values()}
    # every topic before the first message (also collisions, which this small eruption has none of); no status
    assert set(want) <= set(advertised) and topics.STATUS.name not in advertised
    assert topics.THERMAL_IMAGE.name in advertised
    for name, c in advertised.items():
        type_name = topics.BY_NAME[name].type_name
        assert (c["encoding"], c["schemaName"], c["schemaEncoding"]) == ("cdr", type_name, "ros2msg")
        assert c["schema"] == full_text(type_name)  # the definition text the MCAP files carry
    by_sub = client.subscribe_all()
    time.sleep(1.0)  # the subscription reaches the server before the stream starts
    go.set()
    time.sleep(2.0)  # a slow client: the stream (as fast as possible) ends before it reads, and lingers
    n_want = sum(len(v) for v in want.values())
    got = client.receive(by_sub, lambda g: sum(len(v) for v in g.values()) >= n_want)
    assert not client.early
    return got, advertised


@pytest.mark.parametrize("events", ["each", "batched"])
def test_a_client_receives_every_message_of_the_stream_decodable_from_the_schemas(events):
    from mcap.records import Schema
    from mcap_ros2.decoder import DecoderFactory
    from rclpy.serialization import deserialize_message

    config = dataclasses.replace(small_config(), events=events)
    want = expected(config)
    sent = defaultdict(list)  # the bytes the node would publish
    for _, topic, data in EruptionStream(config).messages():
        sent[topic.name].append(bytes(data))
    # as fast as possible, to a client that reads late: with a backlog above the stream's length nothing
    # is dropped, and the server lingers at the end until the client has read the tail and left
    port, thread, go = run_server(config, rate=0.0, backlog=4096, linger=120.0)
    with Client(port) as client:
        got, advertised = receive_everything(client, want, thread, go)
    thread.join(30)  # the client's disconnection ends the linger
    assert not thread.is_alive()
    decoders = {}
    for name in want:
        assert len(got[name]) == len(want[name]), name
        assert [s for s, _ in got[name]] == [s for s, _ in want[name]], f"{name}: timestamps are the sim-time stamps"
        topic = topics.BY_NAME[name]
        assert [deserialize_message(p, topic.type) for _, p in got[name]] == [m for _, m in want[name]], name
        assert [p for _, p in got[name]] == sent[name], f"{name}: the stream's own CDR bytes"
        c = advertised[name]
        schema = Schema(id=1, name=c["schemaName"], encoding=c["schemaEncoding"], data=c["schema"].encode())
        decoders[name] = DecoderFactory().decoder_for("cdr", schema)
    image = decoders[topics.THERMAL_IMAGE.name](got[topics.THERMAL_IMAGE.name][3][1])
    assert (image.encoding, image.width, image.height) == ("16UC1", 640, 480) and len(image.data) == 640 * 480 * 2
    cloud = decoders[topics.PARTICLES.name](got[topics.PARTICLES.name][2][1])
    assert [f.name for f in cloud.fields][:3] == ["x", "y", "z"]
    name, other = topics.DEPOSITS.name, topics.DEPOSIT_BATCHES.name
    if events == "batched":
        name, other = other, name
    assert not got.get(other)  # (its channel may be left advertised by an earlier server in this process)
    stamp, payload = got[name][0]
    deposit = decoders[name](payload)
    if events == "batched":  # the batch carries its tick's stamp; its landings are at or before it
        assert deposit.deposits and all(d.header.stamp.sec * 10**9 + d.header.stamp.nanosec <= stamp
                                        for d in deposit.deposits)
    assert deposit.header.stamp.sec * 10**9 + deposit.header.stamp.nanosec == stamp


def test_pacing_by_sim_time_and_the_latched_scene_for_a_late_client():
    config = small_config("stromboli_table2.yaml")
    span = max(t for t, _ in expected(config)[topics.CLOCK.name]) / 1e9
    port, thread, go = run_server(config, rate=2.0, linger=0.0)
    start = time.monotonic()
    go.set()
    time.sleep(0.3)
    with Client(port) as client:  # joins after the scene went out
        got = client.receive(client.subscribe_all(), lambda g: not thread.is_alive(), timeout_s=span + 60)
    wall = time.monotonic() - start
    assert wall >= 0.9 * span / 2.0, (wall, span)  # sim time at 2x real time
    assert len(got[topics.SCENE.name]) == 1 and b"stromboli" in got[topics.SCENE.name][0][1]
    assert len(got[topics.DEPOSITS.name]) > 0


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def test_cli_port_in_use_is_one_line_and_ctrl_c_stops_cleanly(capsys):
    from cli_run import assert_one_line_error, run_main

    with socket.socket() as busy:
        busy.bind(("127.0.0.1", 0))
        busy.listen()
        port = busy.getsockname()[1]
        rc, _, err = run_main(["serve", "--port", str(port)], capsys)
        assert_one_line_error(rc, err, f"127.0.0.1:{port}", "in use")
    rc, _, err = run_main(["serve", "--rate", "-1"], capsys)
    assert_one_line_error(rc, err, "--rate")
    port = free_port()
    proc = subprocess.Popen([sys.executable, "-m", "ballistic_sim.cli", "serve", "--loop", "--port", str(port),
                             "--set", "bursts.last_burst_time=0.3"], stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            text=True)
    try:
        deadline = time.monotonic() + 120
        while time.monotonic() < deadline:
            try:
                with Client(port):
                    break
            except OSError:
                time.sleep(0.2)
        proc.send_signal(signal.SIGINT)
        out, err = proc.communicate(timeout=30)
    finally:
        proc.kill()
    assert proc.returncode == 0, err
    assert f"serving on ws://127.0.0.1:{port}" in out and "stopped:" in out and "Traceback" not in err
