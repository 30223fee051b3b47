"""From a synthesis result to a certificate: polynomials, bounds delta, notes.

:func:`synthesize_certificate` is the one entry point for every model of the settings
(``sector``/``hover``: one ellipsoid, :mod:`drake_codesign.control.synthesis`; ``axes``:
one ellipsoid per axis, :mod:`drake_codesign.control.axes`).
"""

from __future__ import annotations

import numpy as np

from drake_codesign.control.axes import AxesSynthesisResult, flat_limits, synthesize_axes
from drake_codesign.control.certificate import Certificate
from drake_codesign.control.delta import error_bounds, group_bounds
from drake_codesign.control.engine import step_notes
from drake_codesign.control.error_coordinates import MODE_VARIABLES
from drake_codesign.control.flat import attitude_angle_bound
from drake_codesign.control.polynomial import MaxOfPolynomials, SparsePolynomial
from drake_codesign.control.settings import SynthesisSettings
from drake_codesign.control.synthesis import SynthesisResult, synthesize

# Which (mode, model) pairs are proofs for the true dynamics of the 8-state model.
# flat-rate: the 12-state rigid body under the rate law (drake_codesign.control.flat_rate).
PROOF_MODELS = {
    "taylor": ("paper",),
    "sector": ("paper", "improved"),
    "axes": ("improved", "flat", "flat-rate"),
    "sampled": ("flat-rate",),
}


def is_proof(settings: SynthesisSettings) -> bool:
    """True when a certificate of ``settings`` is a proof for the true dynamics (not hover)."""
    return settings.mode in PROOF_MODELS.get(settings.model, ())


_NOTES_VARIABLES = {
    "paper": (
        "e = [p - p_ref (3, m), v - v_ref (3, m/s), phi, theta (rad)], z-up model of DESIGN.md; "
        "inputs [f_t (N), u_x, u_y (N m)] = the controller polynomials at e, no feed-forward."
    ),
    "improved": (
        "e1..e6 = [p - p_ref, v - v_ref]; e7 = phi - phi_ref, e8 = theta - theta_ref, where "
        "(f_ref/m) [cos(phi_ref) sin(theta_ref), -sin(phi_ref), cos(phi_ref) cos(theta_ref)] "
        "= a_ref + [0, 0, g]: f_ref = m |a_ref + g e_z|, phi_ref = atan2(-a_y, hypot(a_x, "
        "a_z + g)), theta_ref = atan2(a_x, a_z + g); phi_ref_rate, theta_ref_rate are their "
        "time derivatives along the plan (from a_ref and the planned jerk). Inputs [f_t (N), "
        "u_x, u_y (N m)] = the controller polynomials at these 11 variables."
    ),
    "flat": (
        "e1..e6 = [p - p_ref, v - v_ref]; e7 = tan(phi)/cos(theta) + a_y/gamma_v, "
        "e8 = tan(theta) - a_x/gamma_v (thrust-direction ratio errors, dimensionless; "
        "gamma_v = a_z + g); f_ref_z = m gamma_v; rate_x, rate_y = d/dt (a_x, a_y)/gamma_v; "
        "tilt_gain = 1/(cos(phi) cos(theta)), cos2_theta = cos(theta)^2, roll_gain = "
        "cos(phi)^2 cos(theta), coupling = sin(phi) cos(phi) tan(theta) of the true angles "
        "(drake_codesign.control.flat). Inputs [f_t (N), u_x, u_y (N m)] = the controller "
        "polynomials at these 15 variables."
    ),
}


_AXES_SOUNDNESS = {
    "improved": "proof for the true trigonometric dynamics of the 8-state model "
    "(continuous time, attitude-rate inputs, DESIGN.md): per-axis vertex conditions "
    "with the couplings between axes and the trigonometric remainders as proven bounds "
    "(drake_codesign.control.axes), re-checked with numpy; the sampled rotor-level "
    "flight stack is checked by simulation only",
    "flat": "proof for the true trigonometric dynamics of the 8-state model "
    "(continuous time, attitude-rate inputs, DESIGN.md): the linearizing controller makes "
    "every axis an exact linear chain with one gain interval and a proven bound on the "
    "thrust feedback leaking through the tilt (drake_codesign.control.flat); per-axis "
    "vertex conditions re-checked with numpy; the sampled rotor-level flight stack is "
    "checked by simulation only",
}


def quadratic_form_polynomial(P: np.ndarray, n_vars: int) -> SparsePolynomial:
    """e' P e as a polynomial in the first 8 of ``n_vars`` variables."""
    exponents, coefficients = [], []
    for i in range(8):
        for j in range(i, 8):
            row = np.zeros(n_vars, dtype=np.int64)
            row[i] += 1
            row[j] += 1
            exponents.append(row)
            coefficients.append(P[i, i] if i == j else 2.0 * P[i, j])
    return SparsePolynomial(np.array(exponents), np.array(coefficients))


def flat_controller_polynomials(
    K: np.ndarray, settings: SynthesisSettings
) -> dict[str, SparsePolynomial]:
    """The linearizing controller of :mod:`drake_codesign.control.flat` as polynomials.

    Args:
        K: (3, 8) feedback [k_t (N), v_x, v_y (1/s)] = K e.
    """
    variables = MODE_VARIABLES["flat"]
    index = {name: i for i, name in enumerate(variables)}

    def polynomial(terms: dict[tuple[str, ...], float]) -> SparsePolynomial:
        exponents, coefficients = [], []
        for names, coefficient in terms.items():
            row = np.zeros(len(variables), dtype=np.int64)
            for name in names:
                row[index[name]] += 1
            exponents.append(row)
            coefficients.append(coefficient)
        return SparsePolynomial(np.array(exponents), np.array(coefficients))

    def times(factors: tuple[str, ...], gains: np.ndarray, scale: float) -> dict:
        return {(*factors, f"e{i + 1}"): scale * gains[i] for i in range(8) if gains[i] != 0}

    Ix, Iy = settings.Ix, settings.Iy
    thrust = {("tilt_gain", "f_ref_z"): 1.0, **times(("tilt_gain",), K[0], 1.0)}
    u_y = {("cos2_theta", "rate_x"): Iy, **times(("cos2_theta",), K[2], Iy)}
    u_x = {
        ("roll_gain", "rate_y"): -Ix,
        **times(("roll_gain",), K[1], Ix),
        ("coupling", "cos2_theta", "rate_x"): -Ix,
        **times(("coupling", "cos2_theta"), K[2], -Ix),
    }
    return {"thrust": polynomial(thrust), "u_x": polynomial(u_x), "u_y": polynomial(u_y)}


def controller_polynomials(
    result: SynthesisResult | AxesSynthesisResult,
) -> dict[str, SparsePolynomial]:
    """Feed-forward plus feedback K e for thrust, u_x, u_y (see the module docs of the model)."""
    s = result.settings
    if s.mode == "flat":
        return flat_controller_polynomials(result.K, s)
    n_vars = len(MODE_VARIABLES[s.mode])
    names = ("thrust", "u_x", "u_y")
    polynomials = {}
    for k, name in enumerate(names):
        exponents = [np.eye(n_vars, dtype=np.int64)[i] for i in range(8)]
        coefficients = list(result.K[k])
        if s.mode == "paper" and name == "thrust":
            hover = s.mass * s.g
            exponents.append(np.zeros(n_vars, dtype=np.int64))
            coefficients.append(hover)
            for i in (6, 7):  # tilt compensation m g (e7^2 + e8^2) / 2
                row = np.zeros(n_vars, dtype=np.int64)
                row[i] = 2
                exponents.append(row)
                coefficients.append(hover / 2.0)
        if s.mode == "improved":
            inertia = {"thrust": 1.0, "u_x": s.Ix, "u_y": s.Iy}[name]
            exponents.append(np.eye(n_vars, dtype=np.int64)[8 + k])
            coefficients.append(inertia)
        polynomials[name] = SparsePolynomial(np.array(exponents), np.array(coefficients))
    return polynomials


def _certificate(result, V, groups: dict[str, float], notes: dict) -> Certificate:
    """A certificate at level 1 with the controller of ``result`` and the bounds ``groups``."""
    s = result.settings
    return Certificate(
        mode=s.mode,
        variables=MODE_VARIABLES[s.mode],
        V=V,
        eta=1.0,
        controller=controller_polynomials(result),
        delta=groups["all"],
        delta_position=groups["position"],
        delta_velocity=groups["velocity"],
        delta_attitude=groups["attitude"],
        assumptions=s.assumptions(),
        solver=result.solver,
        solve_time_s=round(result.wall_time_s, 3),
        notes=notes,
    )


def certificate_from_result(result: SynthesisResult) -> Certificate:
    """The certificate of a synthesis result: set {e' P e <= 1}, delta from P exactly."""
    s = result.settings
    variables = MODE_VARIABLES[s.mode]
    bounds = error_bounds(result.P, 1.0)
    groups = group_bounds(bounds)
    soundness = (
        "proof for the true trigonometric dynamics: vertex conditions of a sector-bounded "
        "polytopic model, re-checked with numpy"
        if s.model == "sector"
        else "hover-linearized model with a widened disturbance box; the true dynamics are "
        "checked numerically only (drake-codesign verify)"
    )
    notes = {
        "proof": is_proof(s),
        "synthesis_model": s.model,
        "variables": _NOTES_VARIABLES[s.mode],
        "set": "{V <= eta}, V = e' P e in e1..e8",
        "soundness": soundness,
        "model": {k: v for k, v in result.model.notes.items()},
        "angle_limit_rad": s.angle_limit,
        "thrust_deviation_N": s.thrust_deviation,
        "feedback_limits": result.model.feedback_limits.tolist(),
        "n_vertices": result.model.n_vertices,
        "objective": s.objective,
        "worst_vertex_margin": result.check.invariance,
        "steps": step_notes(result.steps),
    }
    return _certificate(result, quadratic_form_polynomial(result.P, len(variables)), groups, notes)


def certificate_from_axes(result: AxesSynthesisResult) -> Certificate:
    """The certificate of a per-axis synthesis: V = max(V_x, V_y, V_z), eta = 1."""
    s = result.settings
    variables = MODE_VARIABLES[s.mode]
    parts = []
    for solution in result.blocks:
        P = np.zeros((8, 8))
        P[np.ix_(solution.block.indices, solution.block.indices)] = solution.P
        parts.append(quadratic_form_polynomial(P, len(variables)))
    groups = group_bounds(result.error_bounds() * (1.0 + 1e-7))
    notes = {
        "proof": is_proof(s),
        "synthesis_model": s.model,
        "variables": _NOTES_VARIABLES[s.mode],
        "set": "{V <= eta}, V = max(V_x, V_y, V_z): the product of one ellipsoid per axis "
        "(x: e1, e4, e8; y: e2, e5, e7; z: e3, e6)",
        "soundness": _AXES_SOUNDNESS[s.mode],
        "angle_limit_rad": s.angle_limit,
        "thrust_deviation_N": s.thrust_deviation,
        "max_pole_radius": s.max_pole_radius,
        "axes": {
            solution.block.name: {
                "gain_interval": list(solution.block.gains),
                "disturbance_bound": solution.block.disturbance,
                "feedback_limit": solution.block.feedback_limit,
                "angle_limit": solution.block.angle_limit,
                "multiplier": solution.multiplier,
                "worst_margin": solution.margin,
                "extents": solution.extents.tolist(),
            }
            for solution in result.blocks
        },
        "steps": step_notes(result.steps),
    }
    if s.mode == "flat":
        notes["attitude_angle_bound_rad"] = attitude_angle_bound(s.acceleration, s.g, s.angle_limit)
        notes["flat_limits"] = flat_limits(s)
    return _certificate(result, MaxOfPolynomials(tuple(parts)), groups, notes)


def synthesize_certificate(
    settings: SynthesisSettings, progress=None
) -> tuple[Certificate, SynthesisResult | AxesSynthesisResult]:
    """Synthesizes with ``settings`` (any model) and returns the certificate and the result.

    Raises the synthesis' SynthesisError / InconsistentLimitsError.
    """
    if settings.model == "taylor":
        from drake_codesign.control.paper_certificate import certificate_from_paper
        from drake_codesign.control.paper_program import synthesize_paper

        result = synthesize_paper(settings, progress)
        return certificate_from_paper(result), result
    if settings.mode == "flat-rate" and settings.model == "sampled":
        from drake_codesign.control.rate_certificate import certificate_from_sampled
        from drake_codesign.control.sampled_rate import synthesize_sampled

        result = synthesize_sampled(settings)
        return certificate_from_sampled(result), result
    if settings.mode == "flat-rate":
        from drake_codesign.control.rate_axes import synthesize_rate_axes
        from drake_codesign.control.rate_certificate import certificate_from_rate_axes

        result = synthesize_rate_axes(settings, progress)
        return certificate_from_rate_axes(result), result
    if settings.model == "axes":
        result = synthesize_axes(settings, progress)
        return certificate_from_axes(result), result
    result = synthesize(settings, progress)
    return certificate_from_result(result), result
