"""The shipped scenarios as bags: the sample rate that keeps a bag small, the recording, the fault-free twin.

A scenario fixes its own duration, so the bag's size is set by the sample rate: :func:`scenario_sample_rate`
takes the highest rate of :data:`RATES` that keeps the run within :data:`BAG_SAMPLES` samples and still
resolves the analysed orders at the scenario's highest speed and every natural frequency (60 s at 200 Hz).
"""

import dataclasses
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from shaft_ros.bag.run_record import RunRecord
from shaft_ros.bag.simulator_bag import SimulatorBag
from shaft_ros.cases.orders import MAX_ORDER
from shaft_ros.errors import CasesError, DivergenceError, ScenarioError
from shaft_ros.physics.ground_truth import active_faults
from shaft_ros.physics.modes import modal_analysis
from shaft_ros.physics.params import DEFAULT_PRESET, load_params
from shaft_ros.physics.scenario import check_scenario, load_scenario
from shaft_ros.physics.scenario_run import run_scenario
from shaft_ros.physics.stepper import Samples

__all__ = ["BAG_SAMPLES", "PRESET", "RATES", "SENSOR", "ScenarioSpec", "description", "fault_events", "fault_free",
    "fault_free_twin", "load_spec", "record_scenario", "scenario_sample_rate"]

PRESET = DEFAULT_PRESET  # the shipped scenarios run on the ship; a scenario's own ``params`` go over it
# Samples per scenario bag: the seven data topics (the model's four, the instruments' three) cost ~470 bytes a
# sample in zstd MCAP (4.37 MiB for the cases' 10 000), so 12 000 stay near 5.4 MiB, under the 6 MiB a bag may
# take in the repository (pipeline.MAX_BAG_BYTES).
BAG_SAMPLES = 12_000
RATES = (1000.0, 500.0, 250.0, 200.0, 125.0, 100.0)  # output rates [Hz] tried, highest first: 0.1 ms steps divide each
SENSOR = "sensor"  # the event kind of a sensor fault (physics.scenario): it changes what is reported, not the physics


def _top_rpm(scenario):
    return max([scenario.rpm] + [e.value for e in scenario.events if e.kind == "speed"])


def scenario_sample_rate(scenario, params):
    """Output rate [Hz] of a scenario's bag: the highest of RATES with at most BAG_SAMPLES samples in the run
    whose Nyquist frequency lies above both MAX_ORDER at the highest speed and the highest natural frequency of
    ``params`` (ShaftParams, the scenario's own applied): the samples alias no mode into the analysed orders.
    CasesError if no rate does."""
    rate = next((r for r in RATES if scenario.duration * r <= BAG_SAMPLES), RATES[-1])
    modal = modal_analysis(scenario.start_params(params))
    top_mode = float(max(modal.torsional_hz.max(), modal.axial_hz.max()))
    needed = 2.0 * max(MAX_ORDER * _top_rpm(scenario) / 60.0, top_mode)
    if scenario.duration * rate > BAG_SAMPLES or rate <= needed:
        raise CasesError(f"scenario {scenario.name!r}: {scenario.duration:g} s cannot be recorded in {BAG_SAMPLES} "
                         f"samples at a rate above {needed:.4g} Hz (order {MAX_ORDER:g} at {_top_rpm(scenario):g} "
                         f"rpm and the highest mode, {top_mode:.4g} Hz, below its Nyquist frequency); shorten it")
    return rate


def description(source):
    """The scenario file's leading comment lines as one paragraph (its authors describe it there)."""
    lines = []
    for line in (source if hasattr(source, "read_text") else Path(source)).read_text().splitlines():
        if not line.startswith("#"):
            break
        lines.append(line.lstrip("#").strip())
    return " ".join(lines)


@dataclass(frozen=True)
class ScenarioSpec:
    """One scenario to record: ``name`` (its bag's), ``source`` (its file, as text), the parsed ``scenario``,
    ``params`` (the PRESET parameter set it runs over), ``sample_rate`` [Hz] and ``description``."""

    name: str
    source: str
    scenario: object
    params: object
    sample_rate: float
    description: str


def load_spec(name, source):
    """The ScenarioSpec of the file ``source`` (a path or a shipped Traversable), checked against PRESET;
    ScenarioError or CasesError (one line) before anything runs."""
    params = load_params(PRESET)
    scenario = load_scenario(source, params)
    return ScenarioSpec(name, str(source), scenario, params, scenario_sample_rate(scenario, params),
                        description(source))


def _physics(chunks, name, sink=lambda chunk: None):
    rows = []
    try:
        for chunk in chunks:
            sink(chunk)
            rows.append(chunk.samples.rows)
    except DivergenceError as exc:
        raise CasesError(f"{name}: {exc}") from None
    return Samples(np.concatenate(rows))


def record_scenario(spec, path):
    """Run ``spec`` and write its bag to the directory ``path`` as ``shaft-ros simulate --scenario FILE --out
    DIR`` does (the reported data, the ground truth, the run record with the scenario); returns the run's physics
    (stepper Samples), which sensor faults leave untouched."""
    chunks = run_scenario(spec.scenario, spec.params, spec.sample_rate, chunk_samples=round(spec.sample_rate))
    bag = SimulatorBag(path, RunRecord(spec.scenario.start_params(spec.params), spec.sample_rate,
                                       scenario=spec.scenario))
    try:
        return _physics(chunks, spec.name, bag.write_chunk)
    finally:
        bag.close()


def fault_events(scenario, params):
    """The events of ``scenario`` that set or end a fault of the physics (its ground truth changes: a
    cylinder, a segment, the propeller), not sensor faults or speed set points."""
    before = scenario.start_params(params)
    found = []
    for event, after in zip(scenario.events, check_scenario(scenario, params)):
        if event.kind == "ice" or (event.kind != SENSOR and active_faults(after) != active_faults(before)):
            found.append(event)
        before = after
    return found


def fault_free(scenario, params):
    """``scenario`` without its fault events (:func:`fault_events`): the same speeds at the same times, a
    healthy shaft. A ``set`` event that also changes something else goes with its fault."""
    dropped = {e.index for e in fault_events(scenario, params)}
    return dataclasses.replace(scenario, events=tuple(e for e in scenario.events if e.index not in dropped))


def fault_free_twin(spec):
    """The physics (Samples) of the run of ``spec``'s :func:`fault_free` scenario: the reference of a fault whose
    speed changes across its onset."""
    try:
        chunks = run_scenario(fault_free(spec.scenario, spec.params), spec.params, spec.sample_rate,
                              chunk_samples=round(spec.sample_rate))
    except ScenarioError as exc:
        raise CasesError(f"{spec.name}: its fault-free twin is no valid scenario: {exc}") from None
    return _physics(chunks, f"{spec.name} (fault-free twin)")
