"""events=batched: the collisions and deposits of a stream in one message per state tick
(ballistic_sim_msgs/Collisions and Deposits on /eruption/collision_batches and /eruption/deposit_batches).
Against the per-event stream of the same eruption: the same events, field for field and in order, each
batch published at the first tick at or after its events; everything else byte for byte the same; and
the readers of recordings (Rerun export, deposit distances, ``info``'s counts) read both alike."""
from __future__ import annotations

import dataclasses

import pytest

pytest.importorskip("rclpy")
pytest.importorskip("ballistic_sim_msgs.msg")

from rclpy.serialization import deserialize_message  # noqa: E402

from ballistic_sim_msgs.msg import Collision, Collisions, Deposit, Deposits  # noqa: E402
from ballistic_sim.config_files import resolve_scene_path  # noqa: E402
from ballistic_sim.physics.scene import load_scene  # noqa: E402
from ballistic_sim.recording import events as recorded_events  # noqa: E402
from ballistic_sim.recording.offline import record_offline  # noqa: E402
from ballistic_sim.recording.reader import open_recording  # noqa: E402
from ballistic_sim.ros import topics, wire  # noqa: E402
from ballistic_sim.ros.stream import EruptionStream, StreamConfig  # noqa: E402

SINGLE = {topics.COLLISIONS.name: Collision, topics.DEPOSITS.name: Deposit}
BATCH = {topics.COLLISION_BATCHES.name: (Collisions, "collisions", topics.COLLISIONS.name),
         topics.DEPOSIT_BATCHES.name: (Deposits, "deposits", topics.DEPOSITS.name)}


@pytest.fixture(scope="module")
def config():
    scene = load_scene(resolve_scene_path("stromboli_table2"), ["bursts.last_burst_time=3.0"])
    return StreamConfig(scene=scene, seed=scene.seed, state_rate=20.0, marker_rate=5.0)


def stream_of(config, **changes):
    stream = EruptionStream(dataclasses.replace(config, **changes))
    return stream, [(t, topic.name, data) for t, topic, data in stream.messages()]


@pytest.mark.parametrize("engine", ["compiled", "python"])
def test_batches_hold_the_per_event_messages(config, engine):
    each_stream, each = stream_of(config, engine=engine)
    batched_stream, batched = stream_of(config, engine=engine, events="batched")
    singles = {name: [deserialize_message(d, cls) for _, n, d in each if n == name] for name, cls in SINGLE.items()}
    assert all(singles.values()), "the scene has collisions and deposits"
    got = {name: [] for name in SINGLE}
    last_tick, ticks = 0.0, set()
    for t, name, data in batched:
        assert name not in SINGLE, "per-event topics are not published when batched"
        if name == topics.CLOCK.name:
            last_tick = t
            ticks.add(t)
        if name in BATCH:
            cls, field, single = BATCH[name]
            batch = deserialize_message(data, cls)
            assert batch.header.stamp == wire_time(t) and batch.header.frame_id == config.frame_id
            events = getattr(batch, field)
            assert events and wire.batch_length(data) == len(events)
            assert t in ticks and t == last_tick, "published with its tick's /clock"
            for e in events:  # each event after the tick before and at or before its own tick
                assert previous_tick(ticks, t) < seconds(e.header.stamp) <= t + 1e-9
            got[single] += events
    assert got == singles  # the same events, field for field, in the same order
    others = [m for m in each if m[1] not in SINGLE]
    assert [m for m in batched if m[1] not in BATCH] == others
    assert batched_stream.counts == each_stream.counts


def wire_time(t):
    from builtin_interfaces.msg import Time

    sec, nanosec = wire.stamp(t)
    return Time(sec=sec, nanosec=nanosec)


def seconds(stamp) -> float:
    return stamp.sec + stamp.nanosec * 1e-9


def previous_tick(ticks, t) -> float:
    return max((x for x in ticks if x < t), default=-1.0)


def test_fewer_messages_when_batched(config):
    _, each = stream_of(config)
    _, batched = stream_of(config, events="batched")
    events = sum(n in SINGLE for _, n, _ in each)
    batches = sum(n in BATCH for _, n, _ in batched)
    assert batches <= 2 * len({t for t, n, _ in batched if n == topics.CLOCK.name}) < events
    assert len(batched) == len(each) - events + batches


def test_recordings_read_the_same_either_way(config, tmp_path):
    """The Rerun export's events and the deposit distances (``compare``) are the same from both files."""
    from ballistic_sim.observation.bag_io import read_contents, read_deposit_distances
    from ballistic_sim.recording.rerun_export import _collect

    read = {}
    for events in ("each", "batched"):
        path = tmp_path / f"{events}.mcap"
        record_offline(dataclasses.replace(config, events=events), path)
        with open_recording(path) as rec:
            c = _collect(rec)
            topics_read = {name for name, _ in recorded_events.read_events(rec, recorded_events.DEPOSIT)}
            read[events] = (c.collisions, c.deposits, read_deposit_distances(rec).tolist(),
                            read_contents(rec).has_deposits, len(c.tick_t))
        assert topics_read == {topics.DEPOSITS.name if events == "each" else topics.DEPOSIT_BATCHES.name}
    assert read["each"] == read["batched"]
    assert read["each"][0] and read["each"][1] and read["each"][3]


def test_an_unknown_setting_is_refused(config):
    with pytest.raises(ValueError, match="events must be one of"):
        dataclasses.replace(config, events="grouped")


@pytest.mark.parametrize("array_replay", [True, False], ids=["array replay", "event by event"])
def test_thermal_frames_are_the_same_when_events_wait_for_their_tick(array_replay):
    """A frame between two ticks shows the state after the events before it, although their messages
    come later, with the tick: the same frames as without batching."""
    scene = load_scene(resolve_scene_path("stromboli_thermal"), ["bursts.last_burst_time=0.5"])
    config = StreamConfig(scene=scene, seed=3, state_rate=10.0, marker_rate=5.0, batched=array_replay)
    _, each = stream_of(config)
    _, batched = stream_of(config, events="batched")
    frames = [m for m in each if m[1] == topics.THERMAL_IMAGE.name]
    assert len(frames) > 10 and frames == [m for m in batched if m[1] == topics.THERMAL_IMAGE.name]
    assert [m for m in each if m[1] not in SINGLE] == [m for m in batched if m[1] not in BATCH]


def test_simulate_writes_batches_on_request_and_refuses_an_unknown_setting(tmp_path, capsys):
    from cli_run import assert_one_line_error, run_main

    path = tmp_path / "b.mcap"
    rc, _, err = run_main(["simulate", "stromboli_table2", "--set", "bursts.last_burst_time=1.0", "--mcap", path,
                           "--events", "batched"], capsys)
    assert rc == 0, err
    with open_recording(path) as rec:
        assert {topics.COLLISION_BATCHES.name, topics.DEPOSIT_BATCHES.name} <= set(rec.topics)
        assert not {topics.COLLISIONS.name, topics.DEPOSITS.name} & set(rec.topics)
    rc, _, err = run_main(["simulate", "--mcap", tmp_path / "c.mcap", "--events", "grouped"], capsys)
    assert_one_line_error(rc, err, "--events")
