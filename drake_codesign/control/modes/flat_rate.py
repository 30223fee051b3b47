"""Flat-rate mode: the thrust direction and its rate as states, the torques from the rotors.

Variables e1..e10 of :mod:`drake_codesign.control.flat_rate` (where the law, the error map
from the 12-state plant state and the rotor budget are); the certificate's claim is about
the rigid body under that law, so its variables are not a function of the 8-state model's
state and the 8-state maps of :class:`~drake_codesign.control.modes.base.CoordinateMode`
raise. Its certificates are written by :mod:`drake_codesign.control.synthesis.rate_certificate`
(notes included) and verified by :mod:`drake_codesign.control.verify_rate`.
"""

from __future__ import annotations

from drake_codesign.control.flat_rate import FLAT_RATE_VARIABLES
from drake_codesign.control.modes.base import CoordinateMode


class FlatRateMode(CoordinateMode):
    """See the module docstring."""

    name = "flat-rate"
    variables = FLAT_RATE_VARIABLES
    rigid_body = True
    needs_snap = True
    attitude_is_ratio = True
    attitude_description = "thrust-direction ratios"
    models = ("axes", "sampled")
    default_preset = "flat-rate-map0-calm"
