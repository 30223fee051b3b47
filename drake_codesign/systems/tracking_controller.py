"""The certificate's polynomial tracking controller as a digital (sample-and-hold) Drake system.

The three polynomials (thrust, u_x, u_y) are compiled once into one
straight-line Python function over their merged monomials
(:class:`CompiledPolynomials`), so a control step is a few dozen float
multiplications in plain Python instead of a symbolic Expression evaluation
(numpy's per-call overhead dominates at these sizes: the certificates have
about a dozen monomials in 8 or 11 variables).
The controller variables are computed from the state and reference with
``math`` on floats (:func:`scalar_controller_variables`, checked against
:func:`drake_codesign.control.coordinates.controller_variables` by the
tests). The result is clipped to the certificate's input bounds (the
certificate's proof assumes those bounds; a clip means the real input left the
certified set) and every clipped step is counted.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from pydrake.systems.framework import EventStatus, LeafSystem

from drake_codesign.control.certificate import CONTROLLER_OUTPUTS, Certificate
from drake_codesign.control.modes import MODES
from drake_codesign.systems.counters import count_event


def merged_monomials(polynomials) -> tuple[list[tuple[int, ...]], np.ndarray]:
    """The monomials of all ``polynomials`` (SparsePolynomial s in the same variables) merged:
    their exponents (one tuple (n_vars,) each, in order of first appearance) and the
    coefficients (n_polynomials, n_monomials), 0.0 where a polynomial lacks the monomial."""
    rows = {}
    for column, polynomial in enumerate(polynomials):
        for exponents, coefficient in zip(
            polynomial.exponents, polynomial.coefficients, strict=True
        ):
            key = tuple(int(e) for e in exponents)
            rows.setdefault(key, [0.0] * len(polynomials))[column] += float(coefficient)
    return list(rows), np.array(list(rows.values()), dtype=float).reshape(-1, len(polynomials)).T


class CompiledPolynomials:
    """Several polynomials in the same variables, evaluated together at one point.

    The monomials of all polynomials are merged into one table (one coefficient per
    polynomial), and the table is compiled once into a straight-line Python function,
    e.g. for x0^2 x3 + 2 x1 and x1::

        def evaluate(z):
            m0 = z[0] * z[0] * z[3]
            m1 = z[1]
            return [0.0 + c0_0 * m0 + c0_1 * m1, 0.0 + c1_0 * m0 + c1_1 * m1]

    with the coefficients c<polynomial>_<monomial> bound as constants: each monomial
    is multiplied out once, then one sum of products per polynomial, on Python floats
    (a loop over the table costs several times more: it runs at every control sample).

    Args:
        polynomials: SparsePolynomial s with the same ``n_vars``.
    """

    def __init__(self, polynomials):
        monomials, table = merged_monomials(polynomials)
        rows = dict(zip(monomials, table.T.tolist(), strict=True))
        lines = ["def evaluate(z):"]
        for i, exponents in enumerate(rows):
            factors = [f"z[{j}]" for j, e in enumerate(exponents) for _ in range(e)]
            lines.append(f"    m{i} = {' * '.join(factors) or '1.0'}")
        constants, sums = {}, []
        for k in range(len(polynomials)):
            terms = ["0.0"]
            for i, coefficients in enumerate(rows.values()):
                constants[f"c{k}_{i}"] = coefficients[k]
                terms.append(f"c{k}_{i} * m{i}")
            sums.append(" + ".join(terms))
        lines.append(f"    return [{', '.join(sums)}]")
        exec("\n".join(lines), constants)  # the source holds only indices and names
        self.evaluate = constants["evaluate"]
        """The compiled function itself: ``evaluate(z)`` is ``self(z)`` without the call
        through ``__call__`` (for a caller at every control sample)."""

    def __call__(self, z: Sequence[float]) -> list[float]:
        """Values (n_polynomials,) at the point ``z`` (n_vars,), as floats."""
        return self.evaluate(z)


def scalar_controller_variables(
    certificate: Certificate, state8: Sequence[float], reference: Sequence[float]
) -> list[float]:
    """``controller_variables`` on floats: state8 (8,) and reference [p, v, a, j] (12,).

    The same formulas as :func:`~drake_codesign.control.coordinates.controller_variables`,
    written with ``math`` by the certificate's mode
    (:meth:`~drake_codesign.control.modes.base.CoordinateMode.scalar_variables`).
    """
    return MODES[certificate.mode].scalar_variables(state8, reference, certificate.assumptions)


def clip3(raw: list[float], bounds) -> tuple[list[float], bool]:
    """``raw`` (3,) clipped to ``bounds`` ((low, high),) * 3, and whether any entry was clipped.

    min(max(u, low), high) written out, without the builtins' or a comprehension's call cost
    (most of a clip at every sample); NaN passes unclipped.
    """
    (low_0, high_0), (low_1, high_1), (low_2, high_2) = bounds
    u_0, u_1, u_2 = raw
    clipped = [
        low_0 if u_0 < low_0 else high_0 if u_0 > high_0 else u_0,
        low_1 if u_1 < low_1 else high_1 if u_1 > high_1 else u_1,
        low_2 if u_2 < low_2 else high_2 if u_2 > high_2 else u_2,
    ]
    return clipped, clipped != raw


class ClippedController:
    """The certificate's controller on floats: k(z), clipped to the certificate's input bounds.

    The law both :class:`TrackingController` and
    :class:`~drake_codesign.systems.flight_computer.FlightComputer` sample.

    Args:
        certificate: the controller polynomials, their mode and their input bounds.

    Attributes:
        hover_command: (3,) [f_t (N), u_x, u_y] that holds the assumed UAV at hover; the
            held command before the first sample.
    """

    def __init__(self, certificate: Certificate):
        self._variables = MODES[certificate.mode].scalar_variables
        self._assumptions = certificate.assumptions
        self._polynomials = CompiledPolynomials(
            [certificate.controller[name] for name in CONTROLLER_OUTPUTS]
        ).evaluate
        assumed = certificate.assumptions
        self._bounds = tuple(zip(assumed.input_lower, assumed.input_upper, strict=True))
        self.hover_command = (assumed.mass * assumed.g, 0.0, 0.0)

    def __call__(
        self, state8: Sequence[float], reference: Sequence[float]
    ) -> tuple[list[float], bool]:
        """The clipped command [f_t (N), u_x, u_y] (3,) and whether any input was clipped.

        For the UAV ``state8`` (8,) [p, v, phi, theta] and the reference [p, v, a, j] (12,).
        """
        raw = self._polynomials(self._variables(state8, reference, self._assumptions))
        return clip3(raw, self._bounds)


class TrackingController(LeafSystem):
    """Certificate controller k(z), clipped to its input bounds, sampled every ``period`` s.

    Input ports:
        state8: (8,) [p (m), v (m/s), phi, theta (rad)] of the UAV.
        reference: (12,) planned [p, v, a, j] (m, m/s, m/s^2, m/s^3).
    Output ports:
        command: (3,) clipped [f_t (N), u_x, u_y], held between samples.
        saturation_events: (1,) number of samples at which any input was clipped.
    """

    def __init__(self, certificate: Certificate, period: float):
        super().__init__()
        self._law = ClippedController(certificate)
        self._state_port = self.DeclareVectorInputPort("state8", 8)
        self._reference_port = self.DeclareVectorInputPort("reference", 12)
        self._command = self.DeclareDiscreteState(np.array(self._law.hover_command))
        self._saturations = self.DeclareDiscreteState(1)
        self.DeclareStateOutputPort("command", self._command)
        self.DeclareStateOutputPort("saturation_events", self._saturations)
        self.DeclarePeriodicDiscreteUpdateEvent(period, 0.0, self._update)
        self.DeclareInitializationDiscreteUpdateEvent(self._initialize)

    def _hold_command(self, context, discrete_state) -> bool:
        """Samples the inputs into the held, clipped command; returns whether it was clipped."""
        command, clipped = self._law(
            self._state_port.Eval(context).tolist(), self._reference_port.Eval(context).tolist()
        )
        discrete_state.set_value(self._command, np.array(command))
        return clipped

    def _initialize(self, context, discrete_state) -> EventStatus:
        self._hold_command(context, discrete_state)
        return EventStatus.Succeeded()

    def _update(self, context, discrete_state) -> EventStatus:
        """Periodic sample; ``discrete_state`` starts as a copy of the current state."""
        if self._hold_command(context, discrete_state):
            count_event(discrete_state, self._saturations)
        return EventStatus.Succeeded()
