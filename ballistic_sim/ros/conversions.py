"""Engine records -> ROS 2 messages. Thin and stateless apart from the marker bookkeeping."""
from __future__ import annotations

import math

import numpy as np
from builtin_interfaces.msg import Time
from geometry_msgs.msg import Point, Vector3
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import CameraInfo, Image, PointCloud2, PointField
from std_msgs.msg import ColorRGBA, Header
from visualization_msgs.msg import Marker, MarkerArray

from ballistic_sim_msgs.msg import Burst, Collision, Deposit

from ..physics.engine import BurstEvent, CollisionEvent, DepositEvent
from ..physics.sampling import InitialState
from ..physics.timeline import StateTick


def to_time(t: float) -> Time:
    """Sim seconds -> builtin_interfaces/Time, rounded to the nearest nanosecond."""
    if not (t >= 0.0 and math.isfinite(t)):
        raise ValueError(f"sim time must be finite and >= 0, got {t!r}")
    sec = math.floor(t)
    nanosec = round((t - sec) * 1e9)
    if nanosec >= 1_000_000_000:
        sec, nanosec = sec + 1, nanosec - 1_000_000_000
    return Time(sec=int(sec), nanosec=int(nanosec))


def to_ns(t: float) -> int:
    """Sim seconds -> integer nanoseconds of the stamp (an MCAP log time)."""
    stamp = to_time(t)
    return stamp.sec * 1_000_000_000 + stamp.nanosec


def to_seconds(stamp: Time) -> float:
    return stamp.sec + stamp.nanosec * 1e-9


def header(t: float, frame_id: str) -> Header:
    return Header(stamp=to_time(t), frame_id=frame_id)


def clock(t: float) -> Clock:
    return Clock(clock=to_time(t))


def _point(p) -> Point:
    return Point(x=float(p[0]), y=float(p[1]), z=float(p[2]))


def _vector(v) -> Vector3:
    return Vector3(x=float(v[0]), y=float(v[1]), z=float(v[2]))


def burst_msg(event: BurstEvent, initial: InitialState, frame_id: str) -> Burst:
    ids = event.ids
    return Burst(
        header=header(event.t, frame_id), burst=int(event.burst), ids=ids.astype(np.uint32).tolist(),
        positions=[_point(p) for p in initial.position[ids]],
        velocities=[_vector(v) for v in initial.velocity[ids]],
        diameters=initial.diameter[ids].tolist(), densities=initial.density[ids].tolist(),
        masses=initial.mass[ids].tolist(),
    )


def collision_msg(event: CollisionEvent, frame_id: str) -> Collision:
    return Collision(
        header=header(event.t, frame_id), i=event.i, j=event.j, point=_point(event.point),
        normal=_vector(event.normal), normal_speed=event.normal_speed, energy_lost=event.energy_lost,
        restitution=event.restitution, same_burst=event.same_burst,
        velocity_before_i=_vector(event.velocity_before_i), velocity_before_j=_vector(event.velocity_before_j),
        velocity_after_i=_vector(event.velocity_i), velocity_after_j=_vector(event.velocity_j),
    )


def deposit_msg(event: DepositEvent, initial: InitialState, n_collisions: int, frame_id: str) -> Deposit:
    i = event.id
    mass = float(initial.mass[i])
    speed = float(np.linalg.norm(event.velocity))
    return Deposit(
        header=header(event.t, frame_id), id=i, burst=int(initial.burst[i]),
        position=_point(event.position), velocity=_vector(event.velocity),
        diameter=float(initial.diameter[i]), mass=mass, impact_speed=speed,
        impact_energy=0.5 * mass * speed * speed, distance=float(math.hypot(event.position[0], event.position[1])),
        n_collisions=int(n_collisions), t_eject=float(initial.t_eject[i]),
    )


# -- PointCloud2 ----------------------------------------------------------------------------------
# float32 like every point cloud RViz and Foxglove draw (exact float64 states are on the event topics).
CLOUD_FIELDS = (("x", np.float32), ("y", np.float32), ("z", np.float32), ("vx", np.float32),
                ("vy", np.float32), ("vz", np.float32), ("radius", np.float32), ("mass", np.float32),
                ("id", np.uint32), ("burst", np.uint32), ("collisions", np.uint32))
CLOUD_DTYPE = np.dtype(list(CLOUD_FIELDS))
_DATATYPE = {np.dtype(np.float32): PointField.FLOAT32, np.dtype(np.uint32): PointField.UINT32}


def cloud_fields() -> list[PointField]:
    return [PointField(name=name, offset=CLOUD_DTYPE.fields[name][1], datatype=_DATATYPE[np.dtype(t)], count=1)
            for name, t in CLOUD_FIELDS]


def point_cloud(tick: StateTick, initial: InitialState, n_collisions: np.ndarray, frame_id: str) -> PointCloud2:
    """All airborne bombs at the tick, filled column by column from numpy (no per-point Python)."""
    ids = tick.ids
    rows = np.empty(len(ids), dtype=CLOUD_DTYPE)
    for k, name in enumerate(("x", "y", "z")):
        rows[name] = tick.position[:, k]
        rows["v" + name] = tick.velocity[:, k]
    rows["radius"] = 0.5 * initial.diameter[ids]
    rows["mass"] = initial.mass[ids]
    rows["id"] = ids
    rows["burst"] = initial.burst[ids]
    rows["collisions"] = n_collisions[ids]
    msg = PointCloud2(header=header(tick.t, frame_id), height=1, width=len(ids), fields=cloud_fields(),
                      is_bigendian=False, point_step=CLOUD_DTYPE.itemsize,
                      row_step=CLOUD_DTYPE.itemsize * len(ids), is_dense=True)
    msg.data = rows.tobytes()
    return msg


def cloud_to_array(msg: PointCloud2) -> np.ndarray:
    """Inverse of point_cloud, for subscribers and tests."""
    return np.frombuffer(bytes(msg.data), dtype=CLOUD_DTYPE, count=msg.width * msg.height)


# -- thermal camera ---------------------------------------------------------------------------------
THERMAL_FRAME_ID = "thermal_optical"  # the camera's optical frame (z forward, x right, y down)
IMAGE_DTYPES = {"16UC1": np.dtype("<u2"), "mono16": np.dtype("<u2"), "32FC1": np.dtype("<f4"),
                "mono8": np.dtype("u1")}


def image_msg(t: float, image: np.ndarray, encoding: str, frame_id: str = THERMAL_FRAME_ID) -> Image:
    """A 16UC1 (counts) or 32FC1 (kelvin) frame; little-endian, rows contiguous."""
    image = np.ascontiguousarray(image, dtype=IMAGE_DTYPES[encoding])
    h, w = image.shape
    msg = Image(header=header(t, frame_id), height=h, width=w, encoding=encoding, is_bigendian=0,
                step=w * image.itemsize)
    msg.data = image.tobytes()
    return msg


def camera_info_msg(t: float, info, frame_id: str = THERMAL_FRAME_ID) -> CameraInfo:
    """sensor_msgs/CameraInfo from an observation.camera_info.CameraInfo."""
    return CameraInfo(header=header(t, frame_id), height=info.height, width=info.width,
                      distortion_model=info.distortion_model, d=[float(x) for x in info.D],
                      k=[float(x) for x in info.K], r=[float(x) for x in info.R], p=[float(x) for x in info.P])


def image_to_array(msg: Image) -> np.ndarray:
    """Inverse of image_msg, for any row step and byte order; ValueError for a non-thermal encoding."""
    dtype = IMAGE_DTYPES.get(msg.encoding)
    if dtype is None:
        raise ValueError(f"image encoding {msg.encoding!r} is not supported ({', '.join(IMAGE_DTYPES)})")
    if msg.is_bigendian:
        dtype = dtype.newbyteorder(">")
    row = msg.width * dtype.itemsize
    if msg.step < row or len(msg.data) < msg.step * msg.height:
        raise ValueError(f"image {msg.width} x {msg.height} {msg.encoding} with step {msg.step} does not fit "
                         f"its {len(msg.data)} bytes")
    raw = np.frombuffer(bytes(msg.data), dtype=np.uint8)[: msg.step * msg.height].reshape(msg.height, msg.step)
    a = np.ascontiguousarray(raw[:, :row]).view(dtype).reshape(msg.height, msg.width)
    return a.astype(dtype.newbyteorder("="))


# -- markers ----------------------------------------------------------------------------------------
def collision_colour(n: int) -> ColorRGBA:
    """Orange for a bomb that never collided, through red to magenta after 4+ collisions."""
    k = min(n, 4) / 4.0
    return ColorRGBA(r=1.0, g=0.55 * (1.0 - k), b=0.8 * k, a=1.0)


COLOURS = [collision_colour(n) for n in range(5)]  # shared, immutable in practice
FLASH = ColorRGBA(r=1.0, g=1.0, b=0.6, a=0.8)


class MarkerBook:
    """Builds MarkerArrays for RViz/Foxglove.

    - ns 'bombs': airborne bombs as SPHERE_LISTs, one per diameter class (id = class; the class's
      geometric-mean diameter is the sphere size, within a factor 2**(1/4) of every member's), points
      coloured by collision count. A class that empties is DELETEd, so nothing outlives its bombs.
    - ns 'collisions': one short-lived sphere per collision (id = collision number, with a lifetime).
    - ns 'deposits': one SPHERE_LIST per tick at which bombs landed (id = batch number), holding only
      those bombs; markers without lifetime stay, so the viewer shows them all while each is sent once
      (resending the whole growing list made markers the largest part of a recording).
    One sphere message per bomb would cost ~20 us each in rclpy, far too slow at 50 Hz for 2000 bombs.
    A new eruption starts with `delete_all()` and a new book.
    """

    FLASH_LIFETIME_S = 0.3
    CLASSES_PER_OCTAVE = 4

    def __init__(self, initial: InitialState, frame_id: str):
        self.initial = initial
        self.frame_id = frame_id
        step = 1.0 / self.CLASSES_PER_OCTAVE
        self._class = np.floor(np.log2(initial.diameter) / step).astype(np.int64)
        self._class_diameter = {int(c): float(2.0 ** ((c + 0.5) * step)) for c in np.unique(self._class)}
        self._shown: set[int] = set()
        self._landed: list[DepositEvent] = []
        self._flashes: list[CollisionEvent] = []
        self._deposit_batches = 0
        self._collision_count = 0

    def on_event(self, event) -> None:
        if isinstance(event, DepositEvent):
            self._landed.append(event)
        elif isinstance(event, CollisionEvent):
            self._flashes.append(event)

    def _marker(self, t, ns, ident, kind, diameter=1.0, position=(0.0, 0.0, 0.0), colour=None) -> Marker:
        m = Marker(header=header(t, self.frame_id), ns=ns, id=int(ident), type=kind, action=Marker.ADD)
        m.pose.position = _point(position)
        m.pose.orientation.w = 1.0
        m.scale = Vector3(x=float(diameter), y=float(diameter), z=float(diameter))
        m.color = colour or COLOURS[0]
        return m

    def tick(self, tick: StateTick, n_collisions: np.ndarray) -> MarkerArray:
        t = tick.t
        markers = []
        classes = self._class[tick.ids]
        shade = np.minimum(n_collisions[tick.ids], 4).tolist()
        present = set()
        for c in np.unique(classes).tolist():
            rows = np.flatnonzero(classes == c)
            m = self._marker(t, "bombs", c, Marker.SPHERE_LIST, self._class_diameter[c])
            m.points = [Point(x=x, y=y, z=z) for x, y, z in tick.position[rows].tolist()]
            m.colors = [COLOURS[shade[r]] for r in rows.tolist()]
            markers.append(m)
            present.add(c)
        for c in sorted(self._shown - present):
            gone = Marker(header=header(t, self.frame_id), ns="bombs", id=c, action=Marker.DELETE)
            markers.append(gone)
        self._shown = present
        if self._landed:
            m = self._marker(t, "deposits", self._deposit_batches, Marker.SPHERE_LIST, 0.5)
            m.points = [_point(e.position) for e in self._landed]
            m.colors = [COLOURS[min(int(n_collisions[e.id]), 4)] for e in self._landed]
            markers.append(m)
            self._deposit_batches += 1
        for e in self._flashes:
            d = self.initial.diameter
            m = self._marker(t, "collisions", self._collision_count, Marker.SPHERE, 2.0 * (d[e.i] + d[e.j]),
                             e.point, FLASH)
            sec = int(self.FLASH_LIFETIME_S)
            m.lifetime.sec, m.lifetime.nanosec = sec, int(round((self.FLASH_LIFETIME_S - sec) * 1e9))
            markers.append(m)
            self._collision_count += 1
        self._landed.clear()
        self._flashes.clear()
        return MarkerArray(markers=markers)


def delete_all(t: float, frame_id: str) -> MarkerArray:
    return MarkerArray(markers=[Marker(header=header(t, frame_id), action=Marker.DELETEALL)])
