"""Helpers of the benchmarks: other processes' CPU time, and a recording of the default run."""

import os


def cpu_seconds(pid):
    """utime + stime [s] of process ``pid`` (fields 14 and 15 of /proc/pid/stat)."""
    with open(f"/proc/{pid}/stat") as f:
        fields = f.read().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


def record_default_run(path, seconds):
    """Simulate ``seconds`` [s] of the default preset at 105 rpm, 1 kHz, into a bag at ``path`` (the same
    SampleRecording that ``sim --record`` and ``simulate --out`` use); returns the bag size [B]."""
    from shaft_ros.bag.reader import BagReader
    from shaft_ros.bag.samples import SampleRecording
    from shaft_ros.batch import run_chunks
    from shaft_ros.params import load_params
    from shaft_ros.stepper import Stepper

    params = load_params()
    SampleRecording(path, params, 1000.0, initial_rpm=105.0).write_run(
        run_chunks(Stepper(params, 1000.0, 105.0), seconds, chunk=10.0))
    with BagReader(path) as bag:
        return bag.size_bytes
