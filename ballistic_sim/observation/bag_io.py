"""The observation package's ROS adapter: thermal frames, CameraInfo and track tables <-> ROS 2
messages in MCAP files. The only module of ``ballistic_sim.observation`` that imports rclpy and
message packages; the rest of the package stays ROS-free.

Topics and types:
- ``<ns>/image_raw`` ``sensor_msgs/msg/Image``: ``16UC1`` (counts; ``mono16`` accepted on input as
  the same) or ``32FC1`` (K), ``is_bigendian`` 0, ``step`` = width x bytes per pixel, header.stamp =
  frame time, frame_id ``thermal_optical``.
- ``<ns>/camera_info`` ``sensor_msgs/msg/CameraInfo``: one per frame, same stamp.
- ``<ns>/tracks`` ``ballistic_sim_msgs/msg/Tracks``: one per frame time that has track points.
``<ns>`` is ``/observation/thermal`` for imports, ``/thermal`` for simulations.

Kelvin per count of 16UC1 frames (``kelvin_per_count``): an explicit value; else the
``observation`` metadata record's ``kelvin_per_count`` (written by import-observation and track);
else ``camera.sensor.kelvin_per_count`` of the scene in the ``ballistic_sim`` / ``observation``
metadata ``scene_yaml``; else 0.04 K (the thermal scene's sensor).
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import yaml

from ..io.outputs import output_file
from ..recording import RecordingError
from ..recording.events import event_topics, read_events
from ..ros.conversions import camera_info_msg, image_msg
from ..ros.conversions import to_ns as stamp_ns
from .camera_info import CameraInfo

__all__ = ["image_msg", "camera_info_msg", "camera_info_from_msg", "tracks_messages",
           "tracks_table", "stamp_ns", "MCAPContents", "read_contents", "resolve_kelvin_per_count",
           "scene_from_metadata", "camera_info_topic", "tracks_topic", "DEFAULT_KELVIN_PER_COUNT",
           "IMAGE_TYPE", "CAMERA_INFO_TYPE", "TRACKS_TYPE", "DEPOSIT_TYPE", "FRAME_ID", "OBSERVATION_NS"]

IMAGE_TYPE = "sensor_msgs/msg/Image"
CAMERA_INFO_TYPE = "sensor_msgs/msg/CameraInfo"
TRACKS_TYPE = "ballistic_sim_msgs/msg/Tracks"
DEPOSIT_TYPE = "ballistic_sim_msgs/msg/Deposit"
FRAME_ID = "thermal_optical"
OBSERVATION_NS = "/observation/thermal"
DEFAULT_KELVIN_PER_COUNT = 0.04


def camera_info_topic(image_topic: str) -> str:
    """The sibling ``camera_info`` of an image topic (``/thermal/image_raw`` -> ``/thermal/camera_info``)."""
    return image_topic.rsplit("/", 1)[0] + "/camera_info"


def tracks_topic(image_topic: str) -> str:
    """``<image topic namespace>/tracks`` (``/thermal/image_raw`` -> ``/thermal/tracks``)."""
    return image_topic.rsplit("/", 1)[0] + "/tracks"


# -- messages -----------------------------------------------------------------------------------------


def camera_info_from_msg(msg) -> CameraInfo:
    return CameraInfo(int(msg.width), int(msg.height), "camera_info", tuple(float(x) for x in msg.k),
                      msg.distortion_model or "plumb_bob", tuple(float(x) for x in msg.d),
                      tuple(float(x) for x in msg.r), tuple(float(x) for x in msg.p))


def tracks_messages(table: dict, frame_id: str = FRAME_ID):
    """(t, Tracks) per distinct time of a track table, in time order."""
    from ballistic_sim_msgs.msg import TrackPoint, Tracks

    from ..ros.conversions import header

    t = np.asarray(table["t"], float)
    order = np.lexsort((np.asarray(table["track_id"]), t))
    times, starts = np.unique(t[order], return_index=True)
    ends = np.append(starts[1:], len(order))
    cols = {c: np.asarray(table[c]) for c in ("track_id", "u", "v", "temperature", "apparent_diameter")}
    for tk, a, b in zip(times, starts, ends):
        rows = order[a:b]
        points = [TrackPoint(track_id=int(cols["track_id"][i]), u=float(cols["u"][i]), v=float(cols["v"][i]),
                             temperature=float(cols["temperature"][i]),
                             apparent_diameter=float(cols["apparent_diameter"][i])) for i in rows]
        yield float(tk), Tracks(header=header(float(tk), frame_id), points=points)


def tracks_table(messages) -> dict[str, np.ndarray]:
    """Tracks messages -> a track table sorted by (track_id, t)."""
    from ..ros.conversions import to_seconds

    cols = {c: [] for c in ("track_id", "t", "u", "v", "temperature", "apparent_diameter")}
    for msg in messages:
        t = to_seconds(msg.header.stamp)
        for p in msg.points:
            cols["track_id"].append(p.track_id)
            cols["t"].append(t)
            cols["u"].append(p.u)
            cols["v"].append(p.v)
            cols["temperature"].append(p.temperature)
            cols["apparent_diameter"].append(p.apparent_diameter)
    out = {c: np.array(v, dtype=np.int64 if c == "track_id" else float) for c, v in cols.items()}
    order = np.lexsort((out["t"], out["track_id"]))
    return {c: a[order] for c, a in out.items()}


# -- reading ------------------------------------------------------------------------------------------
@dataclass
class MCAPContents:
    path: Path
    topics: dict  # name -> type name
    metadata: dict
    problem: str | None = None
    image_topics: list = field(default_factory=list)
    tracks_topics: list = field(default_factory=list)
    has_deposits: bool = False


def read_contents(rec) -> MCAPContents:
    """What an open ``Recording`` holds, sorted by what the observation commands look for."""
    topics = {name: info.type_name for name, info in rec.topics.items()}
    c = MCAPContents(rec.path, topics, dict(rec.metadata), rec.trouble)
    c.image_topics = sorted(n for n, ty in topics.items() if ty == IMAGE_TYPE)
    c.tracks_topics = sorted(n for n, ty in topics.items() if ty == TRACKS_TYPE)
    c.has_deposits = bool(event_topics(rec, DEPOSIT_TYPE))
    return c


def scene_from_metadata(metadata: dict, source: str):
    """The scene stored in an MCAP's ``observation`` or ``ballistic_sim`` metadata ``scene_yaml``, or None."""
    from ..config_files import parse_yaml  # a stored scene is read as any scene file
    from ..physics.scene import SceneError, scene_from_dict

    for record in ("observation", "ballistic_sim"):
        text = (metadata.get(record) or {}).get("scene_yaml")
        if text:
            where = f"{source} ({record} metadata scene_yaml)"
            return scene_from_dict(parse_yaml(text, where, SceneError), where)
    return None


def resolve_kelvin_per_count(metadata: dict, explicit: float | None = None, source: str = "") -> tuple[float, str]:
    """(K per count, where it came from); see the module docstring for the order."""
    if explicit is not None:
        return float(explicit), "--kelvin-per-count"
    value = (metadata.get("observation") or {}).get("kelvin_per_count")
    if value:
        try:
            k = float(value)
        except ValueError:
            raise RecordingError(f"{source}: observation metadata kelvin_per_count {value!r} is not a number") from None
        if math.isfinite(k) and k > 0:
            return k, "observation metadata"
    for record in ("observation", "ballistic_sim"):
        text = (metadata.get(record) or {}).get("scene_yaml")
        if text:
            try:
                cam = (yaml.safe_load(text) or {}).get("camera") or {}
                k = float((cam.get("sensor") or {}).get("kelvin_per_count"))
            except (yaml.YAMLError, TypeError, ValueError, AttributeError):
                continue
            if math.isfinite(k) and k > 0:
                return k, f"{record} metadata scene camera.sensor"
    return DEFAULT_KELVIN_PER_COUNT, "default"


# -- import-observation ------------------------------------------------------------------------------
def write_import(out, stack=None, tracks: dict | None = None, camera_info: CameraInfo | None = None,
                 kelvin_per_count: float = DEFAULT_KELVIN_PER_COUNT, frame_id: str = FRAME_ID,
                 compression: str = "zstd", scene_yaml: str | None = None, sources: dict | None = None,
                 namespace: str = OBSERVATION_NS) -> dict:
    """A frame stack and/or a track table -> an MCAP (topics in the module docstring).

    Tracks go to ``/observation/tracks``. Without frames, the CameraInfo (when given) is written with
    each Tracks message.
    """
    from rclpy.serialization import serialize_message

    from ..recording.bag import BagWriter
    from ..ros.topics import STREAM_QOS

    image_topic, info_topic, tracks_name = f"{namespace}/image_raw", f"{namespace}/camera_info", "/observation/tracks"
    info = stack.camera_info if stack is not None else camera_info
    with output_file(out, "--out") as target, BagWriter(target, compression) as bag:
        meta = {"source": "import-observation", "kelvin_per_count": repr(float(kelvin_per_count))}
        meta.update({k: str(v) for k, v in (sources or {}).items()})
        if scene_yaml:
            meta["scene_yaml"] = scene_yaml
        bag.add_metadata("observation", meta)
        track_msgs = list(tracks_messages(tracks, frame_id)) if tracks is not None and len(tracks["t"]) else []
        if stack is not None:
            bag.add_topic(image_topic, IMAGE_TYPE, [STREAM_QOS])
        if info is not None:
            bag.add_topic(info_topic, CAMERA_INFO_TYPE, [STREAM_QOS])
        if tracks is not None:
            bag.add_topic(tracks_name, TRACKS_TYPE, [STREAM_QOS])
        if stack is not None:
            for t, image in stack.frames():
                ns = stamp_ns(t)
                bag.write(image_topic, ns, serialize_message(image_msg(t, image, stack.encoding, frame_id)))
                bag.write(info_topic, ns, serialize_message(camera_info_msg(t, info, frame_id)))
                while track_msgs and stamp_ns(track_msgs[0][0]) <= ns:
                    tk, msg = track_msgs.pop(0)
                    bag.write(tracks_name, stamp_ns(tk), serialize_message(msg))
        for tk, msg in track_msgs:
            if stack is None and info is not None:
                bag.write(info_topic, stamp_ns(tk), serialize_message(camera_info_msg(tk, info, frame_id)))
            bag.write(tracks_name, stamp_ns(tk), serialize_message(msg))
        bag.close(complete=True, reason="every frame and track point imported")
        size = target.path.stat().st_size
    stats = bag.stats
    return {"topics": dict(stats.per_topic), "messages": stats.messages, "bytes": size}


# -- track -------------------------------------------------------------------------------------------
def iter_images(rec, topic: str):
    """(t, encoded image, encoding) of every frame of an image topic of the open ``Recording``, read
    from the CDR bytes (no rclpy message: the pixels are a read-only view of the payload). The frames
    are one camera's: stamps that increase strictly and one size (at least 1 x 1 px), or
    RecordingError naming the frame (the tracker predicts motion over the time between frames, in
    pixels of one image grid)."""
    from .image_cdr import ImageCdrError, image_from_cdr

    previous_ns, first = None, None
    for n, m in enumerate(rec.messages([topic])):
        rec.expect_type(m, IMAGE_TYPE)
        try:
            ns, image, encoding = image_from_cdr(m.data)
        except ImageCdrError as e:
            raise RecordingError(f"{rec.path}: {topic} frame {n} (logged at {m.log_time * 1e-9:.9f} s): {e}") from None
        where = f"{rec.path}: {topic} frame {n} (t = {ns * 1e-9:.9f} s)"
        if previous_ns is not None and ns <= previous_ns:
            raise RecordingError(f"{where} is not after the frame before it (t = {previous_ns * 1e-9:.9f} s); "
                                 "frames must be in strictly increasing time")
        if min(image.shape) < 1 or (first is not None and image.shape != first):
            raise RecordingError(f"{where} is {image.shape[1]} x {image.shape[0]} px; expected "
                                 + ("at least 1 x 1" if first is None else f"{first[1]} x {first[0]}, as frame 0"))
        previous_ns, first = ns, first or image.shape
        sec, nanosec = divmod(ns, 1_000_000_000)
        yield sec + nanosec * 1e-9, image, encoding  # the float to_seconds gives for the stamp


def iter_frames(rec, topic: str, kelvin_per_count: float):
    """(t, brightness temperature K, encoded image, encoding) of every frame of an image topic."""
    from .thermal import decode

    for t, image, enc in iter_images(rec, topic):
        yield t, decode(image, enc, kelvin_per_count), image, enc


def choose_image_topic(contents: MCAPContents, topic: str | None) -> str:
    if topic is not None:
        if topic not in contents.topics:
            raise RecordingError(f"{contents.path}: no topic {topic} (image topics: "
                                 f"{', '.join(contents.image_topics) or 'none'})")
        if contents.topics[topic] != IMAGE_TYPE:
            raise RecordingError(f"{contents.path}: {topic} is {contents.topics[topic]}, not {IMAGE_TYPE}")
        return topic
    if len(contents.image_topics) == 1:
        return contents.image_topics[0]
    if not contents.image_topics:
        raise RecordingError(f"{contents.path}: no {IMAGE_TYPE} topic to track")
    raise RecordingError(f"{contents.path}: several image topics ({', '.join(contents.image_topics)}): "
                         "choose one with --topic")


def track_frames(frames, threshold: float = 5.0, background: float | None = None, band_um=(7.5, 14.0),
                 **tracker_kwargs) -> tuple[dict, int]:
    """Detect and link: (track table, frames seen). ``frames``: (t, T, ...) in time order."""
    from .detect import detect
    from .track import Tracker

    tracker = Tracker(**tracker_kwargs)
    n = 0
    for t, T, *_ in frames:
        tracker.step(t, detect(T, background, threshold, band_um))
        n += 1
    return tracker.finish(), n


def read_camera_info(rec, topic: str):
    """(CameraInfo of the first message, [(log_time, raw bytes)] of all) of a camera_info topic."""
    from sensor_msgs.msg import CameraInfo as CameraInfoMsg

    first, raw = None, []
    if topic not in rec.topics:
        return None, []
    for m in rec.messages([topic]):
        if first is None:
            first = camera_info_from_msg(rec.decode(m, CameraInfoMsg))
        raw.append((m.log_time, m.data))
    return first, raw


def write_tracks_file(rec, out, image_topic: str, table: dict, kelvin_per_count: float, kelvin_source: str,
                      compression: str = "zstd", frame_id: str = FRAME_ID, extra_meta: dict | None = None) -> dict:
    """The tracks topic, the source's camera_info and deposits (copied) and metadata, to ``out`` (a path, or
    an OutputFile its command commits). Tracks of a damaged or incomplete source (``--allow-damaged``)
    are marked incomplete, with the source's trouble in the metadata."""
    from rclpy.serialization import serialize_message

    from ..recording.bag import BagWriter
    from ..ros.topics import EVENT_QOS, STREAM_QOS

    info_topic, out_topic = camera_info_topic(image_topic), tracks_topic(image_topic)
    metadata = dict(rec.metadata)
    copy = [t for t in (info_topic,) if t in rec.topics]
    deposits = event_topics(rec, DEPOSIT_TYPE)
    copy += deposits
    types = {n: rec.topics[n].type_name for n in copy}
    with output_file(out, "--out") as target, BagWriter(target, compression) as bag:
        if "ballistic_sim" in metadata:
            bag.add_metadata("ballistic_sim", metadata["ballistic_sim"])
        obs = dict(metadata.get("observation") or {})
        obs.update({"kelvin_per_count": repr(float(kelvin_per_count)), "kelvin_per_count_source": kelvin_source,
                    "tracked_from": f"{rec.path.name} {image_topic}", **(extra_meta or {})})
        if rec.trouble:
            obs["source_problem"] = f"{rec.trouble}; {rec.missing_note()}"
        obs.setdefault("source", "track")
        bag.add_metadata("observation", obs)
        for n in copy:
            bag.add_topic(n, types[n], [EVENT_QOS if n in deposits else STREAM_QOS])
        bag.add_topic(out_topic, TRACKS_TYPE, [STREAM_QOS])
        pending = list(tracks_messages(table, frame_id))
        for m in rec.messages(copy):
            while pending and stamp_ns(pending[0][0]) <= m.log_time:
                tk, msg = pending.pop(0)
                bag.write(out_topic, stamp_ns(tk), serialize_message(msg))
            bag.write(m.topic, m.log_time, m.data)
        for tk, msg in pending:
            bag.write(out_topic, stamp_ns(tk), serialize_message(msg))
        if rec.trouble:
            bag.close(complete=False, reason=f"tracked from {rec.path.name}, which is {rec.trouble}")
        else:
            bag.close(complete=True, reason=f"every frame of {image_topic} tracked")
    return {"topics": dict(bag.stats.per_topic), "tracks_topic": out_topic}


def read_tracks(rec, topic: str) -> dict:
    from ballistic_sim_msgs.msg import Tracks

    return tracks_table(rec.decode(m, Tracks) for m in rec.messages([topic]))


def read_deposit_distances(rec) -> np.ndarray | None:
    if not event_topics(rec, DEPOSIT_TYPE):
        return None
    return np.array([d.distance for _, d in read_events(rec, DEPOSIT_TYPE)], float)
