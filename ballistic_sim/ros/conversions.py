"""Engine records -> ROS 2 message objects (rclpy): the reference the CDR bytes of ``wire`` are tested
against, and the builders for small tools. The stream itself publishes and records ``wire``'s bytes."""
from __future__ import annotations

import numpy as np
from builtin_interfaces.msg import Time
from geometry_msgs.msg import Point, Vector3
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import CameraInfo, Image, PointCloud2, PointField
from std_msgs.msg import ColorRGBA, Header
from visualization_msgs.msg import Marker, MarkerArray

from ballistic_sim_msgs.msg import Burst, Collision, Collisions, Deposit, Deposits

from ..physics.engine import BurstEvent, CollisionEvent, DepositEvent
from ..physics.sampling import InitialState
from ..physics.timeline import StateTick
from . import markers
from .wire import CLOUD_DTYPE, CLOUD_FIELDS, IMAGE_DTYPES, IMPACT_FIELDS, THERMAL_FRAME_ID, impact, stamp

__all__ = ["CLOUD_DTYPE", "CLOUD_FIELDS", "IMAGE_DTYPES", "to_time", "to_ns", "to_seconds", "header",
           "clock", "burst_msg", "collision_msg", "deposit_msg", "collisions_msg", "deposits_msg", "point_cloud",
           "cloud_to_array", "image_msg",
           "camera_info_msg", "image_to_array", "marker_array", "delete_all", "THERMAL_FRAME_ID"]


def to_time(t: float) -> Time:
    """Sim seconds -> builtin_interfaces/Time, rounded to the nearest nanosecond."""
    sec, nanosec = stamp(t)
    return Time(sec=sec, nanosec=nanosec)


def to_ns(t: float) -> int:
    """Sim seconds -> integer nanoseconds of the stamp (an MCAP log time)."""
    sec, nanosec = stamp(t)
    return sec * 1_000_000_000 + nanosec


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
    return Deposit(header=header(event.t, frame_id), id=event.id, position=_point(event.position),
                   velocity=_vector(event.velocity), n_collisions=int(n_collisions),
                   **dict(zip(IMPACT_FIELDS, impact(event, initial))))


def collisions_msg(t: float, events: list[CollisionEvent], frame_id: str) -> Collisions:
    return Collisions(header=header(t, frame_id), collisions=[collision_msg(e, frame_id) for e in events])


def deposits_msg(t: float, landings: list[tuple[DepositEvent, int]], initial: InitialState, frame_id: str) -> Deposits:
    """``landings``: (event, the bomb's collision count)."""
    return Deposits(header=header(t, frame_id), deposits=[deposit_msg(e, initial, n, frame_id) for e, n in landings])


# -- PointCloud2 ----------------------------------------------------------------------------------
_DATATYPE = {np.dtype(np.float32): PointField.FLOAT32, np.dtype(np.uint32): PointField.UINT32}


def cloud_fields() -> list[PointField]:
    return [PointField(name=name, offset=CLOUD_DTYPE.fields[name][1], datatype=_DATATYPE[np.dtype(t)], count=1)
            for name, t in CLOUD_FIELDS]


def cloud_rows(tick: StateTick, initial: InitialState, n_collisions: np.ndarray) -> np.ndarray:
    """The rows of a tick's cloud, field by field (the reference for ``wire.cloud_rows``)."""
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
    return rows


def point_cloud(tick: StateTick, initial: InitialState, n_collisions: np.ndarray, frame_id: str) -> PointCloud2:
    """All airborne bombs at the tick."""
    rows = cloud_rows(tick, initial, n_collisions)
    msg = PointCloud2(header=header(tick.t, frame_id), height=1, width=len(rows), fields=cloud_fields(),
                      is_bigendian=False, point_step=CLOUD_DTYPE.itemsize,
                      row_step=CLOUD_DTYPE.itemsize * len(rows), is_dense=True)
    msg.data = rows.tobytes()
    return msg


def cloud_to_array(msg: PointCloud2) -> np.ndarray:
    """Inverse of point_cloud, for subscribers and tests."""
    return np.frombuffer(bytes(msg.data), dtype=CLOUD_DTYPE, count=msg.width * msg.height)


# -- thermal camera ---------------------------------------------------------------------------------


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
def marker_array(t: float, frame_id: str, markers) -> MarkerArray:
    """visualization_msgs/MarkerArray of ``markers.MarkerSpec``s, all stamped ``t``."""
    out = []
    for spec in markers:
        m = Marker(header=header(t, frame_id), ns=spec.ns, id=int(spec.id), type=spec.type, action=spec.action)
        m.pose.position = _point(spec.position)
        m.scale = _vector((spec.scale,) * 3)
        m.color = ColorRGBA(**dict(zip("rgba", (float(c) for c in spec.colour))))
        m.lifetime.sec, m.lifetime.nanosec = spec.lifetime
        if spec.points is not None:
            m.points = [Point(x=x, y=y, z=z) for x, y, z in spec.points.tolist()]
        if spec.colours is not None:
            m.colors = [ColorRGBA(r=r, g=g, b=b, a=a) for r, g, b, a in spec.colours.tolist()]
        out.append(m)
    return MarkerArray(markers=out)


def delete_all(t: float, frame_id: str) -> MarkerArray:
    return marker_array(t, frame_id, markers.delete_all())
