"""The sampled-data certificate of the flat-rate law at a 10 ms hold (map0 limits)."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from drake_codesign.control.hold_allowance import min_snap_crackle
from drake_codesign.control.rate_blocks import law_parameters, rate_blocks
from drake_codesign.control.sampled_checks import (
    SampledBlockSolution,
    check_sampled_block,
    effect_box,
    hold_map,
    recheck_sampled,
    sampled_drift,
)
from drake_codesign.control.synthesis.sampled_rate import SampledSynthesisResult, synthesize_sampled
from drake_codesign.control.synthesis.settings import PRESETS
from drake_codesign.control.verify_rate import _Problem, feedback_gains, held_errors

PERIOD = 0.01


def _settings():
    settings = PRESETS["flat-rate-map0-calm-100hz"]
    assert settings.crackle >= min_snap_crackle(settings.snap, 1.0)  # 1 s min-snap segments
    assert settings.hold_period == PERIOD and settings.model == "sampled"
    return settings


@pytest.fixture(scope="module")
def map0():
    """The shipped flat-rate-map0-calm-100hz as blocks (P = c times V's part, K, c)."""
    certificate = _shipped_sampled()
    settings = _settings()
    problem = _Problem(certificate, "shipped")
    parts = {tuple(support): B for support, B in problem.blocks}
    levels = certificate.notes["sampled"]["levels"]
    gains = feedback_gains(certificate)
    solutions = tuple(
        SampledBlockSolution(b, parts[tuple(b.indices)] * levels[b.name],
                             gains[b.output, list(b.indices)], 0.0, 0.0, levels[b.name])
        for b in rate_blocks(settings)
    )  # fmt: skip
    return SampledSynthesisResult(settings, sampled_drift(settings), solutions, gains, 0.0)


@pytest.mark.parametrize(
    "P", [np.diag([1.0, 1.0, -1.0, 1.0]), np.full((4, 4), np.nan)], ids=["indefinite", "nan"]
)
def test_the_sampled_recheck_fails_a_matrix_that_is_no_ellipsoid(P):
    """A NaN P raised LinAlgError from the eigenvalue solver instead of failing (-1)."""
    settings = _settings()
    x_block = rate_blocks(settings)[0]
    K = np.array([-1.0, -1.0, -1.0, -1.0])
    assert recheck_sampled(x_block, P, K, sampled_drift(settings), 1.0) == -1.0


@pytest.mark.slow
def test_map0_synthesis_at_10ms_reproduces_the_shipped_certificate(map0):
    """The synthesis (about 20-40 s) finds the shipped bounds again."""
    result = synthesize_sampled(_settings())
    assert np.allclose(result.error_bounds(), map0.error_bounds(), rtol=1e-3)
    for solution in result.blocks:
        check = check_sampled_block(solution, result.drift)
        assert check["margin"] >= 0 and check["level"] <= solution.level


def test_hold_map_is_the_matrix_exponential():
    from scipy.linalg import expm

    A = np.array([[0, 1, 0, 0], [0, 0, 9.3, 0], [0, 0, 0, 1], [0, 0, 0, 0.0]])
    B = np.array([[0.0], [0], [0], [1]])
    Ad, Bd = hold_map(A, B, 0.01)
    big = expm(np.block([[A, B], [np.zeros((1, 5))]]) * 0.01)
    assert np.allclose(Ad, big[:4, :4], atol=1e-14)
    assert np.allclose(Bd, big[:4, 4:], atol=1e-14)


def test_shipped_map0_blocks_pass_the_rechecks_at_10ms(map0):
    bounds = map0.error_bounds()
    assert bounds[:3].max() < 0.02  # delta_position of the in-between set, m
    for solution in map0.blocks:
        assert 1.0 <= solution.level < 1.5
        check = check_sampled_block(solution, map0.drift)
        assert check["margin"] >= 0
        assert check["level"] <= solution.level
        limits = dict(solution.block.state_limits)
        for i, bound in limits.items():
            assert solution.extents[i] <= bound  # design bounds hold between samples


def test_a_broken_certificate_fails_the_rechecks(map0):
    x = map0.blocks[0]
    scaled_gain = replace(x, K=1.6 * x.K)
    enlarged = replace(x, P=x.P / 1.5)
    halved = replace(x, level=x.level / 2)
    for broken in (scaled_gain, enlarged, halved):
        check = check_sampled_block(broken, map0.drift)
        assert check["margin"] < 0 or check["level"] > broken.level


def _flights(map0, n, rng):
    """Held flights (n, 21, 10) from points of the sample-time set, references at bounds."""
    s = map0.settings
    h = PERIOD
    e = np.zeros((n, 10))
    for b in map0.blocks:
        u = rng.standard_normal((n, b.block.size))
        u /= np.sqrt(np.einsum("ni,ij,nj->n", u, b.P, u))[:, None]
        on = rng.uniform(size=(n, 1)) < 0.7
        e[:, list(b.block.indices)] = u * np.where(on, 1.0, rng.uniform(0, 1, (n, 1)))
    C = map0.drift.crackle
    keep_a = 1.0 - (s.jerk * h + s.snap * h * h / 2 + C * h**3 / 6) / s.acceleration
    keep_j = 1.0 - (s.snap * h + C * h * h / 2) / s.jerk
    corners = rng.choice([-1.0, 1.0], (n, 3))
    reference = (
        corners * s.acceleration * keep_a,
        rng.choice([-1.0, 1.0], (n, 3)) * s.jerk * keep_j,
        rng.choice([-1.0, 1.0], (n, 3)) * s.snap * (1.0 - C * h / s.snap),
        rng.uniform(-np.pi, np.pi, n),
        rng.choice([-1.0, 1.0, 0.0], n) * law_parameters(s).yaw_rate_limit,
    )
    crackle = rng.choice([-1.0, 1.0], (n, 3)) * C
    return e, reference, held_errors(e, reference, crackle, map0.K, law_parameters(s), h)


def test_one_hold_map_dominates_the_rigid_body_under_the_held_law(map0):
    """e(s) - M(s, gamma_k) e_k stays inside the proven disturbance box at every substep.

    The chain gain at the sample is g + a_z, plus the held thrust feedback k_t / m with
    thrust_leak "split" (flat_rate.thrust_leak: the leak (k_t/m) e8 is then in the gain, not
    in the box)."""
    rng = np.random.default_rng(3)
    e, reference, flights = _flights(map0, 150, rng)
    g = map0.settings.g
    gamma = g + reference[0][:, 2]
    if map0.settings.thrust_leak == "split":
        gamma = gamma + (e @ map0.K[0]) / map0.settings.mass
    worst_fraction = 0.0
    for b in map0.blocks:
        idx = list(b.block.indices)
        for k in range(1, flights.shape[1]):
            s = PERIOD * k / (flights.shape[1] - 1)
            box = effect_box(b.block, map0.drift, s)
            for i in range(len(e)):
                A, B = b.block.vertex_matrices()[0]
                if b.block.size == 4:
                    A = A.copy()
                    A[1, 2] = gamma[i] if b.block.name == "x" else -gamma[i]
                Ad, Bd = hold_map(A, B, s)
                predicted = (Ad + Bd @ b.K[None, :]) @ e[i, idx]
                residual = np.abs(flights[i, k, idx] - predicted)
                assert np.all(residual <= box), (b.block.name, k, residual, box)
                worst_fraction = max(worst_fraction, float((residual / box).max()))
    assert worst_fraction > 0.05  # the residual is not trivially small against the bound


def test_held_flights_stay_in_the_in_between_set_and_return_to_the_sample_set(map0):
    rng = np.random.default_rng(4)
    e, _reference, flights = _flights(map0, 300, rng)
    for b in map0.blocks:
        idx = list(b.block.indices)
        V = np.einsum("nki,ij,nkj->nk", flights[:, :, idx], b.P, flights[:, :, idx])
        assert V.max() <= b.level
        assert V[:, -1].max() <= 1.0
        assert V[:, 0].max() > 0.99  # flights start on the boundary


# -- the shipped sampled-data certificate and verify ------------------------------------------


def _shipped_sampled():
    from drake_codesign.control.certificate import Certificate, shipped_certificates

    return Certificate.load(shipped_certificates()["flat-rate-map0-calm-100hz"])


def _verify(certificate):
    from drake_codesign.control.verify import VerifyOptions, verify_certificate

    return verify_certificate(certificate, VerifyOptions(n_boundary=120, n_interior=50))


def test_shipped_sampled_certificate_verifies_and_claims_the_hold():
    from drake_codesign.cli.verify import claim_line

    certificate = _shipped_sampled()
    a = certificate.assumptions
    assert a.hold_period == PERIOD and a.crackle == pytest.approx(280.0)
    assert "proven in discrete time" in certificate.notes["soundness"]
    assert "proven in discrete time" in claim_line(certificate)
    report = _verify(certificate)
    assert report.passed, report.lines()
    assert [c.name.split(" ")[0] for c in report.checks] == [
        "sampled-data", "rotor", "feedback", "delta", "held",
    ]  # fmt: skip


def test_a_broken_shipped_sampled_certificate_fails_verify():
    from drake_codesign.control.polynomial import MaxOfPolynomials, SparsePolynomial

    certificate = _shipped_sampled()
    scaled = {k: SparsePolynomial(p.exponents, 1.6 * p.coefficients)
              for k, p in certificate.controller.items()}  # fmt: skip
    enlarged = MaxOfPolynomials(
        tuple(SparsePolynomial(p.exponents, p.coefficients / 1.5) for p in certificate.V.parts)
    )
    notes = dict(certificate.notes)
    notes["sampled"] = dict(notes["sampled"])
    notes["sampled"]["levels"] = {k: v / 2 for k, v in notes["sampled"]["levels"].items()}
    for broken in (
        replace(certificate, controller=scaled),
        replace(certificate, V=enlarged),
        replace(certificate, notes=notes),
    ):
        report = _verify(broken)
        assert not report.passed
        assert not report.checks[0].passed  # the discrete proof re-check catches each


def test_fbl_reach_avoid_flies_the_certificate_that_proves_the_hold():
    from drake_codesign.mission import load_mission
    from drake_codesign.pipeline import mission_certificate

    name, certificate = mission_certificate(load_mission("fbl-reach-avoid"))
    assert name == "flat-rate-map0-calm-100hz"
    assert "sampled" in certificate.notes


def test_fbl_multi_mission_flies_the_certificate_that_proves_the_hold():
    from drake_codesign.mission import load_mission
    from drake_codesign.pipeline import mission_certificate

    name, certificate = mission_certificate(load_mission("fbl-multi-mission"))
    assert name == "flat-rate-map1-calm-100hz"
    assert "sampled" in certificate.notes and certificate.assumptions.hold_period == PERIOD


def test_fbl_multi_mission_jerk_limit_does_not_bind_its_min_snap_plan():
    """The mission declares jerk 3.5 (what the map1 hold proof covers), not 5: with its 1 s
    min-snap segments the snap limit 40 bounds every segment's displacement first, so both
    jerk limits give the same planner constraint (the same plan and robustness)."""
    from drake_codesign.mission import load_mission
    from drake_codesign.planning.constraints import displacement_bound
    from drake_codesign.planning.shapes import MIN_SNAP

    mission = load_mission("fbl-multi-mission")
    limits, T = mission.limits, mission.planner.segment_duration
    assert limits.jerk == 3.5 and limits.snap == 40.0 and T == 1.0
    declared = displacement_bound(T, limits.acceleration, limits.jerk, limits.snap, MIN_SNAP)
    fbl = displacement_bound(T, limits.acceleration, 5.0, limits.snap, MIN_SNAP)
    assert declared == fbl == limits.snap * T**4 / MIN_SNAP.peak_snap
    assert MIN_SNAP.peak_jerk * declared / T**3 < limits.jerk  # the plan's jerk: 3.42


def test_map1_100hz_preset_is_what_the_shipped_certificate_claims():
    from drake_codesign.control.certificate import Certificate, shipped_certificates

    settings = PRESETS["flat-rate-map1-calm-100hz"]
    shipped = Certificate.load(shipped_certificates()["flat-rate-map1-calm-100hz"])
    for key in ("acceleration", "jerk", "snap", "wind", "hold_period", "crackle"):
        assert getattr(shipped.assumptions, key) == getattr(settings.assumptions(), key), key
    assert settings.crackle >= min_snap_crackle(settings.snap, 1.0)
    assert shipped.delta_position < 0.04


def test_100_hz_flight_of_an_admissible_reference_from_the_sample_set_boundary():
    """The flight stack (FlightComputer at 100 Hz, rigid body) with the shipped sampled
    certificate, from a point on the sample-time set's boundary, a bang-bang snap reference
    that jumps only on the 10 ms grid (crackle 0 in between: admissible): V/eta <= 1 on a
    1 ms log (the in-between set, proven), no clamp, no clip."""
    import importlib.util
    from pathlib import Path

    root = Path(__file__).resolve().parents[1]
    spec = importlib.util.spec_from_file_location("audit", root / "analysis" / "audit_flat_rate.py")
    audit_flat_rate = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(audit_flat_rate)
    audit = audit_flat_rate.Audit("flat-rate-map0-calm-100hz")
    levels = audit.certificate.notes["sampled"]["levels"]
    rng = np.random.default_rng(5)
    e = rng.standard_normal(10)
    e = e / np.sqrt(audit.values(e).max() * levels["x"])  # V/eta = 1 / c on the worst block
    trajectory = audit_flat_rate.bang_bang_reference(audit.box, 0.6, 0.03, rng)
    a = trajectory.derivative(2).value(0.0)[:, 0]
    j = trajectory.derivative(3).value(0.0)[:, 0]
    start = audit_flat_rate.state_of(e, a, j, 0.7, 0.0, audit.params.g)
    peak, clamps, clips, _ = audit_flat_rate.fly(
        audit, start, trajectory, 0.37, PERIOD, 0.6, np.random.default_rng(2), "python"
    )
    assert peak <= 1.0 and clamps == 0 and clips == 0
    assert peak > 0.5  # the flight starts near the boundary of its set
