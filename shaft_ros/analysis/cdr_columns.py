"""Decode many serialized sensor_msgs/JointState (or std_msgs/Float64) messages at once into numpy columns.

Messages of one publisher share a layout (same frame_id and joint names, so the same byte length and
the same field offsets); decoding them as one byte matrix is ~100x faster than rclpy's per-message
``deserialize_message``, which is what makes an hour of 1 kHz data load in seconds.
"""

import struct
from dataclasses import dataclass

import numpy as np
from numba import njit

from shaft_ros.analysis import AnalysisError

_ENCAPSULATION = {b"\x00\x01": "<", b"\x00\x00": ">"}  # plain CDR, little / big endian
_HEADER = 4  # encapsulation bytes; CDR alignment counts from after them


@dataclass(frozen=True)
class JointStateColumns:
    """``stamp_ns`` (n,) int64 header stamps [ns]; ``names`` the joint names; ``position``, ``velocity``,
    ``effort`` (n, len(names)) float64 in the publisher's units (empty second axis where a field is empty)."""

    stamp_ns: np.ndarray
    names: tuple
    position: np.ndarray
    velocity: np.ndarray
    effort: np.ndarray


@dataclass(frozen=True)
class _Layout:
    endian: str
    size: int
    names: tuple
    fixed: tuple  # (start, stop) byte ranges that must repeat in every message: strings and counts, not padding
    arrays: tuple  # (byte offset, count) of position, velocity, effort


def _endian(data):
    """numpy byte-order character of a serialized message ``data`` (bytes), from its CDR encapsulation."""
    endian = _ENCAPSULATION.get(bytes(data[:2]))
    if endian is None:
        raise AnalysisError(f"not a plain-CDR message (encapsulation {bytes(data[:4]).hex()})")
    return endian


def _layout(data):
    """Field offsets of one serialized JointState."""
    endian = _endian(data)
    pos = 8  # sec, nanosec
    u32 = lambda at: struct.unpack_from(endian + "I", data, _HEADER + at)[0]
    align = lambda at, n: (at + n - 1) // n * n
    fixed = []  # padding bytes are left out: serializers need not zero them
    try:
        fixed.append((pos, pos + 4 + u32(pos)))  # frame_id
        pos = align(fixed[-1][1], 4)
        count = u32(pos)
        fixed.append((pos, pos + 4))
        pos += 4
        names = []
        for _ in range(count):
            pos = align(pos, 4)
            length = u32(pos)
            names.append(bytes(data[_HEADER + pos + 4 : _HEADER + pos + 3 + length]).decode())
            fixed.append((pos, pos + 4 + length))
            pos += 4 + length
        arrays = []
        for _ in range(3):
            pos = align(pos, 4)
            count = u32(pos)
            fixed.append((pos, pos + 4))
            pos += 4
            if count:
                pos = align(pos, 8)
            arrays.append((_HEADER + pos, count))
            pos += 8 * count
    except struct.error:
        raise AnalysisError("truncated JointState message") from None
    if _HEADER + pos > len(data):
        raise AnalysisError("truncated JointState message")
    return _Layout(endian, len(data), tuple(names), tuple((_HEADER + a, _HEADER + b) for a, b in fixed), tuple(arrays))


@njit(cache=True)
def _rows_match(raw, ranges):
    """Whether every row of ``raw`` (n, size) holds row 0's bytes in each [start, stop) of ``ranges``."""
    for i in range(1, raw.shape[0]):
        for r in range(ranges.shape[0]):
            for k in range(ranges[r, 0], ranges[r, 1]):
                if raw[i, k] != raw[0, k]:
                    return False
    return True


def _matrix(messages, size=None):
    """``messages`` (a sequence of bytes, or already an (n, size) uint8 matrix) as one (n, size) uint8 matrix."""
    if isinstance(messages, np.ndarray):
        return messages
    size = len(messages[0]) if size is None else size
    if any(len(m) != size for m in messages):
        raise AnalysisError("messages change size midway (joint names or array lengths changed)")
    return np.frombuffer(b"".join(messages), dtype=np.uint8).reshape(len(messages), size)


def decode_joint_states(messages):
    """Decode serialized JointState ``messages`` sharing one layout: a sequence of bytes, or the (n, size)
    uint8 matrix of BagReader.message_matrix.

    Raises AnalysisError if the messages change joint names, frame_id or array lengths midway.
    """
    if not len(messages):
        raise AnalysisError("no JointState messages to decode")
    raw = _matrix(messages)
    layout = _layout(raw[0].tobytes())
    if not _rows_match(raw, np.array(layout.fixed, np.int64).reshape(-1, 2)):
        raise AnalysisError("JointState messages change joint names or frame_id midway")
    stamp = raw[:, _HEADER : _HEADER + 8].copy().view(layout.endian + "u4")
    columns = [raw[:, o : o + 8 * c].copy().view(layout.endian + "f8").astype(float, copy=False)
               for o, c in layout.arrays]
    return JointStateColumns(
        stamp[:, 0].astype(np.int64) * 1_000_000_000 + stamp[:, 1].astype(np.int64),
        layout.names,
        *columns,
    )


def decode_float64(messages):
    """Values (n,) of serialized std_msgs/Float64 ``messages`` (sequence of bytes or (n, 12) uint8 matrix)."""
    raw = _matrix(messages, 12) if len(messages) else None
    if raw is None or raw.shape[1] != 12:
        raise AnalysisError("not a sequence of std_msgs/Float64 messages")
    endian = _endian(raw[0].tobytes())
    return raw[:, _HEADER:].copy().view(endian + "f8")[:, 0].astype(float)
