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
import struct

import numpy as np

__all__ = ['DecodedJointState', 'JointStateLayout', 'all_finite', 'decode_expected',
           'decode_joint_state',
           'encode_time', 'read_stamp_ns']

_CDR_LE = b'\x00\x01\x00\x00'
_CDR_BE = b'\x00\x00\x00\x00'
_HEADER = 4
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
        self._doubles = struct.Struct('<%dd' % n)
        self._stamp = struct.Struct('<iI')
        # what every message of this layout has in common: all after the stamp, up to the
        # first array's values (names, counts, padding)
        self._fixed_end = min((o for o in offsets if o is not None), default=len(self._template))
        self._fixed = self._template[_HEADER + 8:self._fixed_end]

    def encode(self, stamp_ns: int, position=(), velocity=(), effort=()) -> bytes:
        """Return the CDR bytes of one message stamped ``stamp_ns`` (nanoseconds, >= 0)."""
        buf = bytearray(self._template)
        self._stamp.pack_into(buf, _HEADER, stamp_ns // 1_000_000_000, stamp_ns % 1_000_000_000)
        for offset, values in zip(self._offsets, (position, velocity, effort)):
            if offset is not None:
                self._doubles.pack_into(buf, offset, *values)
        return bytes(buf)

    def decode(self, data: bytes):
        """``(stamp_ns, position, velocity, effort)`` of a message of exactly this layout, or
        None if ``data`` is anything else (decode it with ``decode_joint_state`` to see what).
        Costs a comparison and an unpack: the lock-step nodes' fast path."""
        if (len(data) != len(self._template) or data[:_HEADER] != _CDR_LE
                or data[_HEADER + 8:self._fixed_end] != self._fixed):
            return None
        sec, nanosec = self._stamp.unpack_from(data, _HEADER)
        arrays = [self._doubles.unpack_from(data, offset) if offset is not None else ()
                  for offset in self._offsets]
        return (sec * 1_000_000_000 + nanosec, *arrays)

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
    if all_finite(fields[1]) and all_finite(fields[2]) and all_finite(fields[3]):
        return fields, ''
    return None, f'{what} with non-finite values {list(fields[1:])}; all must be finite'


def all_finite(values) -> bool:
    """True if every value is a finite float (no NaN, no infinity)."""
    return all(math.isfinite(v) for v in values)
