"""Numpy re-check of an 8-state per-axis proof (``notes.synthesis_model: axes``, modes
improved and flat).

The proof (:mod:`drake_codesign.control.axis_blocks`, solved by
:mod:`drake_codesign.control.synthesis.axes`) is three linear blocks with one
uncertain gain and one bounded disturbance each, built from the limits alone; a quadratic
V_k and a linear feedback K_k satisfy its vertex conditions. This module rebuilds the
blocks from the certificate's assumptions and design notes (``angle_limit_rad``,
``thrust_deviation_N``), takes P_k from V's parts and K from the controller, and runs the
synthesis' own numpy re-check
(:func:`~drake_codesign.control.axis_blocks.recheck`: invariance with the best
multiplier per gain vertex, the feedback and attitude limits on each ellipsoid). No solver.

K is read off the controller by inverting the mode's own map from K to the controller
(:meth:`~drake_codesign.control.modes.base.CoordinateMode.controller_polynomials`, affine
in K): improved mode's ``K e`` terms; flat mode's ratio commands, ``k_t`` from the thrust's
``tilt_gain e_i`` terms, ``v_x`` from u_x's ``Ix roll_gain e_i``, ``v_y`` from u_y's ``Iy
cos2_theta e_i`` (:mod:`drake_codesign.control.modes.flat`). The controller rebuilt from
that K must then be the file's, term by term (within 1e-12, relative; absolute for a
term the mode's controller does not have): a controller of another
form (a changed feed-forward or coupling term, a term of another degree) is a FAIL, as
are gains between axes the blocks do not have and a V that is not one quadratic part per
block.
"""

from __future__ import annotations

import numpy as np

from drake_codesign.control.axis_blocks import AxisLimits, axis_blocks, off_block_gain, recheck
from drake_codesign.control.certificate import CONTROLLER_OUTPUTS, Certificate
from drake_codesign.control.modes import MODES
from drake_codesign.control.polynomial import SparsePolynomial, polynomial_parts
from drake_codesign.control.verify import (
    CheckResult,
    positive_note,
    quadratic_matrix,
    support_block,
)
from drake_codesign.errors import InconsistentLimitsError

NAME = "per-axis proof (numpy re-check of every block's vertex conditions)"
_RTOL = 1e-12
"""Relative tolerance of the file's controller coefficients against the rebuilt ones."""


def applies(certificate: Certificate) -> bool:
    """An improved- or flat-mode certificate of the per-axis synthesis."""
    return certificate.mode in ("improved", "flat") and (
        certificate.notes.get("synthesis_model") == "axes"
    )


Terms = dict[tuple[int, ...], float]
"""A polynomial as {exponent row: coefficient} (duplicate rows summed)."""


def _terms(polynomial: SparsePolynomial) -> Terms:
    terms: Terms = {}
    for exponents, coefficient in zip(polynomial.exponents, polynomial.coefficients, strict=True):
        key = tuple(int(x) for x in exponents)
        terms[key] = terms.get(key, 0.0) + float(coefficient)
    return terms


def _monomial(exponents: tuple[int, ...], variables: tuple[str, ...]) -> str:
    pairs = zip(variables, exponents, strict=True)
    factors = [name if k == 1 else f"{name}^{k}" for name, k in pairs if k]
    return " ".join(factors) or "1"


def _controller_terms(certificate: Certificate, K: np.ndarray) -> dict[str, Terms]:
    polynomials = MODES[certificate.mode].controller_polynomials(K, certificate.assumptions)
    return {name: _terms(polynomials[name]) for name in CONTROLLER_OUTPUTS}


def _pivots(certificate: Certificate) -> np.ndarray:
    """(3, 8) of (exponent row, scale): where gain K[r, i] enters output r of the mode's
    controller and with which factor (one term; the mode's map is affine in K)."""
    base = _controller_terms(certificate, np.zeros((3, 8)))
    pivots = np.empty((3, 8), dtype=object)
    for row, name in enumerate(CONTROLLER_OUTPUTS):
        for i in range(8):
            unit = np.zeros((3, 8))
            unit[row, i] = 1.0
            terms = _controller_terms(certificate, unit)[name]
            changed = [(key, c - base[name].get(key, 0.0)) for key, c in terms.items()]
            (pivots[row, i],) = [(key, c) for key, c in changed if c != 0.0]
    return pivots


def feedback(certificate: Certificate) -> tuple[np.ndarray | None, str]:
    """(3, 8) gains K of [thrust, u_x, u_y]'s feedback on e (improved: N and N m per unit
    error; flat: k_t in N, v_x, v_y in 1/s), or None and why: the inverse of the mode's map
    from K to the controller (module docstring), which must give back the file's
    controller, term by term, within a relative 1e-12."""
    file_terms = {name: _terms(certificate.controller[name]) for name in CONTROLLER_OUTPUTS}
    K = np.zeros((3, 8))
    for (row, i), (key, scale) in np.ndenumerate(_pivots(certificate)):
        K[row, i] = file_terms[CONTROLLER_OUTPUTS[row]].get(key, 0.0) / scale
    variables = tuple(certificate.variables)
    for name, rebuilt in _controller_terms(certificate, K).items():
        written = file_terms[name]
        mismatched = [
            key
            for key in sorted(set(written) | set(rebuilt))
            if not np.isclose(written.get(key, 0.0), rebuilt.get(key, 0.0), _RTOL, _RTOL)
        ]
        if not mismatched:
            continue
        key = mismatched[0]
        if not any(key[:8]):  # a term without the error: the feed-forward
            expected = " + ".join(
                f"{c:g} {_monomial(k, variables)}" for k, c in rebuilt.items() if not any(k[:8])
            ).replace("+ -", "- ")
            return None, (
                f"{name}'s feed-forward is not {expected or 0} (the exact feed-forward the "
                "proof's blocks assume)"
            )
        return None, (
            f"{name}'s term {_monomial(key, variables)} is {written.get(key, 0.0):.6g}, not "
            f"{rebuilt.get(key, 0.0):.6g}: the controller is not the mode's "
            f"{MODES[certificate.mode].name} controller with the K of its other terms (the "
            "form the proof's blocks assume)"
        )
    return K, ""


def axes_recheck(certificate: Certificate, source: str = "certificate") -> CheckResult:
    """The re-check of the module docstring, as one check (>= 0: every condition holds)."""
    a, notes = certificate.assumptions, certificate.notes
    design = {
        key: positive_note(notes, key, source) for key in ("angle_limit_rad", "thrust_deviation_N")
    }
    limits = AxisLimits(
        mode=certificate.mode, acceleration=a.acceleration, jerk=a.jerk, wind=a.wind,
        input_lower=a.input_lower, input_upper=a.input_upper, mass=a.mass, Ix=a.Ix, Iy=a.Iy,
        g=a.g, angle_limit=design["angle_limit_rad"],
        thrust_deviation=design["thrust_deviation_N"],
    )  # fmt: skip
    try:
        blocks = axis_blocks(limits)
    except InconsistentLimitsError as error:
        return CheckResult(NAME, 1, -1.0, f"the limits leave no blocks: {error}")
    gains, why = feedback(certificate)
    if gains is None:
        return CheckResult(NAME, 1, -1.0, why)
    why = off_block_gain(gains, blocks)
    if why:
        return CheckResult(NAME, 1, -1.0, why)
    parts: dict[tuple[int, ...], list[np.ndarray]] = {}
    for part in polynomial_parts(certificate.V):
        support, block = support_block(quadratic_matrix(part))
        parts.setdefault(tuple(support.tolist()), []).append(block / certificate.eta)
    expected = {tuple(b.indices) for b in blocks}
    for support, found in parts.items():
        if support not in expected or len(found) > 1:
            errors = ", ".join(f"e{i + 1}" for i in support)
            return CheckResult(
                NAME, 1, -1.0, f"V has a part on ({errors}) that is not one block's ellipsoid"
            )
    margins = []
    for b in blocks:
        if tuple(b.indices) not in parts:
            return CheckResult(NAME, 1, -1.0, f"V has no part on block {b.name}'s errors")
        margins.append(recheck(b, parts[tuple(b.indices)][0], gains[b.output, list(b.indices)]))
    return CheckResult(
        NAME,
        len(margins),
        float(np.min(margins)),
        ", ".join(f"{b.name} {m:.3g}" for b, m in zip(blocks, margins, strict=True)),
    )
