"""``drake-codesign verify CERT``: independent numeric re-check (no SOS solver).

Prints one line per check (what was checked, how many evaluations, the worst margin),
then whether the certificate claims a proof (``notes.proof``: a proof for the true
dynamics of the named model) or was checked numerically only; progress goes to stderr.
The proof is the file's claim: verify re-checks it by sampling (and a flat-rate proof's
per-axis, hold and sampled-data conditions in numpy, :mod:`~drake_codesign.control.verify_rate`)
and does not re-derive it (the SOS multipliers are not in the file), so its verdict says so.
An 8-state per-axis proof (improved and flat modes) is the exception: its stated vertex
conditions are re-checked in numpy (:mod:`drake_codesign.control.verify_axes`), so its
verdict says that the re-check confirmed them (or the FAIL line refutes the proof).
Exit codes: 0 every check passed, 1 a check failed or could not be evaluated (a file
whose numbers overflow or make a matrix singular, or whose limits leave its inputs no room),
2 the file is not a readable certificate. ``CERT`` is a file or a shipped name.
"""

from __future__ import annotations

import argparse
import logging
import time

from drake_codesign.cli.certificates import resolve_certificate
from drake_codesign.control import verify_axes
from drake_codesign.control.certificate import Certificate
from drake_codesign.control.modes import MODES
from drake_codesign.control.verify import UNEVALUABLE, verify_certificate

EXIT_NOT_VERIFIED = 1
VERIFIED_PROOF = "verified (no check refuted it; the file claims a proof, not re-derived here)"
"""The verdict for a certificate claiming a proof whose checks all passed: the sampling
cannot tell a proven certificate from one edited after its proof (a controller gain
changed by 2% passes it), so the verdict says whose claim the proof is."""
VERIFIED_CONDITIONS = (
    "verified (a numpy re-check confirms the per-axis proof's vertex conditions for the "
    "file's V and K; no sampled check refuted it)"
)
"""The verdict for an 8-state per-axis proof (:func:`verify_axes.applies`) whose checks all
passed: the conditions the proof states were re-checked, not only sampled."""
VERIFIED_NUMERIC = "verified (numerically checked only)"
_LOG = logging.getLogger("drake_codesign.verify")


def claim_line(certificate: Certificate) -> str:
    """What the certificate claims: a proof or a numerically checked certificate."""
    if certificate.proof and verify_axes.applies(certificate):
        return (
            "claim: a proof for the true dynamics of the 8-state model (notes.proof true): "
            "its per-axis vertex conditions are re-checked in numpy above, on the blocks "
            "rebuilt from the file's limits with P from V and K from the controller (a FAIL "
            "refutes the proof, ok confirms those conditions); the blocks' coupling bounds "
            "are the code's derivation (drake_codesign.control.axis_blocks, "
            "drake_codesign.control.flat), not re-derived by verify"
        )
    if certificate.proof:
        hold = certificate.assumptions.hold_period
        if not MODES[certificate.mode].rigid_body:
            model = "8-state model"
        elif hold is None:
            model = (
                "12-state rigid body under the certificate's rate law (continuous time; the "
                "100 Hz sample-and-hold is not covered: no assumptions.hold_period)"
            )
        else:
            model = (
                f"12-state rigid body under the certificate's rate law sampled and held for "
                f"at most {hold:g} s (snap jumps only at samples, |d snap/dt| <= "
                f"{certificate.assumptions.crackle:g} m/s^5: "
                + (
                    "proven in discrete time, the samples in {V_k <= 1/c_k}, the flight "
                    "between them in {V <= eta})"
                    if "sampled" in certificate.notes
                    else "the hold allowance is proven)"
                )
            )
        return (
            f"claim: a proof for the true dynamics of the {model} (notes.proof true, as the "
            "file says: verify does not re-derive the proof, the checks above can refute the "
            "claim, not prove it)"
        )
    return (
        "claim: numerically checked only, not a proof (notes.proof false): the sampling "
        "above can refute it, not prove it"
    )


def verdict_line(certificate: Certificate, passed: bool) -> str:
    """The last line of the report: NOT VERIFIED, or what a pass means for this claim."""
    if not passed:
        return "NOT VERIFIED"
    if not certificate.proof:
        return VERIFIED_NUMERIC
    return VERIFIED_CONDITIONS if verify_axes.applies(certificate) else VERIFIED_PROOF


def vehicle_line(certificate: Certificate, source: str = "certificate") -> str:
    """The vehicle the checks were made for: the certificate's own (its assumptions; a
    flat-rate one's rotors from ``notes.rate_law`` and its thrust cap), never a default."""
    a = certificate.assumptions
    line = (
        f"vehicle (the certificate's own): m {a.mass:g} kg, Ix {a.Ix:g}, Iy {a.Iy:g} kg m^2, "
        f"g {a.g:g} m/s^2"
    )
    if MODES[certificate.mode].rigid_body:
        from drake_codesign.control.flat_rate import law_from_certificate
        from drake_codesign.control.verify_rate import thrust_limit

        law = law_from_certificate(certificate, source)
        line += (
            f", Iz {law.Iz:g} kg m^2, rotors b {law.thrust_coefficient:g} N s^2, arm "
            f"{law.arm_length:g} m, d {law.drag_coefficient:g} N m s^2, w_max "
            f"{law.max_rotor_speed:.6g} rad/s (notes.rate_law), thrust cap "
            f"{thrust_limit(certificate, source):g} N"
        )
    return line


def run(args: argparse.Namespace) -> int:
    """Verifies ``args.certificate`` and prints the report on stdout."""
    _, certificate = resolve_certificate(args.certificate, "CERT")
    started = time.perf_counter()

    def progress(line: str) -> None:
        _LOG.info("verify: %s (%.0f s)", line, time.perf_counter() - started)

    header = (
        f"{args.certificate}: mode {certificate.mode}, delta {certificate.delta:.4g}, "
        f"delta_position {certificate.delta_position:.4g} m"
    )
    try:
        report = verify_certificate(certificate, source=args.certificate, progress=progress)
    except UNEVALUABLE as error:
        # Not a verdict on a sound certificate: its numbers broke the arithmetic of a check
        # (e.g. an eta of 1e308), so no check can vouch for it.
        print(header)
        print(f"NOT VERIFIED (a check could not be evaluated: {type(error).__name__}: {error})")
        return EXIT_NOT_VERIFIED
    print(header)
    print(vehicle_line(certificate, args.certificate))
    for line in report.lines():
        print(line)
    print(claim_line(certificate))
    print(verdict_line(certificate, report.passed))
    return 0 if report.passed else EXIT_NOT_VERIFIED
