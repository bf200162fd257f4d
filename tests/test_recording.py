"""Offline MCAP recordings: the file is what rosbag2 writes, reads back with independent readers
(rosbags, mcap-ros2-support) to what was published, and damaged files give clear errors."""
from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import yaml

pytest.importorskip("ballistic_sim_msgs.msg")

from mcap.reader import make_reader  # noqa: E402
from rclpy.serialization import deserialize_message  # noqa: E402

from ballistic_sim.physics.scene import apply_overrides, default_scene, scene_from_dict  # noqa: E402
from ballistic_sim.physics.simulate import simulate  # noqa: E402
from ballistic_sim.recording import RecordingError  # noqa: E402
from ballistic_sim.recording.bag import BagWriter  # noqa: E402
from ballistic_sim.recording.cdr import stamp_ns  # noqa: E402
from ballistic_sim.recording.msgdefs import SEPARATOR, full_text  # noqa: E402
from ballistic_sim.recording.offline import record_offline  # noqa: E402
from ballistic_sim.recording.qos import parse_offered_qos  # noqa: E402
from ballistic_sim.recording.reader import Recording  # noqa: E402
from ballistic_sim.ros import topics  # noqa: E402
from ballistic_sim.ros.stream import EruptionStream, StreamConfig  # noqa: E402
from cli_run import assert_one_line_error, run_main  # noqa: E402

CLI = [str(Path(sys.prefix) / "bin" / "ballistic-sim")]
SCENE = apply_overrides(default_scene(), ["name=recording-test", "bursts.last_burst_time=1.5", "seed=11"])
CONFIG = StreamConfig(scene=SCENE, seed=SCENE.seed, state_rate=20.0, marker_rate=5.0)


@pytest.fixture(scope="module")
def recorded(tmp_path_factory):
    path = tmp_path_factory.mktemp("mcap") / "eruption.mcap"
    result = record_offline(CONFIG, path)
    published = list(EruptionStream(CONFIG).messages())  # what the node publishes, message by message
    return path, result, published


def test_message_definitions_are_complete_rosbag2_texts():
    text = full_text("sensor_msgs/msg/PointCloud2")
    sections = text.split("\n" + SEPARATOR + "\n")
    assert len(SEPARATOR) == 80
    names = [s.splitlines()[0] for s in sections[1:]]
    assert sorted(names) == ["MSG: builtin_interfaces/Time", "MSG: sensor_msgs/PointField", "MSG: std_msgs/Header"]
    assert "uint8[] data" in sections[0]
    # every dependency once, also when two fields share a type
    names = [line for line in full_text("visualization_msgs/msg/MarkerArray").splitlines() if line.startswith("MSG: ")]
    assert len(names) == len(set(names)) and "MSG: geometry_msgs/Point" in names
    assert "MSG: std_msgs/Header" in full_text("ballistic_sim_msgs/msg/Deposit")


def test_the_file_is_what_rosbag2_writes(recorded):
    path, result, published = recorded
    with open(path, "rb") as f:
        reader = make_reader(f)
        header = reader.get_header()
        summary = reader.get_summary()
        metadata = {m.name: m.metadata for m in reader.iter_metadata()}
    assert header.profile == "ros2"
    assert {s.encoding for s in summary.schemas.values()} == {"ros2msg"}
    for schema in summary.schemas.values():
        assert schema.data.decode() == full_text(schema.name)
    channels = {c.topic: c for c in summary.channels.values()}
    assert set(channels) == {t.name for t in topics.data_topics(False, True, "each")} | {topics.SCENE.name}
    for topic, ch in channels.items():
        assert ch.message_encoding == "cdr"
        profiles = yaml.safe_load(ch.metadata["offered_qos_profiles"])
        want = topics.BY_NAME[topic].qos
        assert profiles[0]["reliability"] == "reliable" and profiles[0]["history"] in ("keep_last", "keep_all")
        assert profiles[0]["durability"] == ("transient_local" if want is topics.LATCHED_QOS else "volatile")
        assert set(profiles[0]["deadline"]) == {"sec", "nsec"}
        assert parse_offered_qos(ch.metadata["offered_qos_profiles"])[0].reliability == want.reliability
    # chunked, compressed, indexed, with statistics
    assert summary.chunk_indexes and all(c.compression == "zstd" for c in summary.chunk_indexes)
    assert all(c.message_index_offsets for c in summary.chunk_indexes)
    assert summary.statistics.message_count == len(published) == result.stats.messages
    # what `ros2 bag info` reads: rosbag2 metadata version 9 with per-topic counts
    bag = yaml.safe_load(metadata["rosbag2"]["serialized_metadata"])
    assert bag["version"] == 9 and bag["storage_identifier"] == "mcap" and bag["ros_distro"] == "jazzy"
    assert bag["message_count"] == len(published)
    counts = {t["topic_metadata"]["name"]: t["message_count"] for t in bag["topics_with_message_count"]}
    assert counts == {name: sum(1 for _, t, _ in published if t.name == name) for name in channels}
    # the resolved scene and seed
    ours = metadata["ballistic_sim"]
    assert ours["seed"] == str(SCENE.seed) and ours["scene_name"] == SCENE.name
    assert scene_from_dict(yaml.safe_load(ours["scene_yaml"])) == CONFIG.resolved_scene()


def test_log_times_are_the_stamps_and_never_decrease(recorded):
    path, _, published = recorded
    with Recording(path) as rec:
        messages = list(rec.messages())
    log_times = [m.log_time for m in messages]
    assert log_times == sorted(log_times)
    assert [(m.topic, m.log_time) for m in messages] == [
        (topic.name, round(t * 1e9)) for t, topic, _ in sorted(published, key=lambda p: p[0])]
    for m in messages:
        stamp = stamp_ns(m.type_name, m.data)
        assert stamp is None or stamp == m.log_time


def same_message(ours, theirs) -> bool:
    """Field by field (by our rclpy message's field names), whatever class the other reader decodes to."""
    import array

    if hasattr(ours, "get_fields_and_field_types"):
        return all(same_message(getattr(ours, f), getattr(theirs, f)) for f in ours.get_fields_and_field_types())
    if isinstance(ours, (bytes, array.array)) and getattr(ours, "typecode", "B") in "Bb":
        return bytes(ours) == bytes(np.asarray(theirs, dtype=np.uint8)) if not isinstance(theirs, bytes) \
            else bytes(ours) == theirs
    if isinstance(ours, (list, tuple, array.array, np.ndarray)):
        theirs = list(theirs)
        return len(ours) == len(theirs) and all(same_message(a, b) for a, b in zip(ours, theirs))
    return ours == theirs


def test_every_message_reads_back_with_rosbags_and_mcap_ros2(recorded):
    """Two independent readers decode every message, every field, to exactly what was published."""
    from mcap_ros2.decoder import DecoderFactory
    from rosbags.highlevel import AnyReader

    path, _, published = recorded
    by_topic: dict[str, list] = {}
    for _, topic, data in published:  # the bytes the node publishes, decoded by rclpy
        by_topic.setdefault(topic.name, []).append(deserialize_message(data, topic.type))
    by_rosbags: dict[str, list] = {}
    with AnyReader([path]) as reader:
        for connection, _, raw in reader.messages():
            by_rosbags.setdefault(connection.topic, []).append(reader.deserialize(raw, connection.msgtype))
    by_mcap: dict[str, list] = {}
    with open(path, "rb") as f:
        for _, channel, _, decoded in make_reader(f, decoder_factories=[DecoderFactory()]).iter_decoded_messages(
                log_time_order=True):
            by_mcap.setdefault(channel.topic, []).append(decoded)
    for decoded in (by_rosbags, by_mcap):
        assert {k: len(v) for k, v in decoded.items()} == {k: len(v) for k, v in by_topic.items()}
        for topic, messages in by_topic.items():
            for ours, theirs in zip(messages, decoded[topic]):
                assert same_message(ours, theirs), (topic, ours)


def test_the_recording_holds_the_engine_results(recorded):
    path, _, _ = recorded
    offline = simulate(SCENE)
    with Recording(path) as rec:
        deposits = [deserialize_message(m.data, topics.DEPOSITS.type) for m in rec.messages([topics.DEPOSITS.name])]
    by_id = {d.id: d for d in deposits}
    assert sorted(by_id) == sorted(offline.deposits["id"].tolist())
    for k, i in enumerate(offline.deposits["id"]):
        assert by_id[int(i)].position.x == offline.deposits["x"][k]
        assert by_id[int(i)].n_collisions == offline.deposits["n_collisions"][k]


def test_simulate_mcap_and_info_cli(tmp_path):
    out = tmp_path / "run.mcap"
    r = subprocess.run(CLI + ["simulate", "--set", "bursts.last_burst_time=1.0", "--set", "name=cli-test",
                              "--seed", "5", "--mcap", str(out), "--compression", "lz4"],
                       capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stderr
    info = subprocess.run(CLI + ["info", str(out)], capture_output=True, text=True, timeout=60)
    assert info.returncode == 0, info.stderr
    assert "cli-test, seed 5, collisions on" in info.stdout and "/eruption/deposits" in info.stdout
    data = json.loads(subprocess.run(CLI + ["info", str(out), "--json"], capture_output=True, text=True,
                                     timeout=60).stdout)
    assert data["intact"] and data["seed"] == 5 and data["scene"] == "cli-test"
    counts = {t["name"]: t["count"] for t in data["topics"]}
    with Recording(out) as rec:
        assert counts == {name: t.count for name, t in rec.topics.items()}
        assert data["end_s"] == pytest.approx(rec.end_ns * 1e-9)
    assert counts["/eruption/deposits"] > 0




def test_truncated_file_recovers_what_it_can_and_says_so(recorded, tmp_path, capsys):
    path, _, _ = recorded
    data = path.read_bytes()
    cut = tmp_path / "cut.mcap"
    cut.write_bytes(data[: len(data) * 2 // 3])
    with Recording(cut) as rec:
        assert not rec.intact and "truncated" in rec.problem
        recovered = list(rec.messages())
        assert recovered and rec.metadata["ballistic_sim"]["seed"] == str(SCENE.seed)  # written up front
    with Recording(path) as whole:
        assert len(recovered) < whole.message_count
        full = [(m.topic, m.log_time) for m in whole.messages()]
    assert set((m.topic, m.log_time) for m in recovered) <= set(full)
    r = _cli(capsys, ["info", str(cut)])
    assert r.returncode == 2 and "damaged" in r.stderr and "Traceback" not in r.stderr
    assert "recording-test" in r.stdout  # the recovered part is still described
    r = _cli(capsys, ["rerun", str(cut), "-o", str(tmp_path / "cut.rrd")])
    assert_one_line_error(r.returncode, r.stderr, "truncated", "--allow-damaged")
    assert not (tmp_path / "cut.rrd").exists()
    r = _cli(capsys, ["rerun", str(cut), "-o", str(tmp_path / "cut.rrd"), "--allow-damaged"])
    assert r.returncode == 0 and "warning" in r.stderr and f"the {len(recovered)} messages it holds" in r.stderr


def _cli(capsys, args):
    from types import SimpleNamespace

    rc, out, err = run_main(args, capsys)
    return SimpleNamespace(returncode=rc, stdout=out, stderr=err)


@pytest.mark.parametrize("content, message", [
    (b"", "not an MCAP file"),
    (b"PK\x03\x04 this is a zip file", "not an MCAP file"),
])
def test_not_an_mcap_file(tmp_path, content, message, capsys):
    bad = tmp_path / "bad.mcap"
    bad.write_bytes(content)
    for command in (["info", str(bad)], ["rerun", str(bad), "-o", str(tmp_path / "x.rrd")], ["replay", str(bad)]):
        r = _cli(capsys, command)
        assert r.returncode == 2 and message in r.stderr and "Traceback" not in r.stderr, (command, r.stderr)


def test_corrupt_chunk_in_the_middle(recorded, tmp_path, capsys):
    path, _, _ = recorded
    data = bytearray(path.read_bytes())
    with open(path, "rb") as f:
        chunks = make_reader(f).get_summary().chunk_indexes
    victim = chunks[len(chunks) // 2]
    start = victim.chunk_start_offset + 60
    data[start:start + 200] = bytes(200)  # zeroes inside a compressed chunk
    bad = tmp_path / "corrupt.mcap"
    bad.write_bytes(bytes(data))
    with Recording(bad) as rec, Recording(path) as whole:  # found when it is opened, before any use
        assert not rec.intact and "damaged" in rec.problem
        prefix = [(m.topic, m.log_time) for m in rec.messages()]
        assert 0 < len(prefix) < whole.message_count
        assert f"of {whole.message_count} messages recovered" in rec.missing_note()
    r = _cli(capsys, ["rerun", str(bad), "-o", str(tmp_path / "c.rrd")])
    assert_one_line_error(r.returncode, r.stderr, "damaged", str(bad))


def test_unwritable_or_full_outputs_fail_clearly(tmp_path, capsys):
    from ballistic_sim.io.outputs import OutputError, Outputs

    with Outputs() as outs:
        with pytest.raises(OutputError, match="cannot write"):
            outs.file(tmp_path / "missing" / "x.mcap")
        with pytest.raises(OutputError, match="is a folder"):
            outs.file(tmp_path)
        with pytest.raises(RecordingError, match="unknown compression"):
            BagWriter(outs.file(tmp_path / "x.mcap"), compression="gzip")
    assert list(tmp_path.iterdir()) == []  # nothing written, no temporary left
    if Path("/dev/full").exists():
        r = _cli(capsys, ["simulate", "--set", "bursts.last_burst_time=1.0", "--mcap", "/dev/full"])
        assert r.returncode == 2 and "disk is full" in r.stderr and "Traceback" not in r.stderr
    r = _cli(capsys, ["simulate", "--mcap", str(tmp_path / "nope" / "x.mcap")])
    assert r.returncode == 2 and "cannot write" in r.stderr
    r = _cli(capsys, ["simulate"])
    assert r.returncode == 2 and "nothing to write" in r.stderr


def test_rerun_file_has_the_entities_and_counts(recorded, tmp_path, capsys):
    import rerun.chunk as rrc

    path, result, published = recorded
    out = tmp_path / "eruption.rrd"
    r = _cli(capsys, ["rerun", str(path), "-o", str(out)])
    assert r.returncode == 0, r.stderr
    verify = subprocess.run([str(Path(sys.prefix) / "bin" / "rerun"), "rrd", "verify", str(out)],
                            capture_output=True, text=True, timeout=120)
    assert verify.returncode == 0, verify.stderr + verify.stdout
    reader = rrc.RrdReader(out)
    assert reader.blueprints(), "a default blueprint is saved with the recording"
    rows: dict[str, int] = {}
    for chunk in reader.store().stream():
        name = str(chunk.entity_path)
        rows[name] = rows.get(name, 0) + chunk.num_rows
    n_ticks = sum(1 for _, t, _ in published if t is topics.PARTICLES)
    assert rows["/world/bombs"] == n_ticks == rows["/stats/airborne"]
    assert rows["/world/collisions"] == result.counts["collisions"] == rows["/log/collisions"]
    assert rows["/stats/deposits"] == result.counts["deposits"]
    trajectories = [k for k in rows if k.startswith("/world/trajectories/")]
    assert len(trajectories) == result.counts["deposits"]
    assert "/world/deposits" in rows and "/world/vent" in rows


def test_bombs_in_rerun_match_the_point_clouds(recorded, tmp_path, capsys):
    import rerun.chunk as rrc

    path, _, published = recorded
    out = tmp_path / "e.rrd"
    assert _cli(capsys, ["rerun", str(path), "-o", str(out)]).returncode == 0
    total = 0
    for chunk in rrc.RrdReader(out).store().stream():
        if str(chunk.entity_path) == "/world/bombs":
            batch = chunk.to_record_batch()
            for name in batch.schema.names:
                if name.endswith("positions"):
                    total += sum(len(v) for v in batch.column(name).to_pylist() if v)
    clouds = [deserialize_message(data, t.type) for _, t, data in published if t is topics.PARTICLES]
    assert total == sum(m.width for m in clouds)


def test_rerun_opens_the_mcap_itself(recorded, tmp_path):
    """What `rerun FILE.mcap` does: Rerun's own MCAP loader checks and converts the file."""
    rerun = str(Path(sys.prefix) / "bin" / "rerun")
    path, _, _ = recorded
    check = subprocess.run([rerun, "mcap", "check", str(path)], capture_output=True, text=True, timeout=120)
    assert check.returncode == 0, check.stdout + check.stderr
    assert "PROBLEM" not in check.stdout
    out = tmp_path / "native.rrd"
    convert = subprocess.run([rerun, "mcap", "convert", str(path), "-o", str(out)], capture_output=True, text=True,
                             timeout=120)
    assert convert.returncode == 0, convert.stderr
    verify = subprocess.run([rerun, "rrd", "verify", str(out)], capture_output=True, text=True, timeout=120)
    assert verify.returncode == 0, verify.stdout + verify.stderr


def test_thermal_frames_are_recorded_and_shown_in_rerun(tmp_path, capsys):
    """A scene with a camera: /thermal/image_raw + camera_info at the frame rate, the frames exactly those
    of the observation library's SimulatedObservation, and a thermal image stream in Rerun."""
    import rerun.chunk as rrc

    from ballistic_sim.config_files import resolve_scene_path
    from ballistic_sim.observation.frames import SimulatedObservation
    from ballistic_sim.physics.scene import load_scene
    from ballistic_sim.ros.conversions import image_to_array

    scene = load_scene(resolve_scene_path("stromboli_thermal"), ["bursts.last_burst_time=0.3"])
    path = tmp_path / "thermal.mcap"
    record_offline(StreamConfig(scene=scene, seed=scene.seed, state_rate=10.0, marker_rate=5.0), path)
    with Recording(path) as rec:
        images = [deserialize_message(m.data, topics.THERMAL_IMAGE.type)
                  for m in rec.messages([topics.THERMAL_IMAGE.name])]
        infos = [deserialize_message(m.data, topics.THERMAL_INFO.type)
                 for m in rec.messages([topics.THERMAL_INFO.name])]
    reference = list(SimulatedObservation(scene, engine="python").frames())
    assert len(images) == len(infos) == len(reference) > 0
    for msg, info, frame in zip(images, infos, reference):
        assert msg.encoding == "16UC1" and msg.step == 2 * msg.width
        assert msg.header.stamp == info.header.stamp and msg.header.stamp.nanosec == round(frame.t * 1e9) % 10**9
        assert np.array_equal(image_to_array(msg), frame.image)
        assert tuple(info.k) == scene.camera.camera_info.K and info.width == scene.camera.camera_info.width
    out = tmp_path / "thermal.rrd"
    rc, _, err = run_main(["rerun", str(path), "-o", str(out)], capsys)
    assert rc == 0, err
    rows = sum(c.num_rows for c in rrc.RrdReader(out).store().stream()
               if str(c.entity_path) == "/thermal/thermal_image_raw")
    assert rows == len(images)


@pytest.mark.parametrize("scene_name, extra", [("stromboli_thermal", []), ("stromboli_table2", []),
                                               ("stromboli_thermal", ["air={}", "air.wind.speed=8"])],
                         ids=["thermal", "table2", "thermal, drag and wind"])
def test_both_engines_stream_the_same_messages(scene_name, extra):
    """The stream on the compiled engine (the default: SteppedRun) and on the reference engine: every
    message equal, field by field, in the same order at the same times (thermal frames included; in
    air, the states at every tick come from the integrated flights)."""
    from ballistic_sim.config_files import resolve_scene_path
    from ballistic_sim.physics.scene import load_scene

    scene = load_scene(resolve_scene_path(scene_name), ["bursts.last_burst_time=0.5", *extra])
    streams = [EruptionStream(StreamConfig(scene=scene, seed=3, state_rate=10.0, marker_rate=5.0, engine=engine))
               for engine in ("python", "compiled")]
    a, b = (list(s.messages()) for s in streams)
    assert len(a) == len(b) > 50
    assert [(t, topic.name) for t, topic, _ in a] == [(t, topic.name) for t, topic, _ in b]
    assert all(x == y for (_, _, x), (_, _, y) in zip(a, b))
    assert streams[1].counts == streams[0].counts and streams[1].counts["collisions"] > 0


def test_stream_engine_must_be_known():
    with pytest.raises(ValueError, match="engine"):
        StreamConfig(scene=SCENE, seed=1, engine="fortran")


def test_the_stream_renders_frames_ahead_on_threads_with_the_same_bytes():
    """The stream renders thermal frames on threads while it produces the next items: the same
    messages, in the same order, as rendering each frame in turn; the counts follow what was handed out."""
    from ballistic_sim.config_files import resolve_scene_path
    from ballistic_sim.physics.scene import load_scene

    scene = load_scene(resolve_scene_path("stromboli_thermal"), ["bursts.last_burst_time=0.3"])
    one, three = (EruptionStream(StreamConfig(scene=scene, seed=3, render_threads=n)) for n in (1, 3))
    items = 0
    while out := three.next():
        assert out == one.next()
        items += 1
        assert three.counts == one.counts
    assert one.next() == [] and items > 100 and three.counts["deposits"] == len(three.initial)
