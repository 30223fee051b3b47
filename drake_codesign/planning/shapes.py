"""Segment shapes of the planner's spline families: min-jerk (Fly-by-Logic) and min-snap.

Both families join the waypoints ``p_0 .. p_K`` of a UAV by segments of a fixed
duration ``T``; per axis, segment ``j`` (``s = (t - jT)/T`` in ``[0, 1]``) is::

    p(t)    = p_j + v_j (t - jT) + dp_j h(s),    dp_j = p_{j+1} - p_j - T v_j
    v_{j+1} = v_j + h'(1) dp_j / T

with a shape polynomial ``h`` such that ``h(1) = 1`` and every derivative the
family holds at zero at the waypoints vanishes at both ends; the end velocity is
free, with the natural (optimality) condition of the family's cost. So position,
velocity, acceleration, jerk and snap are fixed linear functions of
``z = [p_0 .. p_K, v_0]``, and each derivative of order ``k >= 2`` on segment
``j`` is ``dp_j h^(k)(s) / T^k``: its exact sup over the segment is
``peak_k |dp_j| / T^k`` with ``peak_k = max_{[0,1]} |h^(k)|``.

- **min-jerk** (Mueller, Hehn, D'Andrea 2015; Fly-by-Logic): degree 5, minimizes
  the integral of squared jerk with ``a = 0`` at both ends; the free end velocity
  gives ``h''''(1) = 0``. ``h = 2.5 s^3 - 1.875 s^4 + 0.375 s^5``, ``h'(1) = 15/8``,
  ``max|h''| = 5/sqrt(3)`` (at ``s = 1 - 1/sqrt(3)``), ``max|h'''| = 15`` (at 0),
  ``h'''' = 45 (s - 1)`` so ``max|h''''| = 45``. The jerk is ``15 dp_j / T^3`` at
  the start of a segment and ``-7.5 dp_{j-1} / T^3`` at the end of the previous
  one: it jumps at every waypoint.
- **min-snap** (this module's addition): degree 7, minimizes the integral of
  squared snap with ``a = j = 0`` at both ends; the free end velocity gives the
  natural condition ``h^(6)(1) = 0`` (the boundary term of the first variation
  at ``s = 1`` is ``h^(6)(1) dv``). Solving the eight conditions
  (``h = h' = h'' = h''' = 0`` at 0; ``h = 1``, ``h'' = h''' = h^(6) = 0`` at 1)::

      h(s)    = 35/6 s^4 - 49/6 s^5 + 35/9 s^6 - 5/9 s^7
      h''(s)  = -70/3 s^2 (s - 1)^2 (s - 3)               >= 0 on [0, 1]
      h'''(s) = -70/3 s (s - 1) (5 s^2 - 15 s + 6)
      h''''(s)= -140/3 (10 s^3 - 30 s^2 + 21 s - 3)

  ``h'(1) = 35/18``; ``max|h''| = 84 - 196 sqrt(105)/25 = 3.6639`` at
  ``s = 3/2 - sqrt(105)/10``; ``max|h'''| = 11.9611`` at the root ``s = 0.19230``
  of ``h''''`` (the other interior extreme is ``-10.6926`` at ``s = 0.76298``);
  ``max|h''''| = 140`` at ``s = 0`` (``93.33`` at 1, ``-60.03`` inside). Jerk is
  zero on both sides of every waypoint, so it is continuous; snap jumps (from
  ``93.3 dp_{j-1}`` to ``140 dp_j``, over ``T^4``) but stays bounded.

Why this construction. A min-snap spline continuous through higher orders
(C^6) would not fix ``a`` and ``j`` at the waypoints; the extremes of a segment
would then depend on several free coefficients, and ``|a(t)| <= amax`` for all t
would no longer be a finite set of linear rows. With ``a = j = 0`` at the
waypoints every segment is one scalar ``dp_j`` times a fixed shape, so all limits
stay exact linear rows (:mod:`.constraints`), the maps stay one causal recursion,
and everything downstream works unchanged.

Both shapes have ``h'' >= 0`` on ``[0, 1]``: the velocity is monotone on every
segment and its extremes are the waypoint velocities. The recursion
``v_{j+1} = (1 - h'(1)) v_j + h'(1) (p_{j+1} - p_j) / T`` is stable for
``0 < h'(1) < 2``: ``1 - h'(1) = -7/8`` (min-jerk), ``-17/18`` (min-snap), so an
error in ``v_j`` shrinks by that factor per segment and never grows with K.

Peak factors of min-snap other than the closed forms above are computed from the
real roots of the next derivative (a stationary value, so a root error ``e``
changes it by ``O(e^2)``; agreement with dense sampling is a test).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

#: Spline names accepted by ``planner.spline`` in a mission file.
SPLINE_NAMES = ("min-jerk", "min-snap")


@dataclass(frozen=True, eq=False)
class SegmentShape:
    """A spline family's shape polynomial h and its exact per-segment constants.

    Attributes:
        name: ``"min-jerk"`` or ``"min-snap"``.
        coefficients: (degree + 1,) coefficients of h(s) in ascending powers.
        end_velocity_gain: h'(1): ``v_{j+1} - v_j = end_velocity_gain * dp_j / T``.
        peak_acceleration: max over [0, 1] of |h''| (``|a| <= peak * |dp_j| / T^2``).
        peak_jerk: max over [0, 1] of |h'''| (``|j| <= peak * |dp_j| / T^3``).
        peak_snap: max over [0, 1] of |h''''| (``|snap| <= peak * |dp_j| / T^4``).
    """

    name: str
    coefficients: np.ndarray
    end_velocity_gain: float
    peak_acceleration: float
    peak_jerk: float
    peak_snap: float

    @property
    def degree(self) -> int:
        """Polynomial degree of a segment (5 or 7)."""
        return self.coefficients.shape[0] - 1

    def peak(self, order: int) -> float:
        """max over [0, 1] of |h^(order)| for order 2 (acceleration) .. 4 (snap)."""
        peaks = {2: self.peak_acceleration, 3: self.peak_jerk, 4: self.peak_snap}
        if order not in peaks:
            raise ValueError(f"order must be 2, 3 or 4, got {order}")
        return peaks[order]

    def derivatives(self, s: np.ndarray, orders: int = 4) -> np.ndarray:
        """h and its first ``orders - 1`` derivatives at the phases ``s``.

        Args:
            s: segment phases (any shape), normally in [0, 1].
            orders: how many functions, h first.

        Returns:
            array of shape ``(orders,) + s.shape``, per unit phase.
        """
        s = np.asarray(s, dtype=float)
        h = np.polynomial.polynomial.Polynomial(self.coefficients)
        return np.stack([h.deriv(k)(s) if k else h(s) for k in range(orders)])


def peak_magnitude(coefficients: np.ndarray, order: int) -> float:
    """max over s in [0, 1] of |h^(order)(s)|, from the ends and the interior critical points.

    Args:
        coefficients: h in ascending powers.
        order: derivative order >= 0.
    """
    derivative = np.polynomial.polynomial.Polynomial(coefficients).deriv(order)
    roots = derivative.deriv().roots() if derivative.degree() >= 1 else np.zeros(0)
    real = roots[np.abs(roots.imag) <= 1e-12].real
    candidates = np.concatenate([[0.0, 1.0], real[(real >= 0.0) & (real <= 1.0)]])
    return float(np.max(np.abs(derivative(candidates))))


#: Fly-by-Logic's min-jerk segment (the paper's case studies; the default).
MIN_JERK = SegmentShape(
    name="min-jerk",
    coefficients=np.array([0.0, 0.0, 0.0, 2.5, -1.875, 0.375]),
    end_velocity_gain=15.0 / 8.0,
    peak_acceleration=5.0 / np.sqrt(3.0),
    peak_jerk=15.0,
    peak_snap=45.0,
)

_MIN_SNAP_COEFFICIENTS = np.array([0.0, 0.0, 0.0, 0.0, 35.0 / 6, -49.0 / 6, 35.0 / 9, -5.0 / 9])

#: The min-snap segment: jerk continuous (zero) at every waypoint.
MIN_SNAP = SegmentShape(
    name="min-snap",
    coefficients=_MIN_SNAP_COEFFICIENTS,
    end_velocity_gain=35.0 / 18.0,
    peak_acceleration=84.0 - 196.0 * np.sqrt(105.0) / 25.0,
    peak_jerk=peak_magnitude(_MIN_SNAP_COEFFICIENTS, 3),
    peak_snap=140.0,
)

_SHAPES = {MIN_JERK.name: MIN_JERK, MIN_SNAP.name: MIN_SNAP}


def segment_shape(name: str) -> SegmentShape:
    """The shape of the spline family ``name`` (one of :data:`SPLINE_NAMES`).

    Raises:
        ValueError: an unknown name.
    """
    if name not in _SHAPES:
        raise ValueError(f"spline must be one of {', '.join(SPLINE_NAMES)}, got {name!r}")
    return _SHAPES[name]
