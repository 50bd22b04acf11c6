"""Linear modal analysis about the mean inertias, and the critical speeds where engine orders cross the modes.

At beta = 0 the coupling k_c |beta| y has no linear part, so the linearised shaft is two uncoupled free-free
chains: torsion (inertias I_0, stiffnesses k_t) and axial (masses m, stiffnesses k_l). The rigid-body mode
of each is dropped. Damping is left out: these are the undamped natural frequencies.
"""

import math
from dataclasses import dataclass

import numpy as np
import scipy.linalg


def chain_stiffness(k):
    """Stiffness matrix (n+1, n+1) of a free-free chain of n springs k [N/m or N m/rad]."""
    n = len(k) + 1
    mat = np.zeros((n, n))
    for i, ki in enumerate(k):
        mat[i:i + 2, i:i + 2] += ki * np.array([[1.0, -1.0], [-1.0, 1.0]])
    return mat


def chain_modes(k, m):
    """Natural frequencies [Hz] (ascending, rigid mode dropped) and mode shapes (n+1 masses x modes,
    each column scaled to a largest |amplitude| of 1, positive at its largest entry) of a free-free chain."""
    w2, vec = scipy.linalg.eigh(chain_stiffness(k), np.diag(m))
    w2, vec = w2[1:], vec[:, 1:]
    peak = vec[np.argmax(np.abs(vec), axis=0), np.arange(vec.shape[1])]
    return np.sqrt(np.clip(w2, 0.0, None)) / (2.0 * math.pi), vec / peak


@dataclass(frozen=True)
class CriticalSpeed:
    """An engine order crossing a natural frequency: rpm = 60 * frequency / order."""
    direction: str       # "torsional" or "axial"
    mode: int            # 1-based mode number
    frequency_hz: float
    order: int
    rpm: float


@dataclass(frozen=True)
class ModalResult:
    torsional_hz: np.ndarray      # (6,) natural frequencies [Hz]
    axial_hz: np.ndarray          # (6,)
    torsional_shapes: np.ndarray  # (7 masses, 6 modes), relative amplitude of theta_j
    axial_shapes: np.ndarray      # (7, 6), relative amplitude of x_j
    critical_speeds: tuple        # CriticalSpeed, sorted by rpm


def modal_analysis(params, rpm_range=(0.0, None), orders=range(1, 25)):
    """Natural frequencies, mode shapes and critical speeds of ``params`` (a ShaftParams).

    rpm_range [rev/min]: (low, high); high None = params.max_rpm. orders: engine orders to cross.
    """
    ft, st = chain_modes(params.k_t, params.inertia)
    fa, sa = chain_modes(params.k_l, params.mass)
    low, high = rpm_range[0], params.max_rpm if rpm_range[1] is None else rpm_range[1]
    crit = [CriticalSpeed(direction, i + 1, float(f), int(k), 60.0 * float(f) / k)
            for direction, freqs in (("torsional", ft), ("axial", fa))
            for i, f in enumerate(freqs) for k in orders
            if low <= 60.0 * f / k <= high]
    return ModalResult(ft, fa, st, sa, tuple(sorted(crit, key=lambda c: c.rpm)))
