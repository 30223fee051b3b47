"""Dense checks: tracking errors between the mission's samples, and their continuous-time bound."""

from __future__ import annotations

import numpy as np
import pytest
from pydrake.polynomial import Polynomial
from pydrake.trajectories import PiecewisePolynomial
from test_sim_support import lqr_certificate

from drake_codesign.mission import fbl_reach_avoid
from drake_codesign.sim import SimulationResult, log_period, max_abs_acceleration, simulate
from drake_codesign.systems.parameters import ControlTiming
from drake_codesign.systems.reference import rest_to_rest_min_jerk
from drake_codesign.trace import Trace

MISSION = fbl_reach_avoid(1)  # 1 UAV, horizon 6 s, sample period 0.05 s
CERTIFICATE = lqr_certificate()
BUMP_START, BUMP_LENGTH, BUMP_HEIGHT = 1.005, 0.04, 0.05  # s, s, m: inside (1.00, 1.05)


def bump_plan(start: np.ndarray) -> PiecewisePolynomial:
    """Hover at ``start``, except a C^2 bump of BUMP_HEIGHT m in x during (1.005, 1.045) s.

    The bump is 64 s^3 (1 - s)^3 (s = (t - 1.005) / 0.04): zero value, slope and curvature at
    both ends, height 1 at s = 1/2; no 0.05 s sample falls inside it.
    """
    shape = 64.0 * np.array([0, 0, 0, 1, -3, 3, -1]) / BUMP_LENGTH ** np.arange(7)

    def segment(bump: bool) -> np.ndarray:
        rows = [Polynomial(np.array([start[i]])) for i in range(3)]
        if bump:
            rows[0] = Polynomial(np.concatenate([[start[0]], np.zeros(6)]) + BUMP_HEIGHT * shape)
        return np.array(rows, dtype=object).reshape(3, 1)

    breaks = [0.0, BUMP_START, BUMP_START + BUMP_LENGTH, 6.0]
    return PiecewisePolynomial([segment(False), segment(True), segment(False)], breaks)


@pytest.fixture(scope="module")
def bumped():
    drone = MISSION.drones[0]
    return simulate(MISSION, {drone.name: bump_plan(drone.start)}, CERTIFICATE)


def test_dense_log_catches_an_error_excursion_between_the_samples(bumped):
    """The reference leaves and returns between two 0.05 s samples: the UAV cannot follow, so
    the error reaches nearly the bump's height at the dense samples, yet the 0.05 s samples
    (sim.csv) see only the UAV's small response."""
    sampled = np.abs(bumped.tracking_error["uav1"][:, 0:3]).max()
    dense = bumped.max_tracking_error()["uav1"]["position"]
    assert bumped.dense_trace.sample_period == pytest.approx(0.01)
    assert sampled < 0.01 < 0.03 < dense <= BUMP_HEIGHT
    assert bumped.position_error_bound()["uav1"] >= BUMP_HEIGHT * 0.95  # the true peak


def test_dense_trace_subsamples_to_the_trace(bumped):
    """The same flight: every 5th dense sample is a sample of the trace (accelerations are
    logged at the sample period only; rotor speeds, held values that change at these very
    instants, are left out)."""
    dense, sampled = bumped.dense_trace.states, bumped.trace.states
    np.testing.assert_allclose(dense[:, ::5, 0:6], sampled[:, :, 0:6], rtol=0, atol=1e-12)
    assert np.isnan(dense[:, :, 6:9]).all() and np.isfinite(sampled).all()
    np.testing.assert_allclose(bumped.dense_trace.t[::5], bumped.trace.t, atol=1e-12)
    for column in ("uav1.phi", "uav1.theta"):
        values = bumped.trace.extra[column]
        np.testing.assert_allclose(bumped.dense_trace.extra[column][::5], values, atol=1e-12)
    assert set(bumped.dense_trace.extra) == set(bumped.trace.extra)
    np.testing.assert_allclose(
        bumped.dense_tracking_error["uav1"][::5], bumped.tracking_error["uav1"], atol=1e-12
    )


def test_plan_acceleration_peak_is_exact():
    plan = bump_plan(np.zeros(3))
    t = np.linspace(0.0, 6.0, 600_001)
    sampled = np.abs(plan.derivative(2).vector_values(t)).max(axis=1)
    exact = max_abs_acceleration(plan, 6.0)
    assert np.all(exact >= sampled - 1e-9) and np.allclose(exact, sampled, rtol=1e-6, atol=1e-12)
    tour = rest_to_rest_min_jerk(np.array([[0, 0, 0], [1, -0.5, 0.2], [1, -0.5, 0.2]]), 2.0)
    peak = np.array([1.0, 0.5, 0.2]) * 10 / np.sqrt(3) / 2.0**2  # min-jerk: 10/sqrt(3) D / T^2
    np.testing.assert_allclose(max_abs_acceleration(tour, 4.0), peak)


def test_position_error_bound_covers_peaks_between_samples():
    """e(t) = c sin(w t + pi/4) with period 4 h: every dense sample sees c / sqrt(2), the peaks
    c lie between them; the bound is sound (>= c) and no larger than its terms say."""
    h, c = 0.01, 0.02
    w = 2 * np.pi / (4 * h)
    t = h * np.arange(601)
    error = np.zeros((t.size, 8))
    error[:, 0], error[:, 3] = c * np.sin(w * t + np.pi / 4), c * w * np.cos(w * t + np.pi / 4)
    trace = Trace(t=t, drone_names=("uav1",), states=np.zeros((1, t.size, 9)))
    result = SimulationResult(
        trace=trace, tracking_error={"uav1": error}, commands={}, saturation_events={},
        mixer_clamps={}, wall_time_s=0.0, model="ideal", dense_trace=trace,
        dense_tracking_error={"uav1": error}, error_acceleration_bound=np.full(3, c * w**2),
    )  # fmt: skip
    dense, bound = result.max_tracking_error()["uav1"]["position"], result.position_error_bound()
    assert dense == pytest.approx(c / np.sqrt(2))
    allowance = c * w * h / 2 / np.sqrt(2) + c * w**2 * h**2 / 8
    assert c <= bound["uav1"] == pytest.approx(dense + allowance)


def test_log_period_divides_the_sample_period_and_reaches_the_control_period():
    assert log_period(0.05, ControlTiming()) == pytest.approx(0.01)
    assert log_period(0.05, ControlTiming(0.002, 0.002)) == pytest.approx(0.002)
    assert log_period(0.05, ControlTiming(0.02, 0.02)) == pytest.approx(0.05 / 3)
    assert log_period(0.05, ControlTiming(0.1, 0.1)) == pytest.approx(0.05)
