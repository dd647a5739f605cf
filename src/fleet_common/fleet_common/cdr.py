"""Plain CDR (XCDR1) for the suite's hot messages: header, strings, then float64 fields only.

Why: at a lockstep step every node handles a dozen small messages, and rclpy's typed path
(C struct -> Python message objects -> our arrays, and back) costs about as much CPU as the DDS
transport itself. Raw subscriptions (``raw=True``) hand us the serialized bytes and
``Publisher.publish(bytes)`` sends bytes, so these messages go wire <-> numpy directly. On the
wire they are the standard types (nav_msgs/Odometry, geometry_msgs/TwistStamped, AccelStamped,
WrenchStamped): ``ros2 topic echo``, rosbag2 and other nodes see no difference.

Every such message is ``std_msgs/Header header`` (int32 sec, uint32 nanosec, string frame_id),
optionally more strings (Odometry's child_frame_id), then float64 values (nested Point,
Quaternion, Vector3 and covariance arrays flatten to a run of doubles in field order), then
optionally a few one-byte fields (bool, uint8: fleet_msgs/HandState's flags).

The encoding (OMG DDS-XTypes 1.3, 7.4.1 "plain CDR", what ROS 2 middlewares send for ROS types):
a 4-byte encapsulation header (0x00 0x01 = little endian, 0x00 0x00 = big endian, options 0),
then fields aligned to their size counted from the end of that header; a string is a uint32
length that includes the terminating NUL, then the bytes. Anything else (XCDR2, truncated data,
a string without its NUL) raises :class:`CdrError` with the reason.

Pure Python + numpy, no ROS import: unit-tested on its own, and against rclpy's serializer.
"""
from __future__ import annotations

import struct
from typing import Sequence, Tuple

import numpy as np

from .units import NS_PER_S

ENCAPSULATION_LE = b'\x00\x01\x00\x00'
_BODY = 4                                 # offsets below are from the end of the encapsulation
_INT_PAIR = {'<': struct.Struct('<iI'), '>': struct.Struct('>iI')}
_UINT32 = {'<': struct.Struct('<I'), '>': struct.Struct('>I')}
_FLOAT64 = {'<': np.dtype('<f8'), '>': np.dtype('>f8')}


class CdrError(ValueError):
    """The bytes are not a plain-CDR message of the expected shape; the text says why."""


def _aligned(offset: int, size: int) -> int:
    return offset + (-offset) % size


def decode_stamped(data: bytes, n_strings: int, n_doubles: int) -> Tuple[int, Tuple[bytes, ...], np.ndarray]:
    """-> (stamp [ns], the strings as bytes without NUL (frame_id first), float64 values (n_doubles,)).

    The doubles are a read-only view of ``data``; copy what you keep beyond the callback's data.
    """
    size = len(data)
    if size < _BODY + 12:
        raise CdrError(f'serialized message of {size} bytes is too short')
    kind = data[1]
    if data[0] != 0 or kind not in (0, 1):
        raise CdrError(f'unsupported CDR encapsulation 0x{data[0]:02x}{data[1]:02x} '
                       '(plain CDR 0x0000 or 0x0001 expected)')
    endian = '<' if kind == 1 else '>'
    sec, nanosec = _INT_PAIR[endian].unpack_from(data, _BODY)
    offset = 8                             # after the stamp, relative to the body
    strings = []
    read_uint32 = _UINT32[endian].unpack_from
    for _ in range(n_strings):
        offset = _aligned(offset, 4)
        if _BODY + offset + 4 > size:
            raise CdrError('serialized message ends inside a string length')
        (length,) = read_uint32(data, _BODY + offset)
        start = _BODY + offset + 4
        if length == 0 or start + length > size:
            raise CdrError(f'string length {length} does not fit the {size}-byte message')
        if data[start + length - 1] != 0:
            raise CdrError('string is not NUL-terminated')
        strings.append(bytes(data[start:start + length - 1]))
        offset += 4 + length
    offset = _aligned(offset, 8)
    needed = _BODY + offset + 8 * n_doubles
    if needed > size:
        raise CdrError(f'serialized message of {size} bytes is shorter than its {n_doubles} float64 '
                       f'fields need ({needed} bytes)')
    doubles = np.frombuffer(data, dtype=_FLOAT64[endian], count=n_doubles, offset=_BODY + offset)
    return sec * NS_PER_S + nanosec, tuple(strings), doubles


class StampedEncoder:
    """Encodes one message shape with fixed strings (e.g. one vehicle's frames) little-endian.

    The header bytes are laid out once; :meth:`encode` writes the stamp, the doubles and the
    trailing one-byte fields (``n_octets`` of them).
    """

    def __init__(self, strings: Tuple[str, ...], n_doubles: int, n_octets: int = 0):
        prefix = bytearray(ENCAPSULATION_LE + bytes(8))          # stamp written per message
        for text in strings:
            raw = text.encode('utf-8') + b'\x00'
            prefix += bytes((-(len(prefix) - _BODY)) % 4)       # align the length to 4
            prefix += _UINT32['<'].pack(len(raw)) + raw
        prefix += bytes((-(len(prefix) - _BODY)) % 8)           # align the doubles to 8
        self._octets_at = len(prefix) + 8 * n_doubles
        self._buffer = bytearray(prefix) + bytes(8 * n_doubles + n_octets)
        self._doubles = np.frombuffer(self._buffer, dtype='<f8', count=n_doubles, offset=len(prefix))
        self.n_doubles = n_doubles
        self.n_octets = n_octets

    def encode(self, t_ns: int, doubles, octets: bytes = b'') -> bytes:
        """``doubles``: n_doubles values (anything numpy can assign); ``octets``: n_octets bytes
        (bool fields as 0/1); -> serialized message."""
        sec, nanosec = divmod(int(t_ns), NS_PER_S)
        _INT_PAIR['<'].pack_into(self._buffer, _BODY, sec, nanosec)
        self._doubles[:] = doubles
        if len(octets) != self.n_octets:
            raise ValueError(f'need {self.n_octets} one-byte fields, got {len(octets)}')
        self._buffer[self._octets_at:] = octets
        return bytes(self._buffer)


class StampedSequenceEncoder:
    """A message that is one sequence of stamped records of one shape, little-endian: per element
    a ``std_msgs/Header`` (stamp, frame_id), more strings, then ``n_doubles`` float64 values.

    That is tf2_msgs/TFMessage (``TransformStamped[]``: header, child_frame_id, translation,
    rotation). Every element's strings are fixed at construction and all carry the same stamp;
    :meth:`encode` writes the stamps and the values into the layout made once.
    """

    def __init__(self, elements: Sequence[Tuple[str, ...]], n_doubles: int):
        buffer = bytearray(ENCAPSULATION_LE) + _UINT32['<'].pack(len(elements))
        self._stamp_at, doubles_at = [], []
        for strings in elements:
            buffer += bytes((-(len(buffer) - _BODY)) % 4)        # a Header starts with int32
            self._stamp_at.append(len(buffer))
            buffer += bytes(8)
            for text in strings:
                raw = text.encode('utf-8') + b'\x00'
                buffer += bytes((-(len(buffer) - _BODY)) % 4)
                buffer += _UINT32['<'].pack(len(raw)) + raw
            buffer += bytes((-(len(buffer) - _BODY)) % 8)
            doubles_at.append(len(buffer))
            buffer += bytes(8 * n_doubles)
        self._buffer = buffer
        self._doubles = [np.frombuffer(buffer, dtype='<f8', count=n_doubles, offset=at) for at in doubles_at]
        self.n_elements, self.n_doubles = len(elements), n_doubles

    def encode(self, t_ns: int, values) -> bytes:
        """``values`` (n_elements, n_doubles) -> serialized message, every element stamped t_ns."""
        values = np.asarray(values, dtype=float)
        if values.shape != (self.n_elements, self.n_doubles):
            raise ValueError(f'need ({self.n_elements}, {self.n_doubles}) values, got {values.shape}')
        stamp = _INT_PAIR['<'].pack(*divmod(int(t_ns), NS_PER_S))
        for at, view, row in zip(self._stamp_at, self._doubles, values):
            self._buffer[at:at + 8] = stamp
            view[:] = row
        return bytes(self._buffer)


_FIXED = {kind: struct.Struct('<' + kind) for kind in ('I', 'Q')}


class CdrWriter:
    """A message written field by field, little-endian, for layouts that change with the content
    (sequences, strings: fleet_msgs/FleetStatus). Each method appends one field (or a run of
    fields of one type) at its CDR alignment; :meth:`data` is the serialized message.
    """

    def __init__(self, prefix: bytes = ENCAPSULATION_LE):
        """``prefix``: the first fields already written (another writer's ``data()``), e.g. a
        header and names that never change; :meth:`set_stamp` then writes that header's stamp."""
        self._buffer = bytearray(prefix)

    def set_stamp(self, t_ns: int) -> None:
        """The stamp of the header the message begins with (written by :meth:`header`)."""
        _INT_PAIR['<'].pack_into(self._buffer, _BODY, *divmod(int(t_ns), NS_PER_S))

    def _align(self, size: int) -> None:
        pad = (_BODY - len(self._buffer)) % size
        if pad:
            self._buffer += bytes(pad)

    def _fixed(self, kind: str, value) -> None:
        packer = _FIXED[kind]
        self._align(packer.size)
        self._buffer += packer.pack(value)

    def header(self, t_ns: int, frame_id: str) -> None:
        """std_msgs/Header: the stamp (int32 sec, uint32 nanosec), then the frame."""
        self._align(4)
        self._buffer += _INT_PAIR['<'].pack(*divmod(int(t_ns), NS_PER_S))
        self.string(frame_id)

    def string(self, text: str) -> None:
        raw = text.encode('utf-8') + b'\x00'
        self.uint32(len(raw))
        self._buffer += raw

    def strings(self, texts: Sequence[str]) -> None:
        """string[]: the count, then each string."""
        self.uint32(len(texts))
        for text in texts:
            self.string(text)

    def uint32(self, value: int) -> None:
        self._fixed('I', value)

    def uint64(self, value: int) -> None:
        self._fixed('Q', value)

    def float64s(self, values, sequence: bool = False) -> None:
        """Consecutive float64 fields (nested Point, Vector3 flatten to these), or with ``sequence``
        a float64[] (its count first)."""
        self._array(np.asarray(values, dtype='<f8').ravel(), 8, sequence)

    def uint16s(self, values) -> None:
        """uint16[]: the count, then the values (each must fit 0..65535)."""
        values = np.asarray(values, dtype=np.int64).ravel()
        if values.size and (values.min() < 0 or values.max() > 0xFFFF):
            raise ValueError(f'uint16 values out of range: {values.min()}..{values.max()}')
        self._array(values.astype('<u2'), 2, True)

    def octets(self, values, signed: bool = False) -> None:
        """Consecutive one-byte fields: bool (as 0/1), uint8, or with ``signed`` int8."""
        self._buffer += struct.pack(f'<{len(values)}{"b" if signed else "B"}', *(int(v) for v in values))

    def _array(self, values: np.ndarray, size: int, sequence: bool) -> None:
        if sequence:
            self.uint32(values.size)
        if values.size:
            self._align(size)
            self._buffer += values.tobytes()

    def data(self) -> bytes:
        return bytes(self._buffer)
