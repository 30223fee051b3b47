"""A polytopic linear model that contains the true trigonometric error dynamics on the set.

On the certified set the attitude error obeys |e7|, |e8| <= alpha (``angle_limit``) and
the thrust feedback |f_t - f_ff| <= kappa (``thrust_deviation``); the synthesis enforces
both. There, every trigonometric term of the error dynamics (module
:mod:`drake_codesign.control.dynamics`) is written *exactly* as a state-dependent gain
times an error, with the gain inside a known interval (sector bounds, mean-value
theorem), plus a bounded additive term. With the controller's feedback
``u_fb = K e`` the true dynamics at any point of the set are therefore::

    de/dt = (A(p) + B(p) K) e + d,   p in a box,   d in a box,

and a quadratic V = e' P e has dV/dt <= 0 on {V = 1} for all of them iff it does at
every vertex (p_i, d_j): dV/dt is affine in (p, d) (no products p d occur). That is
what makes the certificate a proof for the true dynamics, not for a Taylor model.

Paper mode (e7 = phi, e8 = theta, a the planned acceleration). The controller's thrust is
``f = m g (1 + (e7^2 + e8^2)/2) + k_t`` (the fixed quadratic term compensates the tilt
loss of vertical thrust, so k has degree 2); on the set f in [f_lo, f_hi] =
[m g - kappa, m g (1 + alpha^2) + kappa] and::

    de4 = (f/m) cos(e7) sin(e8) - a_x = mu e8 - a_x,
          mu in [(f_lo/m) cos(alpha) sinc(alpha), f_hi/m]
    de5 = -(f/m) sin(e7) - a_y = -nu e7 - a_y,  nu in [(f_lo/m) sinc(alpha), f_hi/m]
    de6 = (f/m) cos(e7) cos(e8) - g - a_z = rho k_t/m + g r - a_z,  rho in [cos(alpha)^2, 1],
          r = cos(e7) cos(e8) (1 + u + v) - 1 in [-3 (alpha^2/2)^2, 0]  (u, v = e7^2/2, e8^2/2)

The bound on r: with cos(x) in [1 - x^2/2, 1 - x^2/2 + x^4/24], the lower end is
(1-u)(1-v)(1+u+v) - 1 = -(u^2 + uv + v^2) + uv(u + v) >= -3 (alpha^2/2)^2, and
cos(x)(1 + x^2/2) <= 1 - 5x^4/24 + x^6/48 <= 1 gives r <= 0. The term g r is an
additive disturbance.

Improved mode has the per-axis model only (:mod:`drake_codesign.control.synthesis.axes`);
its reference ranges are here (:func:`reference_ranges`, :func:`improved_feedback_limits`):
gamma = f_ref/m = |a + g e_z| in [g - a_max, sqrt(2 a_max^2 + (g + a_max)^2)], the
reference angles |phi_ref|, |theta_ref| <= beta = atan(a_max / (g - a_max)). The
feed-forward rates are bounded by |dtheta_ref| <= sqrt(2) j_max / (g - a_max) and
|dphi_ref| <= j_max / (g - a_max) + sqrt(2) a_max j_max / (g - a_max)^2 (Cauchy-Schwarz
on the formulas of :func:`drake_codesign.control.dynamics.reference_attitude_rates`);
they use part of the u_x, u_y range, the feedback gets the rest.
"""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from drake_codesign.control.modes import MODES
from drake_codesign.control.synthesis.settings import SynthesisSettings

N_ERRORS = 8
N_INPUTS = 3


@dataclass(frozen=True)
class UncertainLinearModel:
    """de/dt = (A_i + B_i K) e + d_j for some vertex model i and disturbance vertex j.

    Attributes:
        A: (n_models, 8, 8) open-loop vertex matrices.
        B: (n_models, 8, 3) vertex input matrices of the feedback u_fb = [k_t, k_x, k_y].
        disturbances: (n_disturbances, 8) disturbance vertices. When the disturbance box is
            symmetric only one of each pair +-d is kept: for an ellipsoid centred at 0 the
            conditions at d and -d are the same (substitute e -> -e).
        feedback_limits: (3,) the certified set must keep |k_t|, |k_x|, |k_y| below these
            (N, N m, N m), so that the inputs with feed-forward stay within the input bounds.
        angle_limit: the set must keep |e7|, |e8| below this, rad.
        thrust_feedforward: paper mode: the hover thrust m g, N, of the feed-forward
            m g (1 + (e7^2 + e8^2)/2) (improved: 0, the feed-forward is the reference thrust).
        feedforward_rate_bounds: (2,) bounds of |dphi_ref|, |dtheta_ref|, rad/s.
        notes: how every interval was obtained, with its numbers.
    """

    A: np.ndarray
    B: np.ndarray
    disturbances: np.ndarray
    feedback_limits: np.ndarray
    angle_limit: float
    thrust_feedforward: float
    feedforward_rate_bounds: np.ndarray
    notes: dict[str, Any] = field(default_factory=dict)

    @property
    def n_vertices(self) -> int:
        """Number of (model, disturbance) vertex pairs the conditions are imposed at."""
        return self.A.shape[0] * self.disturbances.shape[0]


class InconsistentLimitsError(ValueError):
    """The settings' limits leave no room for a controller (e.g. feed-forward > input bound)."""


def build_model(settings: SynthesisSettings) -> UncertainLinearModel:
    """The polytopic model of the module docstring for ``settings``.

    With ``settings.model == "hover"`` only the hover linearization is kept (one vertex
    model: mu = nu = gamma = g, rho = 1, no cross terms) and the disturbance box grows by
    ``settings.allowance`` per axis; that model is not a proof for the true dynamics.
    """
    if settings.model not in ("sector", "hover"):
        raise ValueError(
            f"model {settings.model!r} has no one-ellipsoid form "
            "(use drake_codesign.control.synthesis.assemble.synthesize_certificate)"
        )
    if settings.model not in MODES[settings.mode].models:
        raise ValueError(f"mode {settings.mode!r} has no {settings.model} model")
    model = _paper_model(settings)  # the one mode that offers one
    return _hover_model(model, settings) if settings.model == "hover" else model


def _hover_model(model: UncertainLinearModel, s: SynthesisSettings) -> UncertainLinearModel:
    A, B = _base_matrices()
    A[3, 7], A[4, 6] = s.g, -s.g
    B[5, 0], B[6, 1], B[7, 2] = 1.0 / s.mass, 1.0 / s.Ix, 1.0 / s.Iy
    box = model.notes["hover_disturbance_box"]
    lower = np.asarray(box["lower"]) - s.allowance
    upper = np.asarray(box["upper"]) + s.allowance
    notes = dict(model.notes)
    notes["model"] = "hover linearization, disturbance box widened by the allowance"
    notes["disturbance_box"] = {"lower": lower.tolist(), "upper": upper.tolist()}
    for key in ("sector_intervals", "cross_term_bound_x", "hover_disturbance_box"):
        notes.pop(key, None)
    notes["allowance"] = s.allowance
    return UncertainLinearModel(
        A[None],
        B[None],
        _disturbance_vertices(lower, upper),
        model.feedback_limits,
        model.angle_limit,
        model.thrust_feedforward,
        model.feedforward_rate_bounds,
        notes,
    )


def _base_matrices() -> tuple[np.ndarray, np.ndarray]:
    A = np.zeros((N_ERRORS, N_ERRORS))
    A[0:3, 3:6] = np.eye(3)
    return A, np.zeros((N_ERRORS, N_INPUTS))


def _vertex_models(intervals: dict[str, tuple[float, float]], fill) -> tuple:
    names = list(intervals)
    As, Bs = [], []
    for values in itertools.product(*(intervals[name] for name in names)):
        A, B = _base_matrices()
        fill(A, B, dict(zip(names, values, strict=True)))
        As.append(A)
        Bs.append(B)
    return np.array(As), np.array(Bs)


def _disturbance_vertices(lower: np.ndarray, upper: np.ndarray) -> np.ndarray:
    """Vertices of the box [lower, upper] in the velocity rows (3,), as (n, 8) vectors."""
    corners = np.array(list(itertools.product(*zip(lower, upper, strict=True))))
    if np.allclose(lower, -upper):
        # Keep one of each antipodal pair: the first component's sign fixed.
        corners = corners[corners[:, 0] >= 0] if upper[0] > 0 else corners[: len(corners) // 2]
    vectors = np.zeros((len(corners), N_ERRORS))
    vectors[:, 3:6] = corners
    return vectors


def _feedback_limit(lower: float, upper: float, feedforward_bound: float) -> float:
    """Largest c with [-c, c] + [-ff, ff] inside [lower, upper]."""
    return min(upper - feedforward_bound, -lower - feedforward_bound)


def _paper_model(s: SynthesisSettings) -> UncertainLinearModel:
    alpha, kappa, m = s.angle_limit, s.thrust_deviation, s.mass
    hover = m * s.g
    f_lo, f_hi = hover - kappa, hover * (1.0 + alpha**2) + kappa
    if f_lo < s.input_lower[0] or f_hi > s.input_upper[0] or f_lo <= 0:
        raise InconsistentLimitsError(
            f"thrust [{f_lo:.3g}, {f_hi:.3g}] N on the set leaves the input bounds "
            f"[{s.input_lower[0]:g}, "
            f"{s.input_upper[0]:g}] or reaches 0"
        )
    sinc = math.sin(alpha) / alpha
    intervals = {
        "mu": ((f_lo / m) * math.cos(alpha) * sinc, f_hi / m),
        "nu": ((f_lo / m) * sinc, f_hi / m),
        "rho": (math.cos(alpha) ** 2, 1.0),
    }

    def fill(A, B, p):
        A[3, 7] = p["mu"]
        A[4, 6] = -p["nu"]
        B[5, 0] = p["rho"] / m
        B[6, 1] = 1.0 / s.Ix
        B[7, 2] = 1.0 / s.Iy

    As, Bs = _vertex_models(intervals, fill)
    gravity_loss = s.g * 3.0 * (alpha**2 / 2.0) ** 2
    a = s.acceleration + s.wind  # both enter additively: de_v = ... - a_ref + w
    lower = np.array([-a, -a, -a - gravity_loss])
    upper = np.array([a, a, a])
    limits = np.array(
        [
            kappa,
            _feedback_limit(s.input_lower[1], s.input_upper[1], 0.0),
            _feedback_limit(s.input_lower[2], s.input_upper[2], 0.0),
        ]
    )
    notes = {
        "sector_intervals": {name: list(bounds) for name, bounds in intervals.items()},
        "disturbance_box": {"lower": lower.tolist(), "upper": upper.tolist()},
        "hover_disturbance_box": {"lower": lower.tolist(), "upper": upper.tolist()},
        "gravity_loss_bound": gravity_loss,
        "thrust_range_on_set": [f_lo, f_hi],
    }
    return UncertainLinearModel(
        As, Bs, _disturbance_vertices(lower, upper), limits, alpha, hover, np.zeros(2), notes
    )


def reference_ranges(s: SynthesisSettings) -> dict[str, float]:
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


def improved_feedback_limits(s: SynthesisSettings) -> tuple[dict[str, float], np.ndarray]:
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
            _feedback_limit(s.input_lower[1], s.input_upper[1], s.Ix * ranges["phi_rate"]),
            _feedback_limit(s.input_lower[2], s.input_upper[2], s.Iy * ranges["theta_rate"]),
        ]
    )
    if np.any(limits <= 0):
        raise InconsistentLimitsError(
            "the attitude feed-forward alone can exceed the u_x/u_y bounds at this jerk limit"
        )
    return ranges, limits
