"""The one-ellipsoid conditions stated through the SOS engine against the Gram matrices of the
numpy re-check (vertex_check.py) and against the hand-assembled Gram LMIs they replace."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest
from pydrake.solvers import ClarabelSolver, MathematicalProgram
from pydrake.symbolic import Variable

from drake_codesign.control.synthesis import ellipsoid, engine
from drake_codesign.control.synthesis.settings import PRESETS
from drake_codesign.control.synthesis.uncertain_model import build_model
from drake_codesign.control.synthesis.vertex_check import vertex_matrices

HOVER = replace(PRESETS["paper"], model="hover", allowance=0.25, objective="volume")


def _gram_in_basis(p, x) -> np.ndarray:
    """The (9, 9) Gram matrix of a numeric quadratic p in the basis [x; 1] (it is unique)."""
    index = {v.get_id(): k for k, v in enumerate(x)}
    M = np.zeros((9, 9))
    for m, c in p.monomial_to_coefficient_map().items():
        rows = [index[v.get_id()] for v, power in m.get_powers().items() for _ in range(power)]
        i, j = (rows + [8, 8])[:2]
        value = float(c.Evaluate())
        if i == j:
            M[i, i] += value
        else:
            M[i, j] += value / 2.0
            M[j, i] += value / 2.0
    return M


@np.errstate(invalid="ignore")  # symbolic numpy arithmetic re-reads stale floating-point flags
def test_engine_conditions_are_the_recheck_gram_matrices():
    """-dV/dt - lam (V - 1) as the engine states it (e-form, and z-form with e = Q z) has the
    Gram matrices vertex_check.vertex_matrices re-checks in numpy (the z-form's congruent by Q)."""
    model = build_model(HOVER)
    rng = np.random.default_rng(3)
    root = rng.normal(size=(8, 8))
    P = root @ root.T + 8.0 * np.eye(8)
    K = rng.normal(size=(3, 8))
    lam = rng.uniform(0.1, 5.0, model.n_vertices)
    expected = vertex_matrices(P, K, lam, model)
    e = np.array([Variable(f"e{i}") for i in range(8)])
    flows = ellipsoid._flows(model.A + model.B @ K, e, model)
    stated = ellipsoid.invariance_polynomials(e, 2.0 * (P @ e), e @ P @ e, flows, lam)
    for p, M in zip(stated, expected, strict=True):
        np.testing.assert_allclose(_gram_in_basis(p, e), M, rtol=1e-12, atol=1e-9)
    Q = np.linalg.inv(P)
    z = np.array([Variable(f"z{i}") for i in range(8)])
    flows = ellipsoid._flows(model.A @ Q + model.B @ (K @ Q), z, model)
    stated = ellipsoid.invariance_polynomials(z, 2.0 * z, z @ Q @ z, flows, lam)
    T = np.eye(9)
    T[:8, :8] = Q
    for p, M in zip(stated, expected, strict=True):
        np.testing.assert_allclose(_gram_in_basis(p, z), T.T @ M @ T, rtol=1e-9, atol=1e-9)


@np.errstate(invalid="ignore")
def _gram_lmi_initial_step(model, settings, lam: float) -> float:
    """The old statement of the convex (Q, Y) start: each vertex's Gram matrix in the basis
    [z; 1] written out as a matrix >= margin I. Returns its optimal tau."""
    prog = MathematicalProgram()
    Q = prog.NewSymmetricContinuousVariables(8, "Q")
    Y = prog.NewContinuousVariables(3, 8, "Y")
    tau = prog.NewContinuousVariables(1, "tau")[0]
    for A, B in zip(model.A, model.B, strict=True):
        closed = A @ Q + B @ Y
        top = -(closed + closed.T) - lam * Q
        for d in model.disturbances:
            M = np.block([[top, -d[:, None]], [-d[None, :], np.array([[lam]])]])
            prog.AddLinearMatrixInequalityConstraint(M - settings.lmi_margin * np.eye(9))
    c = model.feedback_limits * (1.0 - 1e-5)
    for k in range(3):
        prog.AddLinearMatrixInequalityConstraint(
            np.block([[np.array([[c[k] ** 2]]), Y[k][None, :]], [Y[k][:, None], Q]])
        )
    for i in (6, 7):
        prog.AddLinearConstraint(Q[i, i] <= (model.angle_limit * (1.0 - 1e-5)) ** 2)
    for i in range(8):
        prog.AddLinearConstraint(Q[i, i] <= tau)
    prog.AddLinearCost(tau)
    result = ClarabelSolver().Solve(prog)
    assert result.is_success()
    return float(result.GetSolution(tau))


@pytest.mark.parametrize("lam", [1.0, 3.0, 6.0])
def test_engine_start_has_the_gram_lmi_optimum(lam):
    """The convex start, two statements of one program: the same optimal tau."""
    model = build_model(HOVER)
    solvers = engine.choose_solvers("Clarabel")
    P, K, tau, status, used = ellipsoid.initial_step(model, HOVER, lam, solvers)
    assert status == "kSolutionFound" and used == "Clarabel"
    assert tau == pytest.approx(_gram_lmi_initial_step(model, HOVER, lam), rel=1e-5)
    assert np.all(np.isfinite(P)) and np.all(np.isfinite(K))


def test_every_invariance_condition_goes_through_the_engine(monkeypatch):
    """Each step states one engine SOS condition per vertex (the slabs are the only PSD
    constraints besides, written as matrix inequalities)."""
    model = build_model(HOVER)
    calls = []
    original = engine.add_sos

    def counting(*args, **kwargs):
        calls.append(kwargs.get("name"))
        return original(*args, **kwargs)

    monkeypatch.setattr(engine, "add_sos", counting)
    solvers = engine.choose_solvers("Clarabel")
    P, K, *_ = ellipsoid.initial_step(model, HOVER, 3.0, solvers)
    assert len(calls) == model.n_vertices
    K_new, lam, *_ = ellipsoid.controller_step(P, model, HOVER, solvers)
    assert len(calls) == 2 * model.n_vertices
    P_new, status, _ = ellipsoid.lyapunov_step(K_new, lam, model, HOVER, solvers)
    assert len(calls) == 3 * model.n_vertices and status == "kSolutionFound"


def test_the_pole_disk_bounds_the_closed_loop_poles():
    """max_pole_radius 3 (without it this synthesis puts a pole at 20.5 rad/s): every pole of
    the result lies in the disk, and the candidate passes the numpy re-check."""
    settings = replace(HOVER, objective="position", iterations=2, max_pole_radius=3.0)
    result = ellipsoid.synthesize(settings, lambda_grid=(1.0, 3.0))
    closed = result.model.A[0] + result.model.B[0] @ result.K
    assert np.abs(np.linalg.eigvals(closed)).max() <= 3.0 * (1.0 + 1e-6)
    assert result.check.holds
