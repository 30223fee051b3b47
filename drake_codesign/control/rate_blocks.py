"""The flat-rate per-axis blocks and their numpy re-check: solver-free.

The blocks of :mod:`drake_codesign.control.flat_rate` (the rates are states, the torques
the inputs)::

    x: (e1, e4, e8, e9),  de1 = e4, de4 = gamma e8 + d, de8 = e9, de9 = v_y
    y: (e2, e5, e7, e10), de2 = e5, de5 = -gamma e7 + d, de7 = e10, de10 = v_x
    z: (e3, e6),          de3 = e6, de6 = k_t / m + d_z

with gamma in [g - a, g + a], |d| <= wind + kappa T / m, |d_z| <= wind (with
``thrust_leak`` "split": gamma in [g - a - kappa/m, g + a + kappa/m] and |d| <=
wind + kappa (a / (g - a)) / m, :func:`~drake_codesign.control.flat_rate.thrust_leak`).
Each block gets a quadratic V_k = e' P e and a linear feedback K e; the set is
{max(V_x, V_y, V_z) <= 1}.

With a hold period the blocks also carry the proven inter-sample allowance of the
sample-and-hold (:mod:`drake_codesign.control.hold_allowance`): |d| grows by tilt *
thrust_drift, |d_z| by thrust_drift, and the x/y chains get a second disturbance
|w| <= ratio_drift in their last row (de9 = v_y + w).

:func:`recheck` is the numpy re-check of a solved block's conditions; the synthesis
(:mod:`drake_codesign.control.synthesis.rate_axes`) keeps only solutions that pass it, and
:mod:`drake_codesign.control.verify_rate` re-runs it on a shipped certificate. Everything
here takes the limits as a :class:`RateLimits`; a
:class:`~drake_codesign.control.synthesis.settings.SynthesisSettings` has the same fields
under the same names, so the synthesis passes its settings.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from drake_codesign.control.axis_blocks import ellipsoid_margin
from drake_codesign.control.flat_rate import (
    RateLawParameters,
    RotorBudget,
    rotor_budget,
    thrust_leak,
)
from drake_codesign.control.hold_allowance import BlockRates, HoldAllowance, hold_allowance
from drake_codesign.errors import InconsistentLimitsError

#: upper bounds of the inputs [f_t (N), u_x, u_y (N m)]: the team's fixed choice (f_t up
#: to 2 m g; :class:`~drake_codesign.control.synthesis.settings.SynthesisSettings`' default).
INPUT_UPPER = (9.81, 1.0, 1.0)


@dataclass(frozen=True)
class RateLimits:
    """The limits the flat-rate blocks are built from (the fields of
    :class:`~drake_codesign.control.synthesis.settings.SynthesisSettings` they read, same
    names, same units; see its docstring for each).

    Attributes:
        acceleration (m/s^2), jerk (m/s^3), snap (m/s^4): per-axis reference bounds.
        wind: per-axis wind acceleration bound, m/s^2.
        mass (kg), Ix, Iy (kg m^2), g (m/s^2): the rigid body.
        angle_limit: |e7|, |e8| bound (ratios, no unit).  rate_limit: |e9|, |e10|, 1/s.
        thrust_deviation: |k_t| bound, N.
        thrust_leak: ``"tilt"`` or ``"split"``
            (:func:`~drake_codesign.control.flat_rate.thrust_leak`).
        hold_period: s, or None.  crackle: m/s^5, or None.
        input_upper: (3,) upper input bounds; only the thrust f_t (N) is read (the cap
            the budget's thrust range must stay under).
        law: the vehicle (rigid body, rotors) and yaw hold the budget is about, e.g. a
            certificate's ``notes.rate_law``; None: :class:`RateLawParameters`' defaults
            with this rigid body (what the synthesis builds). Its mass, Ix, Iy, g must be
            the fields above.
    """

    acceleration: float
    jerk: float | None
    snap: float | None
    wind: float
    mass: float
    Ix: float
    Iy: float
    g: float
    angle_limit: float
    rate_limit: float
    thrust_deviation: float
    thrust_leak: str = "tilt"
    hold_period: float | None = None
    crackle: float | None = None
    input_upper: tuple[float, float, float] = INPUT_UPPER
    law: RateLawParameters | None = None


@dataclass(frozen=True)
class RateBlock:
    """One axis chain: de = (A + B K) e + d, the gain in an interval, |d| <= disturbance.

    Attributes:
        name: ``"x"``, ``"y"`` or ``"z"``.
        indices: the block's components of e1..e10 (0-based), chain order
            [position, velocity(, ratio, ratio rate)].
        output: the controller output it drives (0 k_t, 1 v_x, 2 v_y).
        gains: (2,) interval of the chain gain: velocity row of A (x/y, 1/s^2) or the input
            gain (z, 1/kg).
        disturbance: bound of the additive term in the velocity row, m/s^2.
        feedback_limit: |K e| must stay below this on the block's ellipsoid (N or 1/s^2).
        state_limits: (index in the block, bound) pairs: |e_i| <= bound on the ellipsoid.
        input_disturbance: x/y: bound of the additive term in the last row (the hold's
            ratio drift, 1/s^2); 0: none.
    """

    name: str
    indices: tuple[int, ...]
    output: int
    gains: tuple[float, float]
    disturbance: float
    feedback_limit: float
    state_limits: tuple[tuple[int, float], ...]
    input_disturbance: float = 0.0

    @property
    def size(self) -> int:
        """Number of states (4 for x/y, 2 for z)."""
        return len(self.indices)

    def vertex_matrices(self) -> list[tuple[np.ndarray, np.ndarray]]:
        """(A (n, n), B (n, 1)) at each end of the gain interval."""
        vertices = []
        for gain in self.gains:
            A = np.zeros((self.size, self.size))
            B = np.zeros((self.size, 1))
            A[0, 1] = 1.0
            if self.size == 2:
                B[1, 0] = gain
            else:
                A[1, 2] = gain
                A[2, 3] = 1.0
                B[3, 0] = 1.0
            vertices.append((A, B))
        return vertices

    def disturbance_vertices(self) -> list[np.ndarray]:
        """(n,) vertices of the disturbance box up to sign: velocity row d_v and, with an
        input disturbance d_u, (d_v, +d_u) and (d_v, -d_u) in (velocity, last) rows."""
        d = np.zeros(self.size)
        d[1] = self.disturbance
        if self.input_disturbance == 0.0 or self.size < 4:
            return [d]
        vertices = []
        for sign in (1.0, -1.0):
            v = d.copy()
            v[3] = sign * self.input_disturbance
            vertices.append(v)
        return vertices


def law_parameters(limits: RateLimits) -> RateLawParameters:
    """The rate law's constants for ``limits``: its ``law`` when it names one, else the rigid
    body from ``limits`` with the rotors and yaw hold of
    :class:`~drake_codesign.control.flat_rate.RateLawParameters`' defaults, which are
    :class:`~drake_codesign.systems.parameters.QuadrotorParameters`' (settings of the
    synthesis have no ``law``: the synthesis is for the default rotors).

    Raises:
        InconsistentLimitsError: ``limits.law``'s mass, Ix, Iy or g differ from ``limits``'.
    """
    law = getattr(limits, "law", None)
    if law is None:
        return RateLawParameters(mass=limits.mass, Ix=limits.Ix, Iy=limits.Iy, g=limits.g)
    if (law.mass, law.Ix, law.Iy, law.g) != (limits.mass, limits.Ix, limits.Iy, limits.g):
        raise InconsistentLimitsError("the rate law's mass, Ix, Iy, g differ from the limits'")
    return law


def budget(limits: RateLimits) -> RotorBudget:
    """The rotor budget of ``limits`` (:func:`~drake_codesign.control.flat_rate.rotor_budget`).

    Raises:
        InconsistentLimitsError: no snap/jerk bound, or the rotors leave no feedback.
    """
    s = limits
    if s.jerk is None or s.snap is None:
        raise InconsistentLimitsError("flat-rate mode needs jerk and snap bounds")
    result = rotor_budget(
        s.acceleration, s.jerk, s.snap, s.angle_limit, s.rate_limit, s.thrust_deviation,
        law_parameters(s),
    )  # fmt: skip
    if result.feedback_limit <= 0:
        raise InconsistentLimitsError(
            f"the rotors leave no torque for the feedback at these limits (feed-forward and "
            f"rate terms need more than the {result.torque:.3g} N m every rotor can give at "
            f"thrust {result.thrust_low:.3g}..{result.thrust_high:.3g} N)"
        )
    if result.thrust_high > s.input_upper[0]:
        raise InconsistentLimitsError(
            f"thrust on the set up to {result.thrust_high:.3g} N exceeds {s.input_upper[0]:g} N"
        )
    return result


def xy_leak(limits: RateLimits) -> tuple[float, float]:
    """(disturbance m/s^2, gain widening 1/s^2) of the thrust leak in the x/y chains of
    ``limits`` (:func:`~drake_codesign.control.flat_rate.thrust_leak`)."""
    s = limits
    return thrust_leak(s.acceleration, s.angle_limit, s.thrust_deviation, s.mass, s.g,
                       s.thrust_leak)  # fmt: skip


def rate_blocks(
    limits: RateLimits, allowance: HoldAllowance | None = None
) -> tuple[RateBlock, RateBlock, RateBlock]:
    """The x, y, z blocks of ``limits`` (module docstring), carrying ``allowance``."""
    s = limits
    rotors = budget(s)
    leak, widening = xy_leak(s)
    low, high = s.g - s.acceleration - widening, s.g + s.acceleration + widening
    V = rotors.feedback_limit
    state_limits = ((2, s.angle_limit), (3, s.rate_limit))
    d_xy, d_z, d_u = s.wind + leak, s.wind, 0.0
    if allowance is not None:
        d_xy = max(d_xy, allowance.velocity_disturbance)
        d_z = s.wind + allowance.thrust_drift
        d_u = allowance.ratio_drift
    x = RateBlock("x", (0, 3, 7, 8), 2, (low, high), d_xy, V, state_limits, d_u)
    y = RateBlock("y", (1, 4, 6, 9), 1, (-high, -low), d_xy, V, state_limits, d_u)
    z = RateBlock("z", (2, 5), 0, (1.0 / s.mass, 1.0 / s.mass), d_z, s.thrust_deviation, ())
    return x, y, z


def allowance_of(
    limits: RateLimits,
    blocks: tuple[RateBlock, RateBlock, RateBlock],
    P,
    K,
    rates: tuple[BlockRates, BlockRates, BlockRates] | None = None,
) -> HoldAllowance:
    """The hold allowance of solved blocks (P, K: one (n, n) and (n,) per block), or of
    given ``rates`` (x, y, z).

    Raises:
        HoldInfeasibleError: the drift outgrows its bound at this hold period.
    """
    s = limits
    if rates is None:
        rates = tuple(BlockRates.of(b, p, k) for b, p, k in zip(blocks, P, K, strict=True))
    x, y, z = rates
    xy = BlockRates(*(max(a, b) for a, b in zip(
        (x.feedback_rate, x.velocity_gain, x.input_gain),
        (y.feedback_rate, y.velocity_gain, y.input_gain), strict=True)))  # fmt: skip
    return hold_allowance(
        hold_period=s.hold_period, crackle=s.crackle, acceleration=s.acceleration,
        jerk=s.jerk, snap=s.snap, rate_limit=s.rate_limit,
        thrust_deviation=s.thrust_deviation, wind=s.wind, law=law_parameters(s),
        budget=budget(s), xy=xy, z=z, leak=xy_leak(s)[0],
    )  # fmt: skip


def recheck(block: RateBlock, P: np.ndarray, K: np.ndarray) -> float:
    """Worst margin of every condition of (P, K), numpy only (>= 0: all hold).

    :func:`~drake_codesign.control.axis_blocks.ellipsoid_margin` with the feedback bound,
    every state bound and invariance at each (gain, disturbance) vertex.
    """
    vertices = [(A, B, d) for A, B in block.vertex_matrices() for d in block.disturbance_vertices()]
    return ellipsoid_margin(P, K, block.feedback_limit, block.state_limits, vertices)
