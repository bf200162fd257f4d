"""The CDR bytes of ``ros.wire`` against the rclpy message objects of ``ros.conversions`` (the reference):
for every message type the stream publishes, byte for byte equal to an independent encoder driven by
the .msg definitions (mcap-ros2-support's, which zero-fills padding as ours does), and decoded by
rclpy, rosbags and mcap-ros2-support to exactly the reference, field for field. Inputs from hypothesis
(frame ids of every length mod 8, odd image widths, empty sequences), plus empty, one-bomb and 2e5-bomb
clouds and the markers of a real eruption."""
from __future__ import annotations

import array
import functools

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

pytest.importorskip("rclpy")
pytest.importorskip("ballistic_sim_msgs.msg")

from rclpy.serialization import deserialize_message, serialize_message  # noqa: E402

from ballistic_sim.observation.camera_info import CameraInfo as Calibration  # noqa: E402
from ballistic_sim.physics.engine import BurstEvent, CollisionEvent, DepositEvent  # noqa: E402
from ballistic_sim.physics.sampling import InitialState  # noqa: E402
from ballistic_sim.physics.scene import apply_overrides, default_scene  # noqa: E402
from ballistic_sim.physics.timeline import StateTick  # noqa: E402
from ballistic_sim.recording.msgdefs import full_text  # noqa: E402
from ballistic_sim.ros import conversions as conv  # noqa: E402
from ballistic_sim.ros import markers, wire  # noqa: E402

TEXT = st.characters(codec="utf-8", exclude_categories=("Cs",), exclude_characters="\x00")  # strings end at a NUL
HYPOTHESIS = settings(max_examples=60, deadline=None, derandomize=True, database=None)
frame_ids = st.text(TEXT, max_size=9)
times = st.floats(0.0, 1e6, allow_nan=False, allow_infinity=False)
floats = st.floats(allow_nan=False, allow_infinity=False, width=64)


def plain(msg):
    """An rclpy message as nested dicts and lists (what mcap-ros2-support's encoder takes)."""
    if hasattr(msg, "get_fields_and_field_types"):
        return {f: plain(getattr(msg, f)) for f in msg.get_fields_and_field_types()}
    if isinstance(msg, (list, tuple)):
        return [plain(m) for m in msg]
    if isinstance(msg, (array.array, np.ndarray)):
        return msg.tolist()
    return msg


@functools.cache
def _mcap_codec(type_name: str):
    from mcap_ros2._dynamic import generate_dynamic, serialize_dynamic

    text = full_text(type_name)
    return serialize_dynamic(type_name, text)[type_name], generate_dynamic(type_name, text)[type_name]


@functools.cache
def _typestore():
    from rosbags.typesys import Stores, get_types_from_msg, get_typestore

    store = get_typestore(Stores.ROS2_JAZZY)
    for name in ("Burst", "Collision", "Deposit", "Collisions", "Deposits"):
        type_name = f"ballistic_sim_msgs/msg/{name}"
        store.register(get_types_from_msg(full_text(type_name).split("\n" + "=" * 80)[0], type_name))
    return store


def same(ours, theirs) -> bool:
    """Field by field (by the rclpy message's field names), whatever class the other reader decodes to."""
    if hasattr(ours, "get_fields_and_field_types"):
        return all(same(getattr(ours, f), getattr(theirs, f)) for f in ours.get_fields_and_field_types())
    if isinstance(ours, (list, tuple, array.array, np.ndarray)):
        theirs = list(theirs)
        return len(ours) == len(theirs) and all(same(a, b) for a, b in zip(ours, theirs))
    return ours == theirs


def check(data: bytes, reference) -> None:
    """``data`` is exactly ``reference`` on the wire, for every encoder and decoder at hand."""
    kind = type(reference)
    type_name = f"{kind.__module__.split('.')[0]}/msg/{kind.__name__}"
    encode, decode = _mcap_codec(type_name)
    theirs = encode(plain(reference))
    theirs += bytes(-len(theirs) % 4)  # what a DDS reader receives: the payload padded to 4 bytes
    assert data == theirs, "bytes differ from the .msg-driven encoder (padding zero)"
    as_sent = deserialize_message(serialize_message(reference), kind)  # float32 fields rounded
    assert deserialize_message(data, kind) == as_sent
    assert same(as_sent, decode(data)), "mcap-ros2-support decodes something else"
    assert same(as_sent, _typestore().deserialize_cdr(data, type_name)), "rosbags decodes something else"


@HYPOTHESIS
@given(times)
def test_clock(t):
    check(wire.clock(t), conv.clock(t))


@HYPOTHESIS
@given(st.text(TEXT, max_size=40))
def test_string(text):
    from std_msgs.msg import String

    check(wire.string(text), String(data=text))


def bombs(n: int, seed: int = 0) -> InitialState:
    rng = np.random.default_rng(seed)
    return InitialState(burst_times=np.arange(3) * 0.1, burst=rng.integers(0, 3, n), position=rng.normal(0, 10, (n, 3)),
                        velocity=rng.normal(0, 40, (n, 3)), diameter=rng.uniform(0.05, 2.0, n),
                        density=rng.uniform(900, 2500, n))


@HYPOTHESIS
@given(times, st.integers(0, 30), frame_ids, st.integers(0, 2**32 - 1))
def test_burst(t, n, frame_id, burst):
    initial = bombs(40, seed=n)
    event = BurstEvent(t=t, burst=burst, ids=np.sort(np.random.default_rng(n).choice(40, n, replace=False)))
    check(wire.burst(event, wire.BombTable(initial), frame_id), conv.burst_msg(event, initial, frame_id))


vectors = st.lists(st.floats(-1e100, 1e100), min_size=3, max_size=3).map(np.array)  # |v| finite


@HYPOTHESIS
@given(times, st.integers(0, 2**32 - 1), st.integers(0, 2**32 - 1), frame_ids,
       st.lists(vectors, min_size=8, max_size=8), st.lists(floats, min_size=3, max_size=3), st.booleans())
def test_collision(t, i, j, frame_id, v, scalars, same_burst):
    event = CollisionEvent(t=t, i=i, j=j, point=v[0], normal=v[1], normal_speed=scalars[0], energy_lost=scalars[1],
                           restitution=scalars[2], same_burst=same_burst, position_i=v[2], position_j=v[3],
                           velocity_before_i=v[4], velocity_before_j=v[5], velocity_i=v[6], velocity_j=v[7])
    check(wire.collision(event, frame_id), conv.collision_msg(event, frame_id))


@HYPOTHESIS
@given(times, st.integers(0, 39), frame_ids, vectors, vectors, st.integers(0, 2**32 - 1))
def test_deposit(t, i, frame_id, position, velocity, n):
    initial = bombs(40)
    event = DepositEvent(t=t, id=i, position=position, velocity=velocity)
    check(wire.deposit(event, wire.BombTable(initial), n, frame_id), conv.deposit_msg(event, initial, n, frame_id))


collision_events = st.builds(
    lambda t, i, j, v, scalars, same_burst: CollisionEvent(
        t=t, i=i, j=j, point=v[0], normal=v[1], normal_speed=scalars[0], energy_lost=scalars[1], restitution=scalars[2],
        same_burst=same_burst, position_i=v[2], position_j=v[3], velocity_before_i=v[4], velocity_before_j=v[5],
        velocity_i=v[6], velocity_j=v[7]),
    times, st.integers(0, 2**32 - 1), st.integers(0, 2**32 - 1), st.lists(vectors, min_size=8, max_size=8),
    st.lists(floats, min_size=3, max_size=3), st.booleans())


@HYPOTHESIS
@given(times, st.lists(collision_events, max_size=5), frame_ids)
def test_collision_batch(t, events, frame_id):
    """Batches of every length (none, one: the first element aligned after the count, then the rest
    at their own phase), frame ids of every length mod 8."""
    data = wire.collision_batch(t, *wire.collision_rows(events), frame_id)
    check(data, conv.collisions_msg(t, events, frame_id))
    assert wire.batch_length(data) == len(events)


@HYPOTHESIS
@given(times, st.lists(st.tuples(times, st.integers(0, 39), vectors, vectors, st.integers(0, 2**32 - 1)), max_size=5),
       frame_ids)
def test_deposit_batch(t, landings, frame_id):
    initial = bombs(40)
    events = [(DepositEvent(t=te, id=i, position=p, velocity=v), n) for te, i, p, v, n in landings]
    ids = np.array([e.id for e, _ in events], dtype=np.int64)
    position, velocity = (np.array([getattr(e, f) for e, _ in events]).reshape(-1, 3) for f in ("position", "velocity"))
    data = wire.deposit_batch(t, np.array([e.t for e, _ in events]), ids, position, velocity, wire.BombTable(initial),
                              np.array([n for _, n in events], dtype=np.int64), frame_id)
    check(data, conv.deposits_msg(t, events, initial, frame_id))
    assert wire.batch_length(data) == len(events)


def tick_of(initial: InitialState, n: int, t: float = 1.5, seed: int = 1) -> StateTick:
    rng = np.random.default_rng(seed)
    ids = np.sort(rng.choice(len(initial), n, replace=False))
    return StateTick(t=t, index=3, ids=ids, position=rng.normal(0, 100, (n, 3)), velocity=rng.normal(0, 40, (n, 3)))


@HYPOTHESIS
@given(st.integers(0, 50), frame_ids, times)
def test_point_cloud(n, frame_id, t):
    initial = bombs(60, seed=n)
    tick = tick_of(initial, n, t)
    n_col = np.random.default_rng(n).integers(0, 9, 60)
    rows = wire.cloud_rows(tick, wire.BombTable(initial), n_col)
    check(wire.point_cloud(t, rows, frame_id), conv.point_cloud(tick, initial, n_col, frame_id))


@pytest.mark.parametrize("n", [0, 1, 200_000])
def test_point_cloud_empty_one_and_2e5_bombs(n):
    initial = bombs(max(n, 1))
    tick = tick_of(initial, n)
    n_col = np.zeros(len(initial), np.int64)
    data = wire.point_cloud(tick.t, wire.cloud_rows(tick, wire.BombTable(initial), n_col), "vent")
    reference = conv.point_cloud(tick, initial, n_col, "vent")
    got = deserialize_message(data, type(reference))
    assert got == reference and got.width == n and len(got.data) == n * wire.CLOUD_DTYPE.itemsize
    if n < 10:
        check(data, reference)
    rows = conv.cloud_to_array(got)
    assert np.array_equal(rows["id"], tick.ids) and np.array_equal(rows["x"], tick.position[:, 0].astype(np.float32))


@HYPOTHESIS
@given(st.sampled_from(sorted(wire.IMAGE_DTYPES)), st.integers(1, 7), st.integers(1, 7), frame_ids, times,
       st.integers(0, 2**31))
def test_image(encoding, h, w, frame_id, t, seed):
    dtype = wire.IMAGE_DTYPES[encoding]
    pixels = np.random.default_rng(seed).integers(0, 255, (h, w)).astype(dtype)
    check(wire.image(t, pixels, encoding, frame_id), conv.image_msg(t, pixels, encoding, frame_id))


@HYPOTHESIS
@given(st.sampled_from([("plumb_bob", 5), ("none", 0), ("equidistant", 4)]), frame_ids, times,
       st.lists(floats, min_size=33, max_size=33))
def test_camera_info(model, frame_id, t, values):
    info = Calibration(width=641, height=479, camera_name="c", K=tuple(values[:9]), distortion_model=model[0],
                       D=tuple(values[9:9 + model[1]]), R=tuple(values[14:23]), P=tuple(values[21:33]))
    check(wire.camera_info(t, info, frame_id), conv.camera_info_msg(t, info, frame_id))


specs = st.builds(
    markers.MarkerSpec, ns=st.text(max_size=5), id=st.integers(-2**31, 2**31 - 1), type=st.integers(0, 12),
    action=st.sampled_from([0, 2, 3]), scale=floats, position=st.tuples(floats, floats, floats),
    colour=st.tuples(*[st.floats(0, 1, width=32)] * 4),
    lifetime=st.tuples(st.integers(0, 9), st.integers(0, 999_999_999)),
    points=st.one_of(st.none(), st.integers(0, 5).map(lambda n: np.random.default_rng(n).normal(0, 50, (n, 3)))),
    colours=st.one_of(st.none(), st.integers(0, 5).map(lambda n: np.random.default_rng(n).random((n, 4), np.float32))))


@HYPOTHESIS
@given(st.lists(specs, max_size=4), frame_ids, times)
def test_marker_array(marker_specs, frame_id, t):
    check(wire.marker_array(t, frame_id, marker_specs), conv.marker_array(t, frame_id, marker_specs))


def test_a_whole_eruption_is_its_reference_message_for_message():
    """Every item of a real eruption (bursts, collisions, deposits, clouds, every kind of marker, the
    closing tick) encoded both ways, from the same items and the same marker book."""
    from ballistic_sim.physics.engine import Engine, EngineConfig
    from ballistic_sim.physics.sampling import sample
    from ballistic_sim.physics.timeline import Timeline

    scene = apply_overrides(default_scene(), ["bursts.last_burst_time=0.5", "seed=2"])
    initial = sample(scene, scene.seed)
    table = wire.BombTable(initial)
    engine = Engine(initial, EngineConfig.from_scene(scene))
    book, kinds = markers.MarkerBook(initial), set()
    for item in iter(Timeline(engine, 20.0).next, None):
        n_col = engine.n_collisions
        if isinstance(item, StateTick):
            check(wire.point_cloud(item.t, wire.cloud_rows(item, table, n_col), "vent"),
                  conv.point_cloud(item, initial, n_col, "vent"))
            specs = book.tick(item, n_col)
            kinds |= {(m.ns, m.action) for m in specs}
            check(wire.marker_array(item.t, "vent", specs), conv.marker_array(item.t, "vent", specs))
            continue
        book.on_event(item)
        if isinstance(item, BurstEvent):
            check(wire.burst(item, table, "vent"), conv.burst_msg(item, initial, "vent"))
        elif isinstance(item, CollisionEvent):
            check(wire.collision(item, "vent"), conv.collision_msg(item, "vent"))
        else:
            n = int(n_col[item.id])
            check(wire.deposit(item, table, n, "vent"), conv.deposit_msg(item, initial, n, "vent"))
    assert kinds >= {("bombs", markers.ADD), ("bombs", markers.DELETE), ("deposits", markers.ADD),
                     ("collisions", markers.ADD)}
    check(wire.marker_array(1.0, "vent", markers.delete_all()), conv.delete_all(1.0, "vent"))


@HYPOTHESIS
@given(frame_id=frame_ids, ns=st.text(TEXT, min_size=1, max_size=9), lead=st.integers(0, 3),
       flashes=st.integers(wire.LONE_RUN, 3 * wire.LONE_RUN), t=times)
def test_a_run_of_lone_markers_packs_as_each_marker_in_turn(frame_id, ns, lead, flashes, t):
    """Collision flashes packed as arrays (``wire._lone_run``) are the bytes of one ``_marker`` each, at
    every phase the run can start at (after sphere lists of any length)."""
    rng = np.random.default_rng(flashes + lead)
    specs = [markers.MarkerSpec("bombs", c, markers.SPHERE_LIST, scale=0.3, points=rng.normal(size=(c + 1, 3)),
                                colours=np.ones((c + 1, 4), np.float32)) for c in range(lead)]
    specs += [markers.MarkerSpec(ns, 7 + i, markers.SPHERE, scale=float(rng.random()),
                                 position=tuple(rng.normal(size=3).tolist()), colour=markers.FLASH, lifetime=(0, 3))
              for i in range(flashes)]
    specs.append(markers.MarkerSpec("bombs", 3, action=markers.DELETE))
    one_by_one = wire.CdrWriter().put("I", len(specs))
    for m in specs:
        wire._marker(one_by_one, wire.stamp(t), frame_id, m)
    assert wire.marker_array(t, frame_id, specs) == one_by_one.bytes()
    check(wire.marker_array(t, frame_id, specs), conv.marker_array(t, frame_id, specs))
