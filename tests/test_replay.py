"""The array replay of a compiled run (physics/replay.py, ros/batched.py) against the per-event path
(Timeline over SteppedRun, item by item): the same ticks bit for bit, and the same messages byte for
byte, on vacuum, DEM and air scenes; chunk boundaries anywhere; the progress the node reports."""
from __future__ import annotations

import dataclasses
import struct

import numpy as np
import pytest

from ballistic_sim.config_files import resolve_scene_path
from ballistic_sim.physics.compiled import SteppedRun
from ballistic_sim.physics.compiled.engine import CompiledEngine
from ballistic_sim.physics.engine import EngineConfig
from ballistic_sim.physics.replay import SEGMENT_EVENTS, ArrayReplay
from ballistic_sim.physics.sampling import sample
from ballistic_sim.physics.scene import load_scene
from ballistic_sim.physics.timeline import StateTick, Timeline
from ballistic_sim.ros import wire
from ballistic_sim.ros.stream import EruptionStream, StreamConfig

SCENES = {  # (scene file, overrides)
    "vacuum": ("stromboli_table2", ["bursts.last_burst_time=4.0"]),
    "dem": ("stromboli_dem", ["bursts.last_burst_time=4.0"]),
    "air": ("stromboli_table2", ["bursts.last_burst_time=1.5", "air={}", "air.wind.speed=8"]),
    "one bomb": ("stromboli_table2", ["bursts.last_burst_time=0.0", "bursts.particles_per_burst.mean=1"]),
}


def scene_of(name):
    path, extra = SCENES[name]
    return load_scene(resolve_scene_path(path), extra)


def per_event_ticks(scene, rate):
    """Every tick of the Timeline over SteppedRun, with the events before it and the collision counts."""
    initial = sample(scene, scene.seed)
    run = SteppedRun(initial, EngineConfig.from_scene(scene))
    timeline, events, ticks = Timeline(run, rate), 0, []
    while (item := timeline.next()) is not None:
        if isinstance(item, StateTick):
            ticks.append((item.index, item.t, events, item.final, item.ids, item.position, item.velocity,
                          run.n_collisions[item.ids].copy()))
        else:
            events += 1
    return initial, ticks


def array_ticks(scene, initial, rate, max_rows, segment_events=SEGMENT_EVENTS):
    config = EngineConfig.from_scene(scene)
    engine = CompiledEngine(initial, config, "auto")
    replay = ArrayReplay(engine, config.flight_for(initial), rate, segment_events)
    out = []
    for chunk in replay.chunks(max_rows):
        assert len(chunk.tick) == 1 or chunk.offsets[-1] <= max_rows, "a chunk is O(max_rows)"
        for j, k in enumerate(chunk.tick.tolist()):
            a, b = chunk.offsets[j], chunk.offsets[j + 1]
            out.append((k, float(chunk.t[j]), int(chunk.events_before[j]), bool(chunk.final[j]), chunk.ids[a:b],
                        chunk.position[a:b], chunk.velocity[a:b], chunk.n_collisions[a:b]))
    return out


@pytest.mark.parametrize("name", list(SCENES))
def test_the_array_replay_gives_the_timelines_ticks_bit_for_bit(name):
    scene = scene_of(name)
    rate = 7.0  # off the burst grid: pieces open and close between ticks
    initial, ref = per_event_ticks(scene, rate)
    # a tick per chunk, some, all; the run computed a tick at a time, in segments of ~40 events, or at once
    for max_rows, segment_events in [(1, SEGMENT_EVENTS), (100, SEGMENT_EVENTS), (1 << 18, SEGMENT_EVENTS),
                                     (100, 1), (1 << 18, 1), (7, 40), (1 << 18, None)]:
        got = array_ticks(scene, initial, rate, max_rows, segment_events)
        assert len(got) == len(ref) > 2
        for r, g in zip(ref, got):
            assert r[:4] == g[:4]
            assert np.array_equal(r[4], g[4]) and np.array_equal(r[7], g[7])
            assert r[5].tobytes() == g[5].tobytes() and r[6].tobytes() == g[6].tobytes()
    assert ref[-1][3] and not any(r[3] for r in ref[:-1]) and len(ref[-1][4]) == 0


@pytest.mark.parametrize("events", ["each", "batched"])
@pytest.mark.parametrize("name", list(SCENES))
def test_the_batched_stream_gives_the_same_bytes_as_the_per_event_stream(name, events):
    """Every message, in order, at the same time, the same bytes; and after each item the progress the
    node reports (events processed, last time, airborne bombs) as the per-event engine has it. (With
    events=batched too: the collisions and deposits in one message per tick, from both paths.)"""
    scene = scene_of(name)
    config = StreamConfig(scene=scene, seed=scene.seed, state_rate=20.0, marker_rate=5.0, events=events)
    batched, per_event = EruptionStream(config), EruptionStream(dataclasses.replace(config, batched=False))
    assert batched.batched is not None and per_event.batched is None
    items = 0
    while True:
        assert batched.peek_time() == per_event.peek_time() and batched.done == per_event.done
        a, b = batched.next(), per_event.next()
        assert [(t, topic.name) for t, topic, _ in a] == [(t, topic.name) for t, topic, _ in b]
        assert all(x == y for (_, _, x), (_, _, y) in zip(a, b))
        if not a:
            break
        items += 1
        assert batched.engine.processed == per_event.engine.processed
        assert batched.timeline.last_time == per_event.timeline.last_time
        if items % 17 == 0:
            t = batched.timeline.last_time
            for x, y in zip(batched.engine.airborne_state(t), per_event.engine.airborne_state(t)):
                assert x.tobytes() == y.tobytes()
    assert batched.counts == per_event.counts and batched.counts["deposits"] == len(batched.initial) and items > 20


def test_a_small_chunk_gives_the_same_bytes():
    scene = scene_of("vacuum")
    config = StreamConfig(scene=scene, seed=scene.seed)
    small = EruptionStream(config)
    small.batched.max_rows = 50
    assert list(small.messages()) == list(EruptionStream(config).messages())


@pytest.mark.parametrize("events", ["each", "batched"])
def test_the_run_in_small_segments_gives_the_same_bytes_in_a_bounded_window(events):
    """Computed ~30 events at a time as it streams, the eruption's messages are the same bytes as from
    one whole run, and the replay never holds more than a window of them."""
    scene = scene_of("vacuum")
    config = StreamConfig(scene=scene, seed=scene.seed, events=events, segment_events=0)
    whole = list(EruptionStream(config).messages())
    stream = EruptionStream(dataclasses.replace(config, segment_events=30))
    assert stream.batched.replay.segment_events == 30
    replay, got, window = stream.batched.replay, [], 0
    while out := stream.next():
        got += out
        window = max(window, replay.n_events - replay.w0)
    assert got == whole[1:]
    assert replay.n_events > 500 and window < replay.n_events / 4, (window, replay.n_events)


def test_batched_stamps_and_records_are_the_scalar_ones():
    t = np.array([0.0, 1.5, 2.9999999996, 2.9999999995, 1e6 + 0.1234567895, 31.332489558, 7.0000000005])
    sec, nanosec = wire.stamps(t)
    assert list(zip(sec.tolist(), nanosec.tolist())) == [wire.stamp(float(x)) for x in t]
    assert wire.clocks(t) == [wire.clock(float(x)) for x in t]
    layout = struct.Struct("<4s1i3x1I5s2x1?0x2d")
    values = [(b"abcd", -3, 7, b"vent\x00", True, 0.5, -1e300), (b"wxyz", 4, 2**32 - 1, b"a\x00b\x00c", False, 0.0, 3.25)]
    got = wire.pack_many(layout, 2, [v[0] for v in values], [v[1] for v in values], [v[2] for v in values],
                         [v[3] for v in values], [v[4] for v in values], np.array([v[5:] for v in values]))
    assert got == [layout.pack(*v) for v in values]
    with pytest.raises(ValueError, match="finite"):
        wire.stamps(np.array([1.0, -1.0]))


@pytest.mark.parametrize("extra, events, segment_events", [
    ([], "each", SEGMENT_EVENTS), (["air={}", "air.wind.speed=8"], "each", SEGMENT_EVENTS), ([], "batched", SEGMENT_EVENTS),
    ([], "each", 1), ([], "batched", 1)], ids=["vacuum", "air", "batched events", "tiny segments", "batched, tiny"])
def test_thermal_frames_from_the_array_replay_are_the_per_event_ones(extra, events, segment_events):
    """A camera takes each frame's state from the replay after the events handed out so far, as from
    the stepped engine: the same frames, interleaved at the same places (also with the run computed a
    tick at a time: frames between ticks drawn from the window)."""
    scene = load_scene(resolve_scene_path("stromboli_thermal"), ["bursts.last_burst_time=0.5", *extra])
    config = StreamConfig(scene=scene, seed=3, state_rate=10.0, marker_rate=5.0, events=events,
                          segment_events=segment_events)
    batched, per_event = EruptionStream(config), EruptionStream(dataclasses.replace(config, batched=False))
    assert batched.batched is not None
    a, b = list(batched.messages()), list(per_event.messages())
    assert [(t, topic.name) for t, topic, _ in a] == [(t, topic.name) for t, topic, _ in b]
    assert all(x == y for (_, _, x), (_, _, y) in zip(a, b))
    assert sum(topic.name == "/thermal/image_raw" for _, topic, _ in a) > 10


@pytest.mark.parametrize("options", [dict(publish_clock=False, frame_id="a_frame"), dict(collisions=False),
                                     dict(state_rate=3.0, marker_rate=50.0), dict(state_rate=200.0),
                                     dict(events="batched", state_rate=3.0, frame_id="odd")],
                         ids=["no clock, frame id", "no collisions", "slow ticks", "fast ticks", "batched events"])
def test_the_batched_stream_follows_every_stream_option(options):
    scene = scene_of("vacuum")
    config = StreamConfig(scene=scene, seed=scene.seed, **options)
    batched, per_event = EruptionStream(config), EruptionStream(dataclasses.replace(config, batched=False))
    assert batched.batched is not None
    assert list(batched.messages()) == list(per_event.messages())
    assert batched.counts == per_event.counts
