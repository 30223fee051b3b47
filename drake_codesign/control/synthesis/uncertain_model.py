"""The hover-linearized uncertain model of paper mode, and improved mode's reference ranges.

Paper mode (e7 = phi, e8 = theta, a the planned acceleration), the one-ellipsoid start of
the paper program (:mod:`drake_codesign.control.synthesis.ellipsoid`). The controller's
thrust is ``f = m g (1 + (e7^2 + e8^2)/2) + k_t`` (the fixed quadratic term compensates
the tilt loss of vertical thrust); on the set |e7|, |e8| <= alpha (``angle_limit``) and
|k_t| <= kappa (``thrust_deviation``), so f in [m g - kappa, m g (1 + alpha^2) + kappa],
which must lie inside the thrust bounds. With the feedback ``u_fb = K e`` the model is the
hover linearization plus a disturbance box::

    de/dt = (A + B K) e + d,   d in a box (velocity rows),

A[3, 7] = g, A[4, 6] = -g, B = diag(1/m, 1/Ix, 1/Iy) on the rows of e6..e8, and the box
[-a, a] per axis (a = acceleration + wind), the z row lowered by the tilt loss bound
g 3 (alpha^2/2)^2 (with cos(x) in [1 - x^2/2, 1 - x^2/2 + x^4/24],
cos(e7) cos(e8) (1 + (e7^2 + e8^2)/2) - 1 lies in [-3 (alpha^2/2)^2, 0]), then widened
by ``allowance`` per axis to absorb the neglected nonlinearity. It is not a proof for
the true dynamics (``model: hover`` certificates are checked numerically only); the
paper program (``model: taylor``) is the proof.

Improved mode has the per-axis model only; its reference ranges
(:func:`~drake_codesign.control.axis_blocks.reference_ranges`,
:func:`~drake_codesign.control.axis_blocks.improved_feedback_limits`) are with its blocks in
:mod:`drake_codesign.control.axis_blocks`.
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from drake_codesign.control.axis_blocks import symmetric_feedback_limit
from drake_codesign.control.modes import MODES
from drake_codesign.control.synthesis.settings import SynthesisSettings
from drake_codesign.errors import InconsistentLimitsError

N_ERRORS = 8
N_INPUTS = 3


@dataclass(frozen=True)
class UncertainLinearModel:
    """de/dt = (A_i + B_i K) e + d_j for some model i and disturbance vertex j.

    Attributes:
        A: (n_models, 8, 8) open-loop matrices (the hover model: one, the linearization).
        B: (n_models, 8, 3) input matrices of the feedback u_fb = [k_t, k_x, k_y].
        disturbances: (n_disturbances, 8) disturbance vertices. When the disturbance box is
            symmetric only one of each pair +-d is kept: for an ellipsoid centred at 0 the
            conditions at d and -d are the same (substitute e -> -e).
        feedback_limits: (3,) the certified set must keep |k_t|, |k_x|, |k_y| below these
            (N, N m, N m), so that the inputs with feed-forward stay within the input bounds.
        angle_limit: the set must keep |e7|, |e8| below this, rad.
        notes: how the box and the limits were obtained, with their numbers.
    """

    A: np.ndarray
    B: np.ndarray
    disturbances: np.ndarray
    feedback_limits: np.ndarray
    angle_limit: float
    notes: dict[str, Any] = field(default_factory=dict)

    @property
    def n_vertices(self) -> int:
        """Number of (model, disturbance) vertex pairs the conditions are imposed at."""
        return self.A.shape[0] * self.disturbances.shape[0]


def build_model(settings: SynthesisSettings) -> UncertainLinearModel:
    """The hover model of the module docstring for ``settings`` (paper mode, model hover).

    Raises:
        ValueError: another model or mode (they have no one-ellipsoid form).
        InconsistentLimitsError: the thrust range on the set leaves the thrust bounds.
    """
    if settings.model != "hover" or settings.model not in MODES[settings.mode].models:
        raise ValueError(
            f"mode {settings.mode!r} model {settings.model!r} has no one-ellipsoid form "
            "(use drake_codesign.control.synthesis.assemble.synthesize_certificate)"
        )
    return _hover_model(settings)


def _hover_model(s: SynthesisSettings) -> UncertainLinearModel:
    alpha, kappa, m = s.angle_limit, s.thrust_deviation, s.mass
    hover = m * s.g
    f_lo, f_hi = hover - kappa, hover * (1.0 + alpha**2) + kappa
    if f_lo < s.input_lower[0] or f_hi > s.input_upper[0] or f_lo <= 0:
        raise InconsistentLimitsError(
            f"thrust [{f_lo:.3g}, {f_hi:.3g}] N on the set leaves the input bounds "
            f"[{s.input_lower[0]:g}, "
            f"{s.input_upper[0]:g}] or reaches 0"
        )
    A = np.zeros((N_ERRORS, N_ERRORS))
    A[0:3, 3:6] = np.eye(3)
    A[3, 7], A[4, 6] = s.g, -s.g
    B = np.zeros((N_ERRORS, N_INPUTS))
    B[5, 0], B[6, 1], B[7, 2] = 1.0 / m, 1.0 / s.Ix, 1.0 / s.Iy
    gravity_loss = s.g * 3.0 * (alpha**2 / 2.0) ** 2
    a = s.acceleration + s.wind  # both enter additively: de_v = ... - a_ref + w
    lower = np.array([-a, -a, -a - gravity_loss]) - s.allowance
    upper = np.array([a, a, a]) + s.allowance
    limits = np.array(
        [
            kappa,
            symmetric_feedback_limit(s.input_lower[1], s.input_upper[1], 0.0),
            symmetric_feedback_limit(s.input_lower[2], s.input_upper[2], 0.0),
        ]
    )
    notes = {
        "disturbance_box": {"lower": lower.tolist(), "upper": upper.tolist()},
        "gravity_loss_bound": gravity_loss,
        "thrust_range_on_set": [f_lo, f_hi],
        "model": "hover linearization, disturbance box widened by the allowance",
        "allowance": s.allowance,
    }
    return UncertainLinearModel(
        A[None], B[None], _disturbance_vertices(lower, upper), limits, alpha, notes
    )


def _disturbance_vertices(lower: np.ndarray, upper: np.ndarray) -> np.ndarray:
    """Vertices of the box [lower, upper] in the velocity rows (3,), as (n, 8) vectors."""
    corners = np.array(list(itertools.product(*zip(lower, upper, strict=True))))
    if np.allclose(lower, -upper):
        # Keep one of each antipodal pair: the first component's sign fixed.
        corners = corners[corners[:, 0] >= 0] if upper[0] > 0 else corners[: len(corners) // 2]
    vectors = np.zeros((len(corners), N_ERRORS))
    vectors[:, 3:6] = corners
    return vectors
