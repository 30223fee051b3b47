"""Sampled-data blocks with INTEGRAL action under a bounded-rate wind (issue 12, screening).

The held law of :mod:`.wind_rate` has no integral
action, so a constant wind w leaves the position error at G_1 w (about 6 w / lambda^2).
Here each axis' law carries a discrete-time integral of its position error, updated at
the samples and part of the held law::

    z_{k+1} = z_k + h e1_k            (m s; e1 the block's position error at t_k)
    u_k     = K e_k + K_i z_k         (held over [t_k, t_k + h])

The block's state is x = (e, z) (x: e1, e4, e8, e9, z; z block: e3, e6, z). Between
samples z is constant, so the flow over the hold is the held-input flow of the
nilpotent pair A_x = blockdiag(A(gamma), 0), B_x = (B, 0) with the feedback K_x = (K, K_i)
(:class:`IntegralChain`), and the one-hold map is exact::

    x_{k+1} = (Ad_x + Bd_x K_x + L) x_k + (the wind and drift effect, in the e rows only)
    L = h (the z row, the e1 column)  (the integrator's update from the sample)

**Equilibrium.** For a constant wind the closed loop rests at G w with G the fixed point
of that map at the middle gain gamma0 (:func:`integral_offset`): z stationary needs e1 = 0,
so **G_1 = 0 exactly**: x/y rest at e8 = -w / gamma0 (the tilt that holds the wind) with
K G = 0, the integral carrying the tilt's feedback (z = K3 w / (gamma0 K_i)); the z block
at e3 = e6 = 0 with K_i z = -m w (the integral cancels the wind). At a gain gamma != gamma0
the same point moves with (A(gamma) - A(gamma0)) G in the velocity row, exactly as in
wind_rate (B does not depend on the gain; the z block has one gain).

Everything else is wind_rate's proof with x in place of e: the set {(x, w): |w| <= W,
(x - G w)' P (x - G w) <= 1} at the samples, the sample-time S-lemma LMI in Q = P^-1 with
K_x fixed over the vertices of the drift box + the two segments (r(h) w_k and G om(h)),
the in-between level of sampled_rate's S-lemma bound on the flow with z held, the
feedback |K_x x| <= V at the samples and the design bounds on the e rows of the
in-between set. Nothing bounds z but the set itself (no anti-windup is needed on it).
``analysis/integral_flat_rate.py`` screens it; no certificate, flight computer or preset
uses it (docs/DESIGN.md, "Integral action").
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from drake_codesign.control.rate_blocks import RateBlock
from drake_codesign.control.sampled_checks import SampledDrift, hold_map

from .wind_rate import (
    WindRateBlock,
    _chain,
    middle_gain,
    velocity_row,
)


@dataclass(frozen=True)
class IntegralChain:
    """A block of rate_axes with its position error's integral z appended (held between
    samples). Duck-types the parts of :class:`RateBlock` the sampled machinery reads.

    Attributes:
        base: the chain without the integral (n states); this chain has n + 1.
    """

    base: RateBlock

    @property
    def name(self) -> str:
        return self.base.name

    @property
    def size(self) -> int:
        """n + 1."""
        return self.base.size + 1

    @property
    def gains(self) -> tuple[float, float]:
        return self.base.gains

    @property
    def feedback_limit(self) -> float:
        return self.base.feedback_limit

    @property
    def state_limits(self) -> tuple[tuple[int, float], ...]:
        """The base chain's design bounds (indices of e; z has none)."""
        return self.base.state_limits

    def augment(self, A: np.ndarray, B: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(A_x (n+1, n+1), B_x (n+1, 1)) of the base pair (A, B): z' = 0 between samples."""
        n = self.base.size
        A_x, B_x = np.zeros((n + 1, n + 1)), np.zeros((n + 1, 1))
        A_x[:n, :n], B_x[:n] = A, B
        return A_x, B_x

    def vertex_matrices(self) -> list[tuple[np.ndarray, np.ndarray]]:
        """(A_x, B_x) at each end of the gain interval (the flow between samples)."""
        return [self.augment(A, B) for A, B in self.base.vertex_matrices()]

    def chain(self, gain: float) -> tuple[np.ndarray, np.ndarray]:
        """(A_x, B_x) at the chain gain ``gain``."""
        return self.augment(*_chain(self.base, gain))

    def update(self, h: float) -> np.ndarray:
        """(n+1, n+1) L: the integrator's step h e1_k into z at the sample."""
        L = np.zeros((self.size, self.size))
        L[-1, 0] = h
        return L

    def one_hold(self, K_x: np.ndarray, gain: float, h: float) -> np.ndarray:
        """(n+1, n+1) the exact closed-loop map x_k -> x_{k+1} at a fixed gain, no wind."""
        Ad, Bd = hold_map(*self.chain(gain), h)
        return Ad + Bd @ np.asarray(K_x, float)[None, :] + self.update(h)


def integral_offset(chain: IntegralChain, K_x: np.ndarray, h: float) -> np.ndarray:
    """(n+1,) G: the fixed point per unit constant wind of the one-hold map at gamma0,
    (I - M0) G = (int_0^h e^{A0 t} dt) e_v. Its position entry is 0 (module docstring)."""
    gain = middle_gain(chain.base)
    A0, _ = chain.chain(gain)
    _, wind_effect = hold_map(A0, velocity_row(chain)[:, None], h)
    M0 = chain.one_hold(K_x, gain, h)
    return np.linalg.solve(np.eye(chain.size) - M0, wind_effect[:, 0])


def integral_pole_gains(block: RateBlock, poles) -> np.ndarray:
    """(n+1,) K_x = (K, K_i) placing the continuous-time poles of the chain with the
    integral z' = e1 at the middle gain g: x/y chains are five integrators in z
    (z^(5) = g u), s^5 + a4 s^4 + ... + a0 with K_x = -(a1/g, a2/g, a3, a4, a0/g); the z
    block (z''' = b u) s^3 + a2 s^2 + a1 s + a0 with K_x = -(a1, a2, a0) / b."""
    a = np.real(np.poly(np.asarray(poles)))[::-1][:-1]  # a0, a1, ...
    gain = middle_gain(block)
    if block.size == 2:
        return -np.array([a[1], a[2], a[0]]) / gain
    return -np.array([a[1] / gain, a[2] / gain, a[3], a[4], a[0] / gain])


class IntegralRateBlock(WindRateBlock):
    """wind_rate's moving-set block on the chain with the integral (module docstring);
    ``block`` is an :class:`IntegralChain`, K (n+1,) = (K, K_i), G (n+1,) with G_1 = 0."""

    @staticmethod
    def of(block: RateBlock, K, wind: float, wind_rate: float, drift: SampledDrift):
        """The integral block of ``block`` at feedback K_x (n+1,)."""
        chain = IntegralChain(block)
        K = np.asarray(K, float)
        G = integral_offset(chain, K, drift.hold_period)
        return IntegralRateBlock(chain, K, G, wind, wind_rate, drift)

    def middle_chain(self) -> np.ndarray:
        return self.block.chain(middle_gain(self.block.base))[0]

    def closed_maps(self, h: float) -> list[tuple[np.ndarray, np.ndarray]]:
        """(A_x, M) per gain vertex, M = Ad_x + Bd_x K_x + L."""
        chain = self.block
        return [(chain.chain(gain)[0], chain.one_hold(self.K, gain, h)) for gain in chain.gains]

    def drift_rows(self) -> tuple[np.ndarray, np.ndarray]:
        """The base chain's drift rows with a zero for z (the integrator is exact)."""
        d0, d1 = self.drift.rows(self.block.base)
        return np.append(d0, 0.0), np.append(d1, 0.0)

    def hold_vertices(self, A: np.ndarray, h: float) -> np.ndarray:
        """wind_rate's vertices without the repeats the zero z entry of the box makes."""
        return np.unique(super().hold_vertices(A, h), axis=0)
