"""``shaft-ros bench --node``: the simulation node in its own process, measured by this process as subscriber.

The node runs as ``shaft-ros sim`` (real time, so stamps are wall time); this process subscribes with raw
(undeserialized) subscriptions and keeps each message's bytes and arrival time. Reported: CPU of the node
(its /proc utime + stime over the window, % of one core), fraction of the samples in the window received,
stamp grid error, lag = arrival time - stamp (p50, p99), and a sample-rate ladder for the highest rate the
node keeps up with without loss.
"""

import signal
import subprocess
import time

import numpy as np
import rclpy
from diagnostic_msgs.msg import DiagnosticArray
from rclpy.signals import SignalHandlerOptions
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64

from shaft_ros import interfaces as I
from shaft_ros.analysis.cdr_columns import decode_joint_states
from shaft_ros.benchmarks.process import cpu_seconds
from shaft_ros.benchmarks.table import format_table
from shaft_ros.cli.sim import command as sim_command
from shaft_ros.node.messages import data_qos
from shaft_ros.node.sim_node import NODE_NAME

MAIN_SECONDS, QUICK_SECONDS = 60.0, 10.0
LADDER_SECONDS, QUICK_LADDER_SECONDS = 10.0, 4.0
LADDER_RATES = (1000.0, 2000.0, 2500.0, 5000.0, 10000.0)  # each a whole number of 1e-4 s steps per sample
TARGET_CPU, TARGET_LAG_P99 = 25.0, 20.0  # [% of one core], [ms]
SUSTAINED_LAG = 1000.0  # [ms] largest lag of the node behind the wall clock at a rate it sustains
NAMESPACE = "/bench"
START_TIMEOUT = 30.0  # [s] for the node to start and be discovered
DRAIN_TIMEOUT = 30.0  # [s] for the subscriber to receive the samples of the window


class Receiver:
    """Raw subscriptions to data topics of the node in NAMESPACE, plus its /diagnostics.

    Messages are taken in a polling loop rather than through an executor: rclpy's executor costs tens of
    microseconds per message, which would make this process, not the node, the bottleneck above 2 kHz.
    ``received[topic]`` holds (arrival ns, bytes); ``health`` the node's "simulation" status values.
    """

    def __init__(self, topics):
        self.context = rclpy.Context()
        # Ctrl-C must raise KeyboardInterrupt in the polling loop, not quietly shut the context down.
        rclpy.init(context=self.context, signal_handler_options=SignalHandlerOptions.NO)
        self.node = rclpy.create_node("shaft_bench_receiver", namespace=NAMESPACE, context=self.context)
        types = {I.TOPIC_RPM: Float64}
        self.received = {t: [] for t in topics}
        self._subscriptions = [(self.node.create_subscription(types.get(t, JointState), t, lambda m: None,
                                                              data_qos(10000), raw=True), self.received[t])
                               for t in topics]
        self._diagnostics = self.node.create_subscription(DiagnosticArray, I.TOPIC_DIAGNOSTICS, lambda m: None, 10)
        self.health = []

    def _poll(self):
        taken = 0
        for sub, store in self._subscriptions:
            while (item := sub.handle.take_message(sub.msg_type, True)) is not None:
                store.append((time.time_ns(), item[0]))
                taken += 1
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
                time.sleep(0.0005)
        return done()

    def clear(self):
        for messages in self.received.values():
            messages.clear()
        self.health.clear()

    def close(self):
        self.node.destroy_node()
        self.context.try_shutdown()


def _stamp_stats(messages, period_ns, window):
    """(received, expected, max grid error [ns], lag p50 [ms], lag p99 [ms]) of the samples stamped in ``window``.

    ``window`` = (first, last) stamp [ns]; expected = the grid points in it.
    """
    arrival = np.array([t for t, _ in messages], np.int64)
    stamps = decode_joint_states([d for _, d in messages]).stamp_ns
    inside = (stamps >= window[0]) & (stamps <= window[1])
    arrival, stamps = arrival[inside], stamps[inside]
    k = np.round((stamps - stamps[0]) / period_ns).astype(np.int64)
    grid_error = int(np.max(np.abs(stamps - stamps[0] - k * period_ns)))
    expected = int((window[1] - stamps[0]) // period_ns + (stamps[0] - window[0]) // period_ns + 1)
    lag = (arrival - stamps) / 1e6
    return len(np.unique(k)), expected, grid_error, float(np.percentile(lag, 50)), float(np.percentile(lag, 99))


def _start_node(sample_rate):
    cmd = sim_command("--sample-rate", str(sample_rate), "--ros-args", "-r", f"__ns:={NAMESPACE}",
                      "--log-level", "warn")
    return subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stdin=subprocess.DEVNULL)


def _stop_node(proc):
    proc.send_signal(signal.SIGINT)
    try:
        return proc.wait(timeout=20)
    except subprocess.TimeoutExpired:
        proc.kill()
        return proc.wait()


def measure(receiver, sample_rate, seconds):
    """Run the node at ``sample_rate`` and measure it over ``seconds``: CPU, per-topic stamp statistics, health.

    The window is a span of wall-clock stamps; the node is stopped only once every topic has delivered a
    stamp past it (or DRAIN_TIMEOUT passed), so a subscriber that trails does not count as loss.
    """
    receiver.clear()
    proc = _start_node(sample_rate)
    topics = [t for t in receiver.received if t != I.TOPIC_RPM]
    try:
        if not receiver.spin_until(lambda: all(receiver.received[t] for t in topics), START_TIMEOUT):
            raise RuntimeError(f"no data from the node in {NAMESPACE} within {START_TIMEOUT:g} s")
        receiver.spin_until(lambda: False, 1.0)  # let every topic match before the window opens
        receiver.clear()
        cpu0, wall0, start = cpu_seconds(proc.pid), time.monotonic(), time.time_ns()
        receiver.spin_until(lambda: False, seconds)
        cpu = (cpu_seconds(proc.pid) - cpu0) / (time.monotonic() - wall0) * 100.0
        end = time.time_ns()
        receiver.spin_until(lambda: all(_last_stamp(receiver.received[t]) >= end for t in topics), DRAIN_TIMEOUT)
    finally:
        status = _stop_node(proc)
    period_ns = round(1e9 / sample_rate)
    stats = {t: _stamp_stats(receiver.received[t], period_ns, (start, end)) for t in topics}
    health = receiver.health or [{"late_ticks": "?", "max_lag_ms": "nan"}]
    return {"cpu": cpu, "stats": stats, "rpm_count": len(receiver.received.get(I.TOPIC_RPM, ())),
            "exit": status, "late_ticks": health[-1]["late_ticks"],
            "node_lag": max(float(h["max_lag_ms"]) for h in health)}


def _last_stamp(messages):
    return decode_joint_states([messages[-1][1]]).stamp_ns[0] if messages else -1


def _sustained(result):
    """No sample lost, and the node kept up: a stall on a shared machine may delay it, but never by a second."""
    received, expected, _, _, _ = result["stats"][I.TOPIC_TORSIONAL]
    return received == expected and result["node_lag"] < SUSTAINED_LAG


def run(args):
    main_seconds = args.seconds or (QUICK_SECONDS if args.quick else MAIN_SECONDS)
    ladder_seconds = QUICK_LADDER_SECONDS if args.quick else LADDER_SECONDS
    receiver = Receiver((I.TOPIC_TORSIONAL, I.TOPIC_LONGITUDINAL, I.TOPIC_CRANK, I.TOPIC_RPM))
    try:
        main = measure(receiver, 1000.0, main_seconds)
    finally:
        receiver.close()
    # One Python subscriber to all four topics saturates before the node does; the ladder takes one topic and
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

    rows = []
    received_all = sum(s[0] for s in main["stats"].values())
    expected_all = sum(s[1] for s in main["stats"].values())
    rec, exp, grid, p50, p99 = main["stats"][I.TOPIC_TORSIONAL]
    rows.append(("node CPU at 1 kHz, % of one core", f"{main['cpu']:.1f}", f"<= {TARGET_CPU:g}"))
    rows.append(("samples received (3 JointState topics)", f"{received_all} / {expected_all} "
                 f"({100.0 * received_all / expected_all:.3f} %)", "100 %"))
    rows.append(("rpm messages received (window + drain)", str(main["rpm_count"]), f">= {rec}"))
    rows.append(("stamp grid error, max", f"{grid} ns", "0"))
    rows.append(("lag arrival - stamp, p50", f"{p50:.2f} ms", ""))
    rows.append(("lag arrival - stamp, p99", f"{p99:.2f} ms", f"< {TARGET_LAG_P99:g} ms"))
    sustained = [rate for rate, r in ladder if _sustained(r)]
    rows.append(("highest sample rate without loss", f"{max(sustained):g} Hz" if sustained else "none",
                 ">= 5000 Hz"))
    rows.append(("node's own lag behind the wall clock, max", f"{main['node_lag']:.2f} ms", "< 1 tick (10 ms)"))
    rows.append(("late ticks reported by the node", main["late_ticks"], ""))
    rows.append(("node exit status on SIGINT", str(main["exit"]), "0"))
    print(f"Simulation node, {main_seconds:g} s at 1 kHz real time, subscriber in a separate process "
          f"(all four data topics)")
    print(format_table(("measure", "value", "target"), rows))
    print()
    ladder_rows = []
    for rate, r in ladder:
        rec, exp, grid, p50, p99 = r["stats"][I.TOPIC_TORSIONAL]
        ladder_rows.append((f"{rate:g}", f"{r['cpu']:.1f}", f"{rec} / {exp}", f"{p50:.2f}", f"{p99:.2f}",
                            f"{r['node_lag']:.2f}", r["late_ticks"]))
    print(f"Sample-rate ladder, {ladder_seconds:g} s each, subscriber on {NAMESPACE}/{I.TOPIC_TORSIONAL} only "
          f"(stops at the first rate with loss or node lag >= {SUSTAINED_LAG:g} ms)")
    print(format_table(("sample rate Hz", "node CPU %", "torsional received", "lag p50 ms", "lag p99 ms",
                        "node max lag ms", "late ticks"), ladder_rows))
    return 0
