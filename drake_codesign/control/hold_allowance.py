"""The proven inter-sample allowance of the flat-rate law's sample-and-hold (issue 12).

The flight computer evaluates the flat-rate law (:func:`~drake_codesign.control.flat_rate.
flat_rate_wrench`) at the samples t_k = k h and HOLDS the wrench (the rotor speeds) until
t_k + h. On the rigid body the errors then obey the chains of
:mod:`~drake_codesign.control.flat_rate` plus two drift terms that vanish at t_k::

    x: de4 = gamma e8 + (k_t/m) r_x + wind + delta_f r_x,  de9  = v_y + w_x
    y: de5 = -gamma e7 + (k_t/m) r_y + wind + delta_f r_y, de10 = v_x + w_y
    z: de6 = k_t/m + wind + delta_f

``delta_f = f_k b3_z(t)/m - gamma(t) - k_t(e(t))/m`` (the held thrust's vertical share
against the law's at t) and ``w = (r''(t) - rho''(t)) - v(e(t))`` per axis (the ratio
acceleration the held torque realizes against the law's at t). This module bounds both,
for every t in the hold, on the certified set (design bounds |e7|, |e8| <= alpha, |e9|,
|e10| <= beta, |k_t| <= kappa, per-axis |v| <= V, |w_z| <= Omega), so the blocks can carry
them as bounded disturbances (:func:`~drake_codesign.control.rate_blocks.rate_blocks`).

**Assumption** (the certificate's ``assumptions.hold_period`` h and ``assumptions.crackle``
C): the wrench is held for at most h s; on every hold interval (t_k, t_k + h) the
reference's snap is continuous with per-axis |d snap/dt| <= C (its jumps, if any, fall on
sample instants, where the law reads the new value). A min-snap plan (every segment
``dp h(s)``, s = t/T) has |crackle| <= max|h^(5)| / max|h^(4)| * S / T = 7 S / T
(:func:`min_snap_crackle`) and meets it when its segment duration T is a whole number of
hold periods.

**Proof.** Let t* be the first time the errors leave the set; on [t_k, t) with t <= t*
every quantity below is within its set bound. Both drifts are 0 at t_k (the law is exact
at the sample) and their time derivatives are bounded:

* delta_f' = f_k b3_z'/m - j_z - K_z de_z/dt / m with |b3_z'| / b3_z = |r.r'| / (1 + |r|^2)
  <= rho1 := 2 T (beta + R) (T, R: tilt and reference ratio-rate bounds) and f_k b3_z <=
  f_k <= thrust_high, so |delta_f'| <= thrust_high rho1 / m + J + (a_z + |K_z,2| (wind +
  |delta_f|)) / m with a_z = max |K_z (A + B K_z) e| on the z ellipsoid.
* w' = r''' - rho''' - K de/dt. With b = b3: r''' = P(b''')/b_z - 3 (b_z''/b_z) r' -
  3 (b_z'/b_z) r'' (P v = v_xy - r v_z, three quotient-rule derivatives of r = b_xy/b_z)
  and b''' = R (w x q + q'), q = (dw_y + w_x w_z, -dw_x + w_y w_z, -|w_xy|^2). P(b3) = 0,
  so only the body-xy parts count: |P(R u)| / b_z <= (1 + |r|^2)^(3/2) |u_xy|. Under the
  hold the torque is constant, so I ddw = -(dw x I w + w x I dw) (no torque rate); dw_xy
  is bounded through the realized r'' = rho'' + v + w (||b_z M^-1|| <= 1, flat_rate's
  rotor-budget proof) and |dw_z| by the sampled yaw torque. b_z''/b_z = -(|r'|^2 +
  r.r'')/(1 + |r|^2) + 3 (r.r')^2/(1 + |r|^2)^2. rho''' is bounded term by term
  (:func:`ratio_jerk_bound`), and |K de/dt| <= a + |K_2| d_vel + |K_4| |w| with a = max
  |K (A + B K) e| on the block's ellipsoid (both gain vertices), d_vel the velocity row's
  bound. Every bound is affine in sup |w| (and sup |delta_f|), so sup over the hold of
  |w| <= h (c0 + c1 sup |w|) gives sup |w| <= h c0 / (1 - h c1) (needs h c1 < 1).

|w_z| <= Omega stays true under the hold for Ix = Iy: w_z(t) = w_z,k + (t - t_k) k_r (c_k -
w_z,k) is a convex combination of w_z,k and c_k when h k_r <= 1. The held rotor speeds are
the law's at a point of the set, inside the rotor budget: the mixer never clamps.

The allowance depends on the set (a, K): :func:`hold_allowance` takes the blocks' (P, K);
the synthesis fixes a guess, solves, recomputes, and keeps the solution only when the
recomputed allowance is within the one the blocks carried (the proof needs only that).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from drake_codesign.control.flat_rate import RateLawParameters, RotorBudget
from drake_codesign.planning.shapes import MIN_SNAP, peak_magnitude

#: max |h^(5)| / max |h^(4)| of the min-snap segment (980 / 140 = 7 exactly, at s = 0).
MIN_SNAP_CRACKLE_RATIO = peak_magnitude(MIN_SNAP.coefficients, 5) / MIN_SNAP.peak_snap
_ROUND_UP = 1.0 + 1e-9


def min_snap_crackle(snap: float, segment_duration: float) -> float:
    """Per-axis crackle bound (m/s^5) of a min-snap plan with |snap| <= ``snap`` (m/s^4) and
    segments of ``segment_duration`` s: every segment is dp h(t/T), so |snap| = |dp| |h''''|
    / T^4 <= snap bounds |dp| / T^4 and |crackle| = |dp| |h^(5)| / T^5 <= 7 snap / T."""
    return MIN_SNAP_CRACKLE_RATIO * snap / segment_duration


def ratio_jerk_bound(acceleration: float, jerk: float, snap: float, crackle: float, g: float):
    """Per-axis bound of |d3 rho/dt3| (1/s^3) for per-axis |a|, |j|, |s|, |c| bounds.

    With G = g + a_z (G' = j_z, G'' = s_z, G''' = c_z), rho = a_xy / G and::

        rho''' = c/G - 3 s j_z/G^2 - 3 j s_z/G^2 - a c_z/G^2 + 6 j j_z^2/G^3
                 + 6 a j_z s_z/G^3 - 6 a j_z^3/G^4

    bounded term by term with G >= g - a.
    """
    A, J, S, C = acceleration, jerk, snap, crackle
    G = g - A
    return (
        C / G
        + 6.0 * S * J / G**2
        + A * C / G**2
        + 6.0 * J**3 / G**3
        + 6.0 * A * J * S / G**3
        + 6.0 * A * J**3 / G**4
    )


@dataclass(frozen=True)
class BlockRates:
    """What the allowance needs of one solved block (see the module docstring).

    Attributes:
        feedback_rate: a = max over the ellipsoid and both gain vertices of |K (A + B K) e|
            (N/s for z, 1/s^3 for x/y).
        velocity_gain: |K_2|, the gain on the velocity error.
        input_gain: |K_4| (x/y: the gain on the ratio-rate error, which the drift w drives);
            z: 0 (its drift enters the velocity row, counted by velocity_gain).
    """

    feedback_rate: float
    velocity_gain: float
    input_gain: float

    @staticmethod
    def of(block, P: np.ndarray, K: np.ndarray) -> BlockRates:
        """Of a :class:`~drake_codesign.control.rate_blocks.RateBlock` solved as (P, K)."""
        P_inv = np.linalg.inv(P)
        rate = 0.0
        for A, B in block.vertex_matrices():
            row = K @ (A + B @ K[None, :])
            rate = max(rate, math.sqrt(max(float(row @ P_inv @ row), 0.0)))
        input_gain = abs(float(K[3])) if block.size == 4 else 0.0
        return BlockRates(rate * _ROUND_UP, abs(float(K[1])), input_gain)


@dataclass(frozen=True)
class HoldAllowance:
    """The proven drift bounds of one hold (module docstring), all per axis.

    Attributes:
        hold_period: h, s.  crackle: C, m/s^5.
        thrust_drift: sup |delta_f| over the hold, m/s^2 (z velocity row; the x/y velocity
            rows get tilt * thrust_drift).
        ratio_drift: sup |w| over the hold, 1/s^2 (x/y ratio-rate rows).
        ratio_jerk: the bound of |rho'''| used, 1/s^3.
        geometry_rate: the bound of |r'''| under the held torque at ratio_drift, 1/s^3.
        velocity_disturbance: the x/y velocity rows' bound wind + leak (kappa T/m) + T thrust_drift.
    """

    hold_period: float
    crackle: float
    thrust_drift: float
    ratio_drift: float
    ratio_jerk: float
    geometry_rate: float
    velocity_disturbance: float

    def covers(self, other: HoldAllowance) -> bool:
        """True when every drift bound of ``other`` is at most this one's."""
        return (
            other.thrust_drift <= self.thrust_drift
            and other.ratio_drift <= self.ratio_drift
            and other.velocity_disturbance <= self.velocity_disturbance
        )

    @staticmethod
    def from_json(data: dict) -> HoldAllowance:
        """The inverse of :meth:`to_json` (KeyError, TypeError or ValueError when bad)."""
        names = HoldAllowance.__dataclass_fields__
        if set(data) != set(names):
            raise KeyError(sorted(set(data) ^ set(names))[0])
        values = {k: float(data[k]) for k in names}
        if any(not math.isfinite(v) or v < 0 for v in values.values()):
            raise ValueError("hold allowance values must be finite and non-negative")
        return HoldAllowance(**values)

    def to_json(self) -> dict[str, float]:
        """As a JSON object (``notes.hold_allowance``)."""
        return {name: float(getattr(self, name)) for name in self.__dataclass_fields__}


class HoldInfeasibleError(ValueError):
    """The hold's drift outgrows its own bound (h c1 >= 1): no allowance at this period."""


def _geometry(W, T, rho1, rpp_axis, omega, law: RateLawParameters, yaw_torque: float):
    """Bound of |r'''|_2 under a held torque (module docstring) for |r''_i| <= rpp_axis."""
    rpp = math.sqrt(2.0) * rpp_axis
    dw_xy = rpp + 2.0 * rho1 * W + omega * W
    dw_z = (yaw_torque + abs(law.Iy - law.Ix) * W * W / 2.0) / law.Iz
    inertia = abs(law.Iz - law.Iy) / law.Ix + abs(law.Ix - law.Iz) / law.Iy
    ddw = inertia * (dw_xy * omega + W * dw_z)
    q_xy = dw_xy + omega * W
    body = W**3 + omega * q_xy + ddw + omega * dw_xy + W * dw_z
    tilt = 2.0 * T * T
    c_ddot = W * W + 2.0 * T * rpp_axis + 3.0 * rho1 * rho1
    return (1.0 + tilt) ** 1.5 * body + 3.0 * c_ddot * W + 3.0 * rho1 * rpp


def hold_allowance(
    *,
    hold_period: float,
    crackle: float,
    acceleration: float,
    jerk: float,
    snap: float,
    rate_limit: float,
    thrust_deviation: float,
    wind: float,
    law: RateLawParameters,
    budget: RotorBudget,
    xy: BlockRates,
    z: BlockRates,
    leak: float | None = None,
) -> HoldAllowance:
    """The drift bounds of a hold of ``hold_period`` s on the set the arguments describe.

    Args:
        acceleration, jerk, snap, crackle: per-axis reference bounds (SI).
        rate_limit: beta, the set's |e9|, |e10| bound, 1/s.
        thrust_deviation: kappa, N.  wind: m/s^2.
        budget: the set's :class:`~drake_codesign.control.flat_rate.RotorBudget`.
        xy: the worse of the x and y blocks' :class:`BlockRates` (each entry the max).
        z: the z block's.
        leak: the x/y velocity rows' bound of the thrust feedback leaking through the
            tilt, m/s^2 (:func:`~drake_codesign.control.flat_rate.thrust_leak`); None:
            kappa T / m (its "tilt" model).

    Raises:
        HoldInfeasibleError: the drift's self-amplification h c1 reaches 1.
    """
    h, m, omega = hold_period, law.mass, law.yaw_rate_limit
    T, R, D, V = budget.tilt, budget.rate, budget.ratio_acceleration, budget.feedback_limit
    W = math.sqrt(2.0) * (rate_limit + R)
    rho1 = 2.0 * T * (rate_limit + R)
    # Thrust drift: |delta_f'| <= c0 + c1 |delta_f|.
    c0 = budget.thrust_high * rho1 / m + jerk + (z.feedback_rate + z.velocity_gain * wind) / m
    c1 = z.velocity_gain / m
    if h * c1 >= 1.0:
        raise HoldInfeasibleError(f"thrust drift: h |K_z,2| / m = {h * c1:.3g} >= 1")
    thrust = h * c0 / (1.0 - h * c1) * _ROUND_UP
    leak = thrust_deviation * T / m if leak is None else leak
    d_vel = (wind + leak + T * thrust) * _ROUND_UP
    # Ratio drift: |w'| <= g0 + g1 |w| + rho''' + a + |K_2| d_vel + |K_4| |w|.
    E3 = ratio_jerk_bound(acceleration, jerk, snap, crackle, law.g)
    g0 = _geometry(W, T, rho1, D + V, omega, law, budget.yaw_torque)
    g1 = _geometry(W, T, rho1, D + V + 1.0, omega, law, budget.yaw_torque) - g0
    r0 = g0 + E3 + xy.feedback_rate + xy.velocity_gain * d_vel
    r1 = g1 + xy.input_gain
    if h * r1 >= 1.0:
        raise HoldInfeasibleError(f"ratio drift: h (geometry + |K_4|) = {h * r1:.3g} >= 1")
    ratio = h * r0 / (1.0 - h * r1) * _ROUND_UP
    geometry = _geometry(W, T, rho1, D + V + ratio, omega, law, budget.yaw_torque)
    return HoldAllowance(h, crackle, thrust, ratio, E3, geometry, d_vel)
