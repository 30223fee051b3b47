"""Polynomial models of the paper-mode trigonometric terms with proven remainder bounds.

The paper's error dynamics (Sec. III, eq. err_dyn, here in the z-up frame of
:mod:`drake_codesign.control.dynamics`) contain, with the thrust written as
``f_t = m g + q`` (q: the controller's thrust deviation, N)::

    de4 = (g + q/m) cos(phi) sin(theta)
    de5 = -(g + q/m) sin(phi)
    de6 = (g + q/m) cos(phi) cos(theta) - g

Each is split exactly into a gravity part and a thrust-feedback part::

    g cos(phi) sin(theta) = g (theta - theta^3/6 - phi^2 theta/2)  + g r_x
    -g sin(phi)           = -g (phi - phi^3/6)                    + g r_y
    g (cos(phi) cos(theta) - 1) = -g (phi^2 + theta^2)/2          + g r_z
    (q/m) cos(phi) sin(theta) = (q/m) theta c_x,  c_x = cos(phi) sinc(theta)
    (q/m) sin(phi)            = (q/m) phi c_y,    c_y = sinc(phi)
    (q/m) cos(phi) cos(theta) = (q/m) c_z,        c_z = cos(phi) cos(theta)

On the angle range ``|phi|, |theta| <= alpha`` (alpha < pi/2; the certified set must
enforce it) the remainders and gains are bounded as follows (Lagrange remainders of the
Taylor series; with R_s(t) = sin t - t + t^3/6 in [0, t^5/120] for t >= 0 (odd) and
R_c(t) = cos t - 1 + t^2/2 in [0, t^4/24]):

* r_x = phi^2 theta^3/12 + (1 - phi^2/2) R_s(theta) + R_c(phi) (theta - theta^3/6)
  + R_c(phi) R_s(theta), so |r_x| <= alpha^5 (1/12 + 1/120 + 1/24) + alpha^9/2880;
* r_y = -R_s(phi), |r_y| <= alpha^5/120;
* r_z = phi^2 theta^2/4 + R_c(phi)(1 - theta^2/2) + R_c(theta)(1 - phi^2/2)
  + R_c(phi) R_c(theta); every term is >= 0 (alpha < sqrt(2)), so
  0 <= r_z <= alpha^4/4 + alpha^4/12 + alpha^8/576;
* c_x in [cos(alpha) sinc(alpha), 1], c_y in [sinc(alpha), 1], c_z in [cos(alpha)^2, 1]
  (cos is decreasing in |t| and sinc is decreasing in |t| on [0, pi]).

The remainders are bounded disturbances (added to the planned acceleration and the wind)
and the gains are intervals whose vertices the program checks: the error dynamics are
affine in both, so a condition at every vertex holds on the whole box.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class TrigModelBounds:
    """Proven bounds of the paper-mode trigonometric model on |phi|, |theta| <= alpha.

    Attributes:
        alpha: the angle range, rad.
        remainder_lower, remainder_upper: (3,) bounds of [r_x, r_y, r_z] (dimensionless;
            the acceleration remainder is g times these, m/s^2).
        gain_lower, gain_upper: (3,) bounds of [c_x, c_y, c_z] (dimensionless).
    """

    alpha: float
    remainder_lower: tuple[float, float, float]
    remainder_upper: tuple[float, float, float]
    gain_lower: tuple[float, float, float]
    gain_upper: tuple[float, float, float]


def trig_model_bounds(alpha: float) -> TrigModelBounds:
    """The bounds of the module docstring for angle range ``alpha`` (rad, 0 < alpha < 1)."""
    if not 0.0 < alpha < 1.0:
        raise ValueError(f"angle range must be in (0, 1) rad, got {alpha}")
    a = float(alpha)
    r_x = a**5 * (1 / 12 + 1 / 120 + 1 / 24) + a**9 / 2880
    r_y = a**5 / 120
    r_z = a**4 / 4 + a**4 / 12 + a**8 / 576
    sinc = math.sin(a) / a
    # Rounded outward by a relative 1e-12 so that float rounding never makes them tighter.
    widen = 1.0 + 1e-12
    return TrigModelBounds(
        alpha=a,
        remainder_lower=(-r_x * widen, -r_y * widen, 0.0),
        remainder_upper=(r_x * widen, r_y * widen, r_z * widen),
        gain_lower=(math.cos(a) * sinc / widen, sinc / widen, math.cos(a) ** 2 / widen),
        gain_upper=(1.0, 1.0, 1.0),
    )


def trig_remainders(phi: np.ndarray, theta: np.ndarray) -> np.ndarray:
    """The exact remainders [r_x, r_y, r_z] of the module docstring: shape (..., 3)."""
    phi, theta = np.asarray(phi, float), np.asarray(theta, float)
    r_x = np.cos(phi) * np.sin(theta) - (theta - theta**3 / 6 - phi**2 * theta / 2)
    r_y = -np.sin(phi) + (phi - phi**3 / 6)
    r_z = np.cos(phi) * np.cos(theta) - 1 + (phi**2 + theta**2) / 2
    return np.stack([r_x, r_y, r_z], axis=-1)


def trig_gains(phi: np.ndarray, theta: np.ndarray) -> np.ndarray:
    """The exact gains [c_x, c_y, c_z] of the module docstring: shape (..., 3)."""
    phi, theta = np.asarray(phi, float), np.asarray(theta, float)
    return np.stack(
        [np.cos(phi) * np.sinc(theta / np.pi), np.sinc(phi / np.pi), np.cos(phi) * np.cos(theta)],
        axis=-1,
    )
