"""The messages of every coupling step, with named fields, and as CDR bytes.

What the fields carry (the one table; ``msgs_doc/`` says the same):

============================  ==========================  =====================================
meaning                       ``/crowd/foot_forces``       ``/crowd/foot_force``
                              (``JointState``, per host)   (``WrenchStamped``, per walker)
============================  ==========================  =====================================
``continuous`` force (N)      ``effort[i]``                ``wrench.force.y``
``impulsive`` = impulses / h  ``velocity[i]``              ``wrench.torque.y``
``phase`` (rad)               ``position[i]``              (none)
============================  ==========================  =====================================

Code never names ``effort`` or ``torque.y``: it writes and reads through
:class:`ForceBatchWriter`, :class:`ForceBatchReader`, :func:`foot_force` and
:func:`read_foot_force`, with ``continuous=``, ``impulsive=`` and ``phase=``.

Each step the bridge sends the deck state (``trajectory_msgs/JointTrajectory``)
and each host answers with one ``sensor_msgs/JointState`` whose ``name`` list
(the walkers on the deck) changes only when someone joins or leaves.  rclpy
converts every field between Python and C on every publish and every take:
for the batch at N = 1000, ~110 us to serialise and ~120 us to deserialise
(here), a third of a bare rclpy barrier's whole step; for the deck ~15 us,
which counts at small N.  So the nodes write and read the serialised
messages directly:

* :class:`ForceBatchWriter` keeps the bytes of the header and name list and only
  rewrites the stamp and the three float arrays;
* :class:`ForceBatchReader` compares the name list's bytes with the sender's
  previous ones and decodes the names only when they differ;
* :class:`DeckWriter` and :func:`read_deck` do the same for the deck state
  (one joint, one point).

The bytes are the standard ROS 2 CDR encoding (XCDR1, little endian, as
``rmw_fastrtps`` writes it): any ROS 2 node, the recorder, ``rosbags`` and
``mcap_ros2`` read them as ordinary messages, and the readers fall back to
rclpy's deserialiser for anything else.  Padding is written as zeros, so a
recording is byte-for-byte reproducible.

Layout: after the 4-byte encapsulation header, each field aligned to its own
size counted from there; a string is ``uint32 length`` (with the terminating
NUL) then its bytes and the NUL; a sequence is ``uint32 count`` then its
elements.  ``JointState``: ``int32 sec, uint32 nanosec, string frame_id,
string[] name, float64[] position, velocity, effort``.  ``JointTrajectory``:
``header, string[] joint_names, JointTrajectoryPoint[] points`` with a point
``float64[] positions, velocities, accelerations, effort,
int32 sec, uint32 nanosec time_from_start``.
"""

from __future__ import annotations

import functools
import struct
from dataclasses import dataclass

import numpy as np

from .topics import DECK_FRAME, DECK_JOINT, ns_to_stamp, stamp_to_ns

ENCAPSULATION = b'\x00\x01\x00\x00'      # CDR, little endian
_HEAD = 4                                 # alignment counts from here
_U32 = struct.Struct('<I')
_STAMP = struct.Struct('<iI')
_F64 = struct.Struct('<d')


def _align(offset: int, size: int) -> int:
    """``offset`` (in the buffer) moved up to a multiple of ``size`` after the header."""
    return offset + (-(offset - _HEAD)) % size


def _skip_string(data: bytes, offset: int) -> int:
    """End offset of the CDR string at ``offset`` (or after, once aligned)."""
    offset = _align(offset, 4)
    (length,) = _U32.unpack_from(data, offset)
    return offset + 4 + length


def _skip_strings(data: bytes, offset: int) -> int:
    """End offset of the CDR sequence of strings whose count is at ``offset`` (or after)."""
    offset = _align(offset, 4)
    (n,) = _U32.unpack_from(data, offset)
    offset += 4
    for _ in range(n):
        offset = _skip_string(data, offset)
    return offset


class _Template:
    """A CDR buffer under construction: fields appended at their alignment."""

    def __init__(self):
        self.buf = bytearray(ENCAPSULATION)

    def _at(self, size: int) -> int:
        offset = _align(len(self.buf), size)
        self.buf.extend(bytes(offset - len(self.buf)))     # zero padding
        return offset

    def u32(self, value: int) -> int:
        offset = self._at(4)
        self.buf.extend(_U32.pack(value))
        return offset

    def string(self, s: str) -> None:
        self._at(4)
        self.buf.extend(_cdr_string(s))

    def float64s(self, n: int) -> int:
        """A sequence of ``n`` float64 (zeros); returns where its values start."""
        self.u32(n)
        offset = self._at(8) if n else len(self.buf)
        self.buf.extend(bytes(8 * n))
        return offset

    def i32(self, value: int) -> None:
        self._at(4)
        self.buf.extend(struct.pack('<i', value))

    def raw(self, values: np.ndarray, size: int) -> None:
        """Fixed fields (no length): ``values`` as they are, aligned to ``size``."""
        if values.size:
            self._at(size)
            self.buf.extend(values.tobytes())

    def boolean(self, value: bool) -> None:
        self.buf.append(1 if value else 0)


#: ``JointState`` array of each named quantity of a foot-force batch
BATCH_FIELDS = {'continuous': 'effort', 'impulsive': 'velocity', 'phase': 'position'}
#: ``WrenchStamped`` field of each named quantity of a per-walker foot force
FOOT_FORCE_FIELDS = {'continuous': 'wrench.force.y', 'impulsive': 'wrench.torque.y'}


def _deserialize(data: bytes, type_name: str):
    """Rclpy's own decoder, for messages the fast paths do not take (imported late)."""
    from rclpy.serialization import deserialize_message  # lazy: rclpy, slow path

    from .topics import message_class  # lazy: imports rclpy types
    return deserialize_message(data, message_class(type_name))


@dataclass(frozen=True)
class ForceBatch:
    """One decoded host reply.  ``names`` is the same tuple object while it is unchanged.

    Arrays are parallel to ``names``: ``continuous`` (N), ``impulsive`` (N,
    impulses / h) and ``phase`` (rad).
    """

    stamp_ns: int
    frame_id: str
    names: tuple[str, ...]
    continuous: np.ndarray
    impulsive: np.ndarray
    phase: np.ndarray


class ForceBatchWriter:
    """Serialises one host's replies; the header and name bytes are kept."""

    def __init__(self, frame_id: str):
        self.frame_id = frame_id
        self.set_names([])

    def set_names(self, names) -> None:
        """The walkers of the following replies (arrays parallel to ``names``)."""
        self.names = list(names)
        t = _Template()
        t.u32(0)                                   # header.stamp.sec
        t.u32(0)                                   # header.stamp.nanosec
        t.string(self.frame_id)
        t.u32(len(self.names))
        for s in self.names:
            t.string(s)
        n = len(self.names)
        starts = [t.float64s(n) for _ in range(3)]  # position, velocity, effort
        self._buf = t.buf
        self._views = [np.frombuffer(t.buf, dtype='<f8', count=n, offset=at) for at in starts]

    def encode(self, stamp_ns: int, *, continuous, impulsive, phase) -> bytes:
        """The serialised ``JointState`` of one step (arrays in name order)."""
        sec, nanosec = divmod(int(stamp_ns), 1_000_000_000)
        _STAMP.pack_into(self._buf, _HEAD, sec, nanosec)
        position, velocity, effort = self._views
        position[:] = phase
        velocity[:] = impulsive
        effort[:] = continuous
        return bytes(self._buf)


class ForceBatchReader:
    """Decodes replies; each sender's name list is decoded only when it changes."""

    def __init__(self):
        self._names: dict[str, tuple[int, bytes, tuple[str, ...]]] = {}

    def read(self, data: bytes) -> ForceBatch:
        """Decode serialised ``JointState`` bytes (any valid CDR: odd ones via rclpy)."""
        try:
            return self._read_fast(data)
        except (ValueError, struct.error, UnicodeDecodeError):
            return self._read_slow(data)

    def _read_fast(self, data: bytes) -> ForceBatch:
        if data[:4] != ENCAPSULATION:
            raise ValueError('not little-endian XCDR1')
        sec, nanosec = _STAMP.unpack_from(data, _HEAD)
        (length,) = _U32.unpack_from(data, _HEAD + 8)
        start = _HEAD + 12
        if length < 1 or start + length > len(data):
            raise ValueError('bad frame_id')
        frame_id = data[start:start + length - 1].decode()
        names_at = _align(start + length, 4)
        cached = self._names.get(frame_id)
        if cached is not None and cached[0] == names_at and \
                data[names_at:names_at + len(cached[1])] == cached[1]:
            names, end = cached[2], names_at + len(cached[1])
        else:
            names = tuple(_deserialize(data, 'sensor_msgs/msg/JointState').name)
            end = _skip_strings(data, names_at)
            self._names[frame_id] = (names_at, data[names_at:end], names)
        arrays = []
        for _ in range(3):
            count_at = _align(end, 4)
            (n,) = _U32.unpack_from(data, count_at)
            data_at = _align(count_at + 4, 8) if n else count_at + 4
            if data_at + 8 * n > len(data):
                raise ValueError('array beyond the end of the message')
            arrays.append(np.frombuffer(data, dtype='<f8', count=n, offset=data_at))
            end = data_at + 8 * n
        position, velocity, effort = arrays
        return ForceBatch(sec * 1_000_000_000 + nanosec, frame_id, names,
                          continuous=effort, impulsive=velocity, phase=position)

    @staticmethod
    def _read_slow(data: bytes) -> ForceBatch:
        return batch_from_message(_deserialize(data, 'sensor_msgs/msg/JointState'))


def batch_from_message(msg) -> ForceBatch:
    """A decoded ``JointState`` (rclpy's, or any reader's with the same fields) as a batch."""
    return ForceBatch(stamp_to_ns(msg.header.stamp), msg.header.frame_id, tuple(msg.name),
                      continuous=np.asarray(msg.effort, dtype=float),
                      impulsive=np.asarray(msg.velocity, dtype=float),
                      phase=np.asarray(msg.position, dtype=float))


# -- the per-walker foot force -----------------------------------------------

def foot_force(msg, walker: str, stamp_ns: int, *, continuous: float, impulsive: float):
    """Fill a ``geometry_msgs/WrenchStamped`` ``msg`` with one walker's answer; returns it."""
    msg.header.frame_id = walker
    ns_to_stamp(stamp_ns, msg.header.stamp)
    msg.wrench.force.y = float(continuous)
    msg.wrench.torque.y = float(impulsive)
    return msg


def read_foot_force(msg) -> tuple[str, int, float, float]:
    """``(walker, stamp_ns, continuous, impulsive)`` of a ``WrenchStamped`` answer.

    ``walker`` is the node name without namespace (``/crowd/ped_0042`` -> ``ped_0042``).
    """
    return (msg.header.frame_id.rsplit('/', 1)[-1], stamp_to_ns(msg.header.stamp),
            msg.wrench.force.y, msg.wrench.torque.y)


# -- the deck state --------------------------------------------------------

class DeckWriter:
    """Serialises the bridge's deck state: one trajectory point, one joint per coordinate.

    The point deck is one joint, ``deck_lateral``; a span with modes has one
    joint per mode (``mode_1`` ...), its modal coordinate (msgs_doc/bridge__deck.md).
    """

    def __init__(self, frame_id: str = DECK_FRAME, joints=(DECK_JOINT,)):
        joints = (joints,) if isinstance(joints, str) else tuple(joints)
        self.n = len(joints)
        t = _Template()
        t.u32(0)                                   # header.stamp.sec
        t.u32(0)                                   # header.stamp.nanosec
        t.string(frame_id)
        t.u32(self.n)                              # joint_names
        for joint in joints:
            t.string(joint)
        t.u32(1)                                   # points
        self._values = [t.float64s(self.n) for _ in range(3)]   # positions, velocities, accel.
        t.float64s(0)                              # effort
        t.u32(0)                                   # time_from_start.sec
        t.u32(0)                                   # time_from_start.nanosec
        self._buf = t.buf

    def encode(self, stamp_ns: int, position, velocity, acceleration) -> bytes:
        """The serialised ``JointTrajectory`` of the deck state at ``stamp_ns``.

        Floats for one joint, arrays of ``n`` for a deck of ``n`` modes.
        """
        sec, nanosec = divmod(int(stamp_ns), 1_000_000_000)
        _STAMP.pack_into(self._buf, _HEAD, sec, nanosec)
        if self.n == 1 and not isinstance(position, float):     # one mode, as an array
            position, velocity, acceleration = (float(np.ravel(v)[0]) for v in (
                position, velocity, acceleration))
        if self.n == 1:
            for at, value in zip(self._values, (position, velocity, acceleration), strict=True):
                _F64.pack_into(self._buf, at, value)
        else:
            for at, values in zip(self._values, (position, velocity, acceleration), strict=True):
                self._buf[at:at + 8 * self.n] = np.asarray(values, dtype='<f8').tobytes()
        return bytes(self._buf)


def _float64s(data: bytes, offset: int) -> tuple[np.ndarray, int]:
    """A float64 sequence at ``offset`` and its end."""
    offset = _align(offset, 4)
    (n,) = _U32.unpack_from(data, offset)
    start = _align(offset + 4, 8) if n else offset + 4
    end = start + 8 * n
    if end > len(data):
        raise ValueError('array beyond the end of the message')
    return np.frombuffer(data, dtype='<f8', count=n, offset=start), end


def _deck_point(data: bytes) -> tuple[int, int] | None:
    """``(stamp_ns, offset of the first point's positions)`` of a deck message (None: no point).

    Raises ValueError or struct.error for bytes that are not the fast path's CDR.
    """
    if data[:4] != ENCAPSULATION:
        raise ValueError('not little-endian XCDR1')
    sec, nanosec = _STAMP.unpack_from(data, _HEAD)
    offset = _skip_string(data, _HEAD + 8)             # frame_id
    offset = _skip_strings(data, offset)               # joint_names
    offset = _align(offset, 4)
    (points,) = _U32.unpack_from(data, offset)
    if points == 0:
        return None
    return sec * 1_000_000_000 + nanosec, offset + 4


def read_deck_modes(data: bytes):
    """``(stamp_ns, q, q', q'')`` of the deck's first point: arrays over its joints (modes).

    None for a trajectory without a point, or whose three arrays differ in
    length or are empty.
    """
    try:
        head = _deck_point(data)
        if head is None:
            return None
        stamp_ns, offset = head
        arrays = []
        for _ in range(3):
            values, offset = _float64s(data, offset)
            arrays.append(values.copy())
    except (ValueError, struct.error):
        msg = _deserialize(data, 'trajectory_msgs/msg/JointTrajectory')
        if not msg.points:
            return None
        p = msg.points[0]
        stamp_ns = msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec
        arrays = [np.asarray(v, dtype=float) for v in (p.positions, p.velocities,
                                                      p.accelerations)]
    if not arrays[0].size or len({a.size for a in arrays}) != 1:
        return None
    return (stamp_ns, *arrays)


def encode_table(stamp_ns: int, frame_id: str, names, table) -> bytes:
    """A ``JointTrajectory`` table: ``joint_names`` the rows, ``points[j].positions`` column j.

    ``table`` is (len(names), k): k points, each with the positions of every
    name and no velocities, accelerations, efforts or time.  Written as CDR
    directly: rclpy's conversion of k points cost ~0.35 ms a message.  The
    points after the first are one numpy array of bytes: each starts 4 bytes
    past a multiple of 8, so its positions need no padding.
    """
    table = np.asarray(table, dtype='<f8')
    if table.ndim != 2 or table.shape[0] != len(names):
        raise ValueError(f'a table of {len(names)} rows must be 2-D, got shape {table.shape}')
    t = _Template()
    sec, nanosec = divmod(int(stamp_ns), 1_000_000_000)
    t.buf.extend(_STAMP.pack(sec, nanosec))
    t.string(frame_id)
    t.u32(len(names))
    t.buf.extend(b''.join(map(_aligned_string, names)))
    rows, k = table.shape
    t.u32(k)
    for column in table.T[:1 if rows else k]:    # the first point (every point if empty)
        _table_point(t, column)
    if rows and k > 1:
        points = np.zeros((k - 1, 4 + 8 * rows + 20), dtype=np.uint8)
        points[:, :4] = np.frombuffer(_U32.pack(rows), dtype=np.uint8)
        points[:, 4:4 + 8 * rows] = table.T[1:].copy().view(np.uint8)
        t.buf.extend(points.tobytes())
    return bytes(t.buf)


@functools.lru_cache(maxsize=65536)
def _aligned_string(s: str) -> bytes:
    """A CDR string starting at a multiple of 4, padded to the next (walker names, cached)."""
    data = _cdr_string(s)
    return data + bytes(-len(data) % 4)


def _cdr_string(s: str) -> bytes:
    """A CDR string: its length with the NUL (uint32), its UTF-8 bytes, the NUL."""
    data = s.encode() + b'\0'
    return _U32.pack(len(data)) + data


def _table_point(t: _Template, column) -> None:
    """One ``JointTrajectoryPoint`` of ``encode_table``: ``column`` its positions."""
    at = t.float64s(len(column))
    t.buf[at:at + 8 * len(column)] = column.tobytes()
    for _ in range(3):                           # velocities, accelerations, effort
        t.float64s(0)
    t.u32(0)                                     # time_from_start.sec
    t.u32(0)                                     # time_from_start.nanosec


#: marker types the scene uses (visualization_msgs/Marker)
MARKER_CUBE, MARKER_LINE_STRIP, MARKER_LINE_LIST, MARKER_SPHERE_LIST = 1, 4, 5, 7


@dataclass
class MarkerSpec:
    """One ``visualization_msgs/Marker`` (action ADD) of the scene, numbers as numpy arrays."""

    ns: str
    id: int
    type: int
    position: tuple = (0.0, 0.0, 0.0)
    scale: tuple = (1.0, 1.0, 1.0)
    color: tuple = (1.0, 1.0, 1.0, 1.0)
    points: np.ndarray | None = None       # (n, 3) m
    colors: np.ndarray | None = None       # (n, 4) RGBA 0..1, one per point


def encode_marker_array(stamp_ns: int, frame_id: str, markers) -> bytes:
    """A ``visualization_msgs/MarkerArray`` of ``markers`` (:class:`MarkerSpec`) as CDR.

    rclpy builds a message of 1000 points in ~10 ms (a Point object each);
    this writes the arrays' bytes, ~0.1 ms.  Tested against rclpy's decoder.
    """
    sec, nanosec = divmod(int(stamp_ns), 1_000_000_000)
    t = _Template()
    t.u32(len(markers))
    for m in markers:
        t._at(4)
        t.buf.extend(_STAMP.pack(sec, nanosec))
        t.string(frame_id)
        t.string(m.ns)
        t.i32(m.id)
        t.i32(m.type)
        t.i32(0)                                              # ADD
        t.raw(np.array([*m.position, 0.0, 0.0, 0.0, 1.0], dtype='<f8'), 8)   # pose
        t.raw(np.asarray(m.scale, dtype='<f8'), 8)
        t.raw(np.asarray(m.color, dtype='<f4'), 4)
        t.i32(0)                                              # lifetime: forever
        t.u32(0)
        t.boolean(False)                                      # frame_locked
        points = np.zeros((0, 3)) if m.points is None else m.points
        t.u32(len(points))
        t.raw(np.ascontiguousarray(points, dtype='<f8'), 8)
        colors = np.zeros((0, 4)) if m.colors is None else m.colors
        t.u32(len(colors))
        t.raw(np.ascontiguousarray(colors, dtype='<f4'), 4)
        t.string('')                                          # texture_resource
        t._at(4)
        t.buf.extend(_STAMP.pack(0, 0))                       # texture: header, format, data
        t.string('')
        t.string('')
        t.u32(0)
        t.u32(0)                                              # uv_coordinates
        t.string('')                                          # text
        t.string('')                                          # mesh_resource
        t.string('')                                          # mesh_file: filename, data
        t.u32(0)
        t.boolean(False)                                      # mesh_use_embedded_materials
    return bytes(t.buf)


def _first_float64(data: bytes, offset: int) -> tuple[float | None, int]:
    """The first element of a float64 sequence at ``offset`` (None if empty), and its end."""
    offset = _align(offset, 4)
    (n,) = _U32.unpack_from(data, offset)
    if n == 0:
        return None, offset + 4
    offset = _align(offset + 4, 8)
    return _F64.unpack_from(data, offset)[0], offset + 8 * n


def read_deck(data: bytes) -> tuple[int, float, float, float] | None:
    """``(stamp_ns, position, velocity, acceleration)`` of the deck's first point.

    None for a trajectory without a point or with an empty array.
    """
    try:
        head = _deck_point(data)
        if head is None:
            return None
        stamp_ns, offset = head
        values = []
        for _ in range(3):
            value, offset = _first_float64(data, offset)
            if value is None:
                return None
            values.append(value)
        if offset > len(data):
            raise ValueError('array beyond the end of the message')
    except (ValueError, struct.error):
        msg = _deserialize(data, 'trajectory_msgs/msg/JointTrajectory')
        if not msg.points:
            return None
        p = msg.points[0]
        if not (p.positions and p.velocities and p.accelerations):
            return None
        stamp_ns = msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec
        values = [p.positions[0], p.velocities[0], p.accelerations[0]]
    return (stamp_ns, *values)
