"""verify's local optimizer and the planner run on one BLAS thread, and give it back.

docs/RESEARCH.md, "BLAS threads": scipy's L-BFGS-B and the planner's dense-sample products
handed tiny work to OpenBLAS's thread pools. Each test sets two threads first, so that it
fails where the limit is missing even on a one-core machine.
"""

from __future__ import annotations

from dataclasses import replace

import pytest
from threadpoolctl import threadpool_info, threadpool_limits

from drake_codesign.control import verify as verify_module
from drake_codesign.control.certificate import Certificate, shipped_certificates
from drake_codesign.control.verify import VerifyOptions, verify_certificate
from drake_codesign.mission import fbl_reach_avoid
from drake_codesign.planning import PlannerOptions, plan
from drake_codesign.planning import planner as planner_module


def _blas_threads() -> list[int]:
    """The thread count of every BLAS library threadpoolctl sees in this process."""
    return [lib["num_threads"] for lib in threadpool_info() if lib["user_api"] == "blas"]


def _recording(monkeypatch, module, name: str) -> list[list[int]]:
    """Replaces ``module.name`` by a wrapper that records the BLAS thread counts at each
    call; returns the list of records."""
    seen: list[list[int]] = []
    real = getattr(module, name)

    def wrapper(*args, **kwargs):
        seen.append(_blas_threads())
        return real(*args, **kwargs)

    monkeypatch.setattr(module, name, wrapper)
    return seen


@pytest.fixture
def two_blas_threads():
    """Every BLAS library at two threads for the test; yields those counts."""
    with threadpool_limits(limits=2, user_api="blas"):
        before = _blas_threads()
        assert before and set(before) == {2}, "threadpoolctl sees no BLAS library to limit"
        yield before


def test_the_local_optimizer_runs_on_one_blas_thread(monkeypatch, two_blas_threads):
    seen = _recording(monkeypatch, verify_module, "minimize")
    options = VerifyOptions(
        n_boundary=1000, n_interior=500, n_adversarial=8, climb_steps=20, n_optimized=2
    )
    certificate = Certificate.load(shipped_certificates()["paper"])
    verify_certificate(certificate, replace(options, optimizer_iterations=5))
    assert seen == [[1] * len(two_blas_threads)] * 2
    assert _blas_threads() == two_blas_threads


def test_the_planner_runs_on_one_blas_thread(monkeypatch, two_blas_threads):
    seen = _recording(monkeypatch, planner_module, "_plan")
    plan(fbl_reach_avoid(1), options=PlannerOptions(n_random_starts=0))
    assert seen == [[1] * len(two_blas_threads)]
    assert _blas_threads() == two_blas_threads
