"""``generate``: every bag, PNG and report of the paper's Section 4 cases, of the shipped scenarios and of the
default preset's UR M68 assessment, from nothing, into one directory.

The scenarios (cases.scenarios) and then the assessment's sweeps (cases.assessment_report) run in one worker
process while this one runs the cases; once done with those, this one takes over every sweep the worker has
not started. Two processes work at once, never more: the two cores of the machine this was written for.
"""

import json
import math
import multiprocessing
import sys
from concurrent.futures import ProcessPoolExecutor

from shaft_ros.bag.reader import BagReader
from shaft_ros.cases.assessment_report import (
    SWEEP_STEP,
    DefaultAssessment,
    manifest_entry,
    report_section,
    run_sweep,
    write_outputs,
)
from shaft_ros.cases.assessment_report import readme_section as assessment_readme
from shaft_ros.cases.assessment_report import sweeps as assessment_sweeps
from shaft_ros.cases.case_bags import GENERATOR, MANIFEST, SCENARIO_REPORT, CaseRun, prepare_output
from shaft_ros.cases.catalog import build_cases
from shaft_ros.cases.orders import steady_orders, sweep_waterfalls
from shaft_ros.cases.report import bags_readme, report
from shaft_ros.cases.scenario_report import readme_section, scenarios_report
from shaft_ros.cases.scenario_runs import load_spec
from shaft_ros.cases.scenarios import make_scenario
from shaft_ros.errors import CasesError, DivergenceError
from shaft_ros.physics.scenario import shipped_scenarios
from shaft_ros.progress import Progress

__all__ = ["MAX_BAG_BYTES", "generate"]

# Each bag must stay small enough to live in the repository: 6 MiB, since the instruments' three topics joined the
# model's four (5 MiB before), which keeps the scenarios' 12 000 samples (scenario_runs.BAG_SAMPLES).
MAX_BAG_BYTES = 6 * 1024 * 1024
MIN_STEADY_S = 2.0  # shortest analysed part [s]: ~3.5 revolutions at 105 rpm, order resolution ~0.3


def command_line(out, duration_s, sample_rate_hz, settle_s, assess_step=SWEEP_STEP):
    """The command that regenerates the output; ``settle_s`` None (the computed default) and the default
    ``assess_step`` are left out."""
    settle = "" if settle_s is None else f" --settle {settle_s:g}"
    step = "" if assess_step == SWEEP_STEP else f" --assess-step {assess_step:g}"
    return f"{GENERATOR} --out {out} --duration {duration_s:g} --sample-rate {sample_rate_hz:g}{settle}{step}"


def _bag_bytes(path):
    with BagReader(path) as bag:
        return bag.size_bytes


def _warn_size(name, size):
    if size > MAX_BAG_BYTES:
        print(f"{GENERATOR}: warning: {name} is {size / 2**20:.1f} MiB, over {MAX_BAG_BYTES / 2**20:.0f} MiB; lower "
              "--duration or --sample-rate (a scenario: shorten its file)", file=sys.stderr)


def _scenario_specs(scenarios, case_names):
    """ScenarioSpec of each {name: file}, every one loaded and checked before anything is written."""
    specs = [load_spec(name, source) for name, source in scenarios.items()]
    clash = sorted(set(case_names) & {s.name for s in specs})
    if clash:
        raise CasesError(f"scenario {clash[0]!r}: has the name of a case; rename its file")
    return specs


def generate(out="bags", duration_s=20.0, sample_rate_hz=500.0, settle_s=None, force=False, scenarios=None,
             parallel=True, assess_step=SWEEP_STEP):
    """Simulate, record and analyse the five cases and the scenarios into ``out``, and assess the default preset
    against UR M68; write README.md, report.md, scenarios.md, cases.json, the assessment's record and figures
    there.

    ``duration_s`` [s] and ``sample_rate_hz`` [Hz] are the steady cases' recorded part (the sweep's follow from
    them, see :func:`~shaft_ros.cases.catalog.build_cases`); before it every run settles for ``settle_s`` [s]
    (None: 5 time constants of the slowest mode), which is not recorded. ``scenarios``: {name: scenario file}
    (None: the shipped ones, physics.scenario.shipped_scenarios), each recorded whole into ``out``/<name>/
    (cases.scenarios). ``assess_step`` [rev/min]: the assessment's speed step (default that of ``shaft-ros
    assess``), each speed settled ``settle_s`` too. Scenarios and sweeps run in a worker process next to the cases
    unless ``parallel`` is False. Returns the manifest dict. Raises CasesError or ScenarioError (ShaftErrors)
    for bad input.
    """
    if settle_s is not None and not (settle_s >= 0 and math.isfinite(settle_s)):
        raise CasesError(f"--settle must be zero or positive, got {settle_s}")
    if not duration_s >= MIN_STEADY_S:
        raise CasesError(f"--duration {duration_s} s is under the {MIN_STEADY_S:g} s a spectrum needs")
    cases = build_cases(duration_s, sample_rate_hz, settle_s)
    if not math.isfinite(cases[0].settle_s):
        raise CasesError("the default preset has an undamped mode, so no settling time is long enough; give --settle")
    runs = [CaseRun(c) for c in cases]  # every parameter set and sample rate checked before anything is written
    specs = _scenario_specs(shipped_scenarios() if scenarios is None else scenarios, [c.name for c in cases])
    todo = assessment_sweeps(assess_step, settle_s)
    out = prepare_output(out, [c.name for c in cases] + [s.name for s in specs], force)
    # spawn, not fork: this process may hold the bag reader's threads, which a forked child would inherit stuck
    pool = ProcessPoolExecutor(1, multiprocessing.get_context("spawn")) if parallel else None
    try:
        pending = [pool.submit(make_scenario, spec, out) for spec in specs] if pool else []
        assessing = [pool.submit(run_sweep, sweep) for sweep in todo] if pool else []
        bags = _record_cases(runs, out)
        channels, sweeps, pngs = _analyse_cases(runs, out)
        assessed = DefaultAssessment.of(_assess(todo, assessing))
        results = [f.result() for f in pending] if pool else [make_scenario(spec, out) for spec in specs]
    finally:
        if pool:
            pool.shutdown(cancel_futures=True)
    for result in results:
        _warn_size(result.spec.name, result.bag_bytes)
    write_outputs(out, assessed)
    command = command_line(out, duration_s, sample_rate_hz, settle_s, assess_step)
    (out / "README.md").write_text(bags_readme(cases, bags, command) + (readme_section(results) if results else "")
                                   + assessment_readme(assessed))
    (out / "report.md").write_text(report(cases, channels, sweeps, pngs, command, runs[0].params)
                                   + report_section(assessed))
    if results:
        (out / SCENARIO_REPORT).write_text(scenarios_report(results, command))
    manifest = {
        "generator": GENERATOR, "complete": True, "command": command,
        "cases": {c.name: {"rpm": c.rpm, "rpm_to": c.rpm_to, "overrides": list(c.overrides), "duration_s": c.duration_s,
                           "sample_rate_hz": c.sample_rate_hz, "settle_s": c.settle_s, "bag_bytes": bags[c.name]}
                  for c in cases},
        "orders": [{"case": r.case, "direction": r.direction, "segment": r.segment, "unit": r.unit, "rpm": r.rpm,
                    "peaks": [{"order": p.order, "hz": p.hz, "amplitude": p.amplitude, "floor": p.floor,
                               "height_db": p.height_db} for p in r.peaks],
                    "verdict": r.verdict()} for r in channels],
        "scenarios": {r.spec.name: _scenario_entry(r) for r in results},
        "assessment": manifest_entry(assessed),
    }
    (out / MANIFEST).write_text(json.dumps(manifest, indent=2) + "\n")
    return manifest


def _analyse_cases(runs, out):
    """Spectra and figures of the recorded cases: (ChannelOrders of the steady cases, SweepSummary of the sweep,
    {case: PNG paths})."""
    channels, sweeps, pngs = [], [], {}
    for run in runs:
        case, bag = run.case, out / run.case.name
        if case.is_sweep:
            found, pngs[case.name] = sweep_waterfalls(case, run.params, bag, out / f"{case.name}_waterfall")
            sweeps.extend(found)
        else:
            found, pngs[case.name] = steady_orders(case, bag, out / case.name)
            channels.extend(found)
    return channels, sweeps, pngs


def _assess(todo, futures):
    """The Assessment of every sweep of ``todo``, in its order. ``futures``: one per sweep, submitted to the
    worker (empty: none were, all run here). This process runs, last first, each sweep the worker has not
    started (its future still cancellable), so the two meet in the middle; then it waits for the worker's."""
    results = [None] * len(todo)
    with Progress(len(todo), "assess", unit=" sweeps") as bar:
        done = 0
        for i in reversed(range(len(todo))):
            if not futures or futures[i].cancel():
                results[i] = run_sweep(todo[i])
                done += 1
                bar.update(done, f"{todo[i].key} {todo[i].misfire_cylinder or ''}")
        for i, future in enumerate(futures):
            if results[i] is None:
                results[i] = future.result()
                done += 1
                bar.update(done)
    return results


def _record_cases(runs, out):
    """Record every CaseRun into ``out``/<case>/ with a progress line; returns {case: bag bytes}."""
    bags = {}
    with Progress(sum(r.case.settle_s + r.case.duration_s for r in runs), "cases", unit=" s") as bar:
        done = 0.0
        for run in runs:
            def advance(samples, name=run.case.name, offset=done):
                bar.update(offset + samples.t[-1], f"{name} {samples.rpm[-1]:5.1f} rpm")
            try:
                run.record(out / run.case.name, advance)
            except DivergenceError as exc:
                raise CasesError(f"{run.case.name}: {exc}") from None
            done += run.case.settle_s + run.case.duration_s
            bags[run.case.name] = _bag_bytes(out / run.case.name)
            _warn_size(run.case.name, bags[run.case.name])
    return bags


def _scenario_entry(result):
    """cases.json's numbers of one scenario: its run, its ground truth and the orders that change most."""
    spec, sig, sensor = result.spec, result.physical, result.sensor
    entry = {"file": spec.source, "duration_s": spec.scenario.duration, "rpm": spec.scenario.rpm,
             "sample_rate_hz": spec.sample_rate, "bag_bytes": result.bag_bytes, "png": result.png,
             "ground_truth": [{"from_s": s.start, "to_s": s.end, "faults": [f.name for f in s.faults]}
                              for s in result.states]}
    if sig is not None:
        entry["physical"] = {
            "method": sig.method, "faults": list(sig.faults),
            "windows": {w.label: {"source": w.source, "from_s": w.t0, "to_s": w.t1, "rpm": w.rpm,
                                  "revolutions": w.revolutions} for w in (sig.before, sig.after)},
            "changes": [{"direction": c.direction, "segment": c.segment, "unit": c.unit, "largest_line": c.top,
                         "orders": [{"order": x.order, "before": x.before, "after": x.after, "db": x.db}
                                    for x in c.changes]} for c in sig.channels]}
    if sensor is not None:
        entry["sensor"] = [{"from_s": s.t0, "to_s": s.t1, "faults": list(s.faults),
                            "errors": [{"channel": e.channel, "kind": e.kind, "missing": e.missing, "gaps": e.gaps,
                                        "changed": e.changed, "bias": e.bias, "std": e.std, "max_abs": e.max_abs}
                                       for e in s.errors],
                            "floors": [{"channel": f.channel, "true": f.true_floor, "measured": f.measured_floor,
                                        "expected": f.expected_floor, "rise_db": f.rise_db} for f in s.floors]}
                           for s in sensor.stretches]
    return entry
