"""The offline commands run where rclpy cannot be imported: an analyst reading a bag on a laptop needs no ROS
middleware loaded (issue 10). ``simulate --out`` makes the bag the others read, in the same environment.

Each command runs as a user runs it, in a new process whose PYTHONPATH starts with stand-ins for ``rclpy``
and ``rosidl_parser`` (every generated message module imports it first, so no generated message class loads
either). A stand-in logs its name before it raises ImportError, so an import the code catches and survives
fails the test too.
"""

import csv
import json
import os
import re
import subprocess
import sys

import pytest

from shaft_ros.cli import COMMANDS
from shaft_ros.interfaces import DATA_TOPICS, SEGMENT_NAMES, VIBRATIONS, absolute

BLOCKED = ("rclpy", "rosidl_parser")
STAND_IN = '''import os

with open(os.environ["SHAFT_ROS_BLOCKED_LOG"], "a") as log:
    log.write(__name__ + "\\n")
raise ImportError(f"{__name__} is blocked: offline commands must run without it")
'''
RATE, SECONDS = 500, 6.0  # [Hz], [s] of a 105 -> 130 rpm ramp: 3000 samples per topic, 11 revolutions


class NoRos:
    """Runs Python in new processes in which importing any of BLOCKED fails, and says which ones they tried."""

    def __init__(self, root):
        for name in BLOCKED:
            (root / name).mkdir()
            (root / name / "__init__.py").write_text(STAND_IN)
        self.log = root / "blocked_imports.log"
        self.env = dict(os.environ, SHAFT_ROS_BLOCKED_LOG=str(self.log),
                        PYTHONPATH=os.pathsep.join(filter(None, (str(root), os.environ.get("PYTHONPATH")))))

    def python(self, *argv):
        """(CompletedProcess of ``python ARGV``, the blocked modules it tried to import, in order)."""
        self.log.unlink(missing_ok=True)
        proc = subprocess.run([sys.executable, *argv], capture_output=True, text=True, env=self.env, timeout=120)
        return proc, self.log.read_text().split() if self.log.exists() else []

    def shaft_ros(self, *args):
        """``shaft-ros ARGS``, asserted to succeed without trying a blocked import; its CompletedProcess."""
        proc, tried = self.python("-m", "shaft_ros.cli", *args)
        assert tried == [], f"shaft-ros {' '.join(args)} imported {tried}:\n{proc.stderr}"
        assert proc.returncode == 0, proc.stderr
        return proc


@pytest.fixture(scope="module")
def no_ros(tmp_path_factory):
    return NoRos(tmp_path_factory.mktemp("no_ros"))


@pytest.fixture(scope="module")
def sweep(no_ros, tmp_path_factory):
    bag = tmp_path_factory.mktemp("offline") / "sweep"
    no_ros.shaft_ros("simulate", "--rpm", "105", "--ramp-to", "130", "--duration", str(SECONDS),
                     "--sample-rate", str(RATE), "--out", str(bag))
    return bag


def topic_lines(info_stdout):
    """{topic: its line} of ``bag info`` output."""
    return {line.split("Topic: ")[1].split()[0]: line for line in info_stdout.splitlines() if "Topic: " in line}


def test_the_stand_ins_block_rclpy_and_generated_messages(no_ros):
    for statement, first_blocked in (("import rclpy", "rclpy"),
                                     ("from sensor_msgs.msg import JointState", "rosidl_parser")):
        proc, tried = no_ros.python("-c", statement)
        assert proc.returncode == 1 and f"{first_blocked} is blocked" in proc.stderr, proc.stderr
        assert tried == [first_blocked]
        # the real package is installed: only the stand-in stops it
        assert subprocess.run([sys.executable, "-c", statement], capture_output=True, timeout=120).returncode == 0


def test_only_node_and_benchmarks_import_ros(no_ros):
    # module-level imports of every layer below the ROS one, commands or not (the live monitor's maths included)
    proc, tried = no_ros.python("-c", """if True:
        import importlib, pkgutil, shaft_ros
        names = [m.name for m in pkgutil.walk_packages(shaft_ros.__path__, "shaft_ros.")
                 if m.name.split(".")[1] not in ("node", "benchmarks") and not m.name.endswith("__main__")]
        for name in names:
            importlib.import_module(name)
        print(*names)""")
    assert tried == [] and proc.returncode == 0, proc.stderr
    assert {"shaft_ros.wire.decode", "shaft_ros.bag.schema", "shaft_ros.analysis.monitor"} <= set(proc.stdout.split())


def test_help_lists_every_command_without_importing_ros(no_ros):
    # builds every subcommand's parser, so every cli module is imported, the ROS ones included
    listed = {line.split()[0] for line in no_ros.shaft_ros("--help").stdout.splitlines() if line.startswith("    ")}
    assert listed >= set(COMMANDS)


def test_simulate_out_writes_a_bag_that_bag_info_lists(no_ros, sweep):
    info = no_ros.shaft_ros("bag", "info", str(sweep)).stdout
    lines = topic_lines(info)
    for key, (topic, type_name) in DATA_TOPICS.items():
        if key == "measuring_gear":  # from its first counted revolution on: 0.57 s at 105 rpm
            count = int(re.search(r"Count: (\d+) ", lines[absolute(topic)]).group(1))
            assert RATE * (SECONDS - 0.6) < count < RATE * (SECONDS - 0.57)
        else:
            assert f"Type: {type_name} | Count: {int(RATE * SECONDS)} |" in lines[absolute(topic)]


def test_bag_recover_rebuilds_a_truncated_file(no_ros, sweep, tmp_path):
    (raw,) = [f.read_bytes() for f in sweep.glob("*.mcap")]
    cut = tmp_path / "cut_0.mcap"
    cut.write_bytes(raw[: len(raw) * 2 // 3])
    proc = no_ros.shaft_ros("bag", "recover", str(cut), "-o", str(tmp_path / "fixed"))
    kept = int(re.search(r": (\d+) messages kept", proc.stdout).group(1))
    assert 0 < kept < len(DATA_TOPICS) * RATE * SECONDS and "lost: " in proc.stderr
    info = no_ros.shaft_ros("bag", "info", str(tmp_path / "fixed")).stdout
    assert f"Messages:          {kept}" in info
    assert set(topic_lines(info)) == set(topic_lines(no_ros.shaft_ros("bag", "info", str(sweep)).stdout))


def test_spectrum_tabulates_every_channel_of_both_vibration_topics(no_ros, sweep):
    out = no_ros.shaft_ros("spectrum", str(sweep)).stdout
    torsional, longitudinal = VIBRATIONS["torsional"].topic, VIBRATIONS["longitudinal"].topic
    assert f"{sweep} {torsional}: " in out and "order-tracking" in out  # the speed ramps
    sections = out.split(f"{sweep} {longitudinal}: ")
    assert len(sections) == 2
    for section in sections:
        for name in SEGMENT_NAMES:
            table = section.split(f"{name} (mean ")[1]
            assert table.splitlines()[1].startswith("| order | Hz ")  # a peak table, not a note


def test_waterfall_writes_the_map_and_the_critical_speeds_it_crosses(no_ros, sweep, tmp_path):
    prefix = tmp_path / "wf"
    proc = no_ros.shaft_ros("waterfall", str(sweep), "--block-revs", "2", "--out", str(prefix))
    blocks, low, high = re.search(r"(\d+) spectra from ([\d.]+) to ([\d.]+) rpm", proc.stderr).groups()
    assert int(blocks) > 1 and 105 <= float(low) < float(high) <= 130
    assert (tmp_path / "wf.png").stat().st_size > 10_000
    with open(tmp_path / "wf.csv") as f:
        rows = list(csv.reader(f))
    assert rows[0] == ["rpm", "order", "hz", "amplitude_m"] and len(rows) > 100
    critical = [line for line in proc.stdout.splitlines() if line.startswith("critical speed: order ")]
    assert critical and all("axial mode" in line for line in critical)  # the default topic is longitudinal


def test_params_and_modes(no_ros):
    values = json.loads(no_ros.shaft_ros("params", "--json").stdout)
    assert values["preset"] == "ship" and len(values["k_c"]) == 6
    # the default preset's first modes, from its own parameters (this process may import what it likes)
    from shaft_ros.physics.modes import modal_analysis
    from shaft_ros.physics.params import load_params

    ship = modal_analysis(load_params())
    out = no_ros.shaft_ros("modes", "--rpm-min", "60", "--rpm-max", "130").stdout
    assert f"| 1    | {ship.torsional_hz[0]:.2f}" in out and f"| 1    | {ship.axial_hz[0]:.2f}" in out
    assert "critical speeds from 60 to 130" in out


def test_simulate_csv(no_ros, tmp_path):
    path = tmp_path / "run.csv"
    no_ros.shaft_ros("simulate", "--duration", "0.5", "--csv", str(path))
    with open(path) as f:
        rows = list(csv.reader(f))
    assert rows[0][:3] == ["time [s]", "crank_angle [rad]", "rpm [rev/min]"] and len(rows) == 1 + 500


def test_cases_writes_bags_and_report(no_ros, tmp_path):
    out = tmp_path / "bags"
    no_ros.shaft_ros("cases", "--out", str(out), "--duration", "2", "--sample-rate", "200", "--settle", "0.2",
                     "--assess-step", "35")
    manifest = json.loads((out / "cases.json").read_text())
    assert len(manifest["cases"]) == 5
    report = (out / "report.md").read_text()
    assert all(name in report for name in manifest["cases"])


def test_assess_runs_without_ros(no_ros):
    out = no_ros.shaft_ros("assess", "--rpm-min", "104", "--rpm-max", "106", "--rpm-step", "2", "--settle", "1",
                           "--revolutions", "2", "--json").stdout
    record = json.loads(out)
    assert [p["rpm"] for p in record["segments"][0]["points"]] == [104.0, 106.0]


def test_dataset_runs_without_ros(no_ros, tmp_path):
    spec = tmp_path / "tiny.yaml"
    spec.write_text("scenario: {duration: 2, rpm: '{rpm}'}\nfactors: {rpm: [84, 105]}\nsample_rate: 50\n")
    no_ros.shaft_ros("dataset", str(spec), "--out", str(tmp_path / "ds"), "--workers", "2")
    with open(tmp_path / "ds" / "manifest.csv") as f:
        rows = list(csv.DictReader(f))
    assert [(r["run_id"], r["status"], r["factor_rpm"]) for r in rows] == [("run_00000", "ok", "84"),
                                                                         ("run_00001", "ok", "105")]
