"""From a synthesis result to a certificate: polynomials, bounds delta, notes.

:func:`synthesize_certificate` is the one entry point for every model of the settings;
:data:`SYNTHESES` maps the model name to its synthesis (``taylor``: the paper program,
:mod:`drake_codesign.control.synthesis.paper_program`; ``hover``: one ellipsoid,
:mod:`drake_codesign.control.synthesis.ellipsoid`; ``axes``: one ellipsoid per axis,
:mod:`drake_codesign.control.synthesis.axes`, or for the rigid-body mode
:mod:`drake_codesign.control.synthesis.rate_axes`; ``sampled``: the held rate law,
:mod:`drake_codesign.control.synthesis.sampled_rate`).
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np

from drake_codesign.control.axis_blocks import flat_limits
from drake_codesign.control.certificate import Certificate
from drake_codesign.control.delta import error_bounds, group_bounds
from drake_codesign.control.flat import attitude_angle_bound
from drake_codesign.control.modes import MODES
from drake_codesign.control.polynomial import MaxOfPolynomials, SparsePolynomial
from drake_codesign.control.synthesis.axes import AxesSynthesisResult, synthesize_axes
from drake_codesign.control.synthesis.ellipsoid import SynthesisResult, synthesize
from drake_codesign.control.synthesis.engine import step_notes
from drake_codesign.control.synthesis.settings import SynthesisSettings

NUMERIC_ONLY_MODELS = ("hover",)
"""Synthesis models whose certificates are checked numerically only (every other model a
mode offers, :attr:`~drake_codesign.control.modes.base.CoordinateMode.models`, is a proof
for the true dynamics of the mode's model; flat-rate: the 12-state rigid body under the
rate law, :mod:`drake_codesign.control.flat_rate`)."""


def is_proof(settings: SynthesisSettings) -> bool:
    """True when a certificate of ``settings`` is a proof for the true dynamics (not hover)."""
    offered = settings.model in MODES[settings.mode].models
    return offered and settings.model not in NUMERIC_ONLY_MODELS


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


def controller_polynomials(
    result: SynthesisResult | AxesSynthesisResult,
) -> dict[str, SparsePolynomial]:
    """Feed-forward plus feedback K e for thrust, u_x, u_y: the mode's controller."""
    s = result.settings
    return MODES[s.mode].controller_polynomials(result.K, s.assumptions())


def _certificate(result, V, groups: dict[str, float], notes: dict) -> Certificate:
    """A certificate at level 1 with the controller of ``result`` and the bounds ``groups``."""
    s = result.settings
    return Certificate(
        mode=s.mode,
        variables=MODES[s.mode].variables,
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
    """The certificate of a one-ellipsoid (hover-model) synthesis: set {e' P e <= 1}, delta
    from P exactly; numerically checked only (``notes.proof`` false)."""
    s = result.settings
    variables = MODES[s.mode].variables
    bounds = error_bounds(result.P, 1.0)
    groups = group_bounds(bounds)
    soundness = (
        "hover-linearized model with a widened disturbance box; the true dynamics are "
        "checked numerically only (drake-codesign verify)"
    )
    notes = {
        "proof": is_proof(s),
        "synthesis_model": s.model,
        "variables": MODES[s.mode].notes_variables,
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
    variables = MODES[s.mode].variables
    parts = []
    for solution in result.blocks:
        P = np.zeros((8, 8))
        P[np.ix_(solution.block.indices, solution.block.indices)] = solution.P
        parts.append(quadratic_form_polynomial(P, len(variables)))
    groups = group_bounds(result.error_bounds() * (1.0 + 1e-7))
    notes = {
        "proof": is_proof(s),
        "synthesis_model": s.model,
        "variables": MODES[s.mode].notes_variables,
        "set": "{V <= eta}, V = max(V_x, V_y, V_z): the product of one ellipsoid per axis "
        "(x: e1, e4, e8; y: e2, e5, e7; z: e3, e6)",
        "soundness": MODES[s.mode].axes_soundness,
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
                "objective": solution.objective,
            }
            for solution in result.blocks
        },
        "steps": step_notes(result.steps),
    }
    if MODES[s.mode].attitude_is_ratio:  # what the ratio bound means for the angles
        notes["attitude_angle_bound_rad"] = attitude_angle_bound(s.acceleration, s.g, s.angle_limit)
        notes["flat_limits"] = flat_limits(s)
    return _certificate(result, MaxOfPolynomials(tuple(parts)), groups, notes)


Synthesis = Callable[[SynthesisSettings, Any], tuple[Certificate, Any]]
"""(settings, progress callback or None) -> (certificate, the synthesis' result)."""


def _paper(settings: SynthesisSettings, progress) -> tuple[Certificate, Any]:
    from drake_codesign.control.synthesis.paper_certificate import certificate_from_paper
    from drake_codesign.control.synthesis.paper_program import synthesize_paper

    result = synthesize_paper(settings, progress)
    return certificate_from_paper(result), result


def _hover(settings: SynthesisSettings, progress) -> tuple[Certificate, SynthesisResult]:
    result = synthesize(settings, progress)
    return certificate_from_result(result), result


def _axes(settings: SynthesisSettings, progress) -> tuple[Certificate, Any]:
    """One SOS program per axis block: the 8-state modes' blocks, or flat-rate's chains."""
    if MODES[settings.mode].rigid_body:
        from drake_codesign.control.synthesis.rate_axes import synthesize_rate_axes
        from drake_codesign.control.synthesis.rate_certificate import certificate_from_rate_axes

        result = synthesize_rate_axes(settings, progress)
        return certificate_from_rate_axes(result), result
    result = synthesize_axes(settings, progress)
    return certificate_from_axes(result), result


def _sampled(settings: SynthesisSettings, progress) -> tuple[Certificate, Any]:
    """The held rate law (its synthesis reports no steps: ``progress`` is not called)."""
    from drake_codesign.control.synthesis.rate_certificate import certificate_from_sampled
    from drake_codesign.control.synthesis.sampled_rate import synthesize_sampled

    result = synthesize_sampled(settings)
    return certificate_from_sampled(result), result


SYNTHESES: dict[str, Synthesis] = {
    "taylor": _paper,
    "hover": _hover,
    "axes": _axes,
    "sampled": _sampled,
}
"""Model name (settings ``model``, :data:`~drake_codesign.control.synthesis.settings.MODELS`)
-> its synthesis; which mode offers which model is the mode's
:attr:`~drake_codesign.control.modes.base.CoordinateMode.models`."""


def synthesize_certificate(settings: SynthesisSettings, progress=None) -> tuple[Certificate, Any]:
    """Synthesizes with ``settings`` (any model) and returns the certificate and the result.

    Raises the synthesis' SynthesisError / InconsistentLimitsError; ValueError for a model
    that is not in :data:`SYNTHESES`.
    """
    if settings.model not in SYNTHESES:
        raise ValueError(f"no synthesis for model {settings.model!r}; models: {list(SYNTHESES)}")
    return SYNTHESES[settings.model](settings, progress)


def synthesize_verified(
    settings: SynthesisSettings, progress=None, verify_progress=None
) -> tuple[Certificate, SynthesisResult | AxesSynthesisResult, float]:
    """:func:`synthesize_certificate`, then the candidate re-checked by ``verify``'s sampler
    (:func:`drake_codesign.control.verify.verify_certificate`): what ``synthesize`` writes
    and ``run --synthesize`` flies is never a certificate ``drake-codesign verify`` rejects.
    (A campaign's syntheses are not re-checked: its rows claim only each flight's chain.)

    Args:
        progress: the synthesis' per-step callback; verify_progress: verify's per-stage
            line callback (None: silent).

    Returns:
        (certificate, synthesis result, verify wall time in s).

    Raises:
        SynthesisError: the synthesis found none, or verify rejects the candidate (the
            message names the first failed check).
    """
    import time

    from drake_codesign.control.synthesis.engine import SynthesisError
    from drake_codesign.control.verify import verify_certificate

    certificate, result = synthesize_certificate(settings, progress)
    started = time.perf_counter()
    report = verify_certificate(certificate, progress=verify_progress)
    if not report.passed:
        failed = [
            line
            for line, check in zip(report.lines(), report.checks, strict=True)
            if not check.passed
        ]
        raise SynthesisError(f"the synthesized candidate fails the verify re-check ({failed[0]})")
    return certificate, result, time.perf_counter() - started
