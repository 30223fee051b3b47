"""``drake-codesign synthesize [--config FILE] [--out CERT]``: SOS synthesis of a certificate.

Progress (one line per alternation step: step, iteration, objective, solver status,
time) goes to the log (stderr). The candidate is then re-checked with the same
independent sampler as ``drake-codesign verify`` and written only when it passes; a
synthesis that finds no valid certificate, or a candidate that verify rejects, writes
nothing and exits 3 with the reason. A certificate of a model that is not a proof for
the true dynamics (``model: hover``) is written with ``notes.proof`` false and a warning.
"""

from __future__ import annotations

import argparse
import logging
import time

from drake_codesign.control.modes import MODES
from drake_codesign.control.synthesis.assemble import is_proof, synthesize_verified
from drake_codesign.control.synthesis.engine import SynthesisError, describe_status
from drake_codesign.control.synthesis.settings import MODEL_SETTINGS, load_settings
from drake_codesign.control.synthesis.uncertain_model import InconsistentLimitsError
from drake_codesign.errors import InputError, NoSolutionError
from drake_codesign.outputs import check_output_file

_LOG = logging.getLogger("drake_codesign.synthesize")


def _progress(report) -> None:
    _LOG.info(
        "%-10s it %d  objective %-12.6g %-36s %-8s %6.2f s  %s",
        report.step,
        report.iteration,
        report.objective,
        describe_status(report.status),
        report.solver,
        report.wall_time_s,
        "accepted" if report.accepted else "-",
    )


def run(args: argparse.Namespace) -> int:
    """Synthesizes with the settings of ``args.config``, verifies and writes ``args.out``."""
    settings = load_settings(args.config)
    check_output_file(args.out, "--out")  # before the synthesis, not after it
    _LOG.info(
        "synthesizing: mode %s, model %s, objective %s%s",
        settings.mode,
        settings.model,
        settings.objective,
        f", V degree {settings.v_degree}, k degree {settings.k_degree}"
        if MODEL_SETTINGS["v_degree"] == settings.model
        else "",
    )
    if not is_proof(settings):
        _LOG.warning(
            "warning: mode %s with model %s is not a proof for the true dynamics; the "
            "certificate is labelled notes.proof false (numerically checked only)",
            settings.mode,
            settings.model,
        )
    started = time.perf_counter()
    try:
        certificate, result, verify_s = synthesize_verified(
            settings,
            progress=_progress,
            verify_progress=lambda line: _LOG.info(
                "verify: %s (%.0f s)", line, time.perf_counter() - started
            ),
        )
    except InconsistentLimitsError as error:
        raise InputError(args.config or "settings", "", str(error)) from None
    except SynthesisError as error:
        raise NoSolutionError(f"synthesis failed: {error}; nothing written") from None
    try:
        certificate.save(args.out)
    except OSError as error:
        raise InputError("--out", "", f"cannot write {args.out}: {error.strerror}") from None
    attitude_unit = " (ratio)" if MODES[certificate.mode].attitude_is_ratio else " rad"
    _LOG.info(
        "wrote %s: delta %.4g, position %.4g m, velocity %.4g m/s, attitude %.4g%s "
        "(synthesis %.1f s, verify %.1f s; %s)",
        args.out,
        certificate.delta,
        certificate.delta_position,
        certificate.delta_velocity,
        certificate.delta_attitude,
        attitude_unit,
        result.wall_time_s,
        verify_s,
        "a proof" if certificate.proof else "numerically checked only, not a proof",
    )
    return 0
