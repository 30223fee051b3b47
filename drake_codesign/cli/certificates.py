"""``drake-codesign certificates``: the shipped controller certificates, and name lookup.

:func:`resolve_certificate` is how every ``--controller`` argument is read: a path to a
certificate file, or the name of a shipped one (``drake-codesign certificates`` lists them).
"""

from __future__ import annotations

import argparse

from drake_codesign.control.certificate import Certificate, shipped_certificates
from drake_codesign.control.modes import MODES
from drake_codesign.errors import InputError
from drake_codesign.pipeline import load_certificate


def resolve_certificate(text: str, option: str = "--controller") -> tuple[str, Certificate]:
    """(name, certificate) for a ``--controller`` value: an existing file, else a shipped name
    (:func:`drake_codesign.pipeline.load_certificate`).

    Raises:
        InputError: neither a file nor a shipped name (naming ``option``; the message lists
            the names), or a file that is not a valid certificate.
    """
    try:
        return text, load_certificate(text)
    except InputError as error:
        if error.source == text and not error.where:  # not found: name the option
            raise InputError(option, "", f"{text!r} is {error.what}") from None
        raise


def _bound(value: float | None) -> str:
    return "any" if value is None else f"{value:g}"


def _hold(period: float | None) -> str:
    """The claim cell's note of a proven sample-and-hold (empty when none is proven)."""
    return "" if period is None else f" + {period:g} s hold"


def certificate_rows() -> list[tuple[str, ...]]:
    """One row of text cells per shipped certificate (see :func:`run` for the columns)."""
    rows = [("name", "mode", "v a j", "wind", "pos m", "vel m/s", "att", "claim")]
    for name, path in shipped_certificates().items():
        c = Certificate.load(path)
        a = c.assumptions
        mode = MODES[c.mode]
        attitude = f"{c.delta_attitude:.4f} {mode.attitude_unit}"
        model = "rigid body" if mode.rigid_body else "8-state model"
        jerk = _bound(a.jerk) + (f" s{a.snap:g}" if a.snap is not None else "")
        rows.append(
            (
                name,
                c.mode,
                f"{_bound(a.velocity)} {_bound(a.acceleration)} {jerk}",
                f"{a.wind:g}",
                f"{c.delta_position:.4f}",
                f"{c.delta_velocity:.4f}",
                attitude,
                (f"proof ({model})" + _hold(a.hold_period)) if c.proof else "numeric check only",
            )
        )
    return rows


def run(args: argparse.Namespace) -> int:
    """Prints the shipped certificates: name, mode, assumed per-axis limits (|v| |a| |j|,
    "any" where the certificate does not depend on it), wind (m/s^2), the error bounds
    delta_position, delta_velocity, delta_attitude, and whether the claim is a proof."""
    del args  # the command has no options
    rows = certificate_rows()
    widths = [max(len(row[i]) for row in rows) for i in range(len(rows[0]))]
    for row in rows:
        print("  ".join(cell.ljust(w) for cell, w in zip(row, widths, strict=True)).rstrip())
    print(
        "v a j: the per-axis |v| m/s, |a| m/s^2, |j| m/s^3 each assumes (any: not needed; "
        "sN: |snap| <= N m/s^4); proof (8-state model): the rotor-level flight is checked by "
        "simulation; proof (rigid body): flat-rate, the rotor-level model, its 100 Hz "
        "sample-and-hold proven where the claim says '+ 0.01 s hold', else checked by "
        "simulation; a proof is the file's claim (verify samples it and re-checks a per-axis "
        "proof's vertex conditions in numpy; it re-derives no SOS proof); "
        "use a name with --controller NAME"
    )
    return 0
