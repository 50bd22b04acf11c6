"""``shaft-ros bench --node``: the simulation node in its own process, measured by this process as subscriber,
each figure beside the floor this machine allows, measured in the same run and under the same load.

The node runs as ``shaft-ros sim`` (real time, so stamps are wall time); this process subscribes with raw
(undeserialized) subscriptions polled in a loop. The lag of a sample is its reception in this process's DDS
reader (Fast DDS's ``received_timestamp``) minus its stamp, so this process's own Python polling does not
count against the node. Beside every window a bare Python tick loop runs in a process of its own
(benchmarks/tick_loop.py) and gives the floor: what the machine's scheduling and load cost any Python loop
at the node's tick rate. Loaded rows add two busy processes that this benchmark starts and ends itself.

Reported: node CPU (its /proc utime + stime over the window, % of one core), the samples of the window
received, stamp grid error, lag p50 / p99 / max beside the bare loop's, the part of it between the node's
publish call and the reception (transport and this process), the node's own lag and late ticks (from its
/diagnostics), and a sample-rate ladder for the highest rate without loss.

A receiver that falls behind says so instead of reporting loss: Fast DDS keeps at most READER_LIMIT unread
samples per reader and drops what comes while it is full, so a backlog that reached it (or a stall of this
whole process longer than the node's history) makes any shortfall this process's, not the node's.
"""

import json
import subprocess
import time
from typing import cast

import numpy as np
import rclpy
from diagnostic_msgs.msg import DiagnosticArray
from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy
from rclpy.signals import SignalHandlerOptions
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64

from shaft_ros import interfaces as I
from shaft_ros.benchmarks import tick_loop
from shaft_ros.benchmarks.process import busy_processes, cpu_seconds, interrupt, shaft_ros_command
from shaft_ros.interfaces import DATA_HISTORY_S
from shaft_ros.node.parameters import STARTUP
from shaft_ros.node.sim_node import NODE_NAME
from shaft_ros.physics import sensors
from shaft_ros.table import format_table
from shaft_ros.units import NS_PER_S
from shaft_ros.wire.decode import decode_joint_states

__all__ = ["SETTLE", "TICK_RATE", "measure", "run"]

MAIN_SECONDS, QUICK_SECONDS = 60.0, 10.0
SENSOR_SECONDS, QUICK_SENSOR_SECONDS = 20.0, 5.0  # [s] window of each sensor-fault CPU run
SENSOR_REPEATS = 5  # rounds of the conditions, interleaved so a drift of the machine's load hits all alike
TARGET_SENSOR_CPU = 3.0  # [% of one core] over the healthy node
LADDER_SECONDS, QUICK_LADDER_SECONDS = 10.0, 4.0
LADDER_RATES = (1000.0, 2000.0, 2500.0, 5000.0, 10000.0)  # each a whole number of 1e-4 s steps per sample
BUSY = 2  # competing busy processes in the loaded rows, one per core of the development machine
TARGET_CPU = 25.0  # [% of one core]
TARGET_P99_EXCESS, TARGET_MAX_EXCESS = 10.0, 50.0  # [ms] node lag p99 / max over the bare loop's
SUSTAINED_LAG = 1000.0  # [ms] largest lag of the node behind the wall clock at a rate it sustains
NAMESPACE = "/bench"
START_TIMEOUT = 60.0  # [s] for the node to start (a first run after install compiles its kernel) and publish
SETTLE = 1.0  # [s] after the first sample, so every topic has matched before a window opens
DRAIN_TIMEOUT = 30.0  # [s] for the subscriber to receive the samples of the window
READER_LIMIT = 5000  # unread samples a Fast DDS reader holds (its default resource_limits.max_samples)
POLL_IDLE = 0.002  # [s] the receiver sleeps when nothing was queued: little CPU taken from the node
# [Hz] the node's default (a "number" Spec's default is a float)
TICK_RATE = cast(float, next(s.default for s in STARTUP if s.name == "tick_rate"))


class Receiver:
    """Raw subscriptions to data topics of the node in NAMESPACE, plus its /diagnostics.

    Messages are taken in a polling loop rather than through an executor: rclpy's executor costs tens of
    microseconds per message, which would make this process, not the node, the bottleneck above 2 kHz.
    ``received[topic]`` holds (reception ns, publication ns, bytes), both from the message info (the node's
    publish call and the arrival in this process's reader); ``health`` the node's "simulation" status values;
    ``backlog`` the most messages one topic had queued at a poll, ``stall`` the longest gap between polls [ns].
    """

    def __init__(self, topics):
        self.context = rclpy.Context()
        # Ctrl-C must raise KeyboardInterrupt in the polling loop, not quietly shut the context down.
        rclpy.init(context=self.context, signal_handler_options=SignalHandlerOptions.NO)
        self.node = rclpy.create_node("shaft_bench_receiver", namespace=NAMESPACE, context=self.context)
        types = {I.TOPIC_RPM: Float64}
        qos = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=READER_LIMIT, reliability=ReliabilityPolicy.RELIABLE)
        # topic -> (receive time [ns], source time [ns], serialized message) of each message taken
        self.received: dict[str, list[tuple[int, int, bytes]]] = {t: [] for t in topics}
        self._subscriptions = [(self.node.create_subscription(types.get(t, JointState), t, lambda m: None, qos,
                                                              raw=True), self.received[t])
                               for t in topics]
        self._diagnostics = self.node.create_subscription(DiagnosticArray, I.TOPIC_DIAGNOSTICS, lambda m: None, 10)
        self.health = []
        self.backlog = self.stall = 0
        self._last_poll = None

    def _poll(self):
        now = time.monotonic_ns()
        if self._last_poll is not None:
            self.stall = max(self.stall, now - self._last_poll)
        self._last_poll = now
        taken = 0
        for sub, store in self._subscriptions:
            before = len(store)
            while (item := sub.handle.take_message(sub.msg_type, True)) is not None:
                store.append((item[1]["received_timestamp"], item[1]["source_timestamp"], item[0]))
            self.backlog = max(self.backlog, len(store) - before)
            taken += len(store) - before
        while (item := self._diagnostics.handle.take_message(DiagnosticArray, False)) is not None:
            for status in item[0].status:
                if status.name == f"{NAMESPACE}/{NODE_NAME}: simulation":
                    self.health.append({kv.key: kv.value for kv in status.values})
        return taken

    def spin_until(self, done, timeout):
        """Poll until ``done()`` or ``timeout`` [s]; returns ``done()``."""
        end = time.monotonic() + timeout
        while not done() and time.monotonic() < end:
            if not self._poll():
                time.sleep(POLL_IDLE)
        return done()

    def clear(self):
        """Forget what was received and the receiver's own statistics (a new window starts)."""
        for messages in self.received.values():
            messages.clear()
        self.health.clear()
        self.backlog = self.stall = 0
        self._last_poll = None

    @property
    def fell_behind(self):
        """True if this process may have lost samples itself: a full reader queue, or a stall it could not
        have recovered from (longer than the node keeps unacknowledged samples)."""
        return self.backlog >= READER_LIMIT or self.stall >= DATA_HISTORY_S * NS_PER_S

    def close(self):
        self.node.destroy_node()
        self.context.try_shutdown()


def _stamp_stats(messages, period_ns, window):
    """(received, expected, max grid error [ns], lags [ns], delivery [ns]) of the samples stamped in ``window``:
    lag = reception - stamp, delivery = reception - publication (the transport's and this process's share).

    ``window`` = (first, last) stamp [ns]; expected = the grid points in it.
    """
    reception = np.array([t for t, _, _ in messages], np.int64)
    publication = np.array([t for _, t, _ in messages], np.int64)
    stamps = decode_joint_states([d for _, _, d in messages]).stamp_ns
    inside = (stamps >= window[0]) & (stamps <= window[1])
    reception, publication, stamps = reception[inside], publication[inside], stamps[inside]
    k = np.round((stamps - stamps[0]) / period_ns).astype(np.int64)
    grid_error = int(np.max(np.abs(stamps - stamps[0] - k * period_ns)))
    expected = int((window[1] - stamps[0]) // period_ns + (stamps[0] - window[0]) // period_ns + 1)
    return len(np.unique(k)), expected, grid_error, reception - stamps, reception - publication


# Sensor faults of the CPU rows: one of each kind (as a test campaign sets them), and every kind on every channel.
_SMALL = {"gain": {"factor": 1.01}, "bias": {"offset": 1e-6}, "drift": {"rate": 1e-9}, "noise": {"std": 1e-9},
          "spikes": {"rate": 0.1, "amplitude": 1e-6}, "quantization": {"step": 1e-12}, "stuck": {},
          "dropout": {"rate": 0.1, "length": 0.01},  # dropouts rare, so the node publishes nearly every message
          "tooth_spacing": {"std": 1e-3}, "butt_joint": {"error": 1e-2}, "missing_pulses": {"probability": 1e-4},
          "extra_pulses": {"probability": 1e-4}}
EACH_KIND = ("torsional/position", "torsional/velocity/crank1_crank2", "torsional/effort",
             "longitudinal/position/propeller_crank1", "longitudinal/velocity", "longitudinal/effort",
             "crank/velocity", "crank", *(sensors.GEAR,) * len(sensors.GEAR_KINDS))  # each kind's, as sensors.KINDS


def sensor_fault_sets():
    """{condition: list of sensor_faults parameter entries} of the CPU comparison."""
    def entry(kind, channel):
        values = "".join(f", {k}: {v!r}" for k, v in _SMALL[kind].items())
        return f"{{kind: {kind}, channel: {channel}{values}}}"

    every = [entry(kind, sensors.GEAR) for kind in sensors.GEAR_KINDS]
    for topic, (fields, _) in sensors.CHANNELS.items():
        for field, _unit in fields:
            every += [entry(kind, "rpm" if topic == "rpm" else f"{topic}/{field}") for kind in sensors.KINDS
                      if kind != "dropout" and kind not in sensors.GEAR_KINDS]
        every.append(entry("dropout", topic))
    return {"healthy": [], f"each of the {len(sensors.KINDS)} kinds once": [
        entry(kind, channel) for kind, channel in zip(sensors.KINDS, EACH_KIND)],
        f"every kind on every channel ({len(every)} faults)": every}


def _start_node(sample_rate, sensor_faults=(), preset=None, foxglove=False):
    ros_args = ["-r", f"__ns:={NAMESPACE}", "--log-level", "warn"]
    if sensor_faults:
        ros_args += ["-p", f"sensor_faults:={json.dumps(list(sensor_faults))}"]
    own = (["--preset", preset] if preset else []) + (["--foxglove", "127.0.0.1:0"] if foxglove else [])
    cmd = shaft_ros_command("sim", "--sample-rate", str(sample_rate), *own, "--ros-args", *ros_args)
    return subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stdin=subprocess.DEVNULL)


def _last_stamp(messages):
    return decode_joint_states([messages[-1][2]]).stamp_ns[0] if messages else -1


def measure(receiver, sample_rate, seconds, busy=0, sensor_faults=(), preset=None, foxglove=False):
    """Run the node at ``sample_rate`` (with the ``sensor_faults`` parameter entries, on ``preset``, None: the
    default; with ``foxglove``, serving its topics over the Foxglove WebSocket protocol too) and measure it over
    ``seconds`` beside the bare tick loop, with ``busy`` competing busy processes: CPU, stamp statistics of the
    stamped topics, health, the receiver's state.

    The window opens once the node's own first samples have come (messages left from an earlier node are
    drained first and do not count) and is a span of wall-clock stamps; the node is stopped only once every
    topic has delivered a stamp past it (or DRAIN_TIMEOUT passed), so a subscriber that trails does not count
    as loss.
    """
    receiver.spin_until(lambda: False, 0.2)
    receiver.clear()
    launched = time.time_ns()
    proc = _start_node(sample_rate, sensor_faults, preset, foxglove)
    topics = [t for t in receiver.received if t != I.TOPIC_RPM]
    try:
        if not receiver.spin_until(lambda: all(_last_stamp(receiver.received[t]) >= launched for t in topics),
                                   START_TIMEOUT):
            raise RuntimeError(f"no data from the node in {NAMESPACE} within {START_TIMEOUT:g} s")
        with busy_processes(busy, SETTLE + seconds + DRAIN_TIMEOUT):
            receiver.spin_until(lambda: False, SETTLE)
            receiver.clear()
            floor = subprocess.Popen(tick_loop.command(seconds, TICK_RATE, sample_rate), stdout=subprocess.PIPE,
                                     text=True)
            cpu0, wall0, start = cpu_seconds(proc.pid), time.monotonic(), time.time_ns()
            receiver.spin_until(lambda: False, seconds)
            cpu = (cpu_seconds(proc.pid) - cpu0) / (time.monotonic() - wall0) * 100.0
            end = time.time_ns()
        receiver.spin_until(lambda: all(_last_stamp(receiver.received[t]) >= end for t in topics), DRAIN_TIMEOUT)
        baseline = json.loads(floor.communicate(timeout=DRAIN_TIMEOUT)[0])
    finally:
        status = interrupt(proc, 20)
    period_ns = round(NS_PER_S / sample_rate)
    stats = [_stamp_stats(receiver.received[t], period_ns, (start, end)) for t in topics]
    health = receiver.health or [{"late_ticks": "?", "max_lag_ms": "nan"}]
    return {"cpu": cpu, "received": sum(s[0] for s in stats), "expected": sum(s[1] for s in stats),
            "grid": max(s[2] for s in stats), "lag": tick_loop.summary(np.concatenate([s[3] for s in stats])),
            "delivery": tick_loop.summary(np.concatenate([s[4] for s in stats])),
            "baseline": baseline, "rpm_count": len(receiver.received.get(I.TOPIC_RPM, ())), "exit": status,
            "late_ticks": health[-1]["late_ticks"], "node_lag": max(float(h["max_lag_ms"]) for h in health),
            "behind": receiver.fell_behind, "backlog": receiver.backlog, "stall": receiver.stall / 1e6}


def _sustained(result):
    """No sample lost, and the node kept up: a stall on a shared machine may delay it, but never by a second."""
    return result["received"] == result["expected"] and result["node_lag"] < SUSTAINED_LAG


def _received(result):
    if result["behind"]:
        return (f"receiver fell behind (queue {result['backlog']}, stall {result['stall']:.0f} ms): "
                f"{result['received']} / {result['expected']}")
    return f"{result['received']} / {result['expected']}"


def _lags(summary):
    return f"{summary['p50']:.1f} / {summary['p99']:.1f} / {summary['max']:.1f}"


def _comparison_row(condition, r):
    lag, floor = r["lag"], r["baseline"]
    return (condition, _received(r), _lags(lag), _lags(floor), f"{lag['p99'] - floor['p99']:+.1f}",
            f"{lag['max'] - floor['max']:+.1f}", f"{r['delivery']['p99']:.1f} / {r['delivery']['max']:.1f}",
            f"{r['cpu']:.1f}", f"{r['node_lag']:.1f}", r["late_ticks"])


def _sensor_cpu(receiver, seconds, repeats):
    """[(condition, CPU % per run, samples received of the last run)] of each sensor_fault_sets condition."""
    sets = sensor_fault_sets()
    cpus: dict[str, list[float]] = {name: [] for name in sets}
    received = {}
    for _ in range(repeats):
        for name, faults in sets.items():
            result = measure(receiver, 1000.0, seconds, sensor_faults=faults)
            cpus[name].append(result["cpu"])
            received[name] = _received(result)
    return [(name, cpus[name], received[name]) for name in sets]


def run(args):
    main_seconds = args.seconds or (QUICK_SECONDS if args.quick else MAIN_SECONDS)
    ladder_seconds = QUICK_LADDER_SECONDS if args.quick else LADDER_SECONDS
    receiver = Receiver(tuple(topic for topic, _ in I.DATA_TOPICS.values()))  # every data topic, the instruments'
    try:
        idle = measure(receiver, 1000.0, main_seconds)
        paper = measure(receiver, 1000.0, min(main_seconds, SENSOR_SECONDS), preset="paper_stable")
        served = measure(receiver, 1000.0, min(main_seconds, SENSOR_SECONDS), foxglove=True)
        loaded = measure(receiver, 1000.0, main_seconds, busy=BUSY)
        sensor_rows = _sensor_cpu(receiver, QUICK_SENSOR_SECONDS if args.quick else SENSOR_SECONDS,
                                  1 if args.quick else SENSOR_REPEATS)
    finally:
        receiver.close()
    # One Python subscriber to all the topics saturates before the node does; the ladder takes one topic and
    # /diagnostics for the node's own lag, so it measures the node rather than this process.
    receiver = Receiver((I.TOPIC_TORSIONAL,))
    ladder = []
    try:
        for rate in LADDER_RATES:
            ladder.append((rate, measure(receiver, rate, ladder_seconds)))
            if not _sustained(ladder[-1][1]):
                break
    finally:
        receiver.close()

    rows = [
        ("node CPU at 1 kHz, % of one core (ship, the default; its 7 data topics, the instruments' 3 among "
         "them)", f"{idle['cpu']:.1f}", f"<= {TARGET_CPU:g}"),
        ("  the same on paper_stable (the paper's plant)", f"{paper['cpu']:.1f}", f"<= {TARGET_CPU:g}"),
        ("  the same with --foxglove (serving every topic, no client connected)", f"{served['cpu']:.1f}",
         f"<= {TARGET_CPU:g}"),
        (f"samples received ({len(I.DATA_TOPICS) - 1} JointState topics)", _received(idle), "all"),
        ("rpm messages received (window + drain)", str(idle["rpm_count"]),
         f">= {idle['received'] // (len(I.DATA_TOPICS) - 1)}"),
        ("stamp grid error, max", f"{max(idle['grid'], loaded['grid'])} ns", "0"),
        ("node exit status on SIGINT", f"{idle['exit']}, {loaded['exit']}", "0"),
    ]
    print(f"Simulation node, {main_seconds:g} s at 1 kHz real time, subscriber in a separate process "
          f"(all {len(I.DATA_TOPICS)} data topics)")
    print(format_table(("measure", "value", "target"), rows))
    print()
    print(f"Lag reception - stamp [ms] at 1 kHz beside a bare Python tick loop at {TICK_RATE:g} Hz run in its own "
          f"process at the same time; loaded: {BUSY} busy processes started by this benchmark")
    print(format_table(
        ("machine", "samples received", "node lag p50 / p99 / max", "bare loop p50 / p99 / max",
         f"p99 over loop (<= {TARGET_P99_EXCESS:g})", f"max over loop (<= {TARGET_MAX_EXCESS:g})",
         "of it publish -> reception p99 / max", "node CPU %", "node's own max lag", "late ticks"),
        [_comparison_row("idle", idle), _comparison_row(f"{BUSY} busy processes", loaded)]))
    print()
    ladder_rows = [(f"{rate:g}",) + _comparison_row("idle", r)[1:] for rate, r in ladder]
    print(f"Node CPU at 1 kHz with sensor faults (% of one core): median of {len(sensor_rows[0][1])} runs of "
          f"{QUICK_SENSOR_SECONDS if args.quick else SENSOR_SECONDS:g} s per condition, the conditions interleaved; "
          f"idle; subscriber on all {len(I.DATA_TOPICS)} data topics")
    print(format_table(("sensor faults", "CPU per run", "median", f"over healthy (<= +{TARGET_SENSOR_CPU:g})",
                        "samples received"), [
        (name, " / ".join(f"{c:.1f}" for c in cpus), f"{np.median(cpus):.1f}",
         f"{np.median(cpus) - np.median(sensor_rows[0][1]):+.1f}", received)
        for name, cpus, received in sensor_rows]))
    print()
    print(f"Sample-rate ladder, idle, {ladder_seconds:g} s each, subscriber on {NAMESPACE}/{I.TOPIC_TORSIONAL} "
          f"only (stops at the first rate with loss or node lag >= {SUSTAINED_LAG:g} ms; target: lossless at "
          f"5000 Hz)")
    print(format_table(("sample rate Hz", "torsional received", "node lag p50 / p99 / max",
                        "bare loop p50 / p99 / max", "p99 over loop", "max over loop",
                        "of it publish -> reception p99 / max", "node CPU %", "node's own max lag", "late ticks"),
                       ladder_rows))
    return 0
