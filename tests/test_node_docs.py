"""msg_docs/ and the node agree: topics, types, directions, joint names, message fields, parameters."""

import re
from pathlib import Path

import pytest
from rclpy.qos import HistoryPolicy

from shaft_ros import interfaces as I
from shaft_ros.interfaces import DATA_TOPICS
from shaft_ros.node.parameters import parameter_table
from shaft_ros.node.qos import data_qos
from shaft_ros.physics.params import load_params

DOCS = Path(__file__).resolve().parents[1] / "msg_docs"
# doc file -> (name, type, direction, joint names or None, fields documented)
INTERFACES = {
    "torsional.md": (I.TOPIC_TORSIONAL, I.TYPE_JOINT_STATE, "published", I.SEGMENT_NAMES),
    "longitudinal.md": (I.TOPIC_LONGITUDINAL, I.TYPE_JOINT_STATE, "published", I.SEGMENT_NAMES),
    "crank.md": (I.TOPIC_CRANK, I.TYPE_JOINT_STATE, "published", (I.CRANK_JOINT_NAME,)),
    "rpm.md": (I.TOPIC_RPM, I.TYPE_FLOAT64, "published", None),
    "measuring_gear.md": (I.TOPIC_MEASURING_GEAR, I.TYPE_JOINT_STATE, "published", (I.GEAR_JOINT_NAME,)),
    "torque.md": (I.TOPIC_TORQUE, I.TYPE_JOINT_STATE, "published", (I.TORQUE_JOINT_NAME,)),
    "axial_probe.md": (I.TOPIC_AXIAL_PROBE, I.TYPE_JOINT_STATE, "published", (I.PROBE_JOINT_NAME,)),
    "speed_cmd.md": (I.TOPIC_SPEED_CMD, I.TYPE_FLOAT64, "subscribed", None),
    "diagnostics.md": (I.TOPIC_DIAGNOSTICS, I.TYPE_DIAGNOSTIC_ARRAY, "published", None),
    "clock.md": (I.TOPIC_CLOCK, I.TYPE_CLOCK, "published", None),
    "reset.md": ("~/reset", "std_srvs/srv/Trigger", "service", None),
    "faults.md": (I.TOPIC_FAULTS, I.TYPE_DIAGNOSTIC_ARRAY, "published", None),
    "ice_impact.md": ("~/ice_impact", "std_srvs/srv/Trigger", "service", None),
}
JOINT_STATE_FIELDS = ["header.stamp", "header.frame_id", "name", "position", "velocity", "effort"]


def _rows(text):
    """First cell -> the other cells, for every markdown table row (the first row of that name wins)."""
    rows = {}
    for line in text.splitlines():
        if line.startswith("|") and not line.startswith("|---"):
            cells = [c.strip() for c in line.strip("|").split("|")]
            rows.setdefault(cells[0].strip("`"), cells[1:])
    return rows


def _ticked(cell):
    return re.findall(r"`([^`]*)`", cell)


@pytest.mark.parametrize("doc", sorted(INTERFACES))
def test_interface_doc_matches_code(doc):
    name, type_name, direction, joints = INTERFACES[doc]
    text = (DOCS / doc).read_text()
    rows = _rows(text)
    key = "service" if direction == "service" else "topic"
    assert _ticked(rows[key][0])[0] == name
    assert _ticked(rows["type"][0]) == [type_name]
    assert rows["direction"][0] == direction
    assert "```yaml" in text, "every interface doc has an example message"
    if joints is not None:
        assert [r for r in rows if r in JOINT_STATE_FIELDS] == JOINT_STATE_FIELDS
        assert tuple(_ticked(rows["name"][0])) == joints
        for field in ("position", "velocity", "effort"):
            assert rows[field][1], f"{doc}: {field} has no unit column"


def test_index_lists_every_interface_and_the_node_publishes_them():
    rows = _rows((DOCS / "README.md").read_text())
    for name, type_name, direction, _ in INTERFACES.values():
        assert rows[name][:2] == [f"`{type_name}`", direction], name
    assert {topic for topic, _ in DATA_TOPICS.values()} | {I.TOPIC_FAULTS} == {
        n for n, t, d, _ in INTERFACES.values() if d == "published" and not n.startswith("/")}


def test_qos_doc_matches_the_data_profile():
    data = _rows((DOCS / "README.md").read_text())["data topics"]
    qos = data_qos(1000.0)
    assert data[0] == qos.reliability.name.lower() == "reliable"
    assert data[1] == "keep last" and qos.history == HistoryPolicy.KEEP_LAST
    assert _ticked(data[2]) == ["max(10, round(5 * sample_rate))"] and qos.depth == 5000 and data_qos(2.0).depth == 10
    assert data[3] == qos.durability.name.lower() == "volatile"


def test_parameter_doc_is_the_table_the_declarations_give():
    text = (DOCS / "parameters.md").read_text()
    table = "\n".join(line for line in text.splitlines() if line.startswith("|"))
    assert table == parameter_table(load_params()), (
        "msg_docs/parameters.md: replace its table with the output of "
        "python -c 'from shaft_ros.node.parameters import parameter_table as t; "
        "from shaft_ros.physics.params import load_params as p; print(t(p()))'")
