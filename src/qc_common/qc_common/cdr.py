"""CDR wire format of ``sensor_msgs/msg/JointState``, encoded and decoded without rclpy.

The lock-step loop exchanges three JointState messages per simulation step. Building message
objects and letting rclpy serialise them costs more than the middleware itself (see
``docs/performance.md``), so the nodes publish pre-laid CDR bytes with
``publish(bytes)`` and take raw bytes from ``raw=True`` subscriptions. The bytes are exactly what
rclpy would produce (plain CDR, XCDR1, little endian), so every other ROS 2 tool reads them as
ordinary JointState messages; ``tests/test_wire_and_episode.py`` checks that against
``rclpy.serialization``.

Layout (offsets after the 4-byte encapsulation header, each field aligned to its size)::

    int32 stamp.sec, uint32 stamp.nanosec, string frame_id,
    string[] name, float64[] position, float64[] velocity, float64[] effort
"""

from dataclasses import dataclass
import math
import operator
import struct

import numpy as np

__all__ = ['DecodedJointState', 'JointStateLayout', 'all_finite', 'decode_expected',
           'decode_joint_state',
           'encode_time', 'read_stamp_ns']

_CDR_LE = b'\x00\x01\x00\x00'
_CDR_BE = b'\x00\x00\x00\x00'
_HEADER = 4
_STAMP = struct.Struct('<iI')  # builtin_interfaces/Time: sec, nanosec
_EMPTY = np.zeros(0)
_ARRAYS = ('position', 'velocity', 'effort')


def _align(offset: int, size: int) -> int:
    return (offset + size - 1) // size * size


@dataclass(frozen=True)
class DecodedJointState:
    """A JointState as plain Python values; ``stamp_ns`` is the header stamp in nanoseconds."""

    stamp_ns: int
    frame_id: str
    name: tuple
    position: tuple
    velocity: tuple
    effort: tuple


class JointStateLayout:
    """Encoder for JointState messages whose names and array lengths never change.

    Parameters
    ----------
    names : sequence of str
        Joint names, in order.
    position, velocity, effort : bool
        Whether the message carries that array (one value per name) or leaves it empty.
    frame_id : str
        The header's frame_id, the same in every message of the layout.

    Examples
    --------
    >>> layout = JointStateLayout(['actuator'], position=False, velocity=False, effort=True)
    >>> data = layout.encode(1_500_000_000, effort=(42.0,))
    >>> decode_joint_state(data).effort
    (42.0,)
    """

    def __init__(self, names, position=True, velocity=True, effort=False, frame_id=''):
        self.names = tuple(str(n) for n in names)
        self.frame_id = str(frame_id)
        n = len(self.names)
        payload = bytearray()

        def put(fmt, *values, size):
            payload.extend(b'\x00' * (_align(len(payload), size) - len(payload)))
            payload.extend(struct.pack('<' + fmt, *values))

        put('iI', 0, 0, size=4)
        frame = self.frame_id.encode('utf-8') + b'\x00'
        put('I', len(frame), size=4)
        payload.extend(frame)
        put('I', n, size=4)
        for name in self.names:
            raw = name.encode('utf-8') + b'\x00'
            put('I', len(raw), size=4)
            payload.extend(raw)
        offsets = []  # byte offset of each array's values, None for an empty array
        for present in (position, velocity, effort):
            put('I', n if present else 0, size=4)
            offsets.append(None)
            if present and n:
                payload.extend(b'\x00' * (_align(len(payload), 8) - len(payload)))
                offsets[-1] = _HEADER + len(payload)
                payload.extend(b'\x00' * (8 * n))
        self._offsets = tuple(offsets)
        self.fields = tuple(f for f, o in zip(_ARRAYS, offsets) if o is not None)
        self._template = bytes(_CDR_LE + payload)
        # what every message of this layout has in common: all after the stamp, up to the
        # first array's values (names, counts, padding)
        self._fixed_end = min((o for o in offsets if o is not None), default=len(self._template))
        # The whole message as one struct, the bytes every message shares (header, names,
        # counts, padding) as 's' fields around the stamp and the values: each message of the
        # loop is encoded or decoded once per step on its critical path, and one pack or unpack
        # of it all costs a third of a template copy with a pack_into per array, or of slice
        # comparisons with an unpack_from per array.
        self._present = tuple(i for i, o in enumerate(offsets) if o is not None)
        fmt, constants, constant_at, slices, at, index = '<', [], [], [None] * 3, 0, 0
        for array, offset, code in [(None, _HEADER, 'iI')] + [(i, offsets[i], '%dd' % n)
                                                             for i in self._present]:
            constants.append(self._template[at:offset])
            constant_at.append(index)
            fmt += '%ds%s' % (offset - at, code)
            count = 2 if array is None else n
            if array is not None:
                slices[array] = slice(index + 1, index + 1 + n)
            index += 1 + count
            at = offset + struct.calcsize('<' + code)
        constants.append(self._template[at:])
        constant_at.append(index)
        self._wire = struct.Struct(fmt + '%ds' % (len(self._template) - at))
        self._constants = tuple(constants)
        self._pick_constants = operator.itemgetter(*constant_at)
        self._slices = tuple(s or slice(0, 0) for s in slices)  # an absent array unpacks as ()
        # where each constant lies: before the stamp, before each array, after the last
        self._constant_spans = ((0, _HEADER),) + tuple(
            (offsets[i] - len(constant), offsets[i])
            for constant, i in zip(constants[1:], self._present)) + (
            (len(self._template) - len(constants[-1]), len(self._template)),)

    def encode(self, stamp_ns: int, position=(), velocity=(), effort=()) -> bytes:
        """Return the CDR bytes of one message stamped ``stamp_ns`` (nanoseconds, >= 0)."""
        c, present = self._constants, self._present
        arrays = (position, velocity, effort)
        head = (c[0], stamp_ns // 1_000_000_000, stamp_ns % 1_000_000_000, c[1])
        if len(present) == 2:  # the state, the road
            return self._wire.pack(*head, *arrays[present[0]], c[2], *arrays[present[1]], c[3])
        if len(present) == 1:  # a force, the sensors
            return self._wire.pack(*head, *arrays[present[0]], c[2])
        values = []
        for i, array in enumerate(present):
            values += (*arrays[array], c[2 + i])
        return self._wire.pack(*head, *values)

    def encode_arrays(self, stamp_ns: int, position=(), velocity=(), effort=()) -> bytes:
        """``encode`` with the arrays as float64 numpy arrays, their bytes copied whole (a
        look-ahead of hundreds of values in a few microseconds)."""
        c, arrays = self._constants, (position, velocity, effort)
        parts = [c[0], _STAMP.pack(stamp_ns // 1_000_000_000, stamp_ns % 1_000_000_000)]
        for constant, i in zip(c[1:], self._present):
            parts += (constant, np.ascontiguousarray(arrays[i], dtype='<f8').tobytes())
        parts.append(c[len(self._present) + 1])
        return b''.join(parts)

    def decode_arrays(self, data: bytes):
        """``decode`` with the arrays as read-only float64 numpy arrays over ``data``, or None
        if ``data`` is not a message of exactly this layout."""
        if len(data) != len(self._template) or any(
                data[start:end] != constant
                for (start, end), constant in zip(self._constant_spans, self._constants)):
            return None
        seconds, nanoseconds = _STAMP.unpack_from(data, _HEADER)
        arrays, n = [_EMPTY] * 3, len(self.names)
        for i in self._present:
            arrays[i] = np.frombuffer(data, dtype='<f8', count=n, offset=self._offsets[i])
        return (seconds * 1_000_000_000 + nanoseconds, *arrays)

    def decode(self, data: bytes):
        """``(stamp_ns, position, velocity, effort)`` of a message of exactly this layout, or
        None if ``data`` is anything else (decode it with ``decode_joint_state`` to see what).
        Costs one unpack and one comparison: the lock-step nodes' fast path."""
        if len(data) != self._wire.size:
            return None
        v = self._wire.unpack(data)
        if self._pick_constants(v) != self._constants:
            return None
        position, velocity, effort = self._slices
        return v[1] * 1_000_000_000 + v[2], v[position], v[velocity], v[effort]

    def decode_many(self, messages):
        """``(stamps_ns, {field: array (n, len(names))})`` of messages that are all of exactly
        this layout, decoded at once with numpy (an episode of states in a fraction of a
        millisecond instead of milliseconds); None if any message is of another layout."""
        size = len(self._template)
        if any(len(data) != size for data in messages):
            return None
        block = np.frombuffer(b''.join(messages), dtype=np.uint8).reshape(len(messages), size)
        fixed = np.frombuffer(self._template, dtype=np.uint8)
        keep = np.r_[0:_HEADER, _HEADER + 8:self._fixed_end]
        if not (block[:, keep] == fixed[keep]).all():
            return None
        stamp = block[:, _HEADER:_HEADER + 8].copy().view('<u4').astype(np.int64)
        n = len(self.names)
        arrays = {field: block[:, offset:offset + 8 * n].copy().view('<f8')
                  for field, offset in zip(_ARRAYS, self._offsets) if offset is not None}
        return stamp[:, 0] * 1_000_000_000 + stamp[:, 1], arrays


def decode_joint_state(data: bytes) -> DecodedJointState:
    """Decode the CDR bytes of a JointState message.

    Raises
    ------
    ValueError
        If the bytes are not a well-formed CDR JointState (truncated, bad lengths, bad strings).
    """
    if len(data) < _HEADER + 8:
        raise ValueError(f'JointState CDR of {len(data)} bytes is too short')
    head = bytes(data[:_HEADER])
    if head == _CDR_LE:
        endian = '<'
    elif head == _CDR_BE:
        endian = '>'
    else:
        raise ValueError(f'unsupported CDR encapsulation {head.hex()}')
    body = memoryview(data)[_HEADER:]
    offset = 0

    def take(fmt, size):
        nonlocal offset
        offset = _align(offset, size)
        values = struct.unpack_from(endian + fmt, body, offset)
        offset += struct.calcsize(fmt)
        return values

    def take_string():
        nonlocal offset
        (length,) = take('I', 4)
        if length == 0 or offset + length > len(body):
            raise ValueError(f'bad string length {length} at byte {offset}')
        raw = bytes(body[offset:offset + length - 1])
        offset += length
        return raw.decode('utf-8')

    def take_count(what, limit):
        (count,) = take('I', 4)
        if count > limit:
            raise ValueError(f'{what} count {count} exceeds the message size')
        return count

    try:
        sec, nanosec = take('iI', 4)
        frame_id = take_string()
        names = tuple(take_string() for _ in range(take_count('name', len(body) // 5)))
        arrays = []
        for field in ('position', 'velocity', 'effort'):
            count = take_count(field, len(body) // 8)
            arrays.append(take('%dd' % count, 8) if count else ())
    except (struct.error, UnicodeDecodeError) as exc:
        raise ValueError(f'malformed JointState CDR: {exc}') from None
    return DecodedJointState(sec * 1_000_000_000 + nanosec, frame_id, names, *arrays)


def read_stamp_ns(data: bytes) -> int:
    """The header stamp [ns] of a CDR message that starts with a ``std_msgs/Header``
    (or a ``builtin_interfaces/Time``), without decoding the rest."""
    head = bytes(data[:_HEADER])
    if len(data) < _HEADER + 8 or head not in (_CDR_LE, _CDR_BE):
        raise ValueError(f'not a stamped CDR message ({len(data)} bytes, header {head.hex()})')
    sec, nanosec = struct.unpack_from('<iI' if head == _CDR_LE else '>iI', data, _HEADER)
    return sec * 1_000_000_000 + nanosec


def encode_time(stamp_ns: int) -> bytes:
    """CDR bytes of a ``builtin_interfaces/Time`` (hence of a ``rosgraph_msgs/Clock``)."""
    return _CDR_LE + struct.pack('<iI', stamp_ns // 1_000_000_000, stamp_ns % 1_000_000_000)


def decode_expected(layout: JointStateLayout, data: bytes, what: str, frame_ids=None):
    """``(fields, '')`` if ``data`` is a message of ``layout``'s names and arrays with finite
    values (``fields`` as ``layout.decode`` returns them), else ``(None, reason)`` naming what
    is wrong. The frame_id may be anything unless ``frame_ids`` (a collection) is given.
    Messages of exactly ``layout`` take the fast path; others (another frame_id, big-endian
    CDR) are decoded in full."""
    fields = layout.decode(data)
    if fields is None:
        try:
            msg = decode_joint_state(data)
        except ValueError as exc:
            return None, f'{what}: {exc}'
        counts = {f: len(getattr(msg, f)) for f in ('position', 'velocity', 'effort')}
        if msg.name != layout.names or any(
                counts[f] != (len(layout.names) if f in layout.fields else 0) for f in counts):
            return None, (f'{what} with names {list(msg.name)}, position {list(msg.position)}, '
                          f'velocity {list(msg.velocity)}, effort {list(msg.effort)}; expected '
                          f'names {list(layout.names)} and one value each in '
                          + ', '.join(layout.fields))
        if frame_ids is not None and msg.frame_id not in frame_ids:
            return None, (f'{what} with frame_id {msg.frame_id!r}, from another episode; '
                          f'expected one of {sorted(frame_ids)}')
        fields = (msg.stamp_ns, msg.position, msg.velocity, msg.effort)
    # A sum of floats is finite only if every term is (infinities and NaN propagate); only a
    # finite sum that overflowed needs the term-by-term look.
    if (math.isfinite(sum(fields[1]) + sum(fields[2]) + sum(fields[3]))
            or (all_finite(fields[1]) and all_finite(fields[2]) and all_finite(fields[3]))):
        return fields, ''
    return None, f'{what} with non-finite values {list(fields[1:])}; all must be finite'


def all_finite(values) -> bool:
    """True if every value is a finite float (no NaN, no infinity)."""
    return all(math.isfinite(v) for v in values)
