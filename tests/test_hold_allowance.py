"""The proven inter-sample allowance of the flat-rate law's sample-and-hold (issue 12)."""

from __future__ import annotations

import json
from dataclasses import replace

import numpy as np
import pytest

from drake_codesign.control.certificate import Certificate, PlanFacts, shipped_certificates
from drake_codesign.control.flat_rate import reference_ratio_derivatives
from drake_codesign.control.hold_allowance import (
    MIN_SNAP_CRACKLE_RATIO,
    HoldAllowance,
    min_snap_crackle,
    ratio_jerk_bound,
)
from drake_codesign.control.rate_blocks import allowance_of, rate_blocks, recheck
from drake_codesign.control.synthesis.rate_axes import synthesize_rate_axes
from drake_codesign.control.synthesis.rate_certificate import certificate_from_rate_axes
from drake_codesign.control.synthesis.settings import PRESETS
from drake_codesign.control.verify import VerifyOptions, verify_certificate
from drake_codesign.control.verify_rate import _Problem, feedback_gains, held_drift
from drake_codesign.errors import InputError
from drake_codesign.mission import Limits, fbl_reach_avoid
from drake_codesign.planning.shapes import MIN_SNAP

FAST = VerifyOptions(n_boundary=200, n_interior=100, n_adversarial=10, climb_steps=5)


def test_min_snap_crackle_ratio_is_seven_and_dominates_dense_sampling():
    assert pytest.approx(7.0, abs=1e-12) == MIN_SNAP_CRACKLE_RATIO
    s = np.linspace(0.0, 1.0, 200001)
    h = np.polynomial.polynomial.Polynomial(MIN_SNAP.coefficients)
    ratio = np.abs(h.deriv(5)(s)).max() / np.abs(h.deriv(4)(s)).max()
    assert ratio == pytest.approx(7.0, rel=1e-9)
    assert min_snap_crackle(40.0, 1.0) == pytest.approx(280.0)
    assert min_snap_crackle(40.0, 0.5) == pytest.approx(560.0)


def test_ratio_jerk_bound_dominates_the_reference_rho_triple_dot():
    rng = np.random.default_rng(0)
    A, J, S, C, g = 2.0, 5.0, 40.0, 280.0, 9.81
    n = 4000
    a = rng.uniform(-A, A, (n, 3))
    j = rng.choice([-1.0, 1.0], (n, 3)) * J
    s = rng.choice([-1.0, 1.0], (n, 3)) * S
    c = rng.choice([-1.0, 1.0], (n, 3)) * C
    a[: n // 2, 2] = -A  # the smallest gamma
    dt = 1e-5

    def rho_ddot(t):
        return reference_ratio_derivatives(a + j * t + s * t**2 / 2 + c * t**3 / 6,
                                           j + s * t + c * t**2 / 2, s + c * t, g)[3]  # fmt: skip

    third = (rho_ddot(dt) - rho_ddot(-dt)) / (2 * dt)
    bound = ratio_jerk_bound(A, J, S, C, g)
    assert np.abs(third).max() <= bound
    assert np.abs(third).max() > 0.5 * bound  # the bound is not vacuous


def _shipped(name):
    certificate = Certificate.load(shipped_certificates()[name])
    problem = _Problem(certificate, name)
    return certificate, problem


@pytest.mark.parametrize("name", ["flat-rate-map0-calm", "flat-rate-map1-calm"])
@pytest.mark.parametrize("period", [0.01, 0.002])
def test_allowance_dominates_the_sampled_drift_on_the_rigid_body(name, period):
    """The analytic drift bound of a hold against dense sampling of the held flight."""
    certificate, problem = _shipped(name)
    a = certificate.assumptions
    crackle = min_snap_crackle(a.snap, 1.0)
    settings = replace(PRESETS[name], hold_period=period, crackle=crackle)
    blocks = rate_blocks(settings)
    gains = feedback_gains(certificate)
    P = [problem.blocks[k][1] for k in range(3)]
    K = [gains[b.output, list(b.indices)] for b in blocks]
    bound = allowance_of(settings, blocks, P, K)
    rng = np.random.default_rng(1)
    n = 600
    e = problem.boundary(n, rng) * rng.uniform(0.0, 0.98, (n, 1))
    acceleration, jerk, snap, psi, w_z = problem.references(n, rng)
    h = period
    keep = 1.0 - (a.jerk * h + a.snap * h * h / 2 + crackle * h**3 / 6) / a.acceleration
    reference = (acceleration * keep, jerk * (1.0 - (a.snap * h + crackle * h * h / 2) / a.jerk),
                 snap * (1.0 - crackle * h / a.snap), psi, w_z)  # fmt: skip
    c = rng.choice([-1.0, 1.0], (n, 3)) * crackle
    drift = held_drift(e, reference, c, gains, problem.law, period, substeps=20)
    assert drift["ratio"].max() <= bound.ratio_drift
    assert drift["thrust"].max() <= bound.thrust_drift
    assert drift["velocity"].max() <= bound.velocity_disturbance
    assert drift["ratio"].max() > 0.1 * bound.ratio_drift  # sampled drift is not zero


def _hold_certificate(certificate: Certificate, period=0.01, crackle=280.0) -> Certificate:
    return replace(
        certificate,
        assumptions=replace(certificate.assumptions, hold_period=period, crackle=crackle),
    )


def test_check_covers_the_hold_assumption():
    base = Certificate.load(shipped_certificates()["flat-rate-map1-calm"])
    limits = Limits(velocity=1.0, acceleration=2.0, jerk=5.0, snap=40.0)
    held = _hold_certificate(base)
    held.check_covers(limits, PlanFacts("min-snap", 1.0, 0.01))
    held.check_covers(limits, PlanFacts("min-snap", 1.0))  # default 100 Hz
    assert held.covers(limits, PlanFacts("min-snap", 2.0, 0.005))
    refusals = {
        "segment duration must be given": dict(control_period=0.01),
        "holds for 0.02": dict(segment_duration=1.0, control_period=0.02),
        "off the 0.01 s sample grid": dict(segment_duration=1.005, control_period=0.01),
        "the plan allows 560": dict(segment_duration=0.5, control_period=0.01),
    }
    for message, plan in refusals.items():
        with pytest.raises(InputError, match=message):
            held.check_covers(limits, PlanFacts("min-snap", **plan), source="held")
        assert not held.covers(limits, PlanFacts("min-snap", **plan))
    # A certificate without the hold assumption keeps today's meaning (not checked).
    assert base.covers(limits, PlanFacts("min-snap", 0.5, 0.02))
    # A mission's facts carry the segment duration a spline-only plan lacks.
    mission = fbl_reach_avoid(2)
    facts = PlanFacts.of(mission.planner)
    assert facts == PlanFacts("min-snap", 1.0, None)
    assert PlanFacts.of(mission.planner, 0.005).control_period == 0.005
    assert held.covers(limits, facts)
    assert not held.covers(limits, PlanFacts(mission.planner.spline))
    # The assumption survives the file round trip; absent, it is not written.
    data = held.to_json()
    assert data["assumptions"]["hold_period"] == 0.01 and data["assumptions"]["crackle"] == 280
    assert "hold_period" not in base.to_json()["assumptions"]


@pytest.fixture(scope="module")
def held_map0(tmp_path_factory):
    """flat-rate-map0-calm's settings with the allowance of a 2 ms hold (about 30 s)."""
    settings = replace(
        PRESETS["flat-rate-map0-calm"], hold_period=0.002, crackle=min_snap_crackle(40.0, 1.0)
    )
    result = synthesize_rate_axes(settings)
    path = tmp_path_factory.mktemp("hold") / "flat-rate-map0-calm-500hz.json"
    certificate_from_rate_axes(result).save(path)
    return settings, result, path


@pytest.mark.slow
def test_hold_certificate_is_proven_verified_and_a_broken_allowance_is_caught(held_map0):
    settings, result, path = held_map0
    assert result.allowance.covers(result.required)
    certificate = Certificate.load(path)
    assert certificate.assumptions.hold_period == 0.002
    assert "sample-and-hold is proven" in certificate.notes["soundness"]
    assert "Runge-Kutta" in certificate.notes["soundness"]
    report = verify_certificate(certificate, FAST)
    assert report.passed, report.lines()
    assert any("hold allowance (proof re-check" in c.name for c in report.checks)
    assert any("held law on the rigid body (sampled)" in c.name for c in report.checks)
    # Halved in the file: the recomputed allowance exceeds it and the blocks' re-check with
    # it no longer decides the proof; verify fails.
    data = json.loads(path.read_text())
    for key in ("ratio_drift", "thrust_drift"):
        data["notes"]["hold_allowance"][key] /= 2.0
    halved = path.with_name("halved.json")
    halved.write_text(json.dumps(data))
    report = verify_certificate(Certificate.load(halved), FAST)
    check = next(c for c in report.checks if "hold allowance (proof re-check" in c.name)
    assert not check.passed and not report.passed
    # A synthesis with half the allowance: the recomputed one is not within it.
    half = replace(result.allowance, ratio_drift=result.allowance.ratio_drift / 2,
                   thrust_drift=result.allowance.thrust_drift / 2)  # fmt: skip
    blocks = rate_blocks(settings, half)
    P, K = [b.P for b in result.blocks], [b.K for b in result.blocks]
    assert not half.covers(allowance_of(settings, blocks, P, K))
    # And the blocks of the certificate fail the re-check with a much larger drift.
    double = replace(result.allowance, ratio_drift=4 * result.allowance.ratio_drift)
    margins = [recheck(b, p, k) for b, p, k in
               zip(rate_blocks(settings, double), P, K, strict=True)]  # fmt: skip
    assert min(margins) < 0


def test_hold_allowance_json_round_trip():
    allowance = HoldAllowance(0.01, 280.0, 0.1, 1.0, 50.0, 90.0, 0.07)
    assert HoldAllowance.from_json(allowance.to_json()) == allowance
    with pytest.raises(KeyError):
        HoldAllowance.from_json({"hold_period": 0.01})


@pytest.mark.slow
def test_proven_hold_flight_from_the_boundary_stays_in_its_set(held_map0):
    """The audit's boundary direction on the 2 ms hold certificate, a reference whose snap
    switches every 30 ms (on the 2 ms grid, constant in between, inside the a/j/s boxes),
    flown by the FlightComputer at 500 Hz (RK3 at 1e-9): V/eta stays <= 1."""
    import importlib.util
    from pathlib import Path

    root = Path(__file__).resolve().parents[1]
    spec = importlib.util.spec_from_file_location("audit", root / "analysis" / "audit_flat_rate.py")
    audit_flat_rate = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(audit_flat_rate)
    _, _, path = held_map0
    audit = audit_flat_rate.Audit(str(path))
    e = np.array([0.00071, 0.0084, 3e-05, -0.00113, -0.00528, -0.0001, 0.01208, -0.00049,
                  -0.00188, -0.01945])  # fmt: skip
    e = e / np.sqrt(audit.values(e).max())
    a0, j0 = np.array([-0.999, -0.998, 0.999]), np.array([4.996, -5.0, -4.975])
    trajectory = audit_flat_rate.bang_bang_reference(
        audit.box, 1.2, 0.03, np.random.default_rng(2), a0, j0
    )
    a = trajectory.derivative(2).value(0.0)[:, 0]
    j = trajectory.derivative(3).value(0.0)[:, 0]
    start = audit_flat_rate.state_of(e, a, j, 3.127, 0.0095, audit.params.g)
    peak, clamps, clips, _ = audit_flat_rate.fly(
        audit, start, trajectory, 0.37, 0.002, 1.0, np.random.default_rng(2), "python"
    )
    assert peak <= 1.0 + 1e-9 and clamps == 0 and clips == 0


def test_settings_need_both_hold_fields(tmp_path):
    from drake_codesign.control.synthesis.settings import load_settings

    path = tmp_path / "held.yaml"
    path.write_text("mode: flat-rate\nhold_period: 0.002\ncrackle: 280\n")
    settings = load_settings(path)
    assert settings.hold_period == 0.002 and settings.assumptions().crackle == 280.0
    path.write_text("mode: flat-rate\nhold_period: 0.002\n")
    with pytest.raises(InputError, match="crackle"):
        load_settings(path)
    path.write_text("mode: improved\nhold_period: 0.002\ncrackle: 280\n")
    with pytest.raises(InputError, match="hold_period"):
        load_settings(path)


def _held_shipped(period: float, factor: float) -> Certificate:
    """flat-rate-map0-calm with a hold assumption of ``period`` and notes.hold_allowance
    set to ``factor`` times the allowance its own blocks need (its sets are thin enough that
    a 0.1 ms hold is proven by them as they are)."""
    certificate, problem = _shipped("flat-rate-map0-calm")
    crackle = min_snap_crackle(40.0, 1.0)
    settings = replace(PRESETS["flat-rate-map0-calm"], hold_period=period, crackle=crackle)
    blocks = rate_blocks(settings)
    gains = feedback_gains(certificate)
    P = [problem.blocks[k][1] for k in range(3)]
    K = [gains[b.output, list(b.indices)] for b in blocks]
    need = allowance_of(settings, blocks, P, K)
    carried = replace(need, ratio_drift=need.ratio_drift * factor,
                      thrust_drift=need.thrust_drift * factor,
                      velocity_disturbance=need.velocity_disturbance * factor)  # fmt: skip
    notes = {**certificate.notes, "hold_allowance": carried.to_json()}
    assumptions = replace(certificate.assumptions, hold_period=period, crackle=crackle)
    return replace(certificate, assumptions=assumptions, notes=notes)


def test_verify_checks_the_hold_proof_and_catches_a_halved_allowance():
    report = verify_certificate(_held_shipped(1e-4, 1.01), FAST)
    names = [c.name for c in report.checks]
    assert report.passed, report.lines()
    assert any("hold allowance (proof re-check, numpy)" in n for n in names)
    assert any("held law on the rigid body (sampled)" in n for n in names)
    halved = verify_certificate(_held_shipped(1e-4, 0.5), FAST)
    check = next(c for c in halved.checks if "proof re-check" in c.name)
    assert not check.passed and not halved.passed
    # At 1 ms the same blocks cannot carry their own allowance: the re-check fails.
    longer = verify_certificate(_held_shipped(1e-3, 1.01), FAST)
    assert not next(c for c in longer.checks if "proof re-check" in c.name).passed
    # Without hold_period verify runs no hold check (the certificate does not claim it).
    plain = verify_certificate(Certificate.load(shipped_certificates()["flat-rate-map0-calm"]),
                               FAST)  # fmt: skip
    assert not any("hold" in c.name for c in plain.checks)
