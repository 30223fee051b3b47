"""Error dynamics (numpy against Drake symbolic) and the reference attitude."""

from __future__ import annotations

import numpy as np
from pydrake.symbolic import Variable

from drake_codesign.control.dynamics import (
    reference_attitude_rates,
    reference_thrust_attitude,
    state_derivative,
    symbolic_state_derivative,
    thrust_direction,
)
from drake_codesign.control.synthesis.settings import SynthesisSettings

ASSUMPTIONS = SynthesisSettings().assumptions()


def test_numpy_model_matches_the_symbolic_one():
    rng = np.random.default_rng(1)
    x = [Variable(f"x{i}") for i in range(8)]
    u = [Variable(f"u{i}") for i in range(3)]
    w = [Variable(f"w{i}") for i in range(3)]
    symbolic = symbolic_state_derivative(x, u, w, ASSUMPTIONS)
    for _ in range(5):
        state, inputs, wind = rng.normal(size=8), rng.uniform(0, 9, 3), rng.normal(size=3)
        env = dict(zip(x + u + w, [*state, *inputs, *wind], strict=True))
        expected = np.array([e.Evaluate(env) for e in symbolic])
        np.testing.assert_allclose(state_derivative(state, inputs, wind, ASSUMPTIONS), expected)


def test_reference_thrust_attitude_reproduces_the_acceleration():
    rng = np.random.default_rng(2)
    a = rng.uniform(-2, 2, (50, 3))
    f, phi, theta = reference_thrust_attitude(a, ASSUMPTIONS)
    produced = (f / ASSUMPTIONS.mass)[:, None] * thrust_direction(phi, theta)
    np.testing.assert_allclose(produced - [0, 0, ASSUMPTIONS.g], a, atol=1e-12)


def test_reference_rates_match_finite_differences():
    rng = np.random.default_rng(3)
    a, j = rng.uniform(-2, 2, (20, 3)), rng.uniform(-10, 10, (20, 3))
    h = 1e-6
    _, phi_1, theta_1 = reference_thrust_attitude(a + h * j, ASSUMPTIONS)
    _, phi_0, theta_0 = reference_thrust_attitude(a - h * j, ASSUMPTIONS)
    phi_rate, theta_rate = reference_attitude_rates(a, j, ASSUMPTIONS)
    np.testing.assert_allclose(phi_rate, (phi_1 - phi_0) / (2 * h), atol=1e-6)
    np.testing.assert_allclose(theta_rate, (theta_1 - theta_0) / (2 * h), atol=1e-6)
