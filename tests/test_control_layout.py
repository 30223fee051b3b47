"""The layout docs/ARCHITECTURE.md states for control/: the solver-free side imports no
module of the synthesis wing, and verifying a flat-rate, improved or flat certificate
loads none."""

from __future__ import annotations

import subprocess
import sys

import pytest

SOLVER_FREE = (
    "drake_codesign.control.certificate",
    "drake_codesign.control.coordinates",
    "drake_codesign.control.verify",
    "drake_codesign.control.verify_rate",
    "drake_codesign.control.rate_blocks",
    "drake_codesign.control.axis_blocks",
    "drake_codesign.control.verify_axes",
    "drake_codesign.control.sampled_checks",
    "drake_codesign.control.multiplier_search",
    "drake_codesign.control.proof_scope",
    "drake_codesign.control.modes",
    "drake_codesign.sim",
    "drake_codesign.systems.diagram",
)


def _run_fresh(code: str) -> list[str]:
    """stdout lines of ``code`` run in a fresh interpreter (this one may have imported the
    wing already), then the sorted drake_codesign.control.synthesis modules it loaded."""
    code += (
        "\nimport sys\n"
        "print(sorted(m for m in sys.modules if m.startswith('drake_codesign.control.synthesis')))"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    return out.stdout.strip().splitlines()


def test_the_solver_free_side_loads_no_synthesis_module():
    code = f"import importlib\nfor name in {SOLVER_FREE!r}: importlib.import_module(name)"
    assert _run_fresh(code) == ["[]"]


@pytest.mark.parametrize(
    "name", ["flat-rate-map0-calm-100hz", "flat-rate-map0-calm", "improved-map0-calm", "flat-map0"]
)
def test_verifying_a_certificate_loads_no_synthesis_module(name):
    """The sampled-data (100 Hz hold) and the continuous-time flat-rate checks, and the
    8-state per-axis ones (improved, flat: their numpy re-check too), run to the end (the
    report passes), load no module of the wing. Verifying an improved certificate loaded
    synthesis/axes.py and settings.py for the blocks' model."""
    code = (
        "from drake_codesign.control.certificate import Certificate, shipped_certificates\n"
        "from drake_codesign.control.verify import VerifyOptions, verify_certificate\n"
        "options = VerifyOptions(n_boundary=60, n_interior=40, n_adversarial=2, climb_steps=3,\n"
        "                        n_optimized=1, optimizer_iterations=3)\n"
        f"certificate = Certificate.load(shipped_certificates()[{name!r}])\n"
        "print(verify_certificate(certificate, options).passed)"
    )
    assert _run_fresh(code) == ["True", "[]"]
