"""What a person at the terminal sees: the analysis node's start line and its level changes, the scenario events
of ``sim`` as they take effect, its status line ended cleanly before every log line and at the exit, ``sim
--record``'s /diagnostics, ``simulate``'s summary line, ``--version``.

``sim`` runs in a pseudo-terminal (its status line is drawn only on one), stdout and stderr on the same
terminal as a person would see them.
"""

import os
import pty
import re
import select
import subprocess
import time
from pathlib import Path

import pytest
import yaml
from bag_helpers import CLI, cli
from diagnostic_msgs.msg import DiagnosticArray
from rclpy.serialization import deserialize_message

from shaft_ros import __version__
from shaft_ros.bag.reader import BagReader
from shaft_ros.cli import main

MISFIRE_BAG = Path(__file__).resolve().parents[1] / "bags" / "misfire_service_speed"  # cylinder 3 out 20-40 s
LIMITS = Path(__file__).resolve().parents[1] / "shaft_ros" / "analysis" / "limits" / "misfire.yaml"
SCENARIO = """\
duration: 1.5
rpm: 105
events:
  - {at: 0.25, speed: 100}
  - {at: 0.5, set: {cylinder_gas_scale: [1, 1, 0, 1, 1, 1]}}
  - {at: 1.0, sensor: {kind: noise, channel: torsional/position, std: 2e-5}}
"""
STATUS = " rpm (set "  # in sim's status line only
HANG_S = 120  # a hang detector, not a figure


def run_in_terminal(args, cwd):
    """(exit status, everything written to the terminal) of ``shaft-ros ARGS`` in a pseudo-terminal."""
    master, slave = pty.openpty()
    proc = subprocess.Popen([*CLI, *args], stdin=subprocess.DEVNULL, stdout=slave, stderr=slave, cwd=cwd,
                            env=os.environ)
    os.close(slave)
    out = b""
    end = time.monotonic() + HANG_S
    try:
        while time.monotonic() < end:
            if select.select([master], [], [], 1.0)[0]:
                try:
                    data = os.read(master, 65536)
                except OSError:  # EIO: the child's end closed
                    break
                if not data:
                    break
                out += data
        assert proc.wait(timeout=max(1.0, end - time.monotonic())) is not None
    finally:
        if proc.poll() is None:
            proc.kill()
        os.close(master)
    return proc.returncode, out.decode(errors="replace")


def visible_lines(text):
    """The terminal's lines as they stay on screen: each ends at a newline; a carriage return and erase-line
    start it over (the status line's and the log lines' own); colour codes left out."""
    text = re.sub(r"\x1b\[[0-9;]*m", "", text)
    return [re.split(r"\r(?:\x1b\[K)?", line.rstrip("\r"))[-1] for line in text.split("\n")]


@pytest.fixture(scope="module")
def sim_run(tmp_path_factory):
    """``sim --scenario FILE --record DIR`` on a terminal at 1 x real time (its status line is drawn every
    0.25 s): (exit status, terminal text, bag directory)."""
    path = tmp_path_factory.mktemp("sim")
    (path / "events.yaml").write_text(SCENARIO)
    code, text = run_in_terminal(["sim", "--scenario", "events.yaml", "--record", "run"], path)
    assert code == 0, text
    return text, path / "run"


def test_analyze_logs_what_it_watches_and_each_level_change(tmp_path):
    result = cli("analyze", "--bag", str(MISFIRE_BAG), "--limits", "misfire", timeout=HANG_S, cwd=tmp_path)
    assert result.returncode == 0, result.stderr
    lines = result.stderr.splitlines()
    shipped = yaml.safe_load(LIMITS.read_text())["/**"]["ros__parameters"]["order_limits"]
    quantity, order, warn, error = shipped[0].split(":")
    assert ("analysing /shaft/torsional, /shaft/longitudinal, /shaft/measuring_gear, /shaft/torque, /shaft/crank "
            "from a recording: 4 s hann windows") in (
        lines[0]) and f"order limits: {quantity} order {order} WARN {float(warn):g} ERROR {float(error):g}" in lines[0]
    changes = [re.search(r"\[(\w+)\] .*: torsional propeller_crank1: (\w+) -> (\w+) at ([\d.]+) s of the data", line)
               for line in lines[1:]]
    changes = [(m[1], m[2], m[3], float(m[4])) for m in changes if m]
    # the cut-out (20-40 s) seen within a window and an update of its start, and cleared after its end
    (severity, before, after, onset), (_, back_from, back_to, clear) = changes[:2]
    assert (severity, before, after) == ("WARN", "OK", "WARN") and 20 < onset < 25
    assert (back_from, back_to) == ("WARN", "OK") and 40 < clear < 46


def test_sim_logs_each_scenario_event_as_it_takes_effect(sim_run):
    text, _ = sim_run
    events = [line.split("[shaft_sim]: ", 1)[1] for line in visible_lines(text) if "]: scenario event at " in line]
    assert events == ["scenario event at 0.25 s sim time: speed set point 100 rev/min (events[0])",
                      "scenario event at 0.5 s sim time: set cylinder_gas_scale [1, 1, 0, 1, 1, 1] (events[1])",
                      "scenario event at 1 s sim time: sensor noise torsional/position std 2e-05 (events[2])"]


def test_sim_status_line_is_ended_before_each_log_line_and_at_exit(sim_run):
    text, _ = sim_run
    lines = visible_lines(text)
    assert any(STATUS in line for line in lines), text  # drawn at all
    glued = [line for line in lines if STATUS in line and "[INFO]" in line]
    assert not glued, glued
    assert text.endswith("\n") and lines[-1] == "" and lines[-2].startswith("t ") and STATUS in lines[-2], text[-300:]
    assert any("duration reached" in line for line in lines[:-2])


def test_sim_record_keeps_the_diagnostics_it_published(sim_run):
    _, bag = sim_run
    with BagReader(bag) as reader:
        assert reader.topics["/diagnostics"].count >= 1
        arrays = [deserialize_message(m.data, DiagnosticArray) for m in reader.messages(["/diagnostics"])]
    assert arrays and all(any(s.name == "/shaft_sim: simulation" for s in a.status) for a in arrays)


def test_simulate_says_what_it_wrote(tmp_path):
    result = cli("simulate", "--duration", "2", "--out", "run", cwd=tmp_path)
    assert result.returncode == 0, result.stderr
    (line,) = result.stderr.splitlines()
    assert line.startswith("simulated 2 s from 105 rpm, 2000 samples at 1000 Hz") and line.endswith("wrote bag run")


def test_version(capsys):
    with pytest.raises(SystemExit) as stop:
        main(["--version"])
    assert stop.value.code == 0 and capsys.readouterr().out == f"shaft-ros {__version__}\n"
