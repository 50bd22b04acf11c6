"""Serialized (CDR) messages built straight from stepper Samples, a whole batch at a time.

Each sample becomes one ``bytes`` per topic, handed both to ``Publisher.publish`` (which takes serialized
bytes and skips the Python-to-C message conversion) and to a recorder, so a message is serialized once.
The messages of one topic all have the same byte layout (fixed joint names and frame_id), so a template
serialized once by rclpy, with the byte offsets of its stamp and number fields, is filled for n samples at
once with numpy. Because the template comes from ``rclpy.serialization`` the bytes are what the active RMW
would produce itself.
"""

import math

import numpy as np
from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy
from rclpy.serialization import serialize_message
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64

from shaft_ros.interfaces import CRANK_JOINT_NAME, SEGMENT_NAMES

TWO_PI = 2.0 * math.pi
_ENDIAN = {b"\x00\x01": "<", b"\x00\x00": ">"}  # CDR encapsulation id: little / big endian
_NS_PER_S = 1_000_000_000


def _offset(data, pattern):
    """Byte offset of the one occurrence of ``pattern`` in ``data``."""
    first = data.find(pattern)
    if first < 0 or data.find(pattern, first + 1) >= 0:
        raise RuntimeError(f"probe value {pattern.hex()} not found exactly once in the serialized template")
    return first


class Layout:
    """The serialized form of one message type: a template and the byte offsets of its stamp and float64 fields.

    ``build(stamp, values)`` returns a message with ``stamp`` = (sec, nanosec) (ignored when ``stamped`` is
    false) and one list of floats per float64 field, of the lengths ``n_values``. The layout is found by
    serializing one message with distinct probe values and locating their bytes.
    """

    def __init__(self, build, n_values, stamped=True):
        sec, nsec = 0x3A5B7C1D, 0x1E2F3A4B  # byte patterns no template field holds
        probes = [[1.0e-300 * (1 + f * 64 + j) for j in range(n)] for f, n in enumerate(n_values)]
        data = serialize_message(build((sec, nsec), probes))
        self.endian = _ENDIAN[data[:2]]
        self.template = np.frombuffer(data, np.uint8)
        self.size = len(data)
        self.stamp = _offset(data, np.array([sec, nsec], self.endian + "u4").tobytes()) if stamped else None
        self.fields = [(_offset(data, np.array(v, self.endian + "f8").tobytes()), len(v)) for v in probes]

    def encode(self, stamp_ns, *columns):
        """One ``bytes`` per row: ``stamp_ns`` (n,) int64 [ns]; one (n, k) or (n,) float64 array per field."""
        n = len(stamp_ns)
        buf = np.empty((n, self.size), np.uint8)
        buf[:] = self.template
        if self.stamp is not None:
            sec, nsec = np.divmod(np.asarray(stamp_ns, np.int64), _NS_PER_S)
            stamp = buf[:, self.stamp:self.stamp + 8].view(self.endian + "u4")
            stamp[:, 0] = sec
            stamp[:, 1] = nsec
        for (start, k), values in zip(self.fields, columns):
            buf[:, start:start + 8 * k].view(self.endian + "f8")[:] = np.reshape(values, (n, k))
        data = buf.tobytes()
        size = self.size
        return [data[i:i + size] for i in range(0, n * size, size)]


def _joint_state_layout(names, n_fields):
    def build(stamp, values):
        msg = JointState(name=list(names))
        msg.header.stamp.sec, msg.header.stamp.nanosec = stamp
        for field, v in zip(("position", "velocity", "effort"), values):
            setattr(msg, field, v)
        return msg

    return Layout(build, [len(names)] * n_fields)


def _float64_layout():
    return Layout(lambda stamp, values: Float64(data=values[0][0]), [1], stamped=False)


def _clock_layout():
    def build(stamp, values):
        msg = Clock()
        msg.clock.sec, msg.clock.nanosec = stamp
        return msg

    return Layout(build, [])


def data_qos(sample_rate):
    """QoS of the data topics: reliable, keep last about one second of samples (``sample_rate`` [Hz]); a
    reliable publisher serves reliable and best-effort subscribers alike."""
    return QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=max(10, round(sample_rate)),
                      reliability=ReliabilityPolicy.RELIABLE)


class SampleEncoder:
    """Encodes a batch of Samples into the serialized messages of every data topic.

    ``torsional``: JointState of the six segments, position = beta [rad], velocity = beta_dot [rad/s],
    effort = torque [N m]. ``longitudinal``: y [m], y_dot [m/s], axial force [N]. ``crank``: one joint,
    position = crank angle wrapped to [0, 2 pi) [rad], velocity = crank speed [rad/s], no effort.
    ``rpm``: Float64 crank speed [rev/min].
    """

    def __init__(self):
        # one byte layout serves both segment topics
        self.torsional = self.longitudinal = _joint_state_layout(SEGMENT_NAMES, 3)
        self.crank = _joint_state_layout((CRANK_JOINT_NAME,), 2)
        self.rpm = _float64_layout()
        self.clock = _clock_layout()

    def encode(self, stamp_ns, samples):
        """{field name of this encoder: list of bytes, one per sample} for the four data topics."""
        return {
            "torsional": self.torsional.encode(stamp_ns, samples.beta, samples.beta_dot, samples.torque),
            "longitudinal": self.longitudinal.encode(stamp_ns, samples.y, samples.y_dot, samples.force),
            "crank": self.crank.encode(stamp_ns, np.mod(samples.crank_angle, TWO_PI), samples.omega),
            "rpm": self.rpm.encode(stamp_ns, samples.rpm),
        }

    def encode_clock(self, stamp_ns):
        """Serialized rosgraph_msgs/Clock at ``stamp_ns`` [ns]."""
        return self.clock.encode([stamp_ns])[0]
