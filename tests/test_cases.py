"""``shaft-ros cases``: the five bags read back, the report tabulates every case, the orders match the spectra."""

import json
import math

import numpy as np
import pytest

from shaft_ros.analysis.assessment import OPERATING_CONDITION, barred_ranges_from_json
from shaft_ros.analysis.peaks import Peak
from shaft_ros.analysis.run_arrays import load_run
from shaft_ros.bag.faults import fault_timeline
from shaft_ros.bag.reader import BagReader
from shaft_ros.cases.assessment_report import ASSESSED_PRESET, FIGURES, sweep_speeds
from shaft_ros.cases.case_bags import ASSESSMENT_RECORD, MANIFEST, prepare_output
from shaft_ros.cases.catalog import (
    CASES_PRESET,
    DIRECTIONS,
    PAPER,
    SEGMENTS,
    Claim,
    build_cases,
)
from shaft_ros.cases.orders import ChannelOrders
from shaft_ros.cases.pipeline import MAX_BAG_BYTES, generate
from shaft_ros.cli import main
from shaft_ros.errors import CasesError
from shaft_ros.physics.model import Model
from shaft_ros.physics.modes import SETTLE_TIME_CONSTANTS, modal_analysis
from shaft_ros.physics.params import N_CYLINDERS, load_params

DURATION, RATE, SETTLE = 8.0, 250.0, 2.0  # short: the whole pipeline in well under a minute
ASSESS_STEP = 35.0  # the UR M68 sweeps a few speeds, the highest above lambda 1.05 (no tau_C there)
TOPICS = {"/shaft/torsional", "/shaft/longitudinal", "/shaft/crank", "/shaft/rpm", "/shaft/torque",
          "/shaft/axial_probe"}
GEAR = "/shaft/measuring_gear"  # from its first counted revolution on


@pytest.fixture(scope="module")
def made(tmp_path_factory):
    out = tmp_path_factory.mktemp("cases") / "bags"
    return out, generate(out, DURATION, RATE, SETTLE, assess_step=ASSESS_STEP)


def test_every_bag_reads_back_with_its_topics_and_samples(made):
    out, manifest = made
    assert set(manifest["cases"]) == {c.name for c in build_cases()}
    for name, case in manifest["cases"].items():
        with BagReader(out / name) as bag:
            assert bag.problems == []
            assert set(bag.topics) == TOPICS | {GEAR, "/shaft/faults"}
            expected = round(case["duration_s"] * case["sample_rate_hz"])
            assert {bag.topics[t].count for t in TOPICS} == {expected}, name
            revolution = 60.0 / case["rpm"] * case["sample_rate_hz"]  # [samples] at the start speed (a sweep speeds up)
            assert expected - 1.1 * revolution < bag.topics[GEAR].count < expected, name
            # The ground truth: healthy from the first recorded sample, repeated once a second.
            timeline = fault_timeline(bag)
            assert [(state.stamp_ns, state.faults) for state in timeline] == [(bag.start_ns, [])], name
            whole_seconds = bag.end_ns // 10**9 - bag.start_ns // 10**9  # repeats at the whole seconds after it
            assert bag.topics["/shaft/faults"].count == 1 + whole_seconds, name
        assert 0 < case["bag_bytes"] <= MAX_BAG_BYTES
    sweep = load_run(out / "sweep_60_130rpm", "/shaft/torsional")
    assert sweep.speed_variation > 0.5  # the sweep really ramps 60 -> 130 rpm


def test_runs_settle_unrecorded_and_the_report_states_the_computed_decay(made):
    out, manifest = made
    for name, case in manifest["cases"].items():
        assert case["settle_s"] == SETTLE
        with BagReader(out / name) as bag:
            # the bag starts where the settling ends: its first sample is the one after SETTLE on the simulation clock
            assert bag.start_ns == round((SETTLE + 1 / case["sample_rate_hz"]) * 1e9)
    # the cases' plant, the paper's (the UR M68 section's is the ship)
    modal = modal_analysis(load_params(CASES_PRESET))
    slow = modal.slowest_decay()
    report = (out / "report.md").read_text()
    assert f"settles there for {SETTLE:g} s, simulated but not recorded" in report
    assert f"{SETTLE / slow.time_constant_s:.1f} time constants" in report
    assert (f"modal damping {100 * modal.torsional_damping[0]:.2f} %, "
            f"time constant {slow.time_constant_s:.2f} s") in report
    assert "1.7 s" not in report
    assert "/".join(f"{100 * z:.2f}" for z in modal.axial_damping[:3]) + " % (axial)" in report


def test_default_settling_is_five_time_constants_of_the_slowest_mode():
    # the paper's Section 4 cases run on the paper's plant, and settle by its slowest mode
    assert CASES_PRESET == "paper_stable"
    slow = modal_analysis(load_params(CASES_PRESET)).slowest_decay()
    cases = build_cases()
    assert SETTLE_TIME_CONSTANTS == 5.0 and (slow.direction, slow.mode) == ("torsional", 1)
    assert all(c.settle_s == pytest.approx(5 * slow.time_constant_s) for c in cases)
    assert cases[0].settle_s == pytest.approx(16.0, abs=0.1)  # 5 x 3.20 s
    # what is recorded is what is analysed: 20 s of each steady case, the sweep's 40 s ramp
    assert [c.duration_s for c in cases] == [20.0] * 4 + [40.0]


def test_report_has_a_row_per_steady_case_channel_and_the_figures_exist(made):
    out, manifest = made
    report = (out / "report.md").read_text()
    for case in build_cases():
        if case.is_sweep:
            assert f"| {case.name}" in report
            continue
        for direction in DIRECTIONS:
            for segment in SEGMENTS:
                rows = [line for line in report.splitlines()
                        if line.startswith(f"| {case.name} ") and f"| {direction} " in line and f"| {segment} " in line]
                assert len(rows) == 1, (case.name, direction, segment)
            png = out / f"{case.name}_{direction}.png"
            assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and f"({png.name})" in report
    for direction in DIRECTIONS:
        assert (out / f"sweep_60_130rpm_waterfall_{direction}.png").stat().st_size > 10_000
    assert manifest["command"] in (out / "README.md").read_text()


def test_dominant_longitudinal_order_at_105_rpm_is_the_spectrum_maximum(made):
    """The reported order is a real number, and an independent FFT of the bag's steady part peaks there."""
    out, manifest = made
    row = next(r for r in manifest["orders"]
               if (r["case"], r["direction"], r["segment"]) == ("gas_105rpm", "longitudinal", "propeller_crank1"))
    order = row["peaks"][0]["order"]
    assert isinstance(order, float) and math.isfinite(order)
    run = load_run(out / "gas_105rpm", "/shaft/longitudinal")
    x = run.position[run.channel_index("propeller_crank1")]
    revs = int(x.size / run.sample_rate_hz * 105 / 60)
    x = x[: round(revs * run.sample_rate_hz * 60 / 105)]
    amplitude = np.abs(np.fft.rfft((x - x.mean()) * np.hanning(x.size)))
    orders = np.arange(amplitude.size) / revs
    band = (orders >= 0.5) & (orders <= 25)
    top = orders[band][np.argmax(amplitude[band])]
    assert abs(order - top) <= 1.0 / revs
    # The first axial mode (10.74 Hz = order 6.14 at 105 rpm) makes order 6 the largest, as §4.2.1 says.
    assert round(order) == 6


def test_the_ur_m68_section_reports_each_condition_of_the_assessment_it_was_given(made):
    """The default preset's (ship's) assessment (a few speeds here) reaches its JSON record, cases.json, report.md,
    README.md and two figures, every number from the sweeps."""
    out, manifest = made
    entry = manifest["assessment"]
    record = json.loads((out / ASSESSMENT_RECORD).read_text())
    speeds = sweep_speeds(ASSESS_STEP)
    # The record is what `shaft-ros assess --json` prints for the normal condition, loadable as the node's file.
    assert record["preset"] == ASSESSED_PRESET == "ship"
    assert [p["rpm"] for p in record["segments"][0]["points"]] == list(speeds) and len(speeds) >= 3
    assert (record["condition"], record["load_law"], record["steady_load"]) == ("normal", "propeller", True)
    normal = entry["normal"]["segments"][0]
    assert barred_ranges_from_json(out / ASSESSMENT_RECORD)["propeller_crank1"] == \
        tuple(tuple(r) for r in normal["barred_ranges"])
    # All six misfires are assessed; the one shown is the worst: most diverged runs, then the largest ratio.
    misfires = entry["misfires"]
    assert [m["misfire_cylinder"] for m in misfires] == list(range(1, N_CYLINDERS + 1))
    assert entry["misfire"] == max(misfires, key=lambda m: (len(m["diverged_rpm"]), m["segments"][0]["worst_ratio"]))
    # No "typical" blade-order sweep any more: the ship's own blade-order torque is already 10 % of the mean torque
    # (ship.yaml: mean torque P / omega = 1 113 175 N m at rated speed, on the propeller law).
    assert set(entry) >= {"normal", "misfire", "misfires"} and "typical" not in entry and set(FIGURES) == {
        "normal", "misfire"}
    ship = load_params(ASSESSED_PRESET, condition=OPERATING_CONDITION)
    mean = Model(ship).mean_engine_torque
    assert mean == pytest.approx(1113175.0, rel=1e-5)
    assert entry["normal"]["propeller_torque_amplitude"] == ship.propeller_torque_amplitude == pytest.approx(
        0.10 * mean, rel=1e-5)
    report = (out / "report.md").read_text()
    section = report[report.index("## Torsional stress against IACS UR M68"):]
    assert f"`shaft-ros assess` of the `{ASSESSED_PRESET}` preset" in section
    assert (f"over {speeds[0]:g}-{speeds[-1]:g} rpm in {ASSESS_STEP:g} rpm steps ({len(speeds)} speeds)" in section
            and f"settled {SETTLE:.1f} s" in section)
    assert f"--assess-step {ASSESS_STEP:g}" in manifest["command"]
    assert f"The engine's mean torque at the rated speed is {mean / 1e6:.3f} MN m" in section
    for condition in ("normal", "misfire"):
        seg = entry[condition]["segments"][0]
        ranges = ", ".join(f"{a:.1f}-{b:.1f}" for a, b in seg["barred_ranges"]) or "none"
        rows = [line for line in section.splitlines() if line.startswith("| propeller_crank1 ")
                and f"| {ranges} " in line and f"| {seg['worst_ratio']:.2f} at {seg['worst_rpm']:g} rpm" in line]
        assert rows, condition
        png = out / FIGURES[condition]
        assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and f"({png.name})" in section
    # the verdict in plain words, and every reason of it
    limited = sum(p["tau_c"] is not None for p in record["segments"][0]["points"])
    if normal["barred_ranges"]:
        assert "**propeller_crank1 (propeller shaft) is barred over " in section
    else:
        assert (f"**propeller_crank1 (propeller shaft) stays below tau_C at all {limited} speeds with a continuous "
                "limit") in section
    for reason in normal["reasons"]:
        assert f"- propeller_crank1: {reason}." in section
    assert f"| {entry['misfire']['misfire_cylinder']} (worst) " in section
    readme = (out / "README.md").read_text()
    assert f"[{ASSESSMENT_RECORD}]({ASSESSMENT_RECORD})" in readme
    assert f"(cylinder {entry['misfire']['misfire_cylinder']} misfiring, the worst of the six)" in readme


def _orders(peaks, claim, small=None):
    return ChannelOrders("c", "longitudinal", "propeller_crank1", "m", 105.0,
                         tuple(Peak(order=o, hz=o * 1.75, amplitude=a, floor=1e-3 * a) for o, a in peaks), small or {},
                         claim, 0.0)


def test_verdicts_follow_the_stated_orders_largest_and_absent_orders():
    claim = Claim("4.2.1", "q", orders=(1, 6, 13), largest=6)
    assert _orders([(6.02, 3.0), (13.1, 2.0), (1.0, 1.0)], claim).verdict() == "agrees"
    partly = _orders([(3.0, 3.0), (6.1, 2.0)], claim).verdict()
    assert partly.startswith("partly") and "1, 13 not among" in partly and "largest at 3.0, paper 6" in partly
    assert _orders([(2.0, 3.0), (4.0, 1.0)], claim).verdict().startswith("disagrees")
    absent = Claim("4.3.1", "q", orders=(2,), absent=(4,))
    assert _orders([(2.0, 1.0)], absent, {4: 0.05}).verdict() == "agrees"
    assert "order 4 at 50 %" in _orders([(2.0, 1.0)], absent, {4: 0.5}).verdict()
    assert _orders([(2.0, 1.0)], None).verdict() == "paper names no orders"
    # Every claim refers to a real case, direction and segment.
    names = {c.name for c in build_cases()}
    assert all(k[0] in names and k[1] in DIRECTIONS and k[2] in SEGMENTS for k in PAPER)


def test_foreign_output_directory_is_refused_unless_forced(tmp_path, capsys):
    foreign = tmp_path / "mine"
    foreign.mkdir()
    (foreign / "notes.txt").write_text("keep me")
    assert main(["cases", "--out", str(foreign), "--duration", "8", "--settle", "2"]) == 2
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0 and "not the output of a previous 'shaft-ros cases'" in err and "--force" in err
    prepare_output(foreign, ["gas_105rpm"], force=True)
    assert (foreign / "notes.txt").read_text() == "keep me"
    assert json.loads((foreign / MANIFEST).read_text())["generator"] == "shaft-ros cases"
    prepare_output(foreign, ["gas_105rpm"])  # now marked as ours: no --force needed
    (tmp_path / "file").write_text("x")
    with pytest.raises(CasesError, match="not a directory"):
        prepare_output(tmp_path / "file", [])


@pytest.mark.parametrize("argv, message", [
    (["--duration", "1.5"], "is under the 2 s a spectrum needs"),
    (["--settle", "-1"], "--settle must be zero or positive"),
    (["--sample-rate", "300"], "sample_rate: 300 Hz needs a whole number"),
    (["--assess-step", "0"], "--assess-step must be a positive speed step [rev/min], got 0.0"),
])
def test_bad_settings_fail_with_one_line_before_anything_is_written(tmp_path, capsys, argv, message):
    out = tmp_path / "bags"
    assert main(["cases", "--out", str(out), *argv]) == 2
    err = capsys.readouterr().err.strip()
    assert message in err and err.count("\n") == 0
    assert not out.exists()
