"""An eruption recording (MCAP) as a Rerun recording on a `sim_time` timeline.

Entities: world/bombs (every airborne bomb per state tick, one batched Points3D: radii from the
diameters, colour by collision count, class id = burst), world/trajectories/<id> (each bomb's path as
a line strip, logged when it lands), world/collisions (a flash per collision) with a text entry in
log/collisions, world/deposits (all landed bombs so far, on the ground), world/vent, stats/* time
series (airborne, cumulative collisions, deposits) and thermal/* images when the recording has
sensor_msgs/Image topics. Bulk data goes through `send_columns`, one call per entity; a default
blueprint (3D view, time series, log, thermal view) is saved with the recording.
"""
from __future__ import annotations

import functools
from collections import defaultdict
from pathlib import Path

import numpy as np
import rerun as rr
import rerun.blueprint as rrb
import yaml
from sensor_msgs.msg import Image

from ..io.outputs import OutputFile, output_file
from ..ros import topics
from ..ros.conversions import CLOUD_DTYPE, cloud_to_array, image_to_array, to_seconds
from ..ros.markers import PALETTE as MARKER_PALETTE
from . import RecordingError
from .reader import Recording, open_recording

TIMELINE = "sim_time"
PALETTE = MARKER_PALETTE * 255  # collision count 0..4+, as the markers
FLASH_RGBA = (255, 255, 150, 255)
DEPOSIT_RATE_HZ = 10.0  # how often the cumulative deposit cloud is re-logged


def _colours(n_collisions: np.ndarray) -> np.ndarray:
    return PALETTE[np.minimum(n_collisions, len(PALETTE) - 1)].astype(np.uint8)


def _times(seconds) -> list:
    return [rr.TimeColumn(TIMELINE, duration=np.asarray(seconds, dtype=np.float64))]


class _Collected:
    """What the conversion needs from the recording, in one pass over its messages."""

    def __init__(self):
        self.tick_t, self.tick_rows = [], []
        self.collisions = []  # (t, i, j, point, normal_speed)
        self.deposits = []  # (t, id, burst, position, n_collisions, diameter)
        self.bursts = []  # (t, ids, positions)
        self.images = defaultdict(list)  # topic -> [(t, frame)]
        self.scene = None

    def tick(self, msg) -> None:
        if msg.point_step != CLOUD_DTYPE.itemsize or tuple(f.name for f in msg.fields) != CLOUD_DTYPE.names:
            raise ValueError(f"fields {[f.name for f in msg.fields]} are not those of the bombs' point cloud")
        self.tick_t.append(to_seconds(msg.header.stamp))
        self.tick_rows.append(cloud_to_array(msg))

    def collision(self, msg) -> None:
        p = msg.point
        self.collisions.append((to_seconds(msg.header.stamp), msg.i, msg.j, (p.x, p.y, p.z), msg.normal_speed))

    def deposit(self, msg) -> None:
        p = msg.position
        self.deposits.append((to_seconds(msg.header.stamp), msg.id, msg.burst, (p.x, p.y, p.z), msg.n_collisions,
                              msg.diameter))

    def burst(self, msg) -> None:
        self.bursts.append((to_seconds(msg.header.stamp), list(msg.ids), [(p.x, p.y, p.z) for p in msg.positions]))

    def scene_text(self, msg) -> None:
        scene = yaml.safe_load(msg.data)
        self.scene = scene if isinstance(scene, dict) else None

    def image(self, topic: str, msg) -> None:
        self.images[topic].append((to_seconds(msg.header.stamp), image_to_array(msg)))

    @functools.cached_property
    def all_rows(self) -> np.ndarray:
        """Every tick's cloud rows, concatenated in tick order (once the messages are all read)."""
        return np.concatenate(self.tick_rows) if self.tick_rows else np.empty(0, CLOUD_DTYPE)


def _collect(recording: Recording) -> _Collected:
    from ballistic_sim_msgs.msg import Burst, Collision, Collisions, Deposit, Deposits
    from sensor_msgs.msg import PointCloud2
    from std_msgs.msg import String

    c = _Collected()

    def each(field: str, add):  # a batch of events (events:=batched), each as its own message
        return lambda batch: [add(e) for e in getattr(batch, field)]

    handlers = {topics.PARTICLES.name: (PointCloud2, c.tick), topics.COLLISIONS.name: (Collision, c.collision),
                topics.DEPOSITS.name: (Deposit, c.deposit), topics.BURSTS.name: (Burst, c.burst),
                topics.COLLISION_BATCHES.name: (Collisions, each("collisions", c.collision)),
                topics.DEPOSIT_BATCHES.name: (Deposits, each("deposits", c.deposit)),
                topics.SCENE.name: (String, c.scene_text)}
    handlers.update({name: (Image, functools.partial(c.image, name)) for name, info in recording.topics.items()
                     if info.type_name == "sensor_msgs/msg/Image"})
    for m in recording.messages([name for name in handlers if name in recording.topics]):
        cls, add = handlers[m.topic]
        msg = recording.decode(m, cls)
        try:
            add(msg)
        except (ValueError, TypeError, yaml.YAMLError) as e:  # decoded, but not what such a message holds
            raise RecordingError(f"{recording.path}: the {m.topic} message at {m.log_time * 1e-9:.3f} s is not "
                                 f"usable ({' '.join(str(e).split())[:150]})") from None
    return c


def blueprint(has_images: bool) -> rrb.Blueprint:
    side = [rrb.TimeSeriesView(origin="/stats", name="airborne, collisions, deposits"),
            rrb.TextLogView(origin="/log", name="collisions")]
    if has_images:
        side.insert(0, rrb.Spatial2DView(origin="/thermal", name="thermal camera"))
    return rrb.Blueprint(rrb.Horizontal(rrb.Spatial3DView(origin="/world", name="eruption"), rrb.Vertical(*side),
                                        column_shares=[3, 2]), collapse_panels=True)


def _log_bombs(rec, c: _Collected) -> None:
    if not c.tick_t:
        return
    rows = c.all_rows
    lengths = [len(r) for r in c.tick_rows]
    xyz = np.column_stack([rows["x"], rows["y"], rows["z"]])
    rec.send_columns("world/bombs", indexes=_times(c.tick_t), columns=rr.Points3D.columns(
        positions=xyz, radii=rows["radius"], colors=_colours(rows["collisions"]),
        class_ids=rows["burst"].astype(np.uint16)).partition(lengths))
    rec.send_columns("stats/airborne", indexes=_times(c.tick_t), columns=rr.Scalars.columns(scalars=lengths))


def _trajectory_ticks(tick_t, step: float) -> np.ndarray:
    """Mask of the state ticks drawn in trajectories: all, or the first tick of every ``step`` s of sim
    time. Between kept points a free-flight parabola departs from its chord by at most g dt^2 / 8
    (dt = the spacing: 3 cm for 0.15 s at g = 9.81)."""
    t = np.asarray(tick_t, dtype=np.float64)
    if step <= 0.0 or len(t) == 0:
        return np.ones(len(t), dtype=bool)
    slot = np.floor((t - t[0]) / step)
    return np.r_[True, slot[1:] > slot[:-1]]


def _log_trajectories(rec, c: _Collected, step: float = 0.0) -> None:
    """Per bomb: its ejection point, the state ticks it was airborne in (every one, or one per ``step``
    s of sim time), its landing point."""
    start = {}
    for t, ids, positions in c.bursts:
        for i, p in zip(ids, positions):
            start[i] = p
    kept = np.repeat(_trajectory_ticks(c.tick_t, step), [len(r) for r in c.tick_rows])
    rows = c.all_rows[kept] if len(c.all_rows) else c.all_rows
    order = np.argsort(rows["id"], kind="stable")  # ticks are in time order: stable keeps each path in order
    ids = rows["id"][order]
    xyz = np.column_stack([rows["x"], rows["y"], rows["z"]])[order].astype(np.float64)
    cuts = np.flatnonzero(np.diff(ids)) + 1
    path = {int(seg_ids[0]): seg for seg_ids, seg in zip(np.split(ids, cuts), np.split(xyz, cuts)) if len(seg_ids)}
    for t, i, burst, landing, n_col, _ in c.deposits:
        parts = ([np.array([start[i]])] if i in start else []) + [path.get(i, np.empty((0, 3))), np.array([landing])]
        points = np.concatenate(parts)
        rec.set_time(TIMELINE, duration=t)
        rec.log(f"world/trajectories/{i}", rr.LineStrips3D([points], radii=0.05, colors=_colours(np.array([n_col])),
                                                            class_ids=[burst]))


def _log_events(rec, c: _Collected) -> None:
    if c.collisions:
        t = [e[0] for e in c.collisions]
        rec.send_columns("world/collisions", indexes=_times(t), columns=rr.Points3D.columns(
            positions=np.array([e[3] for e in c.collisions]), radii=np.full(len(t), 1.5),
            colors=np.tile(FLASH_RGBA, (len(t), 1)).astype(np.uint8)).partition([1] * len(t)))
        text = [f"collision {i}-{j} at ({p[0]:.1f}, {p[1]:.1f}, {p[2]:.1f}) m, normal speed {u:.2f} m/s"
                for _, i, j, p, u in c.collisions]
        rec.send_columns("log/collisions", indexes=_times(t),
                         columns=rr.TextLog.columns(text=text, level=["INFO"] * len(t)))
        rec.send_columns("stats/collisions", indexes=_times(t),
                         columns=rr.Scalars.columns(scalars=np.arange(1, len(t) + 1)))
    if c.deposits:
        t = np.array([e[0] for e in c.deposits])
        rec.send_columns("stats/deposits", indexes=_times(t),
                         columns=rr.Scalars.columns(scalars=np.arange(1, len(t) + 1)))
        # the cumulative deposit field, re-logged at DEPOSIT_RATE_HZ and after the last landing
        xyz = np.array([e[3] for e in c.deposits])
        colours = _colours(np.array([e[4] for e in c.deposits]))
        radii = 0.5 * np.array([e[5] for e in c.deposits])
        grid = np.arange(t[0], t[-1], 1.0 / DEPOSIT_RATE_HZ)
        stamps = np.append(grid, t[-1])
        counts = np.searchsorted(t, stamps, side="right")
        keep = np.flatnonzero(np.diff(np.concatenate([[0], counts])) > 0)
        stamps, counts = stamps[keep], counts[keep]
        idx = np.concatenate([np.arange(n) for n in counts])
        rec.send_columns("world/deposits", indexes=_times(stamps), columns=rr.Points3D.columns(
            positions=xyz[idx], radii=radii[idx], colors=colours[idx]).partition(counts.tolist()))


def _log_static(rec, c: _Collected) -> None:
    scene = c.scene or {}
    ground = float((scene.get("ground") or {}).get("z", 0.0))
    sigma = float((scene.get("vent") or {}).get("offset_sigma", 10.0))
    angle = np.linspace(0.0, 2.0 * np.pi, 65)
    ring = np.column_stack([sigma * np.cos(angle), sigma * np.sin(angle), np.full_like(angle, ground)])
    rec.log("world/vent", rr.LineStrips3D([ring], colors=[(200, 60, 30)], labels=["vent (1 sigma)"]), static=True)
    if scene:
        rec.log("scene", rr.TextDocument(yaml.safe_dump(scene, sort_keys=False), media_type="text/plain"),
                static=True)


def _log_images(rec, c: _Collected) -> None:
    """Frames as depth images with a colormap; `meter` makes the viewer read the values in kelvin."""
    sensor = ((c.scene or {}).get("camera") or {}).get("sensor") or {}
    for topic, frames in c.images.items():
        entity = "thermal/" + topic.strip("/").replace("/", "_")
        for t, frame in frames:
            per_kelvin = 1.0 / float(sensor.get("kelvin_per_count", 0.04)) if frame.dtype == np.uint16 else 1.0
            rec.set_time(TIMELINE, duration=t)
            rec.log(entity, rr.DepthImage(frame, meter=per_kelvin, colormap="inferno"))


VIEWER_SCHEMES = {"rerun+http": False, "rerun+https": True, "rerun": True}  # scheme: TLS
VIEWER_TIMEOUT_S = 10.0


def check_viewer(url: str, timeout: float) -> None:
    """A Rerun viewer (its gRPC server) answers at ``url`` within ``timeout`` s, or RecordingError.

    The Rerun SDK raises a RuntimeError for a malformed URL, retries a dead one for seconds before it
    raises one, and waits forever (in flush and disconnect) on a port that accepts and stays silent:
    so the URL is checked here, and the server must answer an HTTP/2 connection preface (gRPC's
    transport) before anything is converted or streamed."""
    from urllib.parse import urlsplit

    from ..network import http2_answers, within

    example = "expected a viewer URL such as rerun+http://127.0.0.1:9876/proxy"
    parts = urlsplit(url)
    try:
        port = parts.port
    except ValueError as e:
        raise RecordingError(f"--connect {url!r}: {e}; {example}") from None
    if parts.scheme not in VIEWER_SCHEMES or not parts.hostname or parts.path.rstrip("/") != "/proxy":
        raise RecordingError(f"--connect {url!r}: {example} (scheme rerun+http, rerun+https or rerun; "
                             "path /proxy)")
    tls = VIEWER_SCHEMES[parts.scheme]
    try:
        answered = within(timeout, http2_answers, parts.hostname, (443 if tls else 80) if port is None else port,
                          tls, timeout)
    except TimeoutError:
        raise RecordingError(f"no Rerun viewer answered at {url} within {timeout:g} s") from None
    except OSError as e:
        raise RecordingError(f"cannot reach a Rerun viewer at {url} ({type(e).__name__}: "
                             f"{str(e).strip() or 'no reason given'})") from None
    if not answered:
        raise RecordingError(f"{url} is not a Rerun viewer: it does not answer as a gRPC (HTTP/2) server")


def export_rrd(source, target=None, spawn: bool = False, connect: str | None = None, allow_damaged: bool = False,
               warn=None, trajectory_step: float = 0.0) -> dict:
    """Convert the recording ``source`` (a path, or an OutputFile still being written); write ``target``
    (a path, or an OutputFile its command commits) and/or stream to a viewer. A damaged or incomplete
    recording is refused unless ``allow_damaged`` (then ``warn`` hears about it, and the .rrd holds a
    ``problem`` note). ``trajectory_step`` > 0 draws trajectories through one state tick per that many
    sim seconds. Returns counts of what was logged."""
    if target is None and not spawn and connect is None:
        raise RecordingError("nothing to do: give an output .rrd file, --spawn or --connect")
    if connect is not None:
        check_viewer(connect, VIEWER_TIMEOUT_S)
    stem = (source.target if isinstance(source, OutputFile) else Path(source)).stem
    with open_recording(source.path if isinstance(source, OutputFile) else source, allow_damaged, warn) as recording:
        c = _collect(recording)
        problem = recording.trouble
        note = f"{recording.path} is {problem}: {recording.missing_note()}" if problem else None
    name = (c.scene or {}).get("name", stem)
    rec = rr.RecordingStream("ballistic_sim", recording_id=f"{name}-{stem}")
    bp = blueprint(bool(c.images))
    stream = None
    if target is not None:
        stream = rec.binary_stream()  # the bytes come back here and are written as every output is
        rec.send_blueprint(bp, make_active=False, make_default=True)
    elif spawn:
        rec.spawn(default_blueprint=bp)
    else:
        rec.connect_grpc(connect, default_blueprint=bp)
    rec.set_time(TIMELINE, duration=0.0)
    if note:
        rec.log("problem", rr.TextDocument(note, media_type="text/plain"), static=True)
    _log_static(rec, c)
    _log_bombs(rec, c)
    _log_events(rec, c)
    _log_trajectories(rec, c, trajectory_step)
    _log_images(rec, c)
    try:
        rec.flush()
        if stream is not None:
            data = stream.read() or b""
        rec.disconnect()
    except RuntimeError as e:  # the viewer answered the check, then went away (the SDK's own error)
        raise RecordingError(f"streaming to {connect or 'the viewer'} failed: {str(e).strip()}") from None
    if stream is not None:
        with output_file(target, "rrd") as out:
            out.write_bytes(data + (stream.read(flush=False) or b""))
    return {"ticks": len(c.tick_t), "collisions": len(c.collisions), "deposits": len(c.deposits),
            "images": sum(len(f) for f in c.images.values()), "problem": problem}
