"""The eruption's messages as CDR bytes, built straight from numpy arrays (no ROS message objects).

One encoder for every sink: the eruption node publishes these bytes (rclpy's ``Publisher.publish``
takes serialised bytes) and the offline recorder writes them into MCAP, so a recording made through
DDS and one made offline carry the same payloads, byte for byte. A MarkerArray of 2e4 bombs built
as one rclpy ``Point`` object per bomb took tens of milliseconds; here the points are one
``memoryview`` of the position array, copied once into the message.

The format is what rmw_fastrtps puts on the wire: a 4-byte encapsulation header (little-endian plain
CDR, ``00 01 00 00``), then the fields in .msg order, each primitive aligned to its own size (at most
8) counted from the end of that header; a sequence is a uint32 count then its elements (no
alignment for an empty one); a string is a uint32 length counting a terminating NUL; the message ends
padded to a multiple of 4 bytes, as a DDS reader receives it. Padding bytes are zero (rclpy's own
serialiser leaves them uninitialised, and leaves the end unpadded). ``conversions`` builds the same messages
as rclpy objects, the reference ``tests/test_wire.py`` decodes these bytes against (rclpy, rosbags
and mcap-ros2-support), field for field.
"""
from __future__ import annotations

import functools
import math
import re
import struct

import numpy as np

ENCAPSULATION = b"\x00\x01\x00\x00"  # CDR_LE, no options
_SIZES = {"s": 1, "?": 1, "B": 1, "b": 1, "H": 2, "h": 2, "I": 4, "i": 4, "f": 4, "Q": 8, "q": 8, "d": 8}
_ZEROS = bytes(8)
_TOKEN = re.compile(r"(\d*)([s?BbHhIifQqd])")


@functools.cache
def _layout(fmt: str, phase: int) -> struct.Struct:
    """A little-endian Struct for the primitives ``fmt`` (e.g. '2I9d?12d'; '5s': 5 bytes) written at an
    offset of ``phase`` modulo 8, with CDR's alignment padding between them as pad bytes (zero)."""
    out, offset = [], phase
    for count, code in _TOKEN.findall(fmt):
        size, n = _SIZES[code], int(count or 1)
        pad = -offset % size
        out.append(f"{pad}x{n}{code}")
        offset += pad + n * size
    return struct.Struct("<" + "".join(out))


_NUMPY_CODES = {"?": "?", "B": "u1", "b": "i1", "H": "<u2", "h": "<i2", "I": "<u4", "i": "<i4", "f": "<f4",
                "Q": "<u8", "q": "<i8", "d": "<f8"}


@functools.cache
def _record_dtype(fmt: str, pad: int = 0) -> np.dtype:
    """The numpy record of a little-endian struct format: one field per value ``pack`` takes (``f0``,
    ``f1``, ...), at the struct's offsets; pad bytes (and ``pad`` more at the end) are not fields (zero
    in a zeroed array)."""
    names, formats, offsets, offset = [], [], [], 0
    for count, code in re.findall(r"(\d*)([xs?BbHhIifQqd])", fmt):
        n = int(count or 1)
        if code == "x":
            offset += n
            continue
        for _ in range(1 if code == "s" else n):
            names.append(f"f{len(names)}")
            formats.append(f"S{n}" if code == "s" else _NUMPY_CODES[code])
            offsets.append(offset)
            offset += n if code == "s" else _SIZES[code]
    return np.dtype({"names": names, "formats": formats, "offsets": offsets, "itemsize": struct.calcsize(fmt) + pad})


def pack_many(layout: struct.Struct, n: int, *columns, pad: int = 0) -> list[bytes]:
    """``[layout.pack(*values) + bytes(pad) for values in zip(*columns)]`` as one array: each column an
    array of ``n`` values (or one value for all), or a 2-D array standing for as many consecutive
    values as it has columns."""
    data, size = _records(layout, n, *columns, pad=pad).tobytes(), layout.size + pad
    return [data[i:i + size] for i in range(0, len(data), size)]


def _records(layout: struct.Struct, n: int, *columns, pad: int = 0) -> np.ndarray:
    """``pack_many``'s records as one array (``n`` of them, each ``layout.size + pad`` bytes)."""
    dtype = _record_dtype(layout.format, pad)
    records = np.zeros(n, dtype)
    names = iter(dtype.names)
    for column in columns:
        column = np.asarray(column)
        for part in (column.T if column.ndim == 2 else (column,)):
            records[next(names)] = part
    if next(names, None) is not None:
        raise ValueError(f"{layout.format}: fewer values than fields")
    return records


class CdrWriter:
    """Appends fields to one CDR message; ``bytes()`` returns it with the encapsulation header.

    ``phase`` starts the writer at that offset modulo 8, so that a part written on its own (a
    constant tail, cached) can be spliced with ``raw`` into a message at the same phase."""

    __slots__ = ("_parts", "_offset")

    def __init__(self, phase: int = 0):
        self._parts: list = []
        self._offset = phase

    @property
    def phase(self) -> int:
        return self._offset % 8

    def align(self, size: int) -> None:
        pad = -self._offset % size
        if pad:
            self._parts.append(_ZEROS[:pad])
            self._offset += pad

    def put(self, fmt: str, *values) -> "CdrWriter":
        """Primitives in struct notation, each aligned, e.g. ``put('iI', sec, nanosec)``, ``put('2I9d?', ...)``."""
        st = _layout(fmt, self._offset & 7)
        self._parts.append(st.pack(*values))
        self._offset += st.size
        return self

    def string(self, text: str) -> "CdrWriter":
        data = text.encode() + b"\x00"
        self.put("I", len(data))
        self._parts.append(data)
        self._offset += len(data)
        return self

    def array(self, values: np.ndarray, count: bool = True) -> "CdrWriter":
        """A sequence (``count``: with its uint32 length, the first axis of ``values``) or a fixed-size
        array, of primitives or of structs of one primitive type (Point: (N, 3) float64). Elements are
        aligned to their primitive's size; nothing is aligned for no elements."""
        values = np.ascontiguousarray(values)
        if values.dtype.byteorder == ">":
            values = values.astype(values.dtype.newbyteorder("<"))
        if count:
            self.put("I", len(values))
        if values.size:
            self.align(values.dtype.itemsize)
            view = memoryview(values).cast("B")
            self._parts.append(view)
            self._offset += view.nbytes
        return self

    def raw(self, data: bytes, phase: int) -> "CdrWriter":
        """Splice bytes encoded by a writer started at ``phase``, which must be this writer's phase."""
        if phase != self.phase:
            raise ValueError(f"CDR part encoded at phase {phase} spliced at phase {self.phase}")
        self._parts.append(data)
        self._offset += len(data)
        return self

    def header(self, t: float, frame_id: str) -> "CdrWriter":
        return self.put("iI", *stamp(t)).string(frame_id)

    def body(self) -> bytes:
        return b"".join(self._parts)

    def bytes(self) -> bytes:
        """The message, zero-padded to a multiple of 4 bytes as DDS delivers it (RTPS aligns each
        submessage to 4 and readers get the padding as part of the payload)."""
        self.align(4)
        return b"".join((ENCAPSULATION, *self._parts))


def stamp(t: float) -> tuple[int, int]:
    """Sim seconds -> (sec, nanosec) of a builtin_interfaces/Time, rounded to the nearest nanosecond."""
    if not (t >= 0.0 and math.isfinite(t)):
        raise ValueError(f"sim time must be finite and >= 0, got {t!r}")
    sec = math.floor(t)
    nanosec = round((t - sec) * 1e9)
    if nanosec >= 1_000_000_000:
        sec, nanosec = sec + 1, nanosec - 1_000_000_000
    return int(sec), int(nanosec)


def stamps(t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``stamp`` of each time (the same arithmetic: floor, round half to even, carry)."""
    t = np.asarray(t, float)
    bad = ~((t >= 0.0) & np.isfinite(t))
    if bad.any():
        stamp(float(t[bad][0]))  # raises
    sec = np.floor(t)
    nanosec = np.rint((t - sec) * 1e9)
    carry = nanosec >= 1e9
    sec[carry] += 1.0
    nanosec[carry] -= 1e9
    return sec.astype(np.int64), nanosec.astype(np.int64)


def _constant(build, phase: int) -> bytes:
    w = CdrWriter(phase)
    build(w)
    return w.body()


class BombTable:
    """The per-bomb constants the messages carry, as InitialState names them, computed once per
    eruption (InitialState computes ``mass`` and ``t_eject`` afresh on every access: O(N) per deposit).
    ``cloud_constants``: each bomb's constant cloud fields (radius, mass, id, burst: 4 x 32 bits) as one
    16-byte item, so that a tick gathers them with one take instead of four."""

    def __init__(self, initial):
        self.burst, self.position, self.velocity = initial.burst, initial.position, initial.velocity
        self.diameter, self.density = initial.diameter, initial.density
        self.mass, self.t_eject = initial.mass, initial.t_eject
        constants = np.empty((len(self.burst), 4), "<u4")
        constants.view("<f4")[:, :2] = np.column_stack([0.5 * self.diameter, self.mass])
        constants[:, 2] = np.arange(len(self.burst))
        constants[:, 3] = self.burst
        self.cloud_constants = constants.view("V16").reshape(len(constants))

    def __len__(self) -> int:
        return len(self.burst)


# -- small messages ---------------------------------------------------------------------------------
@functools.cache
def _stamped_layout(frame_id: str, fmt: str) -> tuple[struct.Struct, bytes]:
    """A whole message of fixed size as one Struct: encapsulation, a std_msgs/Header with this
    ``frame_id``, the primitives ``fmt``, the end padding (one pack per event message); and the frame_id
    as the string field's bytes."""
    frame = frame_id.encode() + b"\x00"
    body = _layout(f"iII{len(frame)}s{fmt}", 0)
    return struct.Struct("<4s" + body.format.lstrip("<") + f"{-body.size % 4}x"), frame


def _stamped(fmt: str, t: float, frame_id: str, *values) -> bytes:
    layout, frame = _stamped_layout(frame_id, fmt)
    return layout.pack(ENCAPSULATION, *stamp(t), len(frame), frame, *values)


_TIME = struct.Struct("<4siI")


def clock(t: float) -> bytes:
    """rosgraph_msgs/Clock."""
    return _TIME.pack(ENCAPSULATION, *stamp(t))


def clocks(t: np.ndarray) -> list[bytes]:
    """``clock`` of each time."""
    return pack_many(_TIME, len(t), ENCAPSULATION, *stamps(t))


def string(text: str) -> bytes:
    """std_msgs/String."""
    return CdrWriter().string(text).bytes()


def burst(event, initial, frame_id: str) -> bytes:
    """ballistic_sim_msgs/Burst: the particles one burst ejects."""
    ids = event.ids
    w = CdrWriter().header(event.t, frame_id).put("I", int(event.burst))
    w.array(ids.astype("<u4")).array(initial.position[ids]).array(initial.velocity[ids])
    return w.array(initial.diameter[ids]).array(initial.density[ids]).array(initial.mass[ids]).bytes()


def collision(event, frame_id: str) -> bytes:
    """ballistic_sim_msgs/Collision."""
    e = event
    return _stamped("2I9d?12d", e.t, frame_id, e.i, e.j, *e.point.tolist(), *e.normal.tolist(), e.normal_speed,
                    e.energy_lost, e.restitution, e.same_burst, *e.velocity_before_i.tolist(),
                    *e.velocity_before_j.tolist(), *e.velocity_i.tolist(), *e.velocity_j.tolist())


def _stamped_many(fmt: str, t: np.ndarray, frame_id: str, *columns) -> list[bytes]:
    layout, frame = _stamped_layout(frame_id, fmt)
    return pack_many(layout, len(t), ENCAPSULATION, *stamps(t), len(frame), frame, *columns)


def _collision_columns(pairs, rows, same_burst) -> tuple:
    from ..physics.compiled import layout as L

    return pairs, rows[:, L.R_POINT:L.R_CR + 1], same_burst, rows[:, L.R_VBEFORE_I:L.R_V_J + 3]


def collisions(t, pairs, rows, same_burst, frame_id: str) -> list[bytes]:
    """``collision`` of each of the compiled engine's collision ``rows`` (layout's R_ columns) with
    its ``pairs`` (i, j), from the arrays."""
    return _stamped_many("2I9d?12d", t, frame_id, *_collision_columns(pairs, rows, same_burst))


def collision_rows(events) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """(t, pairs, rows, same_burst) of CollisionEvents, rows in the compiled engine's R_ columns (the
    ones a message carries): what ``collisions`` and ``collision_batch`` take."""
    from ..physics.compiled import layout as L

    rows = np.zeros((len(events), L.R_V_J + 3))
    for k, e in enumerate(events):
        rows[k, L.R_POINT:L.R_CR + 1] = (*e.point, *e.normal, e.normal_speed, e.energy_lost, e.restitution)
        rows[k, L.R_VBEFORE_I:L.R_V_J + 3] = (*e.velocity_before_i, *e.velocity_before_j, *e.velocity_i,
                                              *e.velocity_j)
    pairs = np.array([(e.i, e.j) for e in events], dtype=np.int64).reshape(-1, 2)
    return (np.array([e.t for e in events], float), pairs, rows,
            np.array([e.same_burst for e in events], dtype=bool))


def _stamped_batches(t, counts, frame_id: str, fmt: str, times, *columns) -> list[bytes]:
    """Batch messages: batch k, at ``t[k]``, is a std_msgs/Header then a sequence of the next
    ``counts[k]`` elements, each a message of one stamped type (a std_msgs/Header at its own time in
    ``times`` and the primitives ``fmt``, as ``_stamped`` packs them), from columns of one value per
    element. CDR aligns each element where the sequence puts it: the first after the count, each later
    one where the one before it ends, at one phase for a type that ends on a float64. So all batches'
    first elements are one record array, all the others another, and each batch is three slices."""
    frame = frame_id.encode() + b"\x00"
    head = _layout(f"4siII{len(frame)}sI", 0)  # encapsulation, header, count: 4-aligned at its end
    element = f"iII{len(frame)}s{fmt}"
    first = _layout(element, (head.size - 4) % 8)
    phase = (head.size - 4 + first.size) % 8
    later = _layout(element, phase)
    if (phase + later.size) % 8 != phase:
        raise AssertionError(f"{element}: elements do not repeat at one phase")
    counts = np.asarray(counts, np.int64)
    starts = np.concatenate([[0], np.cumsum(counts)])
    columns = (*stamps(times), len(frame), frame, *columns)
    nonempty = starts[:-1][counts > 0]
    heads = pack_many(head, len(counts), ENCAPSULATION, *stamps(t), len(frame), frame, counts)
    firsts = _records(first, len(nonempty), *(c if np.ndim(c) == 0 else np.asarray(c)[nonempty] for c in columns))
    rest = _records(later, int(starts[-1]), *columns).tobytes()  # element 0 of each batch unused here
    size, first_bytes, out, k = later.size, firsts.tobytes(), [], 0
    for h, n, start in zip(heads, counts.tolist(), starts[:-1].tolist()):
        if n == 0:
            out.append(h)
            continue
        out.append(b"".join((h, first_bytes[k * first.size:(k + 1) * first.size],
                             rest[(start + 1) * size:(start + n) * size])))
        k += 1
    return out


def collision_batches(t, counts, times, pairs, rows, same_burst, frame_id: str) -> list[bytes]:
    """ballistic_sim_msgs/Collisions: batch k, published at ``t[k]``, holds the next ``counts[k]``
    collisions (``collision`` of each row, as ``collisions`` takes them)."""
    return _stamped_batches(t, counts, frame_id, "2I9d?12d", times, *_collision_columns(pairs, rows, same_burst))


def collision_batch(t: float, times, pairs, rows, same_burst, frame_id: str) -> bytes:
    """One ``collision_batches`` batch holding every row."""
    return collision_batches([t], [len(times)], times, pairs, rows, same_burst, frame_id)[0]


def batch_length(data: bytes) -> int:
    """The number of elements in a batch message's bytes (Collisions, Deposits: a std_msgs/Header then
    the sequence)."""
    (frame_length,) = struct.unpack_from("<I", data, 4 + 8)
    return struct.unpack_from("<I", data, 4 + (12 + frame_length + 3 & ~3))[0]


IMPACT_FIELDS = ("burst", "diameter", "mass", "impact_speed", "impact_energy", "distance", "t_eject")


def impact(event, initial) -> tuple:
    """What a Deposit reports about a landing beyond the event itself, in IMPACT_FIELDS order (shared
    with ``conversions``)."""
    i, p, v = event.id, event.position.tolist(), event.velocity
    mass = float(initial.mass[i])
    speed = math.sqrt(float(v.dot(v)))  # np.linalg.norm's own arithmetic, without its overhead
    return (int(initial.burst[i]), float(initial.diameter[i]), mass, speed, 0.5 * mass * speed * speed,
            math.hypot(p[0], p[1]), float(initial.t_eject[i]))


def deposit(event, initial, n_collisions: int, frame_id: str) -> bytes:
    """ballistic_sim_msgs/Deposit."""
    burst_, *doubles, t_eject = impact(event, initial)
    return _stamped("2I11dId", event.t, frame_id, event.id, burst_, *event.position.tolist(),
                    *event.velocity.tolist(), *doubles, n_collisions, t_eject)


def deposits(t, ids, position, velocity, bombs: "BombTable", n_collisions, frame_id: str) -> list[bytes]:
    """``deposit`` of each landing (bomb ``ids`` at ``position`` with ``velocity``), from the arrays.
    Speed and distance per landing with ``impact``'s own functions (np.dot, math.hypot: a vectorised
    norm may round differently)."""
    return _stamped_many("2I11dId", t, frame_id, *_deposit_columns(ids, position, velocity, bombs, n_collisions))


def _deposit_columns(ids, position, velocity, bombs: "BombTable", n_collisions) -> tuple:
    speed = np.array([math.sqrt(float(v.dot(v))) for v in velocity])
    distance = np.array([math.hypot(x, y) for x, y in position[:, :2].tolist()])
    mass = bombs.mass.take(ids)
    return (ids, bombs.burst.take(ids), position, velocity, bombs.diameter.take(ids), mass, speed,
            0.5 * mass * speed * speed, distance, n_collisions, bombs.t_eject.take(ids))


def deposit_batches(t, counts, times, ids, position, velocity, bombs: "BombTable", n_collisions,
                    frame_id: str) -> list[bytes]:
    """ballistic_sim_msgs/Deposits: batch k, published at ``t[k]``, holds the next ``counts[k]`` landings
    (``deposit`` of each, as ``deposits`` takes them)."""
    return _stamped_batches(t, counts, frame_id, "2I11dId", times,
                            *_deposit_columns(ids, position, velocity, bombs, n_collisions))


def deposit_batch(t: float, times, ids, position, velocity, bombs: "BombTable", n_collisions,
                  frame_id: str) -> bytes:
    """One ``deposit_batches`` batch holding every landing."""
    return deposit_batches([t], [len(times)], times, ids, position, velocity, bombs, n_collisions, frame_id)[0]


# -- PointCloud2 ------------------------------------------------------------------------------------
# float32 like every point cloud RViz and Foxglove draw (exact float64 states are on the event topics).
CLOUD_FIELDS = (("x", np.float32), ("y", np.float32), ("z", np.float32), ("vx", np.float32),
                ("vy", np.float32), ("vz", np.float32), ("radius", np.float32), ("mass", np.float32),
                ("id", np.uint32), ("burst", np.uint32), ("collisions", np.uint32))
CLOUD_DTYPE = np.dtype([(name, np.dtype(t).newbyteorder("<")) for name, t in CLOUD_FIELDS])
POINT_FIELD_DATATYPE = {np.dtype(np.float32): 7, np.dtype(np.uint32): 6}  # sensor_msgs/PointField FLOAT32, UINT32


# CLOUD_DTYPE's bytes as blocks that a tick fills with one assignment each
_CLOUD_BLOCKS = np.dtype([("position", "<f4", (3,)), ("velocity", "<f4", (3,)), ("constants", "V16"),
                          ("collisions", "<u4")])
assert _CLOUD_BLOCKS.itemsize == CLOUD_DTYPE.itemsize and CLOUD_DTYPE.names[6:10] == ("radius", "mass", "id", "burst")


def cloud_rows(tick, bombs: BombTable, n_collisions: np.ndarray) -> np.ndarray:
    """The rows of a tick's cloud (all airborne bombs), a block of columns at a time (what
    ``conversions.cloud_rows`` builds field by field)."""
    return cloud_rows_of(tick.ids, tick.position, tick.velocity, bombs, n_collisions.take(tick.ids))


def cloud_rows_of(ids, position, velocity, bombs: BombTable, n_collisions) -> np.ndarray:
    """Cloud rows of bombs ``ids`` (each row its own bomb's ``n_collisions``): one tick's, or many ticks'
    rows together."""
    rows = np.empty(len(ids), _CLOUD_BLOCKS)
    rows["position"] = position
    rows["velocity"] = velocity
    rows["constants"] = bombs.cloud_constants.take(ids)
    rows["collisions"] = n_collisions
    return rows.view(CLOUD_DTYPE)


def _cloud_fields(w: CdrWriter) -> None:
    w.put("I", len(CLOUD_FIELDS))
    for name, kind in CLOUD_FIELDS:
        w.string(name).put("IBI", CLOUD_DTYPE.fields[name][1], POINT_FIELD_DATATYPE[np.dtype(kind)], 1)


@functools.cache
def _cloud_fields_at(phase: int) -> bytes:
    return _constant(_cloud_fields, phase)


@functools.cache
def _cloud_layout(frame_id: str) -> tuple[struct.Struct, bytes, bytes]:
    """Everything of a PointCloud2 before its data bytes as one Struct (encapsulation, header, height,
    width, the constant fields, is_bigendian, point_step, row_step, the data's count); and the frame id."""
    frame = frame_id.encode() + b"\x00"
    head = _layout(f"iII{len(frame)}s2I", 0)
    fields = _cloud_fields_at(head.size % 8)
    rest = _layout("?3I", (head.size + len(fields)) % 8)
    return struct.Struct(f"<4s{head.format[1:]}{len(fields)}s{rest.format[1:]}"), frame, fields


_DENSE = [b"\x01" + bytes(pad) for pad in range(4)]  # is_dense, then the end padding


def point_cloud(t: float, rows: np.ndarray, frame_id: str) -> bytes:
    """sensor_msgs/PointCloud2 of ``rows`` (CLOUD_DTYPE), one row of ``len(rows)`` points, dense."""
    layout, frame, fields = _cloud_layout(frame_id)
    n, size = len(rows), CLOUD_DTYPE.itemsize * len(rows)
    head = layout.pack(ENCAPSULATION, *stamp(t), len(frame), frame, 1, n, fields, False, CLOUD_DTYPE.itemsize,
                       size, size)
    data = np.ascontiguousarray(rows).view(np.uint8)
    return b"".join((head, data, _DENSE[-(len(head) - len(ENCAPSULATION) + size + 1) % 4]))


# -- thermal camera ---------------------------------------------------------------------------------
THERMAL_FRAME_ID = "thermal_optical"  # the camera's optical frame (z forward, x right, y down)
IMAGE_DTYPES = {"16UC1": np.dtype("<u2"), "mono16": np.dtype("<u2"), "32FC1": np.dtype("<f4"),
                "mono8": np.dtype("u1")}


def image(t: float, pixels: np.ndarray, encoding: str, frame_id: str) -> bytes:
    """sensor_msgs/Image: a 16UC1 (counts) or 32FC1 (kelvin) frame; little-endian, rows contiguous."""
    pixels = np.ascontiguousarray(pixels, dtype=IMAGE_DTYPES[encoding])
    h, w_ = pixels.shape
    w = CdrWriter().header(t, frame_id).put("2I", h, w_).string(encoding).put("BI", 0, w_ * pixels.itemsize)
    return w.array(pixels.reshape(-1).view(np.uint8)).bytes()


def camera_info(t: float, info, frame_id: str) -> bytes:
    """sensor_msgs/CameraInfo from an observation.camera_info.CameraInfo (no binning, full-frame ROI)."""
    return _TIME.pack(ENCAPSULATION, *stamp(t)) + _camera_info_after_stamp(info, frame_id)


@functools.cache
def _camera_info_after_stamp(info, frame_id: str) -> bytes:
    """A CameraInfo's bytes after its stamp, the same for every frame of a camera (the stamp's 8 bytes
    leave them at phase 0)."""
    w = CdrWriter(8).string(frame_id).put("2I", info.height, info.width).string(info.distortion_model)
    w.array(np.asarray(info.D, "<f8"))
    for matrix in (info.K, info.R, info.P):
        w.array(np.asarray(matrix, "<f8"), count=False)
    w.put("6I?", 0, 0, 0, 0, 0, 0, False).align(4)
    return w.body()


# -- markers ----------------------------------------------------------------------------------------
def _marker_tail(w: CdrWriter) -> None:
    """Marker's fields after colors, all empty: texture_resource, texture (CompressedImage),
    uv_coordinates, text, mesh_resource, mesh_file, mesh_use_embedded_materials."""
    w.string("").put("iI", 0, 0).string("").string("").put("I", 0)  # texture: header, format, data
    w.put("I", 0).string("").string("").string("").put("I?", 0, False)


@functools.cache
def _marker_tail_at(phase: int) -> bytes:
    return _constant(_marker_tail, phase)


@functools.cache
def _marker_layout(frame_id: str, ns: str, phase: int, lone: bool) -> tuple[struct.Struct, bytes, bytes, bytes]:
    """A Marker from its header to its points' count as one Struct at ``phase`` (a Marker starts
    aligned to 4), with the frame id and ns as the string fields' bytes. ``lone`` (no points, no
    colours: a DELETE, a collision's SPHERE): the whole Marker is of fixed size, both counts and the
    constant tail in the Struct; else ``tail`` is b"" and the points, colours and tail follow."""
    frame, name = frame_id.encode() + b"\x00", ns.encode() + b"\x00"
    head = f"iII{len(frame)}sI{len(name)}s3i10d4fiI?I"
    if not lone:
        return _layout(head, phase), frame, name, b""
    size = _layout(head + "I", phase).size
    tail = _marker_tail_at((phase + size) % 8)
    return _layout(f"{head}I{len(tail)}s", phase), frame, name, tail


def _marker(w: CdrWriter, t: tuple[int, int], frame_id: str, m) -> None:
    w.align(4)  # a Marker starts with its header's int32
    phase = w.phase
    lone = m.points is None and m.colours is None
    layout, frame, ns, tail = _marker_layout(frame_id, m.ns, phase, lone)
    fixed = (*t, len(frame), frame, len(ns), ns, m.id, m.type, m.action, *m.position, 0.0, 0.0, 0.0, 1.0,  # pose
             m.scale, m.scale, m.scale, *m.colour, *m.lifetime, False)
    if lone:
        w.raw(layout.pack(*fixed, 0, 0, tail), phase)
        return
    points = m.points if m.points is not None else _NO_POINTS
    colours = m.colours if m.colours is not None else _NO_COLOURS
    if len(points) and len(colours) and points.dtype == _F8 and colours.dtype == _F4:
        # a sphere list: every padding is known from the phase, so the parts go in as they are
        pad, count, tail = _list_parts(frame_id, m.ns, phase)
        parts = (layout.pack(*fixed, len(points)), pad, _bytes_of(points), count.pack(len(colours)),
                 _bytes_of(colours), tail)
        w._parts.extend(parts)
        w._offset += sum(map(len, parts))
        return
    w.raw(layout.pack(*fixed, len(points)), phase)
    w.array(points, count=False).array(colours)
    w.raw(_marker_tail_at(w.phase), w.phase)


_NO_POINTS = np.zeros((0, 3))
_NO_COLOURS = np.zeros((0, 4), np.float32)
_F8, _F4 = np.dtype("<f8"), np.dtype("<f4")


def _bytes_of(values: np.ndarray) -> memoryview:
    return memoryview(np.ascontiguousarray(values)).cast("B")


@functools.cache
def _list_parts(frame_id: str, ns: str, phase: int) -> tuple[bytes, struct.Struct, bytes]:
    """What a Marker with points and colours (both non-empty; float64 and float32) has between its
    parts, when it starts at ``phase``: the padding before the points, the colours' count (with its
    alignment), the constant tail; points (24 bytes each) and colours (16) leave the phase as it is."""
    head = _marker_layout(frame_id, ns, phase, False)[0]
    at = phase + head.size
    pad = -at % 8
    count = _layout("I", (at + pad) % 8)
    return bytes(pad), count, _marker_tail_at((at + pad + count.size) % 8)


def _lone_run(w: CdrWriter, t: tuple[int, int], frame_id: str, run: list) -> None:
    """Consecutive lone Markers that differ only in id, position and scale (a tick's collision flashes),
    packed as arrays, one per phase at which they start (a Marker starts at phase 0 or 4); the bytes
    of ``_marker`` for each in turn."""
    m = run[0]
    w.align(4)
    layouts, following = {}, {}
    for phase in (0, 4):
        layout, frame, ns, tail = _marker_layout(frame_id, m.ns, phase, True)
        pad = -(phase + layout.size) % 4  # the next Marker's alignment
        layouts[phase] = layout, pad
        following[phase] = (phase + layout.size + pad) % 8
    phases, phase = [], w.phase
    for _ in run:
        phases.append(phase)
        phase = following[phase]
    phases = np.array(phases)
    ids = np.array([r.id for r in run])
    position = np.array([r.position for r in run], float).reshape(-1, 3)
    scale = np.array([r.scale for r in run], float)
    parts = np.empty(len(run), object)
    for phase, (layout, pad) in layouts.items():
        at = np.flatnonzero(phases == phase)
        if len(at):
            s = scale[at]
            parts[at] = pack_many(layout, len(at), *t, len(frame), frame, len(ns), ns, ids[at], m.type, m.action,
                                  position[at], 0.0, 0.0, 0.0, 1.0, s, s, s, *m.colour, *m.lifetime, False, 0, 0,
                                  tail, pad=pad)
    w.raw(b"".join(parts.tolist()), int(phases[0]))


LONE_RUN = 8  # from this many lone Markers in a row, one array pack (``_lone_run``)


def marker_array(t: float, frame_id: str, markers) -> bytes:
    """visualization_msgs/MarkerArray of ``markers.MarkerSpec``s, all stamped ``t``."""
    sec_ns = stamp(t)
    w = CdrWriter().put("I", len(markers))
    k, n = 0, len(markers)
    while k < n:
        m = markers[k]
        end = k + 1
        if m.points is None and m.colours is None:
            key = (m.ns, m.type, m.action, m.colour, m.lifetime)
            while end < n and markers[end].points is None and markers[end].colours is None and \
                    (markers[end].ns, markers[end].type, markers[end].action, markers[end].colour,
                     markers[end].lifetime) == key:
                end += 1
        if end - k >= LONE_RUN:
            _lone_run(w, sec_ns, frame_id, markers[k:end])
        else:
            for m in markers[k:end]:
                _marker(w, sec_ns, frame_id, m)
        k = end
    return w.bytes()
