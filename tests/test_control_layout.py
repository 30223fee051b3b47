"""The layout docs/ARCHITECTURE.md states for control/: the solver-free side imports no
module of the synthesis wing."""

from __future__ import annotations

import subprocess
import sys

SOLVER_FREE = (
    "drake_codesign.control.certificate",
    "drake_codesign.control.coordinates",
    "drake_codesign.control.verify",
    "drake_codesign.control.verify_rate",
    "drake_codesign.control.proof_scope",
    "drake_codesign.control.modes",
    "drake_codesign.sim",
    "drake_codesign.systems.diagram",
)


def test_the_solver_free_side_loads_no_synthesis_module():
    """In a fresh interpreter (this one may have imported the wing already)."""
    code = (
        "import importlib, sys\n"
        f"for name in {SOLVER_FREE!r}: importlib.import_module(name)\n"
        "print(sorted(m for m in sys.modules if m.startswith('drake_codesign.control.synthesis')))"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "[]"
