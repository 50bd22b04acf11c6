"""``shaft-ros spectrum`` and ``analyze --bag`` on a bag written with the project's BagWriter."""

import json

import numpy as np
import pytest
from rclpy.serialization import serialize_message
from sensor_msgs.msg import JointState

from shaft_ros.bag.writer import BagWriter
from shaft_ros.cli import main
from shaft_ros.interfaces import SEGMENT_NAMES

FS, REV_HZ, SECONDS = 1000, 105 / 60, 12.0


def write_bag(path, with_crank=True):
    topics = ["/shaft/longitudinal", "/shaft/torsional"] + (["/shaft/crank"] if with_crank else [])
    with BagWriter(path) as bag:
        for t in topics:
            bag.add_topic(t, "sensor_msgs/msg/JointState")
        for i in range(int(SECONDS * FS)):
            theta = 2 * np.pi * REV_HZ * i / FS
            ns = 1_000_000_000 + i * 1_000_000
            vib = JointState(name=list(SEGMENT_NAMES), position=[3e-5 * np.cos(6 * theta) + 1e-5 * np.cos(13 * theta)] * 6,
                             velocity=[0.0] * 6, effort=[0.0] * 6)
            vib.header.stamp.sec, vib.header.stamp.nanosec = divmod(ns, 1_000_000_000)
            data = serialize_message(vib)
            bag.write("/shaft/longitudinal", data, ns, ns)
            bag.write("/shaft/torsional", data, ns, ns)
            if with_crank:
                crank = JointState(name=["crankshaft"], position=[theta % (2 * np.pi)], velocity=[2 * np.pi * REV_HZ])
                crank.header = vib.header
                bag.write("/shaft/crank", serialize_message(crank), ns, ns)
    return path


@pytest.fixture(scope="module")
def bag(tmp_path_factory):
    return write_bag(tmp_path_factory.mktemp("bags") / "run")


def test_spectrum_json_lists_the_recorded_orders(bag, capsys, tmp_path):
    assert main(["spectrum", str(bag), "--channel", SEGMENT_NAMES[0], "--json", "--plot", str(tmp_path / "p.png")]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["rpm"] == pytest.approx(105) and out["unit"] == "m" and out["method"] == "fft"
    peaks = out["channels"][SEGMENT_NAMES[0]]["peaks"]
    assert round(peaks[0]["order"], 2) == 6.0 and peaks[0]["amplitude"] == pytest.approx(3e-5, rel=0.01)
    assert round(peaks[1]["order"], 2) == 13.0 and peaks[1]["hz"] == pytest.approx(13 * REV_HZ, rel=1e-3)
    assert (tmp_path / "p.png").stat().st_size > 20000


def test_bag_without_crank_or_rpm_is_a_one_line_error(tmp_path, capsys):
    path = write_bag(tmp_path / "nocrank", with_crank=False)
    assert main(["spectrum", str(path)]) == 2
    err = capsys.readouterr().err
    assert "neither /shaft/crank nor /shaft/rpm" in err and "Traceback" not in err and err.count("\n") == 1


def test_unknown_channel_is_named(bag, capsys):
    assert main(["spectrum", str(bag), "--channel", "nope"]) == 2
    assert "no channel 'nope'" in capsys.readouterr().err


def test_analyze_bag_publishes_every_update(bag, capsys):
    assert main(["analyze", "--bag", str(bag), "--ros-args", "-p", "window_s:=4.0", "-p", "update_hz:=2.0"]) == 0
    assert "published 24 updates" in capsys.readouterr().out
