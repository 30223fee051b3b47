"""The exact extremes of a flown wind: max |w| and max |dw/dt| per axis (closed form).

The simulator's wind (:func:`drake_codesign.sim.random_winds`) is a piecewise cubic
(Drake's ``CubicShapePreserving`` through uniform knots in [-W, W], zero end slopes). On a
piece its derivative is a quadratic q(u), u in [0, 1] of the piece; q is determined by its
values at u = 0, 1/2, 1 (q0, qm, q1): q(u) = q0 + (4 qm - 3 q0 - q1) u + 2 (q0 - 2 qm +
q1) u^2, so max |q| on the piece is at an end or at the vertex u* = -b / (2 c) when it lies
inside. The wind itself is extreme at the knots or where q vanishes (the roots of q in the
piece). Both are exact up to rounding (no sampling).

The family's rate bound (:func:`family_rate_bound`): over every knot sequence in [-W, W]
the largest |dw/dt| is 3 W / knot_period, at the midpoint of a piece that rises from -W to
W between zero knot slopes (the shape-preserving slope at a knot is 0 where the data turn,
and then the Hermite cubic's peak slope is 1.5 times the chord's 2 W / knot_period). This
is a maximization over the knot values (Nelder-Mead over six knots, tests/
test_wind_extremes.py samples it), not a proof; the chain's wind link checks each flown
wind's exact max rate against the certificate instead, which is what the proof needs.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from pydrake.trajectories import PiecewisePolynomial

KNOT_PERIOD = 1.0
"""s between the random wind's knots (:class:`drake_codesign.sim.WindSettings`' default)."""


def family_rate_bound(bound: float, knot_period: float = KNOT_PERIOD) -> float:
    """The largest |dw/dt| of the simulator's wind family, m/s^3 (module docstring)."""
    return 3.0 * bound / knot_period


@dataclass(frozen=True)
class WindExtremes:
    """The extremes of one wind over its whole time span.

    Attributes:
        max: max over axes and time of |w_i|, m/s^2.
        max_rate: max over axes and time of |dw_i/dt|, m/s^3.
    """

    max: float
    max_rate: float

    @staticmethod
    def combined(extremes) -> WindExtremes:
        """The extremes of several winds (0 for none)."""
        extremes = list(extremes)
        return WindExtremes(
            max((e.max for e in extremes), default=0.0),
            max((e.max_rate for e in extremes), default=0.0),
        )


def wind_extremes(wind: PiecewisePolynomial) -> WindExtremes:
    """The exact extremes of a piecewise-cubic ``wind`` (rows: axes)."""
    breaks = np.asarray(wind.get_segment_times(), float)
    t0, t1 = breaks[:-1], breaks[1:]
    rate = wind.derivative(1)
    q0 = rate.vector_values(t0)  # (axes, pieces)
    qm = rate.vector_values(0.5 * (t0 + t1))
    q1 = rate.vector_values(t1)
    b = 4.0 * qm - 3.0 * q0 - q1
    c = 2.0 * (q0 - 2.0 * qm + q1)
    with np.errstate(divide="ignore", invalid="ignore"):
        vertex = np.where(c != 0.0, -b / (2.0 * c), -1.0)
    inside = (vertex > 0.0) & (vertex < 1.0)
    at_vertex = np.where(inside, q0 + b * vertex + c * vertex**2, 0.0)
    max_rate = float(np.max(np.abs(np.stack([q0, q1, at_vertex]))))
    values = [np.abs(wind.vector_values(breaks))]
    for k, (a, z) in enumerate(zip(t0, t1, strict=True)):
        for axis in range(q0.shape[0]):
            roots = np.roots([c[axis, k], b[axis, k], q0[axis, k]]) if np.any(
                [c[axis, k], b[axis, k]]
            ) else np.array([])  # fmt: skip
            roots = np.real(roots[np.isreal(roots)])
            for u in roots[(roots > 0.0) & (roots < 1.0)]:
                values.append(np.abs(wind.value(a + u * (z - a))[axis]))
    return WindExtremes(float(max(np.max(v) for v in values)), max_rate)
