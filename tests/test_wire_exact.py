"""Every message we write is exact CDR: readers that check the length (rosbags), PlotJuggler's parser
(rosx_introspection, via mcap-bag-parser), mcap_ros2 and rclpy decode all of them alike, and each is byte for
byte what an independent serializer (rosbags, which writes into a zeroed buffer) makes of the same values,
so no message ends early or late or carries stray padding bytes.
"""

import dataclasses
import signal
import subprocess
import time
from pathlib import Path
from types import SimpleNamespace

import msgpack
import numpy as np
import pytest
import rclpy
import rosx_introspection
import yaml
from bag_helpers import CLI, cli
from mcap.reader import make_reader
from mcap.records import Header, Metadata
from mcap.stream_reader import StreamReader
from mcap_ros2.decoder import DecoderFactory
from rclpy.executors import SingleThreadedExecutor
from rclpy.serialization import deserialize_message
from rosbags.highlevel import AnyReader
from rosbags.typesys import Stores, get_typestore
from sensor_msgs.msg import JointState

from shaft_ros import interfaces as I
from shaft_ros.analysis.run_arrays import load_run
from shaft_ros.bag import metadata, schema
from shaft_ros.bag.reader import BagReader
from shaft_ros.cases.case_bags import CaseRun
from shaft_ros.cases.catalog import build_cases
from shaft_ros.node.qos import data_qos
from shaft_ros.node.raw_subscription import create_draining_subscription
from shaft_ros.physics.sensors import TWO_PI, true_columns
from shaft_ros.wire.encode import SampleEncoder

BAGS = Path(__file__).resolve().parent.parent / "bags"
SHIPPED = sorted(p.parent.name for p in BAGS.glob("*/metadata.yaml"))
ARRAYS = ("position", "velocity", "effort")
# [B] per message of each data topic: 6 segment joints, the one crank joint (effort empty), a Float64, the
# instruments' one joint each (the gear's angle and speed, the torque's effort, the probe's position)
SIZES = {"torsional": 316, "longitudinal": 316, "crank": 72, "rpm": 12, "measuring_gear": 80, "torque": 60,
         "axial_probe": 60}
GEAR = "/" + I.TOPIC_MEASURING_GEAR


def assert_gear_counts_from_its_first_revolution(found, n, rate, rpm):
    """The measuring gear publishes from the first revolution it counted on: n samples less one revolution's."""
    missing = n - found.pop(GEAR)[0]
    assert 60.0 / rpm * rate <= missing <= 60.0 / rpm * rate * (1 + 2 / 60) + 1


@pytest.fixture(scope="module")
def rosbags_store():
    """rosbags' own Jazzy types: an independent serializer (it writes into a zeroed buffer)."""
    return get_typestore(Stores.ROS2_JAZZY)


# -- decoding every message with every reader ---------------------------------------------------------

def _values(type_name, msg):
    """The content of a message decoded by rclpy, rosbags or mcap_ros2, as plain Python values."""
    if type_name == I.TYPE_JOINT_STATE:
        stamp = msg.header.stamp
        return (stamp.sec, stamp.nanosec, msg.header.frame_id, list(msg.name),
                *(np.asarray(getattr(msg, f), float).tolist() for f in ARRAYS))
    if type_name == I.TYPE_FLOAT64:
        return (msg.data,)
    if type_name == I.TYPE_CLOCK:
        return (msg.clock.sec, msg.clock.nanosec)
    if type_name == I.TYPE_DIAGNOSTIC_ARRAY:  # the ground truth on shaft/faults
        stamp = msg.header.stamp
        return (stamp.sec, stamp.nanosec, msg.header.frame_id,
                [(ord(s.level) if isinstance(s.level, bytes) else int(s.level), s.name, s.message, s.hardware_id,
                  [(kv.key, kv.value) for kv in s.values]) for s in msg.status])
    raise AssertionError(f"{type_name}: the test has no comparison for this type")


def _rosx_values(type_name, flat):
    """The same from rosx_introspection's flat keys (``/header/stamp/sec``, ``/name[0]``, ``/position[2]``)."""
    def array(field):
        items = [(int(k[len(field) + 2:-1]), v) for k, v in flat.items() if k.startswith(f"/{field}[")]
        return [v for _, v in sorted(items)]

    if type_name == I.TYPE_JOINT_STATE:
        return (flat["/header/stamp/sec"], flat["/header/stamp/nanosec"], flat["/header/frame_id"], array("name"),
                *(array(f) for f in ARRAYS))
    if type_name == I.TYPE_FLOAT64:
        return (flat["/data"],)
    if type_name == I.TYPE_DIAGNOSTIC_ARRAY:  # the ground truth: /status[i]/name, /status[i]/values[j]/key, ...
        count = len({k.split("]")[0] for k in flat if k.startswith("/status[")})
        statuses = []
        for i in range(count):
            pre = f"/status[{i}]"
            n_values = len({k.split("]")[1] for k in flat if k.startswith(f"{pre}/values[")})
            statuses.append((flat[f"{pre}/level"], flat[f"{pre}/name"], flat[f"{pre}/message"],
                             flat[f"{pre}/hardware_id"],
                             [(flat[f"{pre}/values[{j}]/key"], flat[f"{pre}/values[{j}]/value"])
                              for j in range(n_values)]))
        return (flat["/header/stamp/sec"], flat["/header/stamp/nanosec"], flat["/header/frame_id"], statuses)
    return (flat["/clock/sec"], flat["/clock/nanosec"])


def assert_every_message_decodes_everywhere(bag):
    """Decode every message of every topic of the bag directory ``bag`` with rosbags (types from the bag's
    own schemas), mcap_ros2, rclpy and rosx_introspection; all must agree, and rosbags' serialization of
    what it decoded must be the recorded bytes. Returns {topic: (message count, message sizes)}."""
    decoders = DecoderFactory()
    found = {}
    with AnyReader([bag]) as rosbags_reader:
        store = rosbags_reader.typestore
        total = rosbags_reader.message_count
        for path in sorted(bag.glob("*.mcap")):
            with open(path, "rb") as f:
                parsers = {}
                for sch, channel, message in make_reader(f).iter_messages():
                    type_name, raw = sch.name, message.data
                    if channel.id not in parsers:
                        parsers[channel.id] = (
                            decoders.decoder_for(channel.message_encoding, sch),
                            rosx_introspection.Parser(topic_name="", type_name=type_name, schema=sch.data.decode()),
                            schema.message_class(type_name),
                        )
                    mcap_ros2, rosx, rclpy_class = parsers[channel.id]
                    where = f"{path.name} {channel.topic} message at {message.log_time} ns ({len(raw)} bytes)"
                    by_rosbags = store.deserialize_cdr(raw, type_name)
                    expected = _values(type_name, by_rosbags)
                    assert _values(type_name, mcap_ros2(raw)) == expected, where
                    assert _values(type_name, deserialize_message(raw, rclpy_class)) == expected, where
                    assert _rosx_values(type_name, msgpack.unpackb(rosx.parse_to_msgpack(raw))) == expected, where
                    assert bytes(store.serialize_cdr(by_rosbags, type_name, little_endian=True)) == raw, where
                    count, sizes = found.get(channel.topic, (0, set()))
                    found[channel.topic] = (count + 1, sizes | {len(raw)})
    assert sum(n for n, _ in found.values()) == total > 0
    return found


@pytest.fixture(scope="module")
def sim_bag(tmp_path_factory):
    """A run of the real node (``shaft-ros sim --record``, unpaced so it also publishes /clock)."""
    bag = tmp_path_factory.mktemp("sim") / "run"
    result = cli("sim", "--duration", "2", "--real-time-factor", "0", "--record", str(bag), timeout=120)
    assert result.returncode == 0, result.stderr
    return bag


def test_recorded_run_decodes_in_every_reader(sim_bag):
    found = assert_every_message_decodes_everywhere(sim_bag)
    assert {"/" + topic: found["/" + topic][1] for topic, _ in I.DATA_TOPICS.values()} == {
        "/" + I.DATA_TOPICS[key][0]: {size} for key, size in SIZES.items()}
    assert_gear_counts_from_its_first_revolution(found, 2000, 1000.0, 105.0)
    data = {"/" + topic: 2000 for topic, _ in I.DATA_TOPICS.values() if "/" + topic != GEAR}  # 2 s at 1000 Hz
    assert {t: n for t, (n, _) in found.items() if t in data} == data
    assert found[I.TOPIC_CLOCK][0] > 0 and found[I.TOPIC_CLOCK][1] == {12}


def test_case_bag_decodes_in_every_reader(tmp_path):
    """A bag made by the code path of ``shaft-ros cases`` (what bags/ holds), kept short."""
    case = dataclasses.replace(build_cases()[0], duration_s=1.0, settle_s=0.2, sample_rate_hz=200.0)
    CaseRun(case).record(tmp_path / case.name)
    found = assert_every_message_decodes_everywhere(tmp_path / case.name)
    # 200 samples of each data topic (the gear's from its first revolution on); the ground truth at the first
    # sample (0.205 s) and its repeat at 1 s.
    assert_gear_counts_from_its_first_revolution(found, 200, 200.0, case.rpm)
    assert {t: n for t, (n, _) in found.items()} == {
        **{"/" + topic: 200 for topic, _ in I.DATA_TOPICS.values() if "/" + topic != GEAR},
        I.absolute(I.TOPIC_FAULTS): 2}

    # The analysis reads the 72-byte crank messages (column-wise, as fixed-layout messages) as rclpy does.
    crank = "/" + I.TOPIC_CRANK
    with BagReader(tmp_path / case.name) as reader:
        one_by_one = [deserialize_message(m.data, JointState) for m in reader.messages([crank])]
    run = load_run(tmp_path / case.name)
    assert run.crank_angle.tolist() == [m.position[0] for m in one_by_one]
    assert run.crank_speed.tolist() == [m.velocity[0] for m in one_by_one]


def test_live_topics_carry_the_exact_bytes(rosbags_store):
    """What a subscriber (and so `ros2 bag record`) receives from the running node, over DDS."""
    proc = subprocess.Popen([*CLI, "sim", "--duration", "60", "--ros-args", "-r", "__ns:=/wire"],
                            stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    context = rclpy.Context()
    rclpy.init(context=context)
    try:
        node = rclpy.create_node("wire_probe", context=context)
        executor = SingleThreadedExecutor(context=context)
        executor.add_node(node)
        types = {"/wire/" + topic: type_name for topic, type_name in I.DATA_TOPICS.values()}
        received = {topic: [] for topic in types}
        for topic, type_name in types.items():
            create_draining_subscription(node, schema.message_class(type_name), topic, data_qos(10000.0),
                                         lambda data, info, store=received[topic]: store.append(data))
        deadline = time.monotonic() + 60
        while min(len(r) for r in received.values()) < 500:
            assert proc.poll() is None and time.monotonic() < deadline, proc.stderr.read().decode()
            executor.spin_once(timeout_sec=0.05)
    finally:
        proc.send_signal(signal.SIGINT)
        proc.wait(timeout=30)
        context.try_shutdown()
    for key, (topic, type_name) in I.DATA_TOPICS.items():
        for raw in received["/wire/" + topic]:
            assert len(raw) == SIZES[key], topic
            msg = rosbags_store.deserialize_cdr(raw, type_name)
            assert bytes(rosbags_store.serialize_cdr(msg, type_name, little_endian=True)) == raw, topic


@pytest.mark.parametrize("name", SHIPPED)
def test_shipped_bags_decode_in_every_reader(name):
    found = assert_every_message_decodes_everywhere(BAGS / name)
    assert set(found) == {"/" + topic for topic, _ in I.DATA_TOPICS.values()} | {I.absolute(I.TOPIC_FAULTS)}


def test_bags_are_shipped():
    assert len(SHIPPED) >= 5, f"{BAGS}: expected the reference bags of `shaft-ros cases`"


# -- the templates against an independent serializer ------------------------------------------------

def _random_floats(rng, shape):
    """Values over the whole float64 range, signed zeros and infinities included."""
    values = rng.standard_normal(shape) * 10.0 ** rng.uniform(-300, 300, shape)
    flat = values.reshape(-1)
    flat[:4] = [0.0, -0.0, np.inf, -np.inf]
    return values


def test_templates_equal_an_independent_serialization_byte_for_byte(rosbags_store):
    rng = np.random.default_rng(8)
    n = 500
    stamps = rng.integers(0, 2**31, n) * 1_000_000_000 + rng.integers(0, 1_000_000_000, n)
    stamps[0] = 0
    six = {k: _random_floats(rng, (n, 6)) for k in ("beta", "beta_dot", "torque", "y", "y_dot", "force")}
    one = {k: _random_floats(rng, n) for k in ("omega", "rpm")}
    angle = rng.uniform(-1e3, 1e3, n)
    samples = SimpleNamespace(crank_angle=angle, **six, **one)
    encoder = SampleEncoder()
    encoded = {key: messages for key, (messages, _) in encoder.encode(stamps, true_columns(samples)).items()}

    types = rosbags_store.types
    joint_state, float64, clock = (types[t] for t in (I.TYPE_JOINT_STATE, I.TYPE_FLOAT64, I.TYPE_CLOCK))
    header, time_type = types["std_msgs/msg/Header"], types["builtin_interfaces/msg/Time"]

    def expected(type_name, msg):
        return bytes(rosbags_store.serialize_cdr(msg, type_name, little_endian=True))

    def stamp(i):
        return time_type(sec=int(stamps[i] // 1_000_000_000), nanosec=int(stamps[i] % 1_000_000_000))

    def state(i, names, *arrays):
        arrays += (np.empty(0),) * (3 - len(arrays))
        return joint_state(header=header(stamp=stamp(i), frame_id=""), name=list(names),
                           **{f: np.asarray(a, float) for f, a in zip(ARRAYS, arrays)})

    for i in range(n):
        assert encoded["torsional"][i] == expected(
            I.TYPE_JOINT_STATE, state(i, I.SEGMENT_NAMES, six["beta"][i], six["beta_dot"][i], six["torque"][i])), i
        assert encoded["longitudinal"][i] == expected(
            I.TYPE_JOINT_STATE, state(i, I.SEGMENT_NAMES, six["y"][i], six["y_dot"][i], six["force"][i])), i
        assert encoded["crank"][i] == expected(
            I.TYPE_JOINT_STATE, state(i, [I.CRANK_JOINT_NAME], [np.mod(angle[i], TWO_PI)], [one["omega"][i]])), i
        assert encoded["rpm"][i] == expected(I.TYPE_FLOAT64, float64(data=float(one["rpm"][i]))), i
        assert encoder.encode_clock(int(stamps[i])) == expected(I.TYPE_CLOCK, clock(clock=stamp(i))), i


# -- schema text as rosbag2 writes it -----------------------------------------------------------------

def _msg(type_name):
    pkg, name = type_name.split("/")
    return (schema.share_dir(pkg) / "msg" / f"{name}.msg").read_text()


def _block(type_name):
    return f"\n{'=' * 80}\nMSG: {type_name}\n{_msg(type_name)}"


def test_schema_lists_dependencies_depth_first_in_alphabetical_order():
    # rosbag2's get_full_text: each type's dependencies as a std::set (sorted), each followed at once by
    # its own; DiagnosticArray names std_msgs/Header before DiagnosticStatus, rosbag2 sorts them.
    assert schema.message_definition(I.TYPE_DIAGNOSTIC_ARRAY) == (
        _msg("diagnostic_msgs/DiagnosticArray") + _block("diagnostic_msgs/DiagnosticStatus")
        + _block("diagnostic_msgs/KeyValue") + _block("std_msgs/Header") + _block("builtin_interfaces/Time"))
    assert schema.message_definition(I.TYPE_JOINT_STATE) == (
        _msg("sensor_msgs/JointState") + _block("std_msgs/Header") + _block("builtin_interfaces/Time"))


# -- a killed recorder's file -------------------------------------------------------------------------

def _records(path):
    """The MCAP records of a file as far as they can be read (a killed writer's file ends mid-record)."""
    out = []
    with open(path, "rb") as f:
        try:
            for record in StreamReader(f, emit_chunks=True).records:
                out.append(record)
        except Exception:  # noqa: BLE001 - the cut end; everything before it is what the test is about
            pass
    return out


def test_killed_recorder_leaves_the_rosbag2_record_and_recover_copes(tmp_path):
    bag = tmp_path / "killed"
    proc = subprocess.Popen([*CLI, "sim", "--duration", "60", "--record", str(bag)],
                            stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    try:
        # Data chunks reach the file about every second; once some have, kill without any chance to close.
        deadline = time.monotonic() + 60
        file = bag / "killed_0.mcap"
        while not (file.exists() and file.stat().st_size > 20_000):
            assert proc.poll() is None and time.monotonic() < deadline, proc.stderr.read().decode()
            time.sleep(0.1)
        proc.send_signal(signal.SIGKILL)
    finally:
        proc.kill()
        proc.wait()
    assert not (bag / metadata.FILE_NAME).exists()  # it never got to close

    records = _records(file)
    assert isinstance(records[0], Header) and records[0].profile == "ros2"
    # First after the header, as rosbag2's writer puts it when it opens a file.
    assert isinstance(records[1], Metadata) and records[1].name == metadata.ROSBAG2_RECORD
    info = yaml.safe_load(records[1].metadata["serialized_metadata"])
    assert info["version"] == metadata.VERSION and info["storage_identifier"] == "mcap"
    assert info["relative_file_paths"] == ["killed_0.mcap"] and info["ros_distro"] == metadata.ROS_DISTRO
    assert sum(isinstance(r, Metadata) and r.name == metadata.ROSBAG2_RECORD for r in records) == 1
    with BagReader(file) as reader:
        assert yaml.safe_load(reader.metadata(metadata.ROSBAG2_RECORD)["serialized_metadata"]) == info
        kept = reader.message_count
    assert kept > 0

    result = cli("bag", "recover", str(file), "-o", str(tmp_path / "recovered"))
    assert result.returncode == 0, result.stderr
    with BagReader(tmp_path / "recovered") as reader:
        assert reader.message_count == kept
        final = yaml.safe_load(reader.metadata(metadata.ROSBAG2_RECORD)["serialized_metadata"])
    assert final == metadata.read(tmp_path / "recovered") and final["message_count"] == kept
    assert_every_message_decodes_everywhere(tmp_path / "recovered")
