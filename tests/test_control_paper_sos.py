"""The SOS engine and the paper's program as a proof (issue 11): model, bounds, engine, claim."""

from __future__ import annotations

import json
from dataclasses import replace

import numpy as np
import pytest
from pydrake.solvers import MathematicalProgram
from pydrake.symbolic import Expression, Monomial, Polynomial, Variable

from drake_codesign.control.certificate import Certificate, shipped_certificates
from drake_codesign.control.coordinates import error_derivative
from drake_codesign.control.synthesis.assemble import certificate_from_result, is_proof
from drake_codesign.control.synthesis.ellipsoid import synthesize
from drake_codesign.control.synthesis.engine import add_sos, choose_solvers, recheck_sos, solve
from drake_codesign.control.synthesis.paper_program import (
    OUTPUTS,
    Scaling,
    error_dynamics,
    paper_problem,
)
from drake_codesign.control.synthesis.settings import PRESETS, SynthesisSettings
from drake_codesign.control.synthesis.trig_bounds import (
    trig_gains,
    trig_model_bounds,
    trig_remainders,
)
from drake_codesign.control.verify import VerifyOptions, verify_certificate
from drake_codesign.errors import InputError

SAMPLING_ONLY = VerifyOptions(
    n_boundary=1000, n_interior=500, n_adversarial=8, climb_steps=20, n_optimized=0
)


@pytest.mark.parametrize("alpha", [0.1, 0.25, 0.4, 0.6])
def test_remainder_bounds_hold_and_are_tight_on_a_dense_grid(alpha):
    bounds = trig_model_bounds(alpha)
    grid = np.linspace(-alpha, alpha, 601)
    phi, theta = np.meshgrid(grid, grid)
    r = trig_remainders(phi, theta)
    c = trig_gains(phi, theta)
    lower, upper = np.array(bounds.remainder_lower), np.array(bounds.remainder_upper)
    assert np.all(r >= lower.reshape(1, 1, 3)) and np.all(r <= upper.reshape(1, 1, 3))
    assert np.all(c >= np.array(bounds.gain_lower)) and np.all(c <= np.array(bounds.gain_upper))
    # Not vacuous: the sampled extremes reach most of each bound.
    sampled = np.abs(r).reshape(-1, 3).max(axis=0)
    assert np.all(sampled >= 0.75 * np.maximum(np.abs(lower), upper))


def _random_controller(problem, rng):
    """Random degree-2 polynomials in e with the thrust's constant m g."""
    e = problem.e
    k = {}
    for name in OUTPUTS:
        terms = {}
        for i in range(8):
            terms[Monomial(e[i])] = Expression(rng.normal())
            for j in range(i, 8):
                terms[Monomial(e[i]) * Monomial(e[j])] = Expression(0.3 * rng.normal())
        if name == "thrust":
            terms[Monomial()] = Expression(problem.settings.mass * problem.settings.g)
        k[name] = Polynomial(terms)
    return k


def test_symbolic_error_dynamics_match_the_true_model_at_random_points():
    """With the exact remainders and gains, the polynomial model is the trig dynamics."""
    settings = replace(PRESETS["paper"], wind=0.3)
    problem = paper_problem(settings)
    rng = np.random.default_rng(3)
    k = _random_controller(problem, rng)
    identity = Scaling(np.ones(8), np.ones(3))
    for _ in range(12):
        error = rng.uniform(-0.4, 0.4, 8)
        a = rng.uniform(-1, 1, 3)
        wind = rng.uniform(-0.3, 0.3, 3)
        remainder = trig_remainders(error[6], error[7])
        gains = trig_gains(error[6], error[7])
        d = -a + wind + settings.g * remainder
        f = error_dynamics(problem, k, gains, identity)
        env = {v: x for v, x in zip(problem.e, error, strict=True)}
        env.update({v: x for v, x in zip(problem.d, d, strict=True)})
        model = np.array([fi.Evaluate(env) for fi in f])
        inputs = np.array([k[name].Evaluate(env) for name in OUTPUTS])
        true = error_derivative(
            "paper", error, inputs, a, np.zeros(3), wind, settings.assumptions()
        )
        np.testing.assert_allclose(model, true, rtol=1e-10, atol=1e-10)


def test_engine_end_to_end_on_a_small_program():
    """A 2-variable Lyapunov decrease condition: stated, solved, re-checked in numpy; a
    polynomial that is not a sum of squares is refused by the solver or the re-check."""
    x, y = Variable("x"), Variable("y")
    variables = [x, y]
    X, Y = (Polynomial(Expression(v), variables) for v in variables)
    # dx = -x + y - x^3, dy = -x - y - y^3, V = x^2 + y^2:
    # 0.1 - dV/dt = 0.1 + 2 x^2 + 2 y^2 + 2 x^4 + 2 y^4 (strictly inside the SOS cone)
    V = X * X + Y * Y
    f = [-1.0 * X + Y - X * X * X, -1.0 * X - Y - Y * Y * Y]
    p = 0.1 - (V.Differentiate(x) * f[0] + V.Differentiate(y) * f[1])
    solvers = choose_solvers("auto")
    prog = MathematicalProgram()
    prog.AddIndeterminates(variables)
    t = prog.NewContinuousVariables(1, "t")[0]
    prog.AddBoundingBoxConstraint(-1, 1, t)
    constraint = add_sos(prog, p, variables, 2, flips=((0, 1),), margin=t)
    prog.AddLinearCost(-t)
    result, _ = solve(prog, solvers)
    assert result.is_success()
    assert recheck_sos(p, constraint, result) > 0
    # x^2 y^2 - x y + 0.2 is negative at x = y = 0.6: not SOS.
    bad = X * X * Y * Y - X * Y + 0.2
    prog = MathematicalProgram()
    prog.AddIndeterminates(variables)
    constraint = add_sos(prog, bad, variables, 2, flips=((0, 1),))
    result, _ = solve(prog, solvers)
    assert not result.is_success() or recheck_sos(bad, constraint, result) <= 0


def test_a_hover_model_certificate_never_claims_a_proof(tmp_path):
    for mode in ("paper", "improved"):
        assert not is_proof(replace(PRESETS["paper"], mode=mode, model="hover"))
    assert is_proof(PRESETS["paper"])
    settings = SynthesisSettings(
        mode="paper", angle_limit=0.4, model="hover", allowance=0.25, iterations=1
    )
    certificate = certificate_from_result(synthesize(settings, lambda_grid=(1.0, 3.0)))
    assert certificate.notes["proof"] is False and not certificate.proof
    # A file that claims a proof for a hover model is refused.
    data = certificate.to_json()
    data["notes"]["proof"] = True
    path = tmp_path / "claims.json"
    path.write_text(json.dumps(data))
    with pytest.raises(InputError, match="notes.proof"):
        Certificate.load(path)


def test_every_shipped_certificate_states_its_claim():
    for name, path in shipped_certificates().items():
        certificate = Certificate.load(path)
        assert isinstance(certificate.notes.get("proof"), bool), name


def test_shipped_paper_certificate_is_the_degree_2_proof():
    c = Certificate.load(shipped_certificates()["paper"])
    assert c.proof and c.notes["synthesis_model"] == "taylor"
    assert max(p.degree for p in c.controller.values()) == 2
    assert c.delta <= 0.30
    assert c.notes["recheck_margin"] > 0


@pytest.mark.parametrize("how", ["controller scaled", "eta enlarged"])
def test_a_broken_sos_certificate_fails_verify(how):
    c = Certificate.load(shipped_certificates()["paper"])
    assert verify_certificate(c, SAMPLING_ONLY).passed
    if how == "eta enlarged":
        broken = replace(c, eta=c.eta * 2.0)
    else:
        controller = dict(c.controller)
        for name in ("u_x", "u_y"):
            part = controller[name]
            controller[name] = type(part)(part.exponents, part.coefficients * 0.3)
        broken = replace(c, controller=controller)
    assert not verify_certificate(broken, SAMPLING_ONLY).passed


@pytest.mark.slow
def test_default_synthesis_is_a_degree_2_proof_that_verifies():
    """The default settings: proof, delta <= 0.30 (all components), verify passes."""
    from drake_codesign.control.synthesis.assemble import synthesize_certificate

    certificate, result = synthesize_certificate(PRESETS["paper"])
    assert certificate.proof and certificate.delta <= 0.30
    assert max(p.degree for p in certificate.controller.values()) == 2
    assert result.margin > 0
    assert verify_certificate(certificate).passed


def test_degrees_are_settings_of_the_paper_program():
    from drake_codesign.control.synthesis.settings import settings_from_mapping

    assert PRESETS["paper"].v_degree == 2 and PRESETS["paper"].k_degree == 2
    assert settings_from_mapping({"k_degree": 1}, "s.yaml").k_degree == 1
    with pytest.raises(InputError, match="v_degree"):
        settings_from_mapping({"v_degree": 4}, "s.yaml")  # measured, not offered
    with pytest.raises(InputError, match="k_degree"):
        settings_from_mapping({"preset": "improved-map0-calm", "k_degree": 2}, "s.yaml")
    with pytest.raises(InputError, match="model"):
        settings_from_mapping({"preset": "improved-map0-calm", "model": "taylor"}, "s.yaml")


def test_verify_reports_its_progress():
    lines = []
    c = Certificate.load(shipped_certificates()["paper"])
    options = replace(SAMPLING_ONLY, n_optimized=2, optimizer_iterations=5)
    verify_certificate(c, options, progress=lines.append)
    assert lines[0].startswith("invariance") and lines[-1] == "input bounds and delta box"
    assert any("point 2 of 2" in line for line in lines)
