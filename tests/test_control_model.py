"""Error dynamics, reference attitude and the soundness of the sector-bounded model."""

from __future__ import annotations

import numpy as np
import pytest
from pydrake.symbolic import Variable

from drake_codesign.control.coordinates import error_derivative
from drake_codesign.control.dynamics import (
    reference_attitude_rates,
    reference_thrust_attitude,
    state_derivative,
    symbolic_state_derivative,
    thrust_direction,
)
from drake_codesign.control.synthesis.settings import SynthesisSettings
from drake_codesign.control.synthesis.uncertain_model import build_model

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


def _interval_hull(model, error, feedback):
    """Componentwise [min, max] over the vertex models of (A e + B u_fb) + d, velocity rows."""
    values = model.A @ error + model.B @ feedback  # (n_models, 8)
    lower = np.asarray(model.notes["disturbance_box"]["lower"])
    upper = np.asarray(model.notes["disturbance_box"]["upper"])
    return values[:, 3:6].min(0) + lower, values[:, 3:6].max(0) + upper


@pytest.mark.parametrize(
    "settings",
    [
        SynthesisSettings(mode="paper", acceleration=1.0, angle_limit=0.3, thrust_deviation=1.5),
        SynthesisSettings(
            mode="paper", acceleration=2.0, wind=0.5, angle_limit=0.1, thrust_deviation=1.0
        ),
    ],
    ids=["paper", "paper-wind"],
)
def test_sector_model_contains_the_true_dynamics(settings):
    """Every true velocity derivative on the set lies in the model's interval hull."""
    model = build_model(settings)
    assumptions = settings.assumptions()
    rng = np.random.default_rng(4)
    alpha, kappa = settings.angle_limit, settings.thrust_deviation
    for _ in range(400):
        error = rng.normal(size=8)
        error[6:8] = rng.uniform(-alpha, alpha, 2)
        a = rng.uniform(-1, 1, 3) * settings.acceleration
        wind = rng.uniform(-1, 1, 3) * settings.wind
        k_t = rng.uniform(-kappa, kappa)
        feedback = np.array([k_t, 0.0, 0.0])
        if settings.mode == "paper":
            thrust = settings.mass * settings.g * (1 + (error[6] ** 2 + error[7] ** 2) / 2) + k_t
        else:
            thrust = reference_thrust_attitude(a, assumptions)[0] + k_t
        true = error_derivative(
            settings.mode, error, [thrust, 0, 0], a, np.zeros(3), wind, assumptions
        )
        lower, upper = _interval_hull(model, error, feedback)
        # Paper mode: the planned acceleration is the disturbance, already in the box.
        assert np.all(true[3:6] >= lower - 1e-12), (true[3:6], lower, a, error[6:8], k_t)
        assert np.all(true[3:6] <= upper + 1e-12), (true[3:6], upper, a, error[6:8], k_t)
