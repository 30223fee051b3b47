"""The failures a user sees: bad input (exit 2), no solution (exit 3), a chain that fails (4)."""

from __future__ import annotations


class InputError(Exception):
    """Bad user input: a mission, spec, trace, certificate or CLI argument.

    The command line prints ``error: <str(self)>`` and exits with code 2.

    Args:
        source: the file (or ``spec``, ``--delta``, ...) the problem is in.
        where: the place inside it (``drones.uav1.start``, ``1:17``); may be empty.
        what: what is wrong, as one short sentence.
        context: optional lines shown below the error line (e.g. the offending line of a
            file and a caret under the column); ``str(self)`` stays one line.
    """

    def __init__(self, source: str, where: str, what: str, context: str = ""):
        self.source = str(source)
        self.where = str(where)
        self.what = str(what)
        self.context = str(context)
        super().__init__(str(self))

    def __str__(self) -> str:
        if self.where:
            return f"{self.source}:{self.where}: {self.what}"
        return f"{self.source}: {self.what}"


class InconsistentLimitsError(ValueError):
    """The settings' limits leave no room for a controller (e.g. feed-forward > input bound).

    Raised by the synthesis (:mod:`drake_codesign.control.synthesis.uncertain_model`) and by
    the solver-free flat-rate blocks (:func:`drake_codesign.control.rate_blocks.budget`).
    """


class NoSolutionError(Exception):
    """The problem has no solution at the asked margin; the CLI exits with code 3.

    Raised after every output has been written, so the user can inspect them.
    """


class ChainFailedError(Exception):
    """The guarantee chain does not hold on the flight; the CLI exits with code 4.

    Raised after every output has been written; the message names the failed links.
    """
