"""Serialized (CDR) messages built straight from what the topics report of stepper Samples, a batch at a time.

Each sample becomes one ``bytes`` per topic (unless a sensor dropout removes it), handed both to
``Publisher.publish`` (which takes serialized bytes and skips the Python-to-C message conversion) and to a
recorder, so a message is serialized once.
The messages of one topic all have the same byte layout (fixed joint names and frame_id), so a template,
with the byte offsets of its stamp and number fields, is filled for n samples at once with numpy.

The template is written here from the CDR rules, not taken from ``rclpy.serialization``: rclpy's buffer
ends 4 bytes past the data of a JointState whose last array is empty (76 bytes for the crank topic where
the data ends at 72, which rosbags rejects) and its alignment bytes are whatever the buffer held.
"""

from __future__ import annotations

import struct
from collections.abc import Sequence
from typing import TYPE_CHECKING

import numpy as np
import numpy.typing as npt

from shaft_ros.interfaces import CHANNELS
from shaft_ros.units import NS_PER_S

if TYPE_CHECKING:  # annotations only: encoding loads nothing of the physics
    from shaft_ros.physics.sensors import Measured

__all__ = ["Layout", "SampleEncoder"]

# Plain CDR (XCDR1), little endian, no options: what ROS 2's RMWs send on a little-endian host.
_ENCAPSULATION = b"\x00\x01\x00\x00"
JOINT_STATE_ARRAYS = ("position", "velocity", "effort")


class _CdrWriter:
    """One message in plain little-endian CDR, written field by field with every padding byte zero.

    Alignment counts from the byte after the 4-byte encapsulation header; a primitive is aligned to its
    size; a string is a uint32 length that counts the terminating NUL, then its bytes and the NUL; a
    sequence is a uint32 count, then its elements (aligned only when there is one). Each placeholder
    method writes zeros and returns the byte offset, in the whole message, of what it wrote.
    """

    def __init__(self) -> None:
        self.data = bytearray(_ENCAPSULATION)

    def _put(self, alignment: int, raw: bytes) -> int:
        self.data += bytes(-(len(self.data) - len(_ENCAPSULATION)) % alignment)
        start = len(self.data)
        self.data += raw
        return start

    def uint32(self, value: int) -> int:
        return self._put(4, struct.pack("<I", value))

    def octet(self, value: int) -> int:
        return self._put(1, bytes([value]))

    def stamp(self, stamp_ns: int) -> int:
        """builtin_interfaces/Time of ``stamp_ns`` [ns]: int32 sec, uint32 nanosec."""
        return self._put(4, struct.pack("<iI", *divmod(int(stamp_ns), NS_PER_S)))

    def string(self, text: str) -> None:
        raw = text.encode() + b"\x00"
        self.uint32(len(raw))
        self.data += raw

    def time(self) -> int:
        """builtin_interfaces/Time placeholder: int32 sec, uint32 nanosec."""
        return self._put(4, bytes(8))

    def float64(self) -> int:
        return self._put(8, bytes(8))

    def float64_sequence(self, count: int) -> int:
        """A sequence of ``count`` float64 placeholders; the offset of the first (if ``count`` is 0: of the end of
        the sequence, which has no element to align)."""
        self.uint32(count)
        return self._put(8, bytes(8 * count)) if count else len(self.data)


class Layout:
    """The serialized form of one message type: a template and the byte offsets of its stamp and float64 fields.

    ``template``: the whole message (bytes) with zeros where the values go; ``stamp``: offset of its
    (sec, nanosec) pair, or None for an unstamped type; ``fields``: (offset, number of float64) per field.
    """

    def __init__(self, template: bytes | bytearray, stamp: int | None, fields: Sequence[tuple[int, int]]) -> None:
        self.template = np.frombuffer(bytes(template), np.uint8)
        self.size = len(template)
        self.stamp = stamp
        self.fields = fields

    def encode(self, stamp_ns: npt.NDArray[np.int64] | Sequence[int], *columns: npt.NDArray[np.float64]) -> list[bytes]:
        """One ``bytes`` per row: ``stamp_ns`` (n,) int64 [ns]; one (n, k) or (n,) float64 array per field."""
        n = len(stamp_ns)
        buf = np.empty((n, self.size), np.uint8)
        buf[:] = self.template
        if self.stamp is not None:
            sec, nsec = np.divmod(np.asarray(stamp_ns, np.int64), NS_PER_S)
            stamp = buf[:, self.stamp:self.stamp + 8].view("<u4")
            stamp[:, 0] = sec
            stamp[:, 1] = nsec
        for (start, k), values in zip(self.fields, columns):
            buf[:, start:start + 8 * k].view("<f8")[:] = np.reshape(values, (n, k))
        data = buf.tobytes()
        size = self.size
        return [data[i:i + size] for i in range(0, n * size, size)]


def _joint_state_layout(names: Sequence[str], filled: Sequence[str]) -> Layout:
    """sensor_msgs/JointState with an empty frame_id, the joints ``names``, and of position, velocity, effort the
    arrays ``filled`` holding one value per joint (in that order), the others empty."""
    cdr = _CdrWriter()
    stamp = cdr.time()
    cdr.string("")  # header.frame_id
    cdr.uint32(len(names))
    for name in names:
        cdr.string(name)
    fields = [(cdr.float64_sequence(len(names) if a in filled else 0), len(names)) for a in JOINT_STATE_ARRAYS]
    return Layout(cdr.data, stamp, [f for f, a in zip(fields, JOINT_STATE_ARRAYS) if a in filled])


def _float64_layout() -> Layout:
    """std_msgs/Float64."""
    cdr = _CdrWriter()
    data = cdr.float64()
    return Layout(cdr.data, None, [(data, 1)])


def _clock_layout() -> Layout:
    """rosgraph_msgs/Clock."""
    cdr = _CdrWriter()
    stamp = cdr.time()
    return Layout(cdr.data, stamp, [])


class SampleEncoder:
    """Encodes what the data topics report of a batch of samples (physics.sensors.Measured) into their
    serialized messages.

    ``torsional``: JointState of the six segments, position = beta [rad], velocity = beta_dot [rad/s],
    effort = torque [N m]. ``longitudinal``: y [m], y_dot [m/s], axial force [N]. ``crank``: one joint,
    position = crank angle wrapped to [0, 2 pi) [rad], velocity = crank speed [rad/s], no effort.
    ``rpm``: Float64 crank speed [rev/min].
    """

    def __init__(self) -> None:
        # a JointState topic fills the arrays its CHANNELS fields name, for its joints
        self.layouts = {key: _joint_state_layout(joints, [f for f, _ in fields]) if joints else _float64_layout()
                        for key, (fields, joints) in CHANNELS.items()}
        self.clock = _clock_layout()

    def encode(self, stamp_ns: npt.NDArray[np.int64],
               measured: Measured) -> dict[str, tuple[list[bytes], npt.NDArray[np.int64]]]:
        """{topic key: (list of bytes, (m,) int64 stamps [ns] of those messages)} of ``measured`` (a Measured of
        n samples stamped ``stamp_ns``, (n,) int64 [ns]). A sample a topic drops (``measured.keep``) has no
        message on it; without dropouts each topic gets all n, with ``stamp_ns`` itself."""
        out: dict[str, tuple[list[bytes], npt.NDArray[np.int64]]] = {}
        for key, columns in measured.columns.items():
            keep = measured.keep[key]
            stamps = stamp_ns if keep is None else stamp_ns[keep]
            if keep is not None:
                columns = tuple(c[keep] for c in columns)
            out[key] = (self.layouts[key].encode(stamps, *columns), stamps)
        return out

    def encode_clock(self, stamp_ns: int) -> bytes:
        """Serialized rosgraph_msgs/Clock at ``stamp_ns`` [ns]."""
        return self.clock.encode([stamp_ns])[0]
