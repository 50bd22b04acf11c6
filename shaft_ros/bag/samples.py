"""The simulator's own samples, written straight into a bag (no DDS round trip), and its run record.

Used by ``shaft-ros simulate --out`` and ``shaft-ros sim --record``: the same serialized bytes the node
publishes, on the same topics with the QoS it offers, stamped on the sample grid; log time and publish
time are the sample stamp. The run record holds the resolved parameter set, so the run can be re-made.
"""

import json

import yaml

from shaft_ros import __version__
from shaft_ros import interfaces as I
from shaft_ros.bag.metadata import RUN_PARAMETERS_RECORD
from shaft_ros.bag.writer import BagWriter
from shaft_ros.params import from_dict

TOPIC_TYPES = {"torsional": (I.TOPIC_TORSIONAL, I.TYPE_JOINT_STATE),
               "longitudinal": (I.TOPIC_LONGITUDINAL, I.TYPE_JOINT_STATE),
               "crank": (I.TOPIC_CRANK, I.TYPE_JOINT_STATE),
               "rpm": (I.TOPIC_RPM, I.TYPE_FLOAT64)}


def run_record(params, **run):
    """The MCAP metadata record of a run: preset, software version, every model value (YAML) and ``run``
    settings (sample rate, initial rpm, ...)."""
    record = {"preset": params.preset, "software_version": __version__,
              "parameters": yaml.safe_dump(params.to_dict(), sort_keys=False)}
    record.update({k: json.dumps(v) for k, v in run.items()})
    return record


def params_from_record(record):
    """The ShaftParams a run record was made with."""
    values = yaml.safe_load(record["parameters"])
    return from_dict(values, values.get("preset", "custom"))


class SampleRecording:
    """A bag of the simulator's data topics under ``namespace``.

    ``write(stamps_ns, encoded)`` takes the stamps [ns] and the dict of serialized messages per topic key
    that ``node.messages.SampleEncoder.encode`` returns; ``write_samples(samples)`` encodes a Samples batch
    on the grid t = k / sample_rate itself.
    """

    def __init__(self, path, params, sample_rate, namespace="/", compression="zstd", **run):
        from shaft_ros.node.messages import SampleEncoder
        from shaft_ros.node.sim_node import data_qos

        self.writer = BagWriter(path, compression=compression)
        self.encoder = SampleEncoder()
        self.period_ns = round(1e9 / sample_rate)
        prefix = namespace.rstrip("/") + "/"
        self.topics = {key: prefix + topic for key, (topic, _) in TOPIC_TYPES.items()}
        for key, (_, type_name) in TOPIC_TYPES.items():
            self.writer.add_topic(self.topics[key], type_name, [data_qos(sample_rate)])
        self.writer.add_metadata(RUN_PARAMETERS_RECORD, run_record(params, sample_rate_hz=sample_rate, **run))

    def write(self, stamps_ns, encoded):
        for key, messages in encoded.items():
            topic = self.topics[key]
            for stamp, data in zip(stamps_ns, messages):
                self.writer.write(topic, data, int(stamp), int(stamp))

    def write_samples(self, samples):
        if len(samples) == 0:
            return
        stamps = (samples.t * 1e9 / self.period_ns).round().astype("int64") * self.period_ns
        self.write(stamps, self.encoder.encode(stamps, samples))

    def close(self):
        self.writer.close()
