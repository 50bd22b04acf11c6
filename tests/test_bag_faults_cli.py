"""Scenario runs as a user makes them without ROS: simulate --scenario, the ground truth in the bag, bag faults
(table, CSV, JSON), simulate --from-bag bit for bit, scenario errors; and the faults encoder byte for byte."""

import csv
import io
import json

import pytest
from bag_helpers import cli
from diagnostic_msgs.msg import DiagnosticArray
from rclpy.serialization import deserialize_message
from rosbags.typesys import Stores, get_typestore

from shaft_ros import interfaces as I
from shaft_ros.bag.reader import BagReader
from shaft_ros.physics.ground_truth import active_faults
from shaft_ros.physics.params import load_params
from shaft_ros.wire.faults import decode_faults, encode_faults

# at 1.0005 s falls between samples 1000 and 1001 at 1 kHz: the event takes effect at sample 1001
SCENARIO = """\
duration: 3
rpm: 105
seed: 1
events:
  - {at: 1.0005, set: {cylinder_gas_scale: [1, 1, 0, 1, 1, 1]}}
  - {at: 1.5, set: {k_t_factor: [0.7, 1, 1, 1, 1, 1]}}
  - {at: 2.25, set: {cylinder_gas_scale: [1, 1, 1, 1, 1, 1], k_t_factor: [1, 1, 1, 1, 1, 1]}}
"""
# (stamp [ns], fault names) of each change
TIMELINE = [(0, []), (1_001_000_000, ["cylinder 3 cut out"]),
            (1_500_000_000, ["cylinder 3 cut out", "segment 1 stiffness loss"]), (2_250_000_000, [])]


def run_ok(*args):
    proc = cli(*args, timeout=120)
    assert proc.returncode == 0, proc.stderr
    return proc.stdout


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    """A scenario run (bag A) and its re-make from A's run record (bag B)."""
    tmp = tmp_path_factory.mktemp("scenario")
    scenario = tmp / "scenario.yaml"
    scenario.write_text(SCENARIO)
    run_ok("simulate", "--scenario", str(scenario), "--out", str(tmp / "a"))
    run_ok("simulate", "--from-bag", str(tmp / "a"), "--out", str(tmp / "b"))
    return tmp / "a", tmp / "b", scenario


def _messages(path):
    with BagReader(path) as bag:
        return [(m.topic, m.log_time_ns, m.data) for m in bag.messages()]


def test_the_ground_truth_is_stamped_at_the_event_samples_and_repeated_each_second(runs):
    with BagReader(runs[0]) as bag:
        faults = [(m.log_time_ns, *decode_faults(m.data)) for m in bag.messages(["/shaft/faults"])]
        assert bag.topics["/shaft/faults"].qos_profiles[0]["durability"] == "transient_local"
    changes = [(stamp, [s.name for s in statuses]) for log, stamp, statuses in faults if log == stamp]
    assert changes == TIMELINE
    # repeats on the whole seconds, each with the stamp of the change in effect
    repeats = [(log, stamp) for log, stamp, _ in faults if log != stamp]
    assert repeats == [(1_000_000_000, 0), (2_000_000_000, 1_500_000_000), (3_000_000_000, 2_250_000_000)]
    cut = next(statuses for _, stamp, statuses in faults if stamp == TIMELINE[1][0])[0]
    assert (cut.level, cut.values) == (1, {"cylinder": "3", "gas_scale": "0.0"})


def test_from_bag_re_makes_a_scenario_run_bit_for_bit(runs):
    a, b = _messages(runs[0]), _messages(runs[1])
    gear = "/" + I.TOPIC_MEASURING_GEAR  # it publishes from its first counted revolution (0.57 s at 105 rpm) on
    assert len([m for m in a if m[0] != gear]) == 6 * 3000 + 4 + 3
    assert 3000 - 600 < len([m for m in a if m[0] == gear]) < 3000 - 570
    assert a == b


def test_bag_faults_prints_the_timeline_as_table_csv_and_json(runs):
    table = run_ok("bag", "faults", str(runs[0])).splitlines()
    assert [c.strip() for c in table[0].split("|")[1:5]] == ["stamp [s]", "time [s]", "fault", "parameters"]
    assert [row.split("|")[1].strip() for row in table[2:]] == [
        "0.000000000", "1.001000000", "1.500000000", "1.500000000", "2.250000000"]
    rows = list(csv.DictReader(io.StringIO(run_ok("bag", "faults", "--csv", str(runs[0])))))
    assert [(int(r["stamp_ns"]), float(r["time_s"]), r["fault"]) for r in rows] == [
        (0, 0.0, "healthy"), (1_001_000_000, 1.001, "cylinder 3 cut out"), (1_500_000_000, 1.5, "cylinder 3 cut out"),
        (1_500_000_000, 1.5, "segment 1 stiffness loss"), (2_250_000_000, 2.25, "healthy")]
    assert rows[3]["parameters"] == ("segment=1; segment_name=propeller_crank1; k_t_factor=0.7; k_l_factor=1.0")
    timeline = json.loads(run_ok("bag", "faults", "--json", str(runs[0])))
    assert [(s["stamp_ns"], [f["name"] for f in s["faults"]]) for s in timeline] == TIMELINE
    assert timeline[1]["faults"][0]["values"] == {"cylinder": "3", "gas_scale": "0.0"}


def test_bag_faults_of_a_bag_without_ground_truth_is_one_line(tmp_path):
    path = tmp_path / "plain"
    from shaft_ros.bag.writer import BagWriter

    with BagWriter(path) as w:
        w.add_topic("/shaft/rpm", "std_msgs/msg/Float64")
    proc = cli("bag", "faults", str(path))
    assert proc.returncode == 2 and len(proc.stderr.strip().splitlines()) == 1
    assert "need one /shaft/faults (diagnostic_msgs/msg/DiagnosticArray) topic" in proc.stderr


@pytest.mark.parametrize("text, args, message", [
    ("duration: 1\nrpm: 105\nevents:\n  - {at: 0.5, set: {cylinder_gas_scale: [1, 2]}}\n", [],
     "events[0] (at 0.5 s): set: cylinder_gas_scale: needs a list of 6 numbers"),
    ("duration: 1\nrpm: 105\nevents:\n  - {at: 0.5, set: {k_t: [1, 1, 1, 1, 1, 1]}}\n", [],
     "events[0] (at 0.5 s): set: k_t: is fixed for a run"),
    ("duration: 1\nrpm: 105\nevents:\n  - {at: 0.5, speed: 90}\n  - {at: 0.2, speed: 80}\n", [],
     "events[1] (at 0.2 s): comes before events[0] (at 0.5 s)"),
    ("duration: 1\nrpm: 105\nwind: 3\n", [], "unknown key 'wind'"),
    ("duration: 1\nrpm: 105\n", ["--rpm", "90"], "--rpm: a scenario run takes it from the scenario"),
    (None, [], "cannot read it"),
])
def test_a_bad_scenario_is_one_line_and_nothing_runs(tmp_path, text, args, message):
    scenario = tmp_path / "bad.yaml"
    if text is not None:
        scenario.write_text(text)
    proc = cli("simulate", "--scenario", str(scenario), "--out", str(tmp_path / "out"), *args)
    assert proc.returncode == 2, proc.stderr
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and message in lines[0] and "Traceback" not in proc.stderr
    assert (str(scenario) in lines[0]) == (not args)
    assert not (tmp_path / "out").exists()


@pytest.mark.parametrize("faults", [
    [],
    active_faults(load_params().replace(cylinder_gas_scale=(1, 1, 0, 1, 1, 1), k_l_factor=(1, 0.5, 1, 1, 1, 1),
                                        blade_damage_torque=1e4, ice_impact_torque=2e6), ice_start=3.25),
])
def test_the_faults_encoder_is_byte_for_byte_rosbags_and_rclpy_reads_it(faults):
    data = encode_faults(12_345_678_901, faults)
    msg = deserialize_message(data, DiagnosticArray)
    assert (msg.header.stamp.sec, msg.header.stamp.nanosec) == (12, 345_678_901)
    assert [(s.name, {kv.key: kv.value for kv in s.values}) for s in msg.status] == [tuple(f) for f in faults]
    # rclpy's own bytes are no reference: its padding bytes are whatever its buffer held (wire/encode.py)
    store = get_typestore(Stores.ROS2_JAZZY)
    name = "diagnostic_msgs/msg/DiagnosticArray"
    assert bytes(store.serialize_cdr(store.deserialize_cdr(data, name), name)) == data
    stamp, statuses = decode_faults(data)
    assert stamp == 12_345_678_901 and [(s.name, s.values) for s in statuses] == [tuple(f) for f in faults]


def test_a_replay_recorded_on_the_wall_clock_times_the_changes_from_the_first_state(tmp_path):
    """`record` logs a played bag's ground truth at wall time while its stamps stay the campaign's (from 0)."""
    from shaft_ros.bag.faults import fault_timeline
    from shaft_ros.bag.writer import BagWriter
    from shaft_ros.interfaces import TYPE_DIAGNOSTIC_ARRAY

    wall = 1_797_000_000 * 10**9
    with BagWriter(tmp_path / "run") as bag:
        bag.add_topic("/shaft/faults", TYPE_DIAGNOSTIC_ARRAY)
        for stamp, faults in ((0, []), (20 * 10**9, active_faults(load_params().replace(
                cylinder_gas_scale=(1, 1, 0, 1, 1, 1))))):
            bag.write("/shaft/faults", encode_faults(stamp, faults), wall + stamp + 3 * 10**8, wall + stamp)
    with BagReader(tmp_path / "run") as reader:
        assert [(s.stamp_ns, s.time_s) for s in fault_timeline(reader)] == [(0, 0.0), (20 * 10**9, 20.0)]
