"""From the paper program's result to a certificate (V, eta = 1, k, delta, notes)."""

from __future__ import annotations

import numpy as np
from pydrake.symbolic import Polynomial

from drake_codesign.control.certificate import Certificate
from drake_codesign.control.delta import group_bounds
from drake_codesign.control.modes import MODES
from drake_codesign.control.polynomial import SparsePolynomial
from drake_codesign.control.synthesis.engine import coefficient_map, step_notes
from drake_codesign.control.synthesis.paper_program import OUTPUTS, PaperSynthesisResult

_SOUNDNESS = (
    "proof for the true trigonometric dynamics of the 8-state model (continuous time, "
    "attitude-rate inputs, DESIGN.md), paper mode: the paper's SOS program (Sec. V, eq. "
    "sosopt) with Drake's native SOS constraints; sin/cos replaced by a degree-3 model "
    "whose Lagrange remainders (proven bounds on |phi|, |theta| <= alpha, which the set "
    "itself certifies) join the planned acceleration and the wind in the S-procedure box, "
    "and the tilt gains of the thrust feedback checked at the vertices of their intervals "
    "(drake_codesign.control.synthesis.trig_bounds). Every SOS condition re-checked in numpy: the "
    "residual of the solver's Gram matrices absorbed, the smallest Gram eigenvalue "
    "recheck_margin > 0 (in floating point, not interval arithmetic). The sampled "
    "rotor-level flight stack is checked by simulation only."
)


def sparse_polynomial(p: Polynomial, variables, n_vars: int) -> SparsePolynomial:
    """A numeric Drake polynomial in ``variables`` as the certificate's sparse polynomial."""
    index = {v.get_id(): i for i, v in enumerate(variables)}
    exponents, coefficients = [], []
    for monomial, coefficient in coefficient_map(p).items():
        if coefficient == 0.0:
            continue
        row = np.zeros(n_vars, dtype=np.int64)
        for variable, power in monomial.get_powers().items():
            row[index[variable.get_id()]] = power
        exponents.append(row)
        coefficients.append(coefficient)
    order = np.lexsort(np.array(exponents).T[::-1]) if exponents else []
    return SparsePolynomial(
        np.array(exponents, dtype=np.int64).reshape(-1, n_vars)[order],
        np.array(coefficients)[order],
    )


def certificate_from_paper(result: PaperSynthesisResult) -> Certificate:
    """The certificate of a paper-program result; notes.proof is true."""
    s = result.settings
    problem = result.problem
    n = len(MODES["paper"].variables)
    groups = group_bounds(result.extents)
    trig = problem.trig
    notes = {
        "proof": True,
        "synthesis_model": s.model,
        "variables": (
            "e = [p - p_ref (3, m), v - v_ref (3, m/s), phi, theta (rad)], z-up model of "
            "DESIGN.md; inputs [f_t (N), u_x, u_y (N m)] = the controller polynomials at e, "
            "no feed-forward."
        ),
        "set": f"{{V <= eta}}, V of degree {s.v_degree} in e1..e8",
        "soundness": _SOUNDNESS,
        "v_degree": s.v_degree,
        "k_degree": s.k_degree,
        "angle_limit_rad": s.angle_limit,
        "remainder_bounds": {
            "lower": list(trig.remainder_lower),
            "upper": list(trig.remainder_upper),
            "unit": "dimensionless (times g: m/s^2)",
        },
        "tilt_gain_intervals": {"lower": list(trig.gain_lower), "upper": list(trig.gain_upper)},
        "disturbance_box_m_s2": {
            "lower": problem.d_lower.tolist(),
            "upper": problem.d_upper.tolist(),
            "is": "-a_ref + wind + g * remainder",
        },
        "recheck_margin": result.margin,
        "objective": s.objective,
        "problem_size": result.sizes,
        "steps": step_notes(result.steps),
    }
    return Certificate(
        mode="paper",
        variables=MODES["paper"].variables,
        V=sparse_polynomial(result.V, problem.e, n),
        eta=1.0,
        controller={name: sparse_polynomial(result.k[name], problem.e, n) for name in OUTPUTS},
        delta=groups["all"],
        delta_position=groups["position"],
        delta_velocity=groups["velocity"],
        delta_attitude=groups["attitude"],
        assumptions=s.assumptions(),
        solver=result.solver,
        solve_time_s=round(result.wall_time_s, 3),
        notes=notes,
    )
