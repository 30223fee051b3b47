"""Flat-rate mode: the rate law on the true rigid body, the rotor budget, synthesis, verify."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest

from drake_codesign.control import flat_rate as fr
from drake_codesign.control.certificate import Certificate, PlanFacts, shipped_certificates
from drake_codesign.control.polynomial import MaxOfPolynomials, SparsePolynomial
from drake_codesign.control.rate_blocks import law_parameters, rate_blocks, recheck
from drake_codesign.control.synthesis.assemble import synthesize_certificate
from drake_codesign.control.synthesis.settings import (
    PRESETS,
    SynthesisSettings,
    settings_from_mapping,
)
from drake_codesign.control.verify import VerifyOptions, verify_certificate
from drake_codesign.errors import InputError
from drake_codesign.mission import Limits
from drake_codesign.systems.mixer import squared_rotor_speeds
from drake_codesign.systems.parameters import QuadrotorParameters
from drake_codesign.systems.quadrotor import rigid_body_derivatives

LAW = fr.RateLawParameters()
SETTINGS = SynthesisSettings(
    mode="flat-rate", model="axes", acceleration=1.0, jerk=5.0, snap=20.0, wind=0.5,
    angle_limit=0.2, rate_limit=1.0, thrust_deviation=0.36, objective="position",
    max_pole_radius=20.0,
)  # fmt: skip
FAST = VerifyOptions(n_boundary=1500, n_interior=800, n_adversarial=24, climb_steps=60)


def _samples(n, rng, scale=1.0):
    box = np.array([0.1, 0.1, 0.1, 0.3, 0.3, 0.3, 0.2, 0.2, 1.0, 1.0])
    e = rng.uniform(-1, 1, (n, 10)) * scale * box
    a = rng.uniform(-2, 2, (n, 3))
    j = rng.uniform(-5, 5, (n, 3))
    s = rng.uniform(-20, 20, (n, 3))
    psi = rng.uniform(-math.pi, math.pi, n)
    w_z = rng.uniform(-0.01, 0.01, n)
    return e, a, j, s, psi, w_z


def test_law_constants_are_the_simulated_uavs():
    plant = QuadrotorParameters()
    for name in ("mass", "Ix", "Iy", "Iz", "g", "thrust_coefficient", "arm_length",
                 "drag_coefficient", "max_rotor_speed"):  # fmt: skip
        assert getattr(LAW, name) == getattr(plant, name), name


def test_state_from_error_inverts_the_error_map():
    e, a, j, _, psi, w_z = _samples(200, np.random.default_rng(0))
    p, v = np.zeros((200, 3)), np.ones((200, 3))
    state = fr.state_from_error(e, p, v, a, j, psi, w_z, LAW.g)
    np.testing.assert_allclose(fr.flat_rate_error(state, p, v, a, j, LAW.g), e, atol=1e-12)
    np.testing.assert_allclose(fr.body_rates(state)[:, 2], w_z, atol=1e-14)
    np.testing.assert_allclose(state[:, 5], psi, atol=1e-14)


def test_vectorized_rigid_body_is_the_plants():
    rng = np.random.default_rng(1)
    e, a, j, s, psi, w_z = _samples(40, rng)
    state = fr.state_from_error(e, np.zeros((40, 3)), np.zeros((40, 3)), a, j, psi, w_z, LAW.g)
    wrench = np.column_stack([rng.uniform(3, 8, 40), rng.uniform(-1, 1, (40, 3))])
    wind = rng.uniform(-0.5, 0.5, (40, 3))
    ours = fr.rigid_body_rates(state, wrench, wind, LAW)
    plant = QuadrotorParameters()
    theirs = np.array([
        rigid_body_derivatives(list(state[i]), wrench[i, 0], wrench[i, 1:], list(wind[i]), plant,
                               sin=math.sin, cos=math.cos)
        for i in range(40)
    ])  # fmt: skip
    np.testing.assert_allclose(ours, theirs, atol=1e-12)


def test_the_law_makes_the_true_rigid_body_three_exact_chains():
    """d e / dt along the plant's own derivative (central difference) = the chains of the
    module docstring, at random states with any yaw, references and feedback."""
    rng = np.random.default_rng(2)
    n = 300
    e, a, j, s, psi, w_z = _samples(n, rng)
    p, v = rng.uniform(-1, 1, (n, 3)), rng.uniform(-1, 1, (n, 3))
    crackle = rng.uniform(-50, 50, (n, 3))
    state = fr.state_from_error(e, p, v, a, j, psi, w_z, LAW.g)
    k = rng.uniform(-1, 1, (n, 3)) * np.array([0.4, 6, 6])
    wind = rng.uniform(-0.5, 0.5, (n, 3))
    wrench = fr.flat_rate_wrench(state, k, a, j, s, LAW)
    plant = QuadrotorParameters()
    flow = np.array([
        rigid_body_derivatives(list(state[i]), wrench[i, 0], wrench[i, 1:], list(wind[i]), plant,
                               sin=math.sin, cos=math.cos)
        for i in range(n)
    ])  # fmt: skip

    def error_at(h):
        return fr.flat_rate_error(
            state + h * flow, p + h * v + h * h / 2 * a, v + h * a + h * h / 2 * j,
            a + h * j + h * h / 2 * s, j + h * s + h * h / 2 * crackle, LAW.g,
        )  # fmt: skip

    h = 1e-5
    rate = (error_at(h) - error_at(-h)) / (2 * h)
    gamma = a[:, 2] + LAW.g
    r = fr.ThrustDirection.of(state).r
    expected = np.zeros((n, 10))
    expected[:, 0:3] = e[:, 3:6]
    expected[:, 3] = gamma * e[:, 7] + k[:, 0] / LAW.mass * r[:, 0] + wind[:, 0]
    expected[:, 4] = -gamma * e[:, 6] + k[:, 0] / LAW.mass * r[:, 1] + wind[:, 1]
    expected[:, 5] = k[:, 0] / LAW.mass + wind[:, 2]
    expected[:, 6], expected[:, 7] = e[:, 9], e[:, 8]
    expected[:, 8], expected[:, 9] = k[:, 2], k[:, 1]
    np.testing.assert_allclose(rate, expected, atol=1e-7)


def test_rotor_budget_covers_dense_sampling_of_the_set():
    """On states with |e7|, |e8| <= alpha, |e9|, |e10| <= beta, |k_t| <= kappa, |v| <= V and
    |w_z| <= Omega, every squared rotor speed of the law's wrench lies in [0, w_max^2], and
    the torques stay inside the budget's bounds."""
    s = SETTINGS
    budget = fr.rotor_budget(s.acceleration, s.jerk, s.snap, s.angle_limit, s.rate_limit,
                             s.thrust_deviation, LAW)  # fmt: skip
    assert budget.feedback_limit > 0
    rng = np.random.default_rng(3)
    n = 200_000
    box = np.array([0, 0, 0, 0, 0, 0, s.angle_limit, s.angle_limit, s.rate_limit, s.rate_limit])
    e = rng.choice([-1.0, 1.0], (n, 10)) * box * np.where(rng.uniform(size=(n, 1)) < 0.5, 1.0,
                                                          rng.uniform(0, 1, (n, 10)))  # fmt: skip
    a = rng.choice([-1.0, 1.0], (n, 3)) * s.acceleration
    j = rng.choice([-1.0, 1.0], (n, 3)) * s.jerk
    snap = rng.choice([-1.0, 1.0], (n, 3)) * s.snap
    psi = rng.uniform(-math.pi, math.pi, n)
    w_z = rng.choice([-1.0, 1.0], n) * LAW.yaw_rate_limit
    k = rng.choice([-1.0, 1.0], (n, 3)) * np.array([s.thrust_deviation, budget.feedback_limit,
                                                    budget.feedback_limit])  # fmt: skip
    state = fr.state_from_error(e, np.zeros((n, 3)), np.zeros((n, 3)), a, j, psi, w_z, LAW.g)
    wrench = fr.flat_rate_wrench(state, k, a, j, snap, LAW)
    torques = np.abs(wrench[:, 1:3]).max()
    assert torques <= budget.torque
    assert np.abs(wrench[:, 3]).max() <= budget.yaw_torque
    assert budget.thrust_low <= wrench[:, 0].min() and wrench[:, 0].max() <= budget.thrust_high
    assert np.linalg.norm(fr.body_rates(state)[:, :2], axis=1).max() <= budget.body_rate
    speeds = np.array(squared_rotor_speeds(wrench.T, QuadrotorParameters()))
    assert speeds.min() >= 0.0
    assert speeds.max() <= LAW.max_rotor_speed**2


def test_budget_refuses_limits_the_rotors_cannot_fly():
    with pytest.raises(Exception, match="rotors leave no torque"):
        rate_blocks(replace(SETTINGS, acceleration=2.0, jerk=10.0, snap=50.0))


@pytest.fixture(scope="module")
def certificate() -> Certificate:
    certificate, result = synthesize_certificate(SETTINGS)
    for solution in result.blocks:
        assert recheck(solution.block, solution.P, solution.K) >= 0
    return certificate


def test_synthesis_is_a_proof_with_bounds_inside_the_limits(certificate, tmp_path):
    assert certificate.mode == "flat-rate" and certificate.proof
    assert isinstance(certificate.V, MaxOfPolynomials)
    bounds = np.array(certificate.notes["error_bounds"])
    assert bounds[6:8].max() <= SETTINGS.angle_limit
    assert bounds[8:].max() <= SETTINGS.rate_limit
    assert certificate.notes["rate_law"] == law_parameters(SETTINGS).to_json()
    assert "100 Hz" in certificate.notes["soundness"]
    path = tmp_path / "flat-rate.json"
    certificate.save(path)
    again = Certificate.load(path)
    assert again.assumptions.snap == SETTINGS.snap
    assert again.to_json() == certificate.to_json()


def test_the_near_miss_shrink_is_recorded_as_applied(certificate):
    """notes.axes.<block>.near_miss_shrink is the factor the synthesis applied to the
    solver's P (issue 12); the shipped calm flat-rate files record theirs."""
    for block in certificate.notes["axes"].values():
        assert block["near_miss_shrink"] in (1.0, 1.0001, 1.001)
    for name in ("flat-rate-map0-calm", "flat-rate-map1-calm", "flat-rate-map0-calm-100hz",
                 "flat-rate-map1-calm-100hz"):  # fmt: skip
        shipped = Certificate.load(shipped_certificates()[name])
        factors = {b: n["near_miss_shrink"] for b, n in shipped.notes["axes"].items()}
        assert set(factors) == {"x", "y", "z"} and set(factors.values()) <= {1.0, 1.0001, 1.001}
        if shipped.notes["synthesis_model"] == "axes-sampled":  # never shrinks
            assert set(factors.values()) == {1.0}


def test_verify_accepts_the_certificate_and_refutes_broken_ones(certificate):
    assert verify_certificate(certificate, FAST).passed
    weak = {k: SparsePolynomial(p.exponents, 0.5 * p.coefficients)
            for k, p in certificate.controller.items()}  # fmt: skip
    report = verify_certificate(replace(certificate, controller=weak), FAST)
    assert not report.checks[0].passed  # invariance fails
    report = verify_certificate(replace(certificate, eta=1.5), FAST)
    assert not report.passed
    weaker_rotors = dict(certificate.notes, rate_law=dict(certificate.notes["rate_law"],
                                                          arm_length=0.5))  # fmt: skip
    report = verify_certificate(replace(certificate, notes=weaker_rotors), FAST)
    assert not report.checks[1].passed  # the rotors clamp


def test_coverage_needs_a_jerk_continuous_plan(certificate):
    limits = Limits(velocity=0.75, acceleration=1.0, jerk=5.0, snap=20.0)
    assert certificate.covers(limits, PlanFacts("min-snap"))
    for spline in ("min-jerk", None):  # a min-jerk plan's jerk jumps, whatever its snap limit
        assert not certificate.covers(limits, PlanFacts(spline))
    with pytest.raises(InputError, match="min-snap plans only"):
        certificate.check_covers(limits, PlanFacts("min-jerk"))


def test_coverage_needs_a_snap_bound(certificate):
    limits = Limits(velocity=0.75, acceleration=1.0, jerk=5.0)
    assert not certificate.covers(limits, PlanFacts(), wind=0.5)  # a min-jerk plan bounds no snap
    with pytest.raises(InputError, match="snap"):
        certificate.check_covers(limits, PlanFacts())


def test_settings_need_a_snap_bound():
    with pytest.raises(InputError, match="snap"):
        settings_from_mapping({"mode": "flat-rate", "snap": None}, "s.yaml")
    settings = settings_from_mapping({"mode": "flat-rate", "wind": 0.25}, "s.yaml")
    assert settings.snap == PRESETS["flat-rate-map0-calm"].snap and settings.wind == 0.25
