"""Pacing of the simulation against the wall clock, and the stamp of every sample.

Sample k (k = 1, 2, ...) lies on the exact grid ``origin + k * period``. The index due at a wall instant is
derived from the elapsed monotonic time since the start, never accumulated tick by tick, so the simulation
cannot drift from the wall clock however late single ticks fire.
"""

import time

import numpy as np

NS_PER_S = 1_000_000_000


class Pacer:
    """Maps monotonic wall time [ns] to the latest sample index due, and sample indices to stamps [ns].

    ``real_time_factor``: 1 = wall clock, stamps are wall (system) time; any other value = sim time, stamps
    start at 0 and the node publishes /clock. 0 = unpaced (as fast as possible).
    ``period_ns``: the sample period [ns] (a whole number of integration steps, so exact).
    """

    def __init__(self, period_ns, real_time_factor, monotonic_ns=None, system_ns=None):
        self.period_ns = int(period_ns)
        self.real_time_factor = float(real_time_factor)
        self.sim_time = self.real_time_factor != 1.0
        self.start_mono = time.monotonic_ns() if monotonic_ns is None else monotonic_ns
        wall = time.time_ns() if system_ns is None else system_ns
        self.origin_ns = 0 if self.sim_time else wall

    @property
    def paced(self):
        return self.real_time_factor > 0.0

    def due(self, now_mono_ns):
        """Index of the latest sample whose time has come at monotonic time ``now_mono_ns`` (paced modes only)."""
        return int((now_mono_ns - self.start_mono) * self.real_time_factor) // self.period_ns

    def lag(self, k, now_mono_ns):
        """How far sample k trails the paced target [s]: wall time elapsed * factor minus k periods."""
        return ((now_mono_ns - self.start_mono) * self.real_time_factor - k * self.period_ns) / NS_PER_S

    def stamp(self, k):
        """Stamp [ns] of sample k."""
        return self.origin_ns + k * self.period_ns

    def stamps(self, first, n):
        """Stamps [ns] (int64 array) of samples first .. first + n - 1."""
        return self.origin_ns + np.arange(first, first + n, dtype=np.int64) * self.period_ns
