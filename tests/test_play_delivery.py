"""``shaft-ros play`` (its own process) into reliable subscribers of this process that exist before it starts.

No test here waits for discovery: holding replay until the subscribers that exist are matched, and the exit
until they acknowledged everything, is the player's job (``--wait-for-match``, ``--wait-for-subscribers``).
"""

import subprocess
import time

import pytest
import rclpy
from bag_helpers import CLI, cli, samples
from rclpy.executors import SingleThreadedExecutor
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

from shaft_ros.bag.reader import BagReader
from shaft_ros.bag.schema import message_class
from shaft_ros.bag.writer import BagWriter
from shaft_ros.benchmarks.process import record_default_run
from shaft_ros.interfaces import DATA_TOPICS, absolute
from shaft_ros.node.qos import profile_to_dict
from shaft_ros.node.raw_subscription import create_draining_subscription

TIMEOUT_S = 60.0  # [s] hang detector for a play run
# Deep enough for every message of a test: this process may take them later than they arrive.
RELIABLE = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=100_000, reliability=ReliabilityPolicy.RELIABLE)


class Subscribers:
    """Reliable raw subscriptions of this process, one per topic, keeping every message's bytes in order."""

    def __init__(self):
        self.context = rclpy.Context()
        rclpy.init(context=self.context)
        self.node = rclpy.create_node("play_delivery_probe", context=self.context)
        self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)
        self.received = {}

    def subscribe(self, topic, type_name, qos=RELIABLE):
        store = self.received.setdefault(topic, [])
        create_draining_subscription(self.node, message_class(type_name), topic, qos,
                                     lambda data, info: store.append(bytes(data)))
        return store

    def spin_until(self, done, timeout_s=TIMEOUT_S):
        end = time.monotonic() + timeout_s
        while not done() and time.monotonic() < end:
            self.executor.spin_once(timeout_sec=0.05)

    def close(self):
        self.node.destroy_node()
        self.context.try_shutdown()


@pytest.fixture
def subscribers():
    s = Subscribers()
    yield s
    s.close()


def _expected(bag):
    with BagReader(bag) as reader:
        topics = {name: info.type for name, info in reader.topics.items()}
        return topics, {name: [m.data for m in reader.messages(topics=[name])] for name in topics}


def _play(subscribers, bag, *options, expected=None):
    """Run ``shaft-ros play BAG OPTIONS`` while spinning ``subscribers``; then spin until they hold
    ``expected`` ({topic: [bytes]}) or the hang detector fires. Returns play's CompletedProcess-like result."""
    player = subprocess.Popen([*CLI, "play", str(bag), *options], stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                              text=True)
    subscribers.spin_until(lambda: player.poll() is not None)
    if player.poll() is None:
        player.kill()
    out, err = player.communicate()
    if expected is not None:
        # What play had acknowledged is in this process's reader queues, not all taken yet: 41 424 messages of
        # the seven topics take this Python subscriber some 4 s idle and three times that beside busy cores.
        subscribers.spin_until(lambda: all(len(subscribers.received[t]) >= len(d) for t, d in expected.items()),
                               timeout_s=60.0)
    return subprocess.CompletedProcess(player.args, player.returncode, out, err)


def test_rate_1_delivers_every_message_in_order(tmp_path, subscribers):
    bag = tmp_path / "paced"
    data = samples(300)
    with BagWriter(bag) as w:  # 3 s at 100 Hz on two topics, interleaved
        for topic in ("/delivery/a", "/delivery/b"):
            w.add_topic(topic, "sensor_msgs/msg/JointState", [profile_to_dict(QoSProfile(depth=10))])
        for i, d in enumerate(data):
            t = 10**18 + i * 10_000_000
            w.write("/delivery/a" if i % 2 else "/delivery/b", d, t, t)
    topics, expected = _expected(bag)
    for topic, type_name in topics.items():
        subscribers.subscribe(topic, type_name)
    played = _play(subscribers, bag, expected=expected)
    assert played.returncode == 0 and "warning" not in played.stderr and "Traceback" not in played.stderr, \
        played.stderr
    assert subscribers.received == expected


def test_rate_0_delivers_every_message_of_every_topic_in_order(tmp_path, subscribers):
    bag = tmp_path / "run"
    record_default_run(bag, 6)  # 6 s of the node's seven topics at 1 kHz: 41 424 messages
    topics, expected = _expected(bag)
    # ... and the ground truth (transient local): at the first sample and on each whole second after it.
    data_topics = [absolute(topic) for key, (topic, _) in DATA_TOPICS.items() if key != "measuring_gear"]
    gear = absolute(DATA_TOPICS["measuring_gear"][0])  # from its first counted revolution (0.57 s at 105 rpm) on
    assert {t: len(m) for t, m in expected.items() if t != gear} == {**dict.fromkeys(data_topics, 6_000),
                                                                     "/shaft/faults": 7}
    assert 6_000 - 600 < len(expected[gear]) < 6_000 - 570
    for topic, type_name in topics.items():
        subscribers.subscribe(topic, type_name)
    played = _play(subscribers, bag, "--rate", "0", expected=expected)
    assert played.returncode == 0 and "warning" not in played.stderr and "Traceback" not in played.stderr, \
        played.stderr
    for topic in topics:
        got = subscribers.received[topic]
        assert got == expected[topic], f"{topic}: {len(got)} of {len(expected[topic])}, first at index " \
            f"{expected[topic].index(got[0]) if got else None}"


def test_wait_for_subscribers_holds_replay_for_a_subscriber_that_comes_later(tmp_path, subscribers):
    bag = tmp_path / "late"
    data = samples(50)
    with BagWriter(bag) as w:
        w.add_topic("/delivery/late", "sensor_msgs/msg/JointState", [profile_to_dict(QoSProfile(depth=10))])
        for i, d in enumerate(data):
            w.write("/delivery/late", d, 10**18 + i * 1_000_000, 10**18 + i * 1_000_000)
    player = subprocess.Popen([*CLI, "play", str(bag), "--rate", "0", "--wait-for-subscribers", "1"],
                              stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    # The player is up and waiting before there is anything to match: only then subscribe.
    subscribers.spin_until(lambda: subscribers.node.count_publishers("/delivery/late") > 0 or player.poll() is not None)
    assert player.poll() is None, player.communicate()
    store = subscribers.subscribe("/delivery/late", "sensor_msgs/msg/JointState")
    subscribers.spin_until(lambda: player.poll() is not None)
    subscribers.spin_until(lambda: len(store) >= len(data), timeout_s=10.0)
    assert player.wait(1) == 0, player.communicate()
    assert store == data


def test_incompatible_subscriber_is_named_and_not_waited_for(tmp_path, subscribers):
    bag = tmp_path / "volatile"
    with BagWriter(bag) as w:
        w.add_topic("/delivery/volatile", "sensor_msgs/msg/JointState", [profile_to_dict(QoSProfile(depth=10))])
        for i, d in enumerate(samples(20)):
            w.write("/delivery/volatile", d, 10**18 + i * 1_000_000, 10**18 + i * 1_000_000)
    latched = QoSProfile(depth=10, durability=DurabilityPolicy.TRANSIENT_LOCAL)  # a volatile offer never serves it
    store = subscribers.subscribe("/delivery/volatile", "sensor_msgs/msg/JointState", latched)
    # Waiting for it would outlast the hang detector: --wait-for-match is far longer.
    played = _play(subscribers, bag, "--rate", "0", "--wait-for-match", str(3 * TIMEOUT_S))
    assert played.returncode == 0, played.stderr
    lines = [line for line in played.stderr.splitlines() if "warning" in line]
    assert len(lines) == 1 and "/delivery/volatile: not delivered to /play_delivery_probe" in lines[0] \
        and "transient local" in lines[0].lower(), played.stderr
    assert store == []


@pytest.mark.parametrize("option, value, message", [
    ("--wait-for-match", "-1", "--wait-for-match must be >= 0 seconds, got -1.0"),
    ("--wait-for-match", "nan", "--wait-for-match must be >= 0 seconds, got nan"),
    ("--wait-for-subscribers", "-2", "--wait-for-subscribers must be >= 0, got -2"),
])
def test_bad_wait_options_are_one_line_errors(tmp_path, option, value, message):
    bag = tmp_path / "tiny"
    with BagWriter(bag) as w:
        w.add_topic("/delivery/tiny", "sensor_msgs/msg/JointState")
        w.write("/delivery/tiny", samples(1)[0], 1, 1)
    result = cli("play", str(bag), option, value)
    assert result.returncode == 2 and result.stderr == f"shaft-ros play: error: {message}\n"
