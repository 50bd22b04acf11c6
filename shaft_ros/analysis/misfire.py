"""Which cylinder misfires, from the phase of engine order 1 of the free-end speed against the firing order.

A cylinder that stops firing takes its gas torque out of the crankshaft once a revolution at its own firing
angle, so the order-1 vibration it leaves has the phase of cylinder 1's cut-out shifted by that cylinder's firing
phase. Below the first torsional mode (order 1 at 63-105 rpm is 1.0-1.75 Hz, the ship's mode 1 4.5 Hz) the
shaft answers quasi-statically, so the phase of cylinder 1's cut-out (``reference``) hardly moves with speed
and one calibration holds over the speed range it was made on (misfire_ias.yaml). Which cylinder it is can be
told where one misfires; two that misfire together read as one between them, and two 180 deg apart in the
firing order cancel each other's order 1 (nothing to name: no alarm).
"""

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from shaft_ros.analysis.run_arrays import RunData
from shaft_ros.errors import AnalysisError

__all__ = ["CylinderPhases", "order_phase"]

TWO_PI = 2.0 * math.pi


def _wrapped(angle: float) -> float:
    """``angle`` [rad] in [-pi, pi)."""
    return (angle + math.pi) % TWO_PI - math.pi


def order_phase(run: RunData, channel: str, order: float = 1.0) -> float:
    """Phase [rad, -pi..pi) of engine ``order`` of ``channel`` of ``run`` against the crank angle: the argument of
    2 mean(x exp(-i order phi)) over the whole revolutions of the record (phi the crank angle at each sample, from
    ``/shaft/crank``). AnalysisError without the crank or a whole revolution."""
    if run.crank_t is None or run.crank_angle is None:
        raise AnalysisError(f"{run.topic}: the phase of an order needs /shaft/crank")
    phi = np.interp(run.t, run.crank_t, np.unwrap(run.crank_angle))
    turns = np.floor((phi - phi[0]) / TWO_PI)
    whole = turns < turns[-1]  # the last, unfinished revolution out
    if not whole.any():
        raise AnalysisError(f"{run.topic}: under one revolution in the window, no phase of order {order:g}")
    x = run.position[run.channel_index(channel)][whole]
    return float(np.angle(np.mean(x * np.exp(-1j * order * phi[whole]))))


@dataclass(frozen=True)
class CylinderPhases:
    """Where each cylinder's misfire puts the phase of order 1: ``reference`` [rad] cylinder 1's, ``firing``
    (6,) [rad] the firing phases (ShaftParams.firing_phase); cylinder c's is reference + firing[c - 1]."""

    reference: float
    firing: Sequence[float]

    def expected(self) -> list[float]:
        """The order-1 phase [rad, -pi..pi) of each cylinder's misfire, cylinders 1-6."""
        return [_wrapped(self.reference + f) for f in self.firing]

    def name(self, phase: float) -> tuple[int, float]:
        """(cylinder 1-6 whose misfire's phase is nearest to ``phase`` [rad], how far off [rad])."""
        off = [abs(_wrapped(phase - e)) for e in self.expected()]
        best = int(np.argmin(off))
        return best + 1, off[best]
