"""A recorded run as arrays: one vibration topic's channels on a uniform time grid, plus the shaft's angle and speed."""

from dataclasses import dataclass

import numpy as np

from shaft_ros.analysis import AnalysisError
from shaft_ros.analysis.cdr_columns import decode_float64, decode_joint_states
from shaft_ros.interfaces import TOPIC_CRANK, TOPIC_LONGITUDINAL, TOPIC_RPM, TOPIC_TORSIONAL, absolute
from shaft_ros.progress import Progress

# topic -> (symbol, displacement unit); the velocity unit is the displacement unit per second.
QUANTITIES = {
    "/" + TOPIC_TORSIONAL: ("beta", "rad"),
    "/" + TOPIC_LONGITUDINAL: ("y", "m"),
}
CHUNK = 100_000  # messages decoded per batch: bounds the transient byte copies to ~30 MB


@dataclass(frozen=True)
class RunData:
    """One vibration topic of a run.

    ``t`` (n,) [s] since the first message of the recording, uniform at ``sample_rate_hz``;
    ``position``/``velocity`` (channels, n) in ``unit`` and ``unit``/s; ``names`` the channels;
    ``crank_t`` (m,) [s], ``crank_angle`` (m,) [rad] and ``crank_speed`` (m,) [rad/s], or None without
    ``/shaft/crank``; ``rpm`` the mean speed [rev/min] (from the crank, else ``/shaft/rpm``);
    ``speed_variation`` the relative spread (max - min) / mean of the speed.
    """

    topic: str
    symbol: str
    unit: str
    names: tuple
    t: np.ndarray
    sample_rate_hz: float
    position: np.ndarray
    velocity: np.ndarray
    crank_t: np.ndarray | None
    crank_angle: np.ndarray | None
    crank_speed: np.ndarray | None
    rpm: float
    speed_variation: float

    def channel_index(self, name):
        if name not in self.names:
            raise AnalysisError(f"{self.topic} has no channel {name!r}; channels: {', '.join(self.names)}")
        return self.names.index(name)


def uniform_rate(t, what):
    """Sample rate [Hz] of time stamps ``t`` [s], which must be evenly spaced (a dropped message breaks that)."""
    if t.size < 2:
        raise AnalysisError(f"{what} has {t.size} messages in the selected range; a spectrum needs many")
    dt = np.diff(t)
    step = float(np.median(dt))
    worst = int(np.argmax(np.abs(dt - step)))
    if not step > 0 or abs(dt[worst] - step) > 0.01 * step:
        raise AnalysisError(f"{what} is not evenly sampled: step {dt[worst]:.6g} s at t = {t[worst]:.6f} s against {step:.6g} s")
    return 1.0 / step


def _collect(bag, decoders, start_ns, end_ns):
    """Per topic, a list of (decoded chunk, log times [ns]) in the time range.

    Each topic is read at once as a byte matrix where the bag allows it (indexed, one message size); the
    rest one message at a time, in batches of CHUNK so an hour of data is held once.
    """
    out, slow = {}, {}
    chunks = sum(len(f.chunks) for f in bag.files)
    with Progress(chunks, "reading bag", unit=" chunks") as bar:
        done = [0]

        def advance():
            done[0] += 1
            bar.update(done[0])

        for topic, bulk in bag.message_matrices(list(decoders), start_ns, end_ns, advance).items():
            if bulk is None:
                slow[topic] = decoders[topic]
            else:
                # decoded chunk by chunk: the columns are half the size of the raw bytes
                out[topic] = [(decoders[topic](raw), times) for times, raw in bulk if len(times)]
    if slow:
        out.update(_collect_one_by_one(bag, slow, start_ns, end_ns))
    return out


def _collect_one_by_one(bag, decoders, start_ns, end_ns):
    """_collect's path for damaged or unindexed files and changing message sizes."""
    pending = {t: ([], []) for t in decoders}
    out = {t: [] for t in decoders}

    def flush(topic):
        data, times = pending[topic]
        if data:
            out[topic].append((decoders[topic](data), np.array(times, dtype=np.int64)))
            data.clear()
            times.clear()

    with Progress(sum(bag.topics[t].count for t in decoders), "reading bag", unit=" msgs") as bar:
        for done, msg in enumerate(bag.messages(topics=list(decoders), start_ns=start_ns, end_ns=end_ns), 1):
            data, times = pending[msg.topic]
            data.append(msg.data)
            times.append(msg.log_time_ns)
            if len(data) == CHUNK:
                flush(msg.topic)
                bar.update(done)
        for topic in decoders:
            flush(topic)
    return out


def load_run(path, topic="/" + TOPIC_LONGITUDINAL, start_s=None, end_s=None):
    """Read ``topic`` (a JointState vibration topic), ``/shaft/crank`` and ``/shaft/rpm`` from the bag at ``path``.

    ``start_s``/``end_s`` [s] are measured from the first message of the recording. Returns :class:`RunData`.
    Raises AnalysisError (or the reader's BagError) with one line saying what is missing.
    """
    from shaft_ros.bag.reader import BagReader

    topic = absolute(topic)
    crank, rpm_topic = "/" + TOPIC_CRANK, "/" + TOPIC_RPM
    with BagReader(path) as bag:
        if topic not in bag.topics:
            joint_topics = [n for n, i in bag.topics.items() if i.type == "sensor_msgs/msg/JointState" and n != crank]
            raise AnalysisError(f"{path} has no topic {topic}; vibration topics in it: {', '.join(joint_topics) or 'none'}")
        if bag.message_count == 0:
            raise AnalysisError(f"{path} contains no messages")
        origin_ns = bag.start_ns  # the first log time, from the chunk index
        start_ns = None if start_s is None else origin_ns + int(start_s * 1e9)
        end_ns = None if end_s is None else origin_ns + int(end_s * 1e9)
        # /shaft/rpm is only the fallback for a bag without the crank
        speed_topic = (crank, decode_joint_states) if crank in bag.topics else (rpm_topic, decode_float64)
        decoders = dict([(topic, decode_joint_states), speed_topic])
        decoded = _collect(bag, {t: d for t, d in decoders.items() if t in bag.topics}, start_ns, end_ns)
    cols = [c for c, _ in decoded[topic]]
    if not cols:
        raise AnalysisError(f"{topic} has no messages between {start_s or 0} s and {end_s if end_s is not None else 'the end'}")
    if any(c.names != cols[0].names for c in cols):
        raise AnalysisError(f"{topic} changes its joint names midway")
    t = (np.concatenate([c.stamp_ns for c in cols]) - origin_ns) * 1e-9
    position = np.concatenate([c.position for c in cols]).T.copy()
    velocity = np.concatenate([c.velocity for c in cols]).T.copy()
    if decoded.get(crank):
        crank_cols = [c for c, _ in decoded[crank]]
        crank_t = (np.concatenate([c.stamp_ns for c in crank_cols]) - origin_ns) * 1e-9
        crank_angle = np.concatenate([c.position[:, 0] for c in crank_cols])
        crank_speed = np.concatenate([c.velocity[:, 0] for c in crank_cols])
        return run_from_columns(topic, cols[0].names, t, position, velocity, crank_t, crank_angle, crank_speed)
    if decoded.get(rpm_topic):
        rev_per_min = np.concatenate([v for v, _ in decoded[rpm_topic]])
        return run_from_columns(topic, cols[0].names, t, position, velocity, rev_per_min=rev_per_min)
    raise AnalysisError(f"{path} has neither /{TOPIC_CRANK} nor /{TOPIC_RPM} in the selected range: engine orders need the shaft speed")


def run_from_columns(topic, names, t, position, velocity, crank_t=None, crank_angle=None, crank_speed=None,
                     rev_per_min=None):
    """RunData of vibration ``topic`` from its columns: ``t`` (n,) [s]; ``position``, ``velocity``
    (channels, n); the crank's ``crank_t`` [s], ``crank_angle`` [rad], ``crank_speed`` [rad/s] (m,), clipped
    here to the vibration's time span; or, without the crank, the speed ``rev_per_min`` (k,) [rev/min]."""
    rate = uniform_rate(t, topic)
    symbol, unit = QUANTITIES.get(topic, ("x", ""))
    if crank_t is not None:
        # Order tracking interpolates the vibration at crank times, so the crank must not outrun it.
        inside = (crank_t >= t[0]) & (crank_t <= t[-1])
        if not inside.any():
            raise AnalysisError(f"no /{TOPIC_CRANK} sample within the {topic} record: engine orders need the shaft speed")
        crank_t, crank_angle, crank_speed = crank_t[inside], crank_angle[inside], crank_speed[inside]
        rev_per_min = crank_speed * (60.0 / (2 * np.pi))
    mean_rpm = float(np.mean(rev_per_min))
    if not mean_rpm > 0:
        raise AnalysisError(f"mean shaft speed is {mean_rpm:.6g} rev/min; engine orders need a turning shaft")
    return RunData(topic, symbol, unit, tuple(names), t, rate, position, velocity, crank_t, crank_angle, crank_speed,
                   mean_rpm, float(np.ptp(rev_per_min) / mean_rpm))
