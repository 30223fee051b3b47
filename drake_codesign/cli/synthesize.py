"""``drake-codesign synthesize [--config FILE] [--out CERT]``: SOS synthesis of a certificate.

Progress (one line per step: step, iteration, objective, solver status, time) goes to the
log (stderr). The certificate is written only when the synthesis produced a valid one;
on failure nothing is written and the message names the step and the solver's status.
"""

from __future__ import annotations

import argparse
import logging

from drake_codesign.control.assemble import synthesize_certificate
from drake_codesign.control.settings import load_settings
from drake_codesign.control.synthesis import StepReport, SynthesisError
from drake_codesign.control.uncertain_model import InconsistentLimitsError
from drake_codesign.errors import InputError, NoSolutionError

_LOG = logging.getLogger("drake_codesign.synthesize")


def _progress(report: StepReport) -> None:
    _LOG.info(
        "%-10s it %d  objective %-12.6g %-36s %-8s %6.2f s  %s",
        report.step,
        report.iteration,
        report.objective,
        report.status,
        report.solver,
        report.wall_time_s,
        "accepted" if report.accepted else "-",
    )


def run(args: argparse.Namespace) -> int:
    """Synthesizes with the settings of ``args.config`` and writes ``args.out``."""
    settings = load_settings(args.config)
    _LOG.info(
        "synthesizing: mode %s, model %s, objective %s",
        settings.mode,
        settings.model,
        settings.objective,
    )
    try:
        certificate, result = synthesize_certificate(settings, progress=_progress)
    except InconsistentLimitsError as error:
        raise InputError(args.config or "settings", "", str(error)) from None
    except SynthesisError as error:
        raise NoSolutionError(f"synthesis failed: {error}") from None
    certificate.save(args.out)
    attitude_unit = " (ratio)" if certificate.mode == "flat" else " rad"
    _LOG.info(
        "wrote %s: delta %.4g, position %.4g m, velocity %.4g m/s, attitude %.4g%s (%.1f s)",
        args.out,
        certificate.delta,
        certificate.delta_position,
        certificate.delta_velocity,
        certificate.delta_attitude,
        attitude_unit,
        result.wall_time_s,
    )
    return 0
