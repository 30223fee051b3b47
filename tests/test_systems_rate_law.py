"""The flat-rate law in the flight stack: the float law is the certified one, and it flies."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest

from drake_codesign.control import flat_rate as fr
from drake_codesign.control.certificate import Certificate, shipped_certificates
from drake_codesign.control.coordinates import evaluate_controller
from drake_codesign.control.synthesis.assemble import synthesize_certificate
from drake_codesign.control.synthesis.settings import PRESETS
from drake_codesign.errors import InputError
from drake_codesign.mission import fbl_reach_avoid
from drake_codesign.sim import simulate
from drake_codesign.systems.attitude_loop import RateLaw
from drake_codesign.systems.parameters import QuadrotorParameters
from drake_codesign.systems.reference import rest_to_rest_min_snap


@pytest.fixture(scope="module")
def certificate():
    windy = replace(
        PRESETS["flat-rate-map0-calm"],
        wind=0.5,
        angle_limit=0.2,
        rate_limit=0.8,
        thrust_deviation=0.36,
    )  # the best map0 point in wind 0.5 (0.28 m)
    return synthesize_certificate(windy)[0]


def test_float_law_is_the_certified_law(certificate):
    law = RateLaw(certificate, QuadrotorParameters())
    params = fr.law_from_certificate(certificate, "c")
    rng = np.random.default_rng(5)
    for _ in range(200):
        e = rng.uniform(-1, 1, 10) * np.array([0.1, 0.1, 0.1, 0.3, 0.3, 0.3, 0.2, 0.2, 0.8, 0.8])
        reference = np.concatenate([rng.uniform(-2, 2, 6), rng.uniform(-1, 1, 3),
                                    rng.uniform(-5, 5, 3)])  # fmt: skip
        snap = rng.uniform(-20, 20, 3)
        state = fr.state_from_error(e, reference[0:3], reference[3:6], reference[6:9],
                                    reference[9:12], rng.uniform(-3, 3), rng.uniform(-0.01, 0.01),
                                    params.g)  # fmt: skip
        feedback, clipped, wrench = law(state.tolist(), reference.tolist(), snap.tolist())
        raw = evaluate_controller(certificate, e)
        lower, upper = certificate.assumptions.input_lower, certificate.assumptions.input_upper
        np.testing.assert_allclose(feedback, np.clip(raw, lower, upper), atol=1e-9)
        assert clipped == bool(np.any(raw != np.clip(raw, lower, upper)))
        expected = fr.flat_rate_wrench(state, np.array(feedback), reference[6:9],
                                       reference[9:12], snap, params)  # fmt: skip
        np.testing.assert_allclose(wrench, expected, rtol=1e-9, atol=1e-9)


def test_law_refuses_another_uav(certificate):
    with pytest.raises(InputError, match="arm_length"):
        RateLaw(certificate, replace(QuadrotorParameters(), arm_length=1.0))


def test_flies_a_min_snap_reference_in_wind_inside_its_set_without_clamps(certificate):
    """Rotor-level plant, 100 Hz, random wind 0.5: the whole flight stays in the certified
    set (V <= eta at every dense sample, every group inside its bound), the mixer never
    clamps and the feedback is never clipped."""
    mission = fbl_reach_avoid(1)
    start = np.array(mission.drones[0].start)
    waypoints = np.array([start, start + [1.0, 1.0, 0.0], start + [1.0, 1.0, -0.6], start])
    trajectory = rest_to_rest_min_snap(waypoints, 4.0)
    times = np.linspace(0.0, trajectory.end_time(), 2001)
    a = certificate.assumptions
    for order, bound in ((1, a.velocity or math.inf), (2, a.acceleration), (3, a.jerk),
                         (4, a.snap)):  # fmt: skip
        assert np.abs(trajectory.derivative(order).vector_values(times)).max() <= bound
    result = simulate(mission, {"uav1": trajectory}, certificate, wind=0.5, seed=1,
                      duration=trajectory.end_time())  # fmt: skip
    assert result.mixer_clamps == {"uav1": 0}
    assert result.saturation_events == {"uav1": 0}
    assert result.max_lyapunov_ratio(certificate.eta)["uav1"] <= 1.0
    error = result.dense_tracking_error["uav1"]
    assert np.abs(error[:, 0:3]).max() <= certificate.delta_position
    assert np.abs(error[:, 3:6]).max() <= certificate.delta_velocity
    assert np.abs(error[:, 6:8]).max() <= certificate.delta_attitude


@pytest.mark.parametrize("name", ["flat-rate-map0-calm", "flat-rate-map1-calm"])
def test_zero_error_on_a_hover_reference_gives_the_hover_wrench(name):
    """On a hover reference with zero errors (any position, yaw 0) the shipped certificate's
    law asks exactly the hover wrench [m g, 0, 0, 0], unclipped."""
    certificate = Certificate.load(shipped_certificates()[name])
    parameters = QuadrotorParameters()
    law = RateLaw(certificate, parameters)
    state = [1.0, 2.0, 3.0] + [0.0] * 9
    reference = [1.0, 2.0, 3.0] + [0.0] * 9
    feedback, clipped, wrench = law(state, reference, [0.0, 0.0, 0.0])
    assert not clipped
    np.testing.assert_allclose(feedback, 0.0, atol=1e-12)
    np.testing.assert_allclose(wrench, [parameters.mass * parameters.g, 0, 0, 0], atol=1e-12)
