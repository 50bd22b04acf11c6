"""Names shared by the node, the recorder, the analysis and the docs: topics, message types, channel names.

Units follow REP-103 (SI: rad, m, s, N, N m); rpm is the one exception, named in the topic.
"""

# Shaft segment i joins mass i and mass i+1 (mass 1 = propeller, masses 2-7 = cranks 1-6).
SEGMENT_NAMES = (
    "propeller_crank1",
    "crank1_crank2",
    "crank2_crank3",
    "crank3_crank4",
    "crank4_crank5",
    "crank5_crank6",
)
CRANK_JOINT_NAME = "crankshaft"

TOPIC_TORSIONAL = "shaft/torsional"
TOPIC_LONGITUDINAL = "shaft/longitudinal"
TOPIC_CRANK = "shaft/crank"
TOPIC_RPM = "shaft/rpm"
TOPIC_SPEED_CMD = "shaft/speed_cmd"
TOPIC_DIAGNOSTICS = "/diagnostics"
TOPIC_CLOCK = "/clock"

TYPE_JOINT_STATE = "sensor_msgs/msg/JointState"
TYPE_FLOAT64 = "std_msgs/msg/Float64"
TYPE_DIAGNOSTIC_ARRAY = "diagnostic_msgs/msg/DiagnosticArray"
TYPE_CLOCK = "rosgraph_msgs/msg/Clock"

# The simulator's data topics: encoder field -> (topic, type), in publishing order.
DATA_TOPICS = {"torsional": (TOPIC_TORSIONAL, TYPE_JOINT_STATE),
               "longitudinal": (TOPIC_LONGITUDINAL, TYPE_JOINT_STATE),
               "crank": (TOPIC_CRANK, TYPE_JOINT_STATE),
               "rpm": (TOPIC_RPM, TYPE_FLOAT64)}


def absolute(name):
    """``name`` with a leading slash (the fully qualified form of a topic in the root namespace)."""
    return name if name.startswith("/") else "/" + name
