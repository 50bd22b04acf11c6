"""The simulator's own samples, written straight into a bag (no DDS round trip), and its run record.

Used by ``shaft-ros simulate --out`` and ``shaft-ros sim --record``: the same serialized bytes the node
publishes, on the same topics with the QoS it offers, stamped on the sample grid; log time and publish
time are the sample stamp, with the run record (shaft_ros.bag.run_record) beside them. The ground truth
(``shaft/faults``, wire.faults) is written at each change, at the sample where it takes effect, and repeated
once a second of sim time (on the whole seconds of the sample grid) as the node publishes it.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable, Mapping
from pathlib import Path
from typing import TYPE_CHECKING

from shaft_ros import interfaces as I
from shaft_ros.bag.run_record import RunRecord
from shaft_ros.bag.writer import BagWriter
from shaft_ros.physics.ground_truth import Fault, FaultChange
from shaft_ros.physics.sensors import Measured, SensorChain
from shaft_ros.units import NS_PER_S
from shaft_ros.wire.encode import SampleEncoder
from shaft_ros.wire.faults import encode_faults

if TYPE_CHECKING:
    import numpy as np
    import numpy.typing as npt

    from shaft_ros.physics.scenario_run import RunChunk
    from shaft_ros.physics.stepper import Samples

__all__ = ["SimulatorBag"]


class SimulatorBag:
    """A bag of the simulator's data topics under ``namespace``, at the sample rate of its run ``record``
    (a RunRecord, which it carries).

    ``write(encoded)`` takes what ``wire.encode.SampleEncoder.encode`` returns ({topic key: (messages,
    stamps [ns])}); ``write_samples(samples, measured)`` encodes what the topics report of a Samples batch
    (physics.sensors.Measured; default: healthy sensors and instruments, the run's params throughout) on the grid
    t = k / sample_rate itself;
    ``write_chunk(chunk)`` a physics.scenario_run.RunChunk, sensor faults and ground truth included.
    """

    def __init__(self, path: str | Path, record: RunRecord, namespace: str = "/", compression: str = "zstd") -> None:
        sample_rate = record.sample_rate_hz
        self.writer = BagWriter(path, compression=compression, flush_interval_s=None)
        self.encoder = SampleEncoder()
        self._params = record.params
        self._healthy = SensorChain(sample_rate)  # what healthy sensors and instruments report of plain Samples
        self.period_ns = round(NS_PER_S / sample_rate)
        prefix = namespace.rstrip("/") + "/"
        self.topics = {key: prefix + topic for key, (topic, _) in I.DATA_TOPICS.items()}
        for key, (_, type_name) in I.DATA_TOPICS.items():
            self.writer.add_topic(self.topics[key], type_name, [I.data_qos_profile(sample_rate)])
        self.faults_topic = prefix + I.TOPIC_FAULTS  # added with the first ground truth written
        record.write_to(self.writer)
        self._repeat = max(1, round(sample_rate))  # samples between repeats of the ground truth
        self._faults: bytes | None = None  # the serialized ground truth in effect
        self._next_repeat = self._repeat

    def write(self, encoded: Mapping[str, tuple[list[bytes], npt.NDArray[np.int64]]]) -> None:
        for key, (messages, stamps) in encoded.items():
            self.writer.write_batch(self.topics[key], messages, stamps.tolist())

    def write_samples(self, samples: Samples, measured: Measured | None = None) -> None:
        if len(samples) == 0:
            return
        stamps = (samples.t * NS_PER_S / self.period_ns).round().astype("int64") * self.period_ns
        if measured is None:
            measured = self._healthy.measure(samples, self._params)
        self.write(self.encoder.encode(stamps, measured))

    def _repeat_faults(self, before: int) -> None:
        """The 1 Hz repeats of the state in effect at the whole seconds before sample ``before``."""
        while self._faults is not None and self._next_repeat < before:
            stamp = self._next_repeat * self.period_ns
            self.writer.write(self.faults_topic, self._faults, stamp, stamp)
            self._next_repeat += self._repeat

    def write_faults(self, change: FaultChange) -> None:
        """The ground truth from a ground_truth.FaultChange, stamped at its sample."""
        if self._faults is None:
            self.writer.add_topic(self.faults_topic, I.TYPE_DIAGNOSTIC_ARRAY, [I.faults_qos_profile()])
        self._repeat_faults(change.sample)
        stamp = change.sample * self.period_ns
        self._faults = encode_faults(stamp, change.faults)
        self.writer.write(self.faults_topic, self._faults, stamp, stamp)
        # The next repeat is the first whole second after the change (a run may start late on the grid).
        self._next_repeat = max(self._next_repeat, (change.sample // self._repeat + 1) * self._repeat)

    def write_chunk(self, chunk: RunChunk) -> None:
        """A RunChunk: its samples, its ground-truth changes and the repeats up to its last sample."""
        for change in chunk.changes:
            self.write_faults(change)
        self._write_samples_and_repeats(chunk.samples, chunk.measured)

    def _write_samples_and_repeats(self, samples: Samples, measured: Measured | None = None) -> None:
        self.write_samples(samples, measured)
        if len(samples):
            self._repeat_faults(round(samples.t[-1] * NS_PER_S / self.period_ns) + 1)

    def write_run(self, chunks: Iterable[Samples], on_chunk: Callable[[Samples], object] = lambda samples: None,
                  faults: Iterable[Fault] = ()) -> None:
        """Write every Samples of ``chunks`` (e.g. batch.run_chunks), calling ``on_chunk(samples)`` after each,
        and close the bag, also when the run fails, so what was written stays readable. ``faults``: the
        ground_truth.Fault list in effect through the whole run (one without events: healthy, the default, or
        faulted from its start), recorded as its ground truth from the first sample on."""
        try:
            for samples in chunks:
                if self._faults is None and len(samples):
                    first = round(samples.t[0] * NS_PER_S / self.period_ns)
                    self.write_faults(FaultChange(first, float(samples.t[0]), list(faults)))
                self._write_samples_and_repeats(samples)
                on_chunk(samples)
        finally:
            self.close()

    def close(self) -> None:
        self.writer.close()
