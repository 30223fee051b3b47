"""What every coordinate mode provides: :class:`CoordinateMode`.

A mode names the tracking-error coordinates a certificate is written in: its variables,
the maps from the UAV state and the plan to them (numpy, batched, and on floats for the
flight computer), the attitude rows of the error dynamics and the controller polynomial
a synthesized feedback gain becomes. The modes are registered in
:data:`drake_codesign.control.modes.MODES`; code outside ``modes/`` asks the mode object
instead of testing its name.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import TYPE_CHECKING, ClassVar

import numpy as np

if TYPE_CHECKING:
    from drake_codesign.control.certificate import Assumptions
    from drake_codesign.control.polynomial import SparsePolynomial


class CoordinateMode:
    """One coordinate mode (a stateless object; one instance per mode in the registry).

    Class attributes:
        name: the certificate's ``mode`` string.
        variables: the certificate's variable names, in column order.
        rigid_body: the certificate's claim is about the 12-state rigid body under its rate
            law (the controller is evaluated from the whole plant state, verified by
            :mod:`drake_codesign.control.verify_rate`); False: the 8-state model.
        feeds_forward: the controller uses the reference's attitude and rates, so the
            certificate assumes a jerk bound and the verifier samples the planned
            acceleration box inside (the dynamics are not affine in it).
        needs_snap: the law needs the planned snap (a snap bound, a min-snap plan).
        attitude_is_ratio: e7, e8 are thrust-direction ratio errors (no unit), not angles.
        attitude_description: what e7, e8 measure, for figures and tables.
        models: the synthesis models offered for the mode (settings ``model``).
        default_preset: the preset a settings file of this mode starts from.
        notes_variables: the certificate's ``notes.variables`` text ("" when the
            certificate writer gives its own).
        axes_soundness: the ``notes.soundness`` text of a per-axis (``axes``) certificate.
    """

    name: ClassVar[str]
    variables: ClassVar[tuple[str, ...]]
    rigid_body: ClassVar[bool] = False
    feeds_forward: ClassVar[bool] = True
    needs_snap: ClassVar[bool] = False
    attitude_is_ratio: ClassVar[bool] = False
    attitude_description: ClassVar[str]
    models: ClassVar[tuple[str, ...]]
    default_preset: ClassVar[str]
    notes_variables: ClassVar[str] = ""
    axes_soundness: ClassVar[str] = ""

    @property
    def attitude_unit(self) -> str:
        """``"ratio"`` or ``"rad"``: the unit of e7, e8 (and of delta_attitude)."""
        return "ratio" if self.attitude_is_ratio else "rad"

    def variables_from_error(
        self, error: np.ndarray, ref_a: np.ndarray, ref_j: np.ndarray, assumptions: Assumptions
    ) -> np.ndarray:
        """From the error e (..., 8) and the planned acceleration/jerk (..., 3) to the
        variables (..., len(variables))."""
        raise self._not_8_state()

    def variables_from_state(
        self,
        state8: np.ndarray,
        ref_p: np.ndarray,
        ref_v: np.ndarray,
        ref_a: np.ndarray,
        ref_j: np.ndarray,
        assumptions: Assumptions,
    ) -> np.ndarray:
        """The variables (..., len(variables)) of the state8 (..., 8) and the planned position,
        velocity, acceleration and jerk (..., 3) each."""
        raise self._not_8_state()

    def attitude_rows(
        self,
        error: np.ndarray,
        phi_dot: np.ndarray,
        theta_dot: np.ndarray,
        ref_a: np.ndarray,
        ref_j: np.ndarray,
        assumptions: Assumptions,
    ) -> tuple[np.ndarray, np.ndarray, tuple[np.ndarray, np.ndarray]]:
        """The true angles (phi, theta), rad, of the error e (..., 8) and the rows (de7, de8)
        of the true error dynamics for the angle rates phi_dot, theta_dot (rad/s)."""
        raise self._not_8_state()

    def scalar_variables(
        self, state8: Sequence[float], reference: Sequence[float], assumptions: Assumptions
    ) -> list[float]:
        """The variables on floats: state8 (8,) and reference [p, v, a, j] (12,), with ``math``
        (numpy's overhead on 3-vectors is most of a control step)."""
        raise self._not_8_state()

    def controller_polynomials(
        self, K: np.ndarray, assumptions: Assumptions
    ) -> dict[str, SparsePolynomial]:
        """The controller [thrust, u_x, u_y] with the feedback K (3, 8) as polynomials in
        :attr:`variables`."""
        raise self._not_8_state()

    def _not_8_state(self) -> ValueError:
        return ValueError(
            f"mode {self.name}: its variables are not a function of the 8-state model's "
            "state (the 12-state plant state gives them)"
        )

    def __repr__(self) -> str:
        return f"<coordinate mode {self.name}>"


ERROR_VARIABLES = ("e1", "e2", "e3", "e4", "e5", "e6", "e7", "e8")
"""e1..e8: position, velocity and attitude errors, the first 8 variables of every 8-state
mode."""


def state_error(state8: np.ndarray, ref_p: np.ndarray, ref_v: np.ndarray) -> np.ndarray:
    """A copy of state8 (..., 8) with e1..e6 = p - ref_p, v - ref_v; e7, e8 still phi, theta."""
    error = np.asarray(state8, dtype=float).copy()
    error[..., :3] -= ref_p
    error[..., 3:6] -= ref_v
    return error


def scalar_state_error(state8: Sequence[float], reference: Sequence[float]) -> list[float]:
    """[p - p_ref, v - v_ref] (6,) on floats, for state8 (8,) and the reference [p, v, ...];
    written out (a comprehension over the six costs more than the subtractions, at every
    control sample)."""
    s, r = state8, reference
    return [s[0] - r[0], s[1] - r[1], s[2] - r[2], s[3] - r[3], s[4] - r[4], s[5] - r[5]]
