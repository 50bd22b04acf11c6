"""Spectral peaks with sub-bin order and amplitude, so a tone between bins reads its true amplitude."""

from dataclasses import dataclass

import numpy as np
import scipy.signal

from shaft_ros.analysis import AnalysisError


@dataclass(frozen=True)
class Peak:
    """One spectral line: ``order`` (engine order), ``hz`` [Hz], ``amplitude`` in the spectrum's unit."""

    order: float
    hz: float
    amplitude: float


def _offset_and_gain(window_name, ratio):
    """Sub-bin offset (0..1 towards the larger neighbour) and the window's response at it, from neighbour/peak ``ratio``.

    Closed forms for a single tone: rect |W(d)| = sinc(d), hann |W(d)| = sinc(d) / (1 - d^2).
    The flattop's top is flat to 0.1 %, so its gain is 1; its offset comes from a power centroid instead.
    """
    if window_name == "rect":
        d = ratio / (1.0 + ratio)
        return d, np.sinc(d)
    if window_name == "hann":
        d = (2.0 * ratio - 1.0) / (1.0 + ratio) if ratio > 0.5 else 0.0
        return d, np.sinc(d) / (1.0 - d * d)
    return None, 1.0


def refine(spectrum, k):
    """Sub-bin (order, amplitude) of the peak at bin ``k`` of ``spectrum``."""
    a = spectrum.amplitude
    left = a[k - 1] if k > 0 else 0.0
    right = a[k + 1] if k + 1 < a.size else 0.0
    side = 1.0 if right >= left else -1.0
    neighbour = max(left, right)
    d, gain = _offset_and_gain(spectrum.window, neighbour / a[k] if a[k] > 0 else 0.0)
    if d is None:
        # The flattop main lobe spans +-5 bins; a power centroid over +-3 of them is unbiased to 0.005 bin.
        lo, hi = max(k - 3, 0), min(k + 4, a.size)
        power = a[lo:hi] ** 2
        offset = float(np.sum(power * np.arange(lo - k, hi - k)) / np.sum(power))
    else:
        offset = side * d
    return float(spectrum.orders[k] + offset * spectrum.order_step), float(a[k] / gain)


def find_peaks(spectrum, count=8, min_order=0.5, max_order=None, rel_height=0.01):
    """The ``count`` largest peaks of ``spectrum`` between ``min_order`` and ``max_order``, largest first.

    A peak must exceed ``rel_height`` times the largest amplitude in the range. ``min_order`` keeps the
    leakage of the removed mean out of the table. Returns a list of :class:`Peak`.
    """
    orders = spectrum.orders
    top = orders[-1] if max_order is None else max_order
    if top <= min_order:
        raise AnalysisError(f"order range {min_order}..{top} is empty")
    band = np.flatnonzero((orders >= min_order) & (orders <= top))
    if band.size < 3:
        raise AnalysisError(f"the spectrum has {band.size} bins between orders {min_order} and {top}; record longer or widen the range")
    a = spectrum.amplitude[band]
    idx, props = scipy.signal.find_peaks(a, height=rel_height * float(a.max()))
    best = idx[np.argsort(props["peak_heights"])[::-1][:count]] + band[0]
    peaks = []
    for k in best:
        order, amplitude = refine(spectrum, int(k))
        peaks.append(Peak(order, order * spectrum.hz_per_order, amplitude))
    return peaks


def amplitude_at(spectrum, order, tolerance=0.25):
    """The :class:`Peak` of largest amplitude within ``order`` +- ``tolerance`` (engine orders)."""
    band = np.flatnonzero(np.abs(spectrum.orders - order) <= tolerance)
    if band.size == 0:
        raise AnalysisError(f"order {order} is outside the spectrum (0..{spectrum.orders[-1]:.4g})")
    k = int(band[np.argmax(spectrum.amplitude[band])])
    refined_order, amplitude = refine(spectrum, k)
    return Peak(refined_order, refined_order * spectrum.hz_per_order, amplitude)
