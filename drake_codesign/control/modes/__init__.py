"""The coordinate modes, one module each, and their registry :data:`MODES`.

``MODES[certificate.mode]`` (or ``MODES[settings.mode]``) is the mode object
(:class:`~drake_codesign.control.modes.base.CoordinateMode`): what differs between the
modes is asked of it, never decided by testing the mode's name.
"""

from __future__ import annotations

from drake_codesign.control.modes.base import CoordinateMode
from drake_codesign.control.modes.flat import FlatMode
from drake_codesign.control.modes.flat_rate import FlatRateMode
from drake_codesign.control.modes.improved import ImprovedMode
from drake_codesign.control.modes.paper import PaperMode

MODES: dict[str, CoordinateMode] = {
    mode.name: mode for mode in (PaperMode(), ImprovedMode(), FlatMode(), FlatRateMode())
}
"""Every coordinate mode by its name (the certificate's and the settings' ``mode``)."""

MODE_NAMES = tuple(MODES)
"""The mode names, in the order of :data:`MODES` (for messages)."""
