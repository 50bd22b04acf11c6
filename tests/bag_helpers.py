"""Shared pieces of the bag tests: JointState samples and a subprocess runner of the CLI."""

import os
import subprocess
import sys

from rclpy.serialization import serialize_message
from sensor_msgs.msg import JointState

CLI = [sys.executable, "-m", "shaft_ros.cli"]


def joint_state(i):
    """A distinct JointState per index, so byte-for-byte comparisons can tell messages apart."""
    m = JointState()
    m.header.stamp.sec, m.header.stamp.nanosec = divmod(i, 1000)
    m.header.frame_id = "shaft"
    m.name = [f"segment{k}" for k in range(6)]
    m.position = [i * 1e-3 + k for k in range(6)]
    m.velocity = [float(-i)] * 6
    m.effort = [0.5 * i] * 6
    return m


def samples(n):
    return [serialize_message(joint_state(i)) for i in range(n)]


def cli(*args, timeout=60, **kwargs):
    """Run ``shaft-ros ARGS`` in a new process (inheriting the test's ROS domain); return CompletedProcess."""
    return subprocess.run([*CLI, *args], capture_output=True, text=True, timeout=timeout, env=os.environ, **kwargs)
