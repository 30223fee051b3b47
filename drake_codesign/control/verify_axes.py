"""Numpy re-check of an improved-mode per-axis proof (``notes.synthesis_model: axes``).

The proof (:mod:`drake_codesign.control.synthesis.axes`) is three linear blocks with one
uncertain gain and one bounded disturbance each, built from the limits alone; a quadratic
V_k and a linear feedback K_k satisfy its vertex conditions. This module rebuilds the
blocks from the certificate's assumptions and design notes (``angle_limit_rad``,
``thrust_deviation_N``), takes P_k from V's parts and K_k from the controller's linear part
in e, and runs the synthesis' own numpy re-check
(:func:`~drake_codesign.control.synthesis.axes.recheck`: invariance with the best
multiplier per gain vertex, the feedback and attitude limits on each ellipsoid). No solver.
Flat mode's controller maps the blocks' ratio commands through its extra variables, so its
K is not read off the file here; it is re-checked by sampling only.
"""

from __future__ import annotations

import numpy as np

from drake_codesign.control.certificate import CONTROLLER_OUTPUTS, Certificate
from drake_codesign.control.polynomial import polynomial_parts
from drake_codesign.control.verify import CheckResult, _quadratic_matrix, _support_block
from drake_codesign.errors import InconsistentLimitsError, InputError

NAME = "per-axis proof (numpy re-check of every block's vertex conditions)"


def applies(certificate: Certificate) -> bool:
    """An improved-mode certificate of the per-axis synthesis."""
    return certificate.mode == "improved" and certificate.notes.get("synthesis_model") == "axes"


def _feedback(certificate: Certificate) -> tuple[np.ndarray | None, str]:
    """(3, 8) gains K of [thrust, u_x, u_y] on e, or None and why: the controller must be
    the mode's exact feed-forward plus K e (``thrust = f_ref + K[0] e``, ``u_x = Ix
    phi_ref_rate + K[1] e``, ``u_y = Iy theta_ref_rate + K[2] e``,
    :mod:`drake_codesign.control.modes.improved`), which the blocks' model assumes."""
    a = certificate.assumptions
    feedforward = {"thrust": (8, 1.0), "u_x": (9, a.Ix), "u_y": (10, a.Iy)}  # variable, gain
    gains = np.zeros((3, 8))
    for row, name in enumerate(CONTROLLER_OUTPUTS):
        polynomial = certificate.controller[name]
        reference = np.zeros(len(certificate.variables) + 1)  # per reference variable; constant
        for exponents, coefficient in zip(
            polynomial.exponents, polynomial.coefficients, strict=True
        ):
            on_error, on_reference = int(exponents[:8].sum()), int(exponents[8:].sum())
            if on_error + on_reference > 1:
                return None, f"{name} is not the feed-forward plus K e (a term of degree > 1)"
            if on_error:
                gains[row, int(np.flatnonzero(exponents[:8])[0])] += coefficient
            elif on_reference:
                reference[int(np.flatnonzero(exponents)[0])] += coefficient
            else:
                reference[-1] += coefficient
        index, gain = feedforward[name]
        expected = np.zeros_like(reference)
        expected[index] = gain
        if not np.allclose(reference, expected, rtol=1e-12, atol=1e-12):
            return None, (
                f"{name}'s feed-forward is not {gain:g} {certificate.variables[index]} (the "
                "exact feed-forward the proof's blocks assume)"
            )
    return gains, ""


def axes_recheck(certificate: Certificate, source: str = "certificate") -> CheckResult:
    """The re-check of the module docstring, as one check (>= 0: every condition holds)."""
    from drake_codesign.control.synthesis.axes import improved_blocks, recheck
    from drake_codesign.control.synthesis.settings import SynthesisSettings

    a, notes = certificate.assumptions, certificate.notes
    design = {}
    for key in ("angle_limit_rad", "thrust_deviation_N"):
        value = notes.get(key)
        if isinstance(value, bool) or not isinstance(value, (int, float)) or not value > 0:
            raise InputError(source, f"notes.{key}", f"expected a positive number, got {value!r}")
        design[key] = float(value)
    settings = SynthesisSettings(
        mode="improved", model="axes", acceleration=a.acceleration, jerk=a.jerk, wind=a.wind,
        input_lower=a.input_lower, input_upper=a.input_upper, mass=a.mass, Ix=a.Ix, Iy=a.Iy,
        g=a.g, angle_limit=design["angle_limit_rad"],
        thrust_deviation=design["thrust_deviation_N"],
    )  # fmt: skip
    try:
        blocks = improved_blocks(settings)
    except InconsistentLimitsError as error:
        return CheckResult(NAME, 1, -1.0, f"the limits leave no blocks: {error}")
    gains, why = _feedback(certificate)
    if gains is None:
        return CheckResult(NAME, 1, -1.0, why)
    parts = {}
    for part in polynomial_parts(certificate.V):
        support, block = _support_block(_quadratic_matrix(part))
        parts[tuple(support.tolist())] = block / certificate.eta
    margins = []
    for b in blocks:
        P = parts.get(tuple(b.indices))
        if P is None:
            return CheckResult(NAME, 1, -1.0, f"V has no part on block {b.name}'s errors")
        margins.append(recheck(b, P, gains[b.output, list(b.indices)]))
    return CheckResult(
        NAME,
        len(margins),
        float(np.min(margins)),
        ", ".join(f"{b.name} {m:.3g}" for b, m in zip(blocks, margins, strict=True)),
    )
