"""``shaft-ros sim --foxglove``: the node's topics over the Foxglove WebSocket protocol, read by the protocol's
own npm client (``@foxglove/ws-protocol``, installed by the test with npm) while a ROS subscriber reads the same
topics over DDS: every channel carries the ros2msg schema a bag records and the very CDR bytes the ROS topic
does; the shipped layout names only what the server serves; a bad address is one line before anything starts.
"""

import base64
import json
import os
import re
import shutil
import subprocess
import time
from pathlib import Path

import numpy as np
import pytest
import rclpy
from bag_helpers import CLI, cli
from rclpy.executors import SingleThreadedExecutor
from rclpy.serialization import deserialize_message
from std_msgs.msg import Float64MultiArray

from shaft_ros import interfaces as I
from shaft_ros.bag import schema
from shaft_ros.benchmarks.process import interrupt
from shaft_ros.node.foxglove_view import ORDER_STEP
from shaft_ros.node.qos import data_qos
from shaft_ros.node.raw_subscription import create_draining_subscription
from shaft_ros.wire.decode import decode_joint_states

CLIENT = Path(__file__).with_name("foxglove_client.js")
LAYOUT = Path(__file__).resolve().parents[1] / "shaft_ros" / "node" / "foxglove_layout.json"
PER_TOPIC = 200  # messages of each data topic the client keeps
SPECTRA = 9  # spectra (one a second of stamps) the client waits for: the last of a settled ship (4.7 s + 4 s)
TIMEOUT = 120.0  # [s] hang detector on a shared machine (the first run compiles the kernel for 30-50 s)


@pytest.fixture(scope="module")
def npm_client(tmp_path_factory):
    """A folder holding the npm client's packages, for ``node foxglove_client.js``."""
    folder = tmp_path_factory.mktemp("npm")
    proc = subprocess.run([shutil.which("npm") or "npm", "install", "--no-audit", "--no-fund", "--silent",
                           "--prefix", str(folder), "@foxglove/ws-protocol@0.8.0", "ws@8"],
                          capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr
    return folder / "node_modules"


@pytest.fixture(scope="module")
def served(npm_client):
    """(what the npm client got: advertisements and messages by topic, what a ROS subscriber got by topic) of one
    run of ``shaft-ros sim --foxglove 127.0.0.1:0`` (port 0: a free one, read from the node's log)."""
    sim = subprocess.Popen([*CLI, "sim", "--duration", "60", "--foxglove", "127.0.0.1:0"], stdout=subprocess.DEVNULL,
                           stderr=subprocess.PIPE, text=True)
    context = rclpy.Context()
    rclpy.init(context=context)
    ros = {absolute: [] for absolute in (I.absolute(t) for t, _ in I.DATA_TOPICS.values())}
    try:
        node = rclpy.create_node("foxglove_probe", context=context)
        executor = SingleThreadedExecutor(context=context)
        executor.add_node(node)
        for topic, type_name in I.DATA_TOPICS.values():
            store = ros[I.absolute(topic)]
            create_draining_subscription(node, schema.message_class(type_name), topic, data_qos(1000.0),
                                         lambda data, info, store=store: store.append(bytes(data)))
        port = None
        deadline = time.monotonic() + TIMEOUT
        for line in sim.stderr:  # the node logs the bound port once it serves, after the kernel is loaded
            found = re.search(r"Foxglove WebSocket protocol on ws://127\.0\.0\.1:(\d+)", line)
            if found:
                port = int(found.group(1))
                break
            assert time.monotonic() < deadline, "no Foxglove address logged"
        assert port is not None, "the node ended without serving"
        # the client's messages must be ones the ROS subscriber has too: it starts once every topic reached both
        while not all(ros.values()):
            assert sim.poll() is None and time.monotonic() < deadline, "no ROS message on some topic"
            executor.spin_once(timeout_sec=0.05)
        wait = ",".join([f"{I.absolute(t)}={PER_TOPIC}" for t, _ in I.DATA_TOPICS.values()]
                        + [f"/shaft/order_spectrum/ias/measuring_gear={SPECTRA}"])
        # into a file: the test spins its ROS node meanwhile and reads the client's lines when it has ended
        with open(npm_client.parent / "client.jsonl", "w+") as out, open(npm_client.parent / "client.err", "w+") as err:
            client = subprocess.Popen(["node", str(CLIENT), f"ws://127.0.0.1:{port}", str(PER_TOPIC),
                                       str(int(TIMEOUT * 1000)), wait], stdout=out, stderr=err, text=True,
                                      env={**os.environ, "NODE_PATH": str(npm_client)})
            while client.poll() is None:
                executor.spin_once(timeout_sec=0.05)
            out.seek(0)
            err.seek(0)
            lines, problems = out.read(), err.read()
        assert client.returncode == 0, problems
        for _ in range(40):  # what DDS delivers a little after the socket
            executor.spin_once(timeout_sec=0.05)
    finally:
        interrupt(sim, 30)
        context.try_shutdown()
    lines = [json.loads(line) for line in lines.splitlines()]
    advertised = {line["advertise"]: line for line in lines if "advertise" in line}
    messages = {}
    for line in lines:
        if "topic" in line:
            messages.setdefault(line["topic"], []).append((int(line["logTime"]), base64.b64decode(line["data"])))
    return advertised, messages, ros


def test_every_topic_is_advertised_with_the_schema_a_bag_records(served):
    advertised, _, _ = served
    expected = {I.absolute(topic): type_name for topic, type_name in I.DATA_TOPICS.values()}
    expected.update({I.absolute(I.TOPIC_FAULTS): I.TYPE_DIAGNOSTIC_ARRAY, I.TOPIC_DIAGNOSTICS: I.TYPE_DIAGNOSTIC_ARRAY,
                     I.absolute(I.TOPIC_SPEED_CMD): I.TYPE_FLOAT64})
    for topic, type_name in expected.items():
        channel = advertised[topic]
        assert (channel["encoding"], channel["schemaEncoding"], channel["schemaName"]) == ("cdr", "ros2msg", type_name)
        assert channel["schema"] == schema.message_definition(type_name), topic


def test_the_socket_carries_the_bytes_of_the_ros_topics(served):
    _, messages, ros = served
    for topic, type_name in I.DATA_TOPICS.values():
        topic = I.absolute(topic)
        got = [data for _, data in messages[topic]]
        assert len(got) == PER_TOPIC, topic
        if type_name == I.TYPE_JOINT_STATE:
            # each message is the ROS topic's message of the same stamp, and the log time is that stamp
            by_stamp = dict(zip(decode_joint_states(ros[topic]).stamp_ns.tolist(), ros[topic]))
            stamps = decode_joint_states(got).stamp_ns.tolist()
            assert [by_stamp.get(s) for s in stamps] == got, topic
            assert stamps == [t for t, _ in messages[topic]], topic
        else:  # shaft/rpm has no header: the same run of messages as on the ROS topic
            first = ros[topic].index(got[0])
            assert ros[topic][first:first + len(got)] == got


def test_the_ias_order_spectrum_is_served_on_the_analysis_nodes_grid(served):
    advertised, messages, _ = served
    assert advertised["/shaft/order_spectrum/orders"]["schemaName"] == "std_msgs/msg/Float64MultiArray"
    orders = np.array(deserialize_message(messages["/shaft/order_spectrum/orders"][0][1], Float64MultiArray).data)
    spectra = [np.array(deserialize_message(d, Float64MultiArray).data)
               for _, d in messages["/shaft/order_spectrum/ias/measuring_gear"]]
    assert len(spectra) >= SPECTRA and all(s.shape == orders.shape for s in spectra)
    assert orders[60] == pytest.approx(6 * 1.0) and orders[1] == pytest.approx(ORDER_STEP)
    # the firing order 6 of the free-end IAS stands out: at 105 rpm on the ship 0.11 rad/s
    last = spectra[-1]
    assert int(np.argmax(last)) == 60 and last[60] > 0.05


def test_the_shipped_layout_plots_what_the_server_serves(served):
    advertised, _, _ = served
    layout = json.loads(LAYOUT.read_text())
    panels = layout["configById"]
    paths = [p["value"] for c in panels.values() for p in c.get("paths", [])]
    topics = {re.match(r"(/[\w/]+?)\.", p).group(1) for p in paths}
    topics |= {c["topicToRender"] for c in panels.values() if "topicToRender" in c}
    assert topics <= set(advertised), topics - set(advertised)
    assert {"/shaft/measuring_gear", "/shaft/torque", "/shaft/axial_probe", "/shaft/rpm", "/diagnostics",
            "/shaft/order_spectrum/ias/measuring_gear"} <= topics

    def leaves(node):
        return [node] if isinstance(node, str) else leaves(node["first"]) + leaves(node["second"])

    assert sorted(leaves(layout["layout"])) == sorted(panels)  # every panel placed, none missing


@pytest.mark.parametrize("address, message", [("127.0.0.1:notaport", "the port must be a whole number"),
                                              ("127.0.0.1:70000", "the port must be from 0")])
def test_a_bad_address_is_one_line(address, message):
    proc = cli("sim", "--duration", "1", "--foxglove", address)
    assert proc.returncode == 2 and message in proc.stderr and len(proc.stderr.strip().splitlines()) == 1
