"""verify's batched evaluation equals the per-vertex, per-point loop it replaced.

The reference below is the loop verify ran before the vertex pairs and the optimizer's
finite-difference points were batched: one (acceleration, jerk) vertex pair at a time and
one point at a time. Batching changes only the rounding of the BLAS reductions (about
1e-14 absolute in dV/dt), so both are compared to 1e-12 relative.
"""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from drake_codesign.control.certificate import Certificate, shipped_certificates
from drake_codesign.control.coordinates import (
    error_derivative,
    error_to_variables,
    evaluate_controller,
)
from drake_codesign.control.verify import VerifyOptions, _Problem, verify_certificate

NAMES = ["paper", "improved-map0-calm", "flat-map1"]
SMALL = VerifyOptions(
    n_boundary=300,
    n_interior=200,
    n_adversarial=12,
    climb_steps=30,
    n_optimized=2,
    optimizer_iterations=20,
)


def _problem(name: str) -> _Problem:
    certificate = Certificate.load(shipped_certificates()[name])
    return _Problem(certificate, VerifyOptions(), name)


def _per_vertex_derivative(problem: _Problem, error, accelerations=None, jerks=None):
    """The loop verify ran before batching: max over vertex pairs and winds, (n,)."""
    padded = problem._pad(error)
    values = np.stack([np.asarray(part(padded)).reshape(-1) for part in problem.parts])
    level = values.max(axis=0)
    active = values >= level - 1e-9 * np.maximum(np.abs(level), 1.0)
    gradients = [part.gradient(padded)[..., :8] for part in problem.parts]
    worst = np.full(error.shape[0], -np.inf)
    candidates = [None] if accelerations is not None else problem.accelerations
    jerk_candidates = [None] if jerks is not None else problem.jerks
    for a, j in itertools.product(candidates, jerk_candidates):
        a_n = accelerations if a is None else np.broadcast_to(a, (len(error), 3))
        j_n = jerks if j is None else np.broadcast_to(j, (len(error), 3))
        inputs = evaluate_controller(problem.c, error_to_variables(problem.c, error, a_n, j_n))
        calm = error_derivative(
            problem.c.mode, error, inputs, a_n, j_n, np.zeros_like(a_n), problem.a
        )
        for is_active, gradient in zip(active, gradients, strict=True):
            rate = np.einsum("ni,ni->n", gradient, calm) + (gradient[:, 3:6] @ problem.winds.T).max(
                axis=1
            )
            worst = np.maximum(worst, np.where(is_active, rate, -np.inf))
    return worst


def _per_vertex_input_margin(problem: _Problem, error):
    margin = np.full(error.shape[0], np.inf)
    for a, j in itertools.product(problem.accelerations, problem.jerks):
        a_n, j_n = np.broadcast_to(a, (len(error), 3)), np.broadcast_to(j, (len(error), 3))
        inputs = evaluate_controller(problem.c, error_to_variables(problem.c, error, a_n, j_n))
        distance = np.minimum(inputs - problem.lower, problem.upper - inputs).min(axis=1)
        margin = np.minimum(margin, distance)
    return margin


@pytest.mark.parametrize("name", NAMES)
def test_batched_vertices_equal_the_per_vertex_loop(name):
    problem = _problem(name)
    rng = np.random.default_rng(7)
    points = problem.boundary_points(rng.standard_normal((400, 8)))
    expected = _per_vertex_derivative(problem, points)
    np.testing.assert_allclose(problem.worst_derivative(points), expected, rtol=1e-12, atol=0)
    # Inside the set too, where the rates are far from the boundary's.
    inside = points * rng.uniform(0, 1, (len(points), 1))
    np.testing.assert_allclose(
        problem.input_margin(inside), _per_vertex_input_margin(problem, inside), rtol=1e-12
    )


@pytest.mark.parametrize("name", NAMES)
def test_one_batch_of_points_equals_point_by_point(name):
    """The optimizer's finite-difference points, evaluated together, as one by one."""
    problem = _problem(name)
    rng = np.random.default_rng(8)
    points = problem.boundary_points(rng.standard_normal((15, 8)))
    a = rng.uniform(-1, 1, (15, 3)) * problem.a.acceleration
    j = rng.uniform(-1, 1, (15, 3)) * (problem.a.jerk or 0.0)
    for args in ((), (a,), (a, j)):
        batch = problem.worst_derivative(points, *args)
        single = [
            problem.worst_derivative(points[k : k + 1], *(x[k : k + 1] for x in args))[0]
            for k in range(len(points))
        ]
        np.testing.assert_allclose(batch, single, rtol=1e-12, atol=0)
        reference = _per_vertex_derivative(problem, points, *args)
        np.testing.assert_allclose(batch, reference, rtol=1e-12, atol=0)


def test_reported_margins_are_those_of_the_per_point_verifier():
    """improved-map0-calm with small counts: the margins the unbatched verifier reported
    (commit 355cc08, same seed and counts)."""
    certificate = Certificate.load(shipped_certificates()["improved-map0-calm"])
    report = verify_certificate(certificate, SMALL)
    margins = [check.worst_margin for check in report.checks]
    expected = [3.529373263585449, 0.7855061957211883, 9.428568429475925e-10, 9.428568429475925e-10]
    # the sampled checks as before; then the numpy re-check of the per-axis proof (added
    # later, no sampling: the angle limit of block x binds)
    np.testing.assert_allclose(margins[:4], expected, rtol=1e-12, atol=1e-16)
    assert [check.evaluations for check in report.checks] == [711552, 116144, 854, 8, 3]
    assert report.checks[4].name.startswith("per-axis proof") and 0 < margins[4] < 1e-5
