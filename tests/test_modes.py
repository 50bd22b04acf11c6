"""Natural frequencies vs an independent eigen-solve in relative coordinates, and critical speeds."""

import numpy as np
import pytest

from shaft_ros.modes import modal_analysis
from shaft_ros.params import load_params


def relative_coordinate_frequencies(k, m):
    """Frequencies [Hz] of q'' = -A q in relative coordinates q_i = u_(i+1) - u_i (non-symmetric A)."""
    n = len(k)
    a = np.zeros((n, n))
    for i in range(n):
        # q_i'' = (k_(i+1) q_(i+1) - k_i q_i) / m_(i+1) - (k_i q_i - k_(i-1) q_(i-1)) / m_i
        a[i, i] = k[i] / m[i + 1] + k[i] / m[i]
        if i + 1 < n:
            a[i, i + 1] = -k[i + 1] / m[i + 1]
        if i > 0:
            a[i, i - 1] = -k[i - 1] / m[i]
    return np.sort(np.sqrt(np.linalg.eigvals(a).real)) / (2 * np.pi)


def test_frequencies_match_relative_coordinate_eigen_solve():
    p = load_params()
    res = modal_analysis(p)
    assert res.torsional_hz == pytest.approx(relative_coordinate_frequencies(p.k_t, p.inertia), rel=1e-10)
    assert res.axial_hz == pytest.approx(relative_coordinate_frequencies(p.k_l, p.mass), rel=1e-10)


def test_frequencies_of_the_checked_model():
    res = modal_analysis(load_params())
    assert res.torsional_hz == pytest.approx([4.8, 21.3, 38.1, 52.2, 65.4, 74.8], abs=0.06)
    assert res.axial_hz == pytest.approx([10.7, 23.1, 34.5, 45.5, 56.3, 63.9], abs=0.06)


def test_mode_shapes_are_orthogonal_in_the_mass_metric():
    p = load_params()
    res = modal_analysis(p)
    g = res.torsional_shapes.T @ np.diag(p.inertia) @ res.torsional_shapes
    assert np.allclose(g - np.diag(np.diag(g)), 0.0, atol=1e-9 * np.max(np.abs(g)))
    assert np.allclose(np.max(np.abs(res.torsional_shapes), axis=0), 1.0)


def test_critical_speeds_are_order_crossings_in_range():
    res = modal_analysis(load_params(), rpm_range=(60.0, 130.0), orders=range(1, 25))
    assert res.critical_speeds
    for c in res.critical_speeds:
        assert 60.0 <= c.rpm <= 130.0
        assert c.rpm == pytest.approx(60.0 * c.frequency_hz / c.order)
    # first axial mode (10.74 Hz) is crossed by order 6 at 107.4 rpm, just above the rated 105
    assert any(c.direction == "axial" and c.mode == 1 and c.order == 6 and abs(c.rpm - 107.4) < 0.1
               for c in res.critical_speeds)
    assert [c.rpm for c in res.critical_speeds] == sorted(c.rpm for c in res.critical_speeds)
