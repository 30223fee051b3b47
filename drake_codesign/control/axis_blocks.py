"""The per-axis blocks of the 8-state modes (improved, flat) and their numpy re-check:
solver-free: one ellipsoid per axis, the couplings as proven bounds.

Improved mode (errors against the reference attitude, exact feed-forward; flat mode's
exact chains are :func:`flat_blocks`, :mod:`drake_codesign.control.flat`). The
certified set is the product ``{V_x <= 1} x {V_y <= 1} x {V_z <= 1}`` of three
ellipsoids, i.e. ``{max(V_x, V_y, V_z) <= 1}``, in the axis blocks

* x: (e1, e4, e8) driven by k_y (de8 = k_y / Iy, exact),
* y: (e2, e5, e7) driven by k_x (de7 = k_x / Ix, exact),
* z: (e3, e6) driven by the thrust feedback k_t.

On the product set |e7|, |e8| <= alpha (``angle_limit``) and |k_t| <= kappa
(``thrust_deviation``); every block's synthesis enforces its share of these, so they hold
wherever the set holds. With the reference ranges of
:func:`reference_ranges` (gamma = f_ref/m in
[gamma_lo, gamma_hi], |phi_ref|, |theta_ref| <= beta) the true angles Phi = phi_ref + e7,
Theta = theta_ref + e8 stay within B = beta + alpha < pi/2, and the true trigonometric
error dynamics (:func:`drake_codesign.control.dynamics.error_derivative`) are, exactly::

    de4 = gamma cos(Phi) (sin(Theta) - sin(theta_ref))    = g_x e8,
              g_x = gamma cos(Phi) cos(xi) in [gamma_lo cos(B)^2, gamma_hi]  (mean value)
        + gamma sin(theta_ref) (cos(Phi) - cos(phi_ref))  |.| <= gamma_hi sin(beta) sin(B) alpha
        + (k_t/m) cos(Phi) sin(Theta) + w_x               |.| <= kappa sin(B) / m + w
    de5 = -gamma (sin(Phi) - sin(phi_ref))                = g_y e7,
              g_y = -gamma cos(zeta) in [-gamma_hi, -gamma_lo cos(B)]
        - (k_t/m) sin(Phi) + w_y                          |.| <= kappa sin(B) / m + w
    de6 = (k_t/m) cos(Phi) cos(Theta)                     = rho k_t / m, rho in [cos(B)^2, 1]
        + gamma (cos(Phi) cos(Theta) - cos(phi_ref) cos(theta_ref))   |.| <= gamma_hi c_z
        + w_z                                             |.| <= w

with c_z the maximum of |cos(Phi) cos(Theta) - cos(phi_ref) cos(theta_ref)| over the box,
computed on a grid and raised by the grid's Lipschitz error (:func:`tilt_loss_bound`).
Each block is then a linear system with one uncertain gain in an interval and one bounded
additive disturbance, and a quadratic V_k is invariant for all of them if its condition
holds at the two gain vertices and the disturbance vertex (the disturbance box is
symmetric and V_k even). At a boundary point of the product set some V_k = 1 while every
other block is inside its ellipsoid, which is where the coupling bounds were proven: the
product set is forward invariant for the true dynamics. That is the proof; every block
is re-checked with numpy (own multipliers) before it is accepted.

Improved mode's reference ranges (:func:`reference_ranges`, :func:`improved_feedback_limits`):
gamma = f_ref/m = |a + g e_z| in [g - a_max, sqrt(2 a_max^2 + (g + a_max)^2)], the
reference angles |phi_ref|, |theta_ref| <= beta = atan(a_max / (g - a_max)). The
feed-forward rates are bounded by |dtheta_ref| <= sqrt(2) j_max / (g - a_max) and
|dphi_ref| <= j_max / (g - a_max) + sqrt(2) a_max j_max / (g - a_max)^2 (Cauchy-Schwarz
on the formulas of :func:`drake_codesign.control.dynamics.reference_attitude_rates`);
they use part of the u_x, u_y range, the feedback gets the rest.

:func:`recheck` is the numpy re-check of a solved block's conditions; the synthesis
(:mod:`drake_codesign.control.synthesis.axes`, one SOS program per block) keeps only
solutions that pass it, and :mod:`drake_codesign.control.verify_axes` re-runs it on a
shipped certificate. Everything here takes the limits as an :class:`AxisLimits`; a
:class:`~drake_codesign.control.synthesis.settings.SynthesisSettings` has the same fields
under the same names, so the synthesis passes its settings.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from drake_codesign.control import flat
from drake_codesign.control.certificate import CONTROLLER_OUTPUTS
from drake_codesign.control.multiplier_search import golden_section_argmax
from drake_codesign.errors import InconsistentLimitsError


@dataclass(frozen=True)
class AxisLimits:
    """The limits the 8-state per-axis blocks are built from (the fields of
    :class:`~drake_codesign.control.synthesis.settings.SynthesisSettings` they read, same
    names, same units; see its docstring for each).

    Attributes:
        mode: ``"improved"`` or ``"flat"``.
        acceleration (m/s^2), jerk (m/s^3 or None: 0): per-axis reference bounds.
        wind: per-axis wind acceleration bound, m/s^2.
        input_lower, input_upper: (3,) bounds of [f_t (N), u_x, u_y (N m)].
        mass (kg), Ix, Iy (kg m^2), g (m/s^2): the vehicle.
        angle_limit: |e7|, |e8| bound on the set (rad; flat: ratios, no unit).
        thrust_deviation: |k_t| bound on the set, N.
    """

    mode: str
    acceleration: float
    jerk: float | None
    wind: float
    input_lower: tuple[float, float, float]
    input_upper: tuple[float, float, float]
    mass: float
    Ix: float
    Iy: float
    g: float
    angle_limit: float
    thrust_deviation: float


@dataclass(frozen=True)
class AxisBlock:
    """One axis: de = (A + B K) e + d, gain in an interval, |d| <= disturbance.

    Attributes:
        name: ``"x"``, ``"y"`` or ``"z"``.
        indices: the error components (indices into e1..e8, 0-based) of the block, in the
            order [position, velocity(, attitude)].
        output: the controller output it drives (0 thrust, 1 u_x, 2 u_y).
        gains: (2,) the interval of the uncertain gain (velocity row of A for x/y, input
            gain for z), 1/s^2 for x/y and 1/kg for z.
        disturbance: bound of the additive term in the velocity row, m/s^2.
        feedback_limit: |K e| on the block's ellipsoid must stay below this (N or N m).
        angle_limit: |attitude error| on the ellipsoid must stay below this, rad; None: z.
        input_gain: x/y: de_attitude = input_gain k (1/Iy, 1/Ix, 1/(kg m^2); flat mode: 1, k
            is then the ratio rate v, 1/s); z: unused (0).
    """

    name: str
    indices: tuple[int, ...]
    output: int
    gains: tuple[float, float]
    disturbance: float
    feedback_limit: float
    angle_limit: float | None
    input_gain: float

    @property
    def size(self) -> int:
        """Number of states of the block (3 for x/y, 2 for z)."""
        return len(self.indices)

    def vertex_matrices(self) -> list[tuple[np.ndarray, np.ndarray]]:
        """(A, B) of the block at each end of the gain interval: A (n, n), B (n, 1)."""
        vertices = []
        for gain in self.gains:
            A = np.zeros((self.size, self.size))
            A[0, 1] = 1.0
            B = np.zeros((self.size, 1))
            if self.angle_limit is None:  # z: de6 = gain k_t
                B[1, 0] = gain
            else:
                A[1, 2] = gain
                B[2, 0] = self.input_gain
            vertices.append((A, B))
        return vertices

    def disturbance_vector(self) -> np.ndarray:
        """(n,) the disturbance vertex (velocity row; -d gives the same condition)."""
        d = np.zeros(self.size)
        d[1] = self.disturbance
        return d


def tilt_loss_bound(beta: float, alpha: float, n: int = 401) -> float:
    """Rigorous max of |cos(Phi) cos(Theta) - cos(p) cos(q)| over |p|, |q| <= beta and
    |Phi - p|, |Theta - q| <= alpha (beta + alpha < pi/2).

    By symmetry p, q in [0, beta]. For fixed (p, q) the inner maximum is exact: cos(Phi)
    ranges over [cos(p + alpha), c(p)] with c(p) = 1 if p <= alpha else cos(p - alpha)
    (cos is even and decreasing on [0, pi/2]), so cos(Phi) cos(Theta) ranges over
    [cos(p + alpha) cos(q + alpha), c(p) c(q)] (both factors positive). The outer maximum
    is taken on an n x n grid and raised by the grid's Lipschitz error: the inner maximum
    has partial derivatives of size at most 2 sin(beta + alpha) in p and q.
    """
    p = np.linspace(0.0, beta, n)
    low = np.cos(p + alpha)
    high = np.where(p <= alpha, 1.0, np.cos(p - alpha))
    reference = np.outer(np.cos(p), np.cos(p))
    worst = np.maximum(reference - np.outer(low, low), np.outer(high, high) - reference)
    h = beta / (n - 1)
    lipschitz_error = 2.0 * (2.0 * math.sin(beta + alpha)) * h / 2.0
    return float(worst.max() + lipschitz_error)


def axis_blocks(settings: AxisLimits) -> tuple[AxisBlock, AxisBlock, AxisBlock]:
    """The x, y, z blocks for ``settings``: improved mode as in the module docstring
    (:func:`improved_blocks`), flat mode as in :mod:`drake_codesign.control.flat`
    (:func:`flat_blocks`)."""
    blocks = {"improved": improved_blocks, "flat": flat_blocks}.get(settings.mode)
    if blocks is None:
        raise InconsistentLimitsError("the per-axis model needs mode 'improved' or 'flat'")
    return blocks(settings)


def improved_blocks(s: AxisLimits) -> tuple[AxisBlock, AxisBlock, AxisBlock]:
    """Improved mode's x, y, z blocks (the module docstring)."""
    alpha, kappa, m, w = s.angle_limit, s.thrust_deviation, s.mass, s.wind
    ranges, (_, c_x, c_y) = improved_feedback_limits(s)
    gamma_lo, gamma_hi, beta = ranges["gamma_lo"], ranges["gamma_hi"], ranges["beta"]
    big = beta + alpha
    leak = kappa * math.sin(big) / m
    cos_big = math.cos(big)
    x = AxisBlock(
        "x",
        (0, 3, 7),
        2,
        (gamma_lo * cos_big**2, gamma_hi),
        w + gamma_hi * math.sin(beta) * math.sin(big) * alpha + leak,
        c_y,
        alpha,
        1.0 / s.Iy,
    )
    y = AxisBlock(
        "y", (1, 4, 6), 1, (-gamma_hi, -gamma_lo * cos_big), w + leak, c_x, alpha, 1.0 / s.Ix
    )
    z = AxisBlock(
        "z",
        (2, 5),
        0,
        (cos_big**2 / m, 1.0 / m),
        w + gamma_hi * tilt_loss_bound(beta, alpha),
        kappa,
        None,
        0.0,
    )
    return x, y, z


def flat_limits(s: AxisLimits) -> dict[str, float]:
    """Flat mode: the tilt bound T, the feedback limits and the thrust range on the set.

    Returns a dict with ``tilt`` (T), ``limit_x``, ``limit_y`` (|v_x|, |v_y| limits, 1/s),
    ``thrust_low``, ``thrust_high`` (N) and ``rate`` (the reference ratio-rate bound, 1/s).

    Raises:
        InconsistentLimitsError: the thrust range leaves the thrust bounds, or the
            feed-forward alone can exceed the u_x/u_y bounds.
    """
    tilt = flat.tilt_ratio_bound(s.acceleration, s.g, s.angle_limit)
    low, high = flat.thrust_range(s.mass, s.acceleration, s.g, s.thrust_deviation, tilt)
    if low < max(s.input_lower[0], 0.0) or high > s.input_upper[0]:
        raise InconsistentLimitsError(
            f"thrust on the set [{low:.3g}, {high:.3g}] N leaves the thrust bounds "
            f"[{s.input_lower[0]:g}, {s.input_upper[0]:g}]"
        )
    limit_x, limit_y = flat.feedback_limits(
        s.acceleration, s.jerk or 0.0, s.g, tilt, s.input_lower, s.input_upper, s.Ix, s.Iy
    )
    if limit_x <= 0 or limit_y <= 0:
        raise InconsistentLimitsError(
            "the attitude feed-forward alone can exceed the u_x/u_y bounds at this jerk limit"
        )
    return {
        "tilt": tilt,
        "limit_x": limit_x,
        "limit_y": limit_y,
        "thrust_low": low,
        "thrust_high": high,
        "rate": flat.ratio_rate_bound(s.acceleration, s.jerk or 0.0, s.g),
    }


def flat_blocks(s: AxisLimits) -> tuple[AxisBlock, AxisBlock, AxisBlock]:
    """The exact per-axis chains of flat mode (:mod:`drake_codesign.control.flat`).

    x: de4 = gamma_v e8 + leak + w_x, de8 = v_y; y: de5 = -gamma_v e7 + leak + w_y,
    de7 = v_x; z: de6 = k_t/m + w_z; gamma_v in [g - a, g + a], |leak| <= kappa T / m.
    """
    limits = flat_limits(s)
    low, high = s.g - s.acceleration, s.g + s.acceleration
    leak = s.thrust_deviation * limits["tilt"] / s.mass
    x = AxisBlock("x", (0, 3, 7), 2, (low, high), s.wind + leak, limits["limit_y"],
                  s.angle_limit, 1.0)  # fmt: skip
    y = AxisBlock("y", (1, 4, 6), 1, (-high, -low), s.wind + leak, limits["limit_x"],
                  s.angle_limit, 1.0)  # fmt: skip
    z = AxisBlock("z", (2, 5), 0, (1.0 / s.mass, 1.0 / s.mass), s.wind, s.thrust_deviation,
                  None, 0.0)  # fmt: skip
    return x, y, z


def vertex_gram(P: np.ndarray, K: np.ndarray, lam: float, A, B, d) -> np.ndarray:
    """[[-(Acl'P + P Acl) - lam P, -P d], [-d'P, lam]], Acl = A + B K: (n+1, n+1)."""
    closed = A + B @ K[None, :]
    n = P.shape[0]
    M = np.zeros((n + 1, n + 1))
    M[:n, :n] = -(closed.T @ P + P @ closed) - lam * P
    M[:n, n] = M[n, :n] = -P @ d
    M[n, n] = lam
    return M


def set_bound_margins(
    P: np.ndarray,
    K: np.ndarray,
    feedback_limit: float,
    state_limits,
    state_level: float = 1.0,
) -> list[float] | None:
    """The margins of a block's bounds on its ellipsoid {e: e'P e <= 1}, numpy only.

    Args:
        P: (n, n) the ellipsoid's matrix.  K: (n,) the block's feedback row.
        feedback_limit: c of |K e| <= c on the ellipsoid (N, N m or 1/s^2).
        state_limits: (index, bound) pairs: |e_i| <= bound on {e'P e <= state_level}.
        state_level: the level of the set the state bounds are about (1: the ellipsoid).

    Returns:
        [c - sqrt(K P^-1 K'), bound - sqrt(state_level (P^-1)_ii) ...], or None when P is
        not finite and positive definite (no ellipsoid).
    """
    if not np.isfinite(P).all() or not np.linalg.eigvalsh(P)[0] > 0:
        return None
    P_inv = np.linalg.inv(P)
    margins = [feedback_limit - math.sqrt(max(K @ P_inv @ K, 0.0))]
    return margins + [bound - math.sqrt(state_level * P_inv[i, i]) for i, bound in state_limits]


def ellipsoid_margin(
    P: np.ndarray,
    K: np.ndarray,
    feedback_limit: float,
    state_limits,
    vertices,
) -> float:
    """The worst margin of a block's conditions on {e: e'P e <= 1}, numpy only (>= 0: all hold).

    Args:
        P, K, feedback_limit, state_limits: as :func:`set_bound_margins`; P not finite and
            positive definite: -1 (no ellipsoid).
        vertices: (A (n, n), B (n, 1), d (n,)) triples: invariance is checked at each with its
            best multiplier (golden section; the min eigenvalue of :func:`vertex_gram` is
            concave in lam).

    Returns:
        min over :func:`set_bound_margins` and each vertex's min eigenvalue; NaN when one is
        NaN (a NaN margin fails, never drops out).
    """
    margins = set_bound_margins(P, K, feedback_limit, state_limits)
    if margins is None:
        return -1.0
    for A, B, d in vertices:

        def min_eig(lam, A=A, B=B, d=d):
            return np.linalg.eigvalsh(vertex_gram(P, K, lam, A, B, d))[0]

        margins.append(min_eig(golden_section_argmax(min_eig, 0.0, 1e3, 100)))
    return float(np.min(margins))


def recheck(block: AxisBlock, P: np.ndarray, K: np.ndarray) -> float:
    """The worst margin of every condition of (P, K) with numpy alone (>= 0: all hold).

    :func:`ellipsoid_margin` with the block's input bound, its attitude bound
    alpha - sqrt((P^-1)_aa) (x/y) and invariance at each gain vertex.
    """
    d = block.disturbance_vector()
    limits = () if block.angle_limit is None else ((2, block.angle_limit),)
    vertices = [(A, B, d) for A, B in block.vertex_matrices()]
    return ellipsoid_margin(P, K, block.feedback_limit, limits, vertices)


def off_block_gain(K: np.ndarray, blocks) -> str:
    """Why the feedback K (3, n) has a gain the per-axis ``blocks`` (an :class:`AxisBlock` or a
    rate block: ``output``, ``indices``) do not, one between axes, or "" when it has none."""
    inside = np.zeros(K.shape, dtype=bool)
    for b in blocks:
        inside[b.output, list(b.indices)] = True
    for row, i in zip(*np.nonzero((K != 0) & ~inside), strict=True):
        return (
            f"{CONTROLLER_OUTPUTS[row]} has a gain {K[row, i]:.6g} on e{i + 1}, which its "
            "axis block does not contain (the proof's blocks have no feedback between axes)"
        )
    return ""


def symmetric_feedback_limit(lower: float, upper: float, feedforward_bound: float) -> float:
    """Largest c with [-c, c] + [-ff, ff] inside [lower, upper]."""
    return min(upper - feedforward_bound, -lower - feedforward_bound)


def reference_ranges(s: AxisLimits) -> dict[str, float]:
    """Bounds on the reference thrust per mass, reference angles and their rates."""
    a, g = s.acceleration, s.g
    j = s.jerk if s.jerk is not None else 0.0
    low = g - a
    return {
        "gamma_lo": low,
        "gamma_hi": math.sqrt(2.0 * a * a + (g + a) ** 2),
        "beta": math.atan(a / low),
        "phi_rate": j / low + math.sqrt(2.0) * a * j / low**2,
        "theta_rate": math.sqrt(2.0) * j / low,
    }


def improved_feedback_limits(s: AxisLimits) -> tuple[dict[str, float], np.ndarray]:
    """Improved mode: the reference ranges and the limits (3,) of |k_t|, |k_x|, |k_y| (N, N m,
    N m) that keep the inputs, feed-forward included, within their bounds.

    Raises:
        InconsistentLimitsError: the reference tilt plus the angle limit reaches 90 degrees,
            the reference thrust +- thrust_deviation leaves the thrust bounds, or the
            attitude feed-forward alone can exceed the u_x/u_y bounds.
    """
    kappa, m = s.thrust_deviation, s.mass
    ranges = reference_ranges(s)
    gamma_lo, gamma_hi = ranges["gamma_lo"], ranges["gamma_hi"]
    if ranges["beta"] + s.angle_limit >= math.pi / 2:
        raise InconsistentLimitsError("reference tilt plus angle limit reaches 90 degrees")
    if m * gamma_lo - kappa < s.input_lower[0] or m * gamma_hi + kappa > s.input_upper[0]:
        raise InconsistentLimitsError(
            f"reference thrust [{m * gamma_lo:.3g}, {m * gamma_hi:.3g}] N +- {kappa:g} N "
            f"leaves the thrust bounds [{s.input_lower[0]:g}, {s.input_upper[0]:g}]"
        )
    limits = np.array(
        [
            kappa,
            symmetric_feedback_limit(s.input_lower[1], s.input_upper[1], s.Ix * ranges["phi_rate"]),
            symmetric_feedback_limit(
                s.input_lower[2], s.input_upper[2], s.Iy * ranges["theta_rate"]
            ),
        ]
    )
    if np.any(limits <= 0):
        raise InconsistentLimitsError(
            "the attitude feed-forward alone can exceed the u_x/u_y bounds at this jerk limit"
        )
    return ranges, limits
