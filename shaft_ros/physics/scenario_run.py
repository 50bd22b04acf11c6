"""Running a scenario on the sample grid: one mechanism for the batch runner and the live node.

An event at time ``at`` [s] takes effect at sample k = the first k with k / sample_rate >= at
(:func:`scenario.grid_sample`, exact on the decimal values): the stepper runs to sample k, the event is
applied, and the run goes on. So the dynamics from t_k = k / sample_rate on follow it: sample k (the state at
t_k) is the last one computed before it, sample k + 1 the first it shapes (k = 0: before the first step).
Events at the same sample apply in file order. The ground truth changes at sample k too, stamped t_k. A sensor
event (physics.sensors) likewise shapes the reported values of samples k + 1 on.
The run ends at sample grid_sample(duration); an event at ``at: duration`` is applied there, after the last
sample, and shows only in the ground truth.
"""

from collections.abc import Iterator
from typing import NamedTuple

import numpy as np

from shaft_ros.errors import DivergenceError
from shaft_ros.physics import kernel as K
from shaft_ros.physics.ground_truth import FaultChange, FaultTracker
from shaft_ros.physics.params import ShaftParams
from shaft_ros.physics.scenario import EVENT_KINDS, Event, Scenario, check_scenario, grid_sample
from shaft_ros.physics.sensors import Measured, SensorChain, joined, true_columns
from shaft_ros.physics.stepper import Samples, Stepper

__all__ = ["AppliedEvent", "RunChunk", "Runner", "ScenarioClock", "run_scenario"]


class AppliedEvent(NamedTuple):
    """A scenario Event as applied: after sample ``sample`` was computed, at ``time`` = sample / sample_rate [s]."""

    sample: int
    time: float
    event: Event


class RunChunk(NamedTuple):
    """What one advance produced: ``samples`` (Samples, the physics), ``measured`` (sensors.Measured, what the
    data topics report of them), ``events`` (AppliedEvent list) and ``changes`` (ground_truth.FaultChange
    list), each with its sample index, in order."""

    samples: Samples
    measured: Measured
    events: list[AppliedEvent]
    changes: list[FaultChange]


def apply_event(stepper: Stepper, event: Event, sensors: SensorChain) -> Stepper:
    """Apply a scenario Event to ``stepper`` and ``sensors`` (SensorChain) now; returns the Stepper that goes on
    (``set`` and ``ice`` continue it with new parameters). Raises ParameterError if what is in effect rejects it
    (the live node: an operator changed a parameter or a sensor fault since the scenario was checked)."""
    return EVENT_KINDS[event.kind].apply(event.value, stepper, sensors)


class ScenarioClock:
    """The events of a scenario on the sample grid, each handed out once: ask :meth:`due` at a sample.

    Checks the scenario against ``params`` first (ScenarioError: nothing runs). ``start_params``: the parameter
    set the run starts with (``params`` with the scenario's own applied); ``end_sample``: the index of the
    run's last sample, grid_sample(duration).
    """

    def __init__(self, scenario: Scenario, params: ShaftParams, sample_rate: float) -> None:
        check_scenario(scenario, params)
        self.start_params = scenario.start_params(params)
        self.sample_rate = float(sample_rate)
        self.seed = scenario.seed
        self.end_sample = grid_sample(scenario.duration, sample_rate)
        self._pending = [(grid_sample(e.at, sample_rate), e) for e in scenario.events]
        self._next = 0

    @property
    def next_sample(self) -> int | None:
        """Sample index of the next event not yet handed out, or None."""
        return self._pending[self._next][0] if self._next < len(self._pending) else None

    def due(self, k: int) -> list[AppliedEvent]:
        """The events not yet handed out whose sample is <= k, as AppliedEvent, in order."""
        out: list[AppliedEvent] = []
        while self._next < len(self._pending) and self._pending[self._next][0] <= k:
            sample, event = self._pending[self._next]
            out.append(AppliedEvent(sample, sample / self.sample_rate, event))
            self._next += 1
        return out


class Runner:
    """A stepper driven by a ScenarioClock (or none), with its sensors and its ground truth: :meth:`advance` to
    a sample.

    ``sensors``: the run's SensorChain (seeded with the scenario's seed, else ``seed``). The live node keeps one
    Runner and calls ``advance(due)`` each tick; when it changes ``stepper`` or ``sensors`` itself (its
    parameters, ~/reset) it calls :meth:`observe` for the ground truth of that change.
    """

    def __init__(self, stepper: Stepper, clock: ScenarioClock | None = None, seed: int = 0) -> None:
        self.stepper = stepper
        self.clock = clock
        self.sensors = SensorChain(stepper.sample_rate, clock.seed if clock is not None else seed)
        self.truth = FaultTracker(stepper.sample_rate)

    def observe(self, samples: Samples | None = None) -> FaultChange | None:
        """The ground_truth.FaultChange since the last observation, or None (``samples``: of the last run)."""
        return self.truth.observe(self.stepper, samples, self.sensors.faults)

    def advance(self, target: int) -> RunChunk:
        """Run to sample ``target``, applying each event due on the way at its sample (those at ``target``
        included). Raises DivergenceError whose ``.samples`` are every good row of this call, ``.measured`` their
        sensors.Measured."""
        pieces: list[Samples] = []
        measured: list[Measured] = []
        events: list[AppliedEvent] = []
        changes: list[FaultChange] = []

        def observed(change: FaultChange | None) -> None:
            if change is not None:
                changes.append(change)

        while True:
            k = self.stepper.sample_index
            due = self.clock.due(k) if self.clock is not None else []
            for applied in due:
                self.stepper = apply_event(self.stepper, applied.event, self.sensors)
                events.append(applied)
            if due or self.truth.faults is None:
                observed(self.observe())
            if k >= target:
                break
            upcoming = None if self.clock is None else self.clock.next_sample
            stop = target if upcoming is None else min(target, upcoming)
            try:
                samples = self.stepper.run(stop - k)
            except DivergenceError as exc:
                good = exc.samples
                exc.samples = Samples.joined(pieces + [good])
                exc.measured = joined(measured + [self.sensors.measure(good, self.stepper.params)])
                raise
            pieces.append(samples)
            measured.append(self.sensors.measure(samples, self.stepper.params))
            observed(self.observe(samples))
        if not pieces:
            empty = Samples(np.empty((0, K.N_COLS)))
            return RunChunk(empty, true_columns(empty), events, changes)
        return RunChunk(Samples.joined(pieces), joined(measured), events, changes)


def run_scenario(scenario: Scenario, params: ShaftParams, sample_rate: float = 1000.0,
                 chunk_samples: int = 1000) -> Iterator[RunChunk]:
    """A scenario run from rest at ``scenario.rpm`` with ``params`` (ShaftParams; the scenario's own ``params``
    applied over it): checks it (ScenarioError before anything runs), then returns an iterator of RunChunk of
    ``chunk_samples`` samples each (the last: the rest) up to sample grid_sample(duration); events between are
    applied at their samples inside a chunk. The first chunk's ``changes`` start with the state at sample 0.
    Raises DivergenceError (``.samples``: the good rows of that chunk) if the state runs away."""
    if not isinstance(chunk_samples, int) or chunk_samples < 1:
        raise ValueError(f"chunk_samples: must be a whole number >= 1, got {chunk_samples!r}")
    clock = ScenarioClock(scenario, params, sample_rate)
    runner = Runner(Stepper(clock.start_params, sample_rate, scenario.rpm), clock)
    return _chunks(runner, clock.end_sample, chunk_samples)


def _chunks(runner: Runner, end: int, chunk_samples: int) -> Iterator[RunChunk]:
    while True:
        target = min(runner.stepper.sample_index + chunk_samples, end)
        yield runner.advance(target)
        if target == end:
            return
