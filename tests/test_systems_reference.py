"""reference_values: the reference source's output recomputed after a flight, bit for bit."""

from __future__ import annotations

import numpy as np
import pytest

from drake_codesign.systems.reference import (
    make_reference_source,
    on_sample_grid,
    reference_values,
    rest_to_rest_min_jerk,
    rest_to_rest_min_snap,
)


@pytest.mark.parametrize("spline", [rest_to_rest_min_jerk, rest_to_rest_min_snap])
def test_reference_values_are_the_sources_output_exactly(spline):
    rng = np.random.default_rng(4)
    trajectory = on_sample_grid(spline(rng.normal(size=(6, 3)), 1.05), 0.01)
    source = make_reference_source(trajectory)
    context = source.CreateDefaultContext()
    times = 0.01 * np.arange(560)  # past the end (5.25 s): position held, derivatives zero
    expected = []
    for t in times:
        context.SetTime(t)
        expected.append(source.get_output_port().Eval(context).copy())
    expected = np.array(expected).T
    computed = reference_values(trajectory, times)
    assert computed.shape == (12, times.shape[0])
    assert np.array_equal(computed, expected)
    assert np.all(computed[3:, times > trajectory.end_time()] == 0.0)
