"""Spectral analysis of shaft vibration: order spectra, order tracking, peaks, waterfalls, plots, the analysis node."""

from shaft_ros.errors import ShaftError


class AnalysisError(ShaftError, ValueError):
    """The data cannot be analysed as asked (too short, constant, non-finite, missing a topic, ...)."""
