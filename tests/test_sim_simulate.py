"""simulate(): traces, errors, counters, wind, and every bad input it must refuse."""

from __future__ import annotations

import dataclasses
import os

import numpy as np
import pytest
from test_sim_support import lqr_certificate

from drake_codesign.control.polynomial import SparsePolynomial
from drake_codesign.errors import InputError
from drake_codesign.mission import fbl_reach_avoid
from drake_codesign.sim import SimulationDiverged, WindSettings, random_winds, simulate
from drake_codesign.systems.reference import rest_to_rest_min_jerk
from drake_codesign.trace import read_trace, write_trace

MISSION = fbl_reach_avoid(2)  # 2 UAVs, horizon 6 s, sample period 0.05 s
CERTIFICATE = lqr_certificate()


def reach_plan(mission=MISSION, duration=6.0):
    """Each UAV flies 1 m in x and y and 0.5 m down in 3 s, then holds."""
    plan = {}
    for drone in mission.drones:
        end = drone.start + np.array([1.0, 1.0, -0.5])
        plan[drone.name] = rest_to_rest_min_jerk(np.array([drone.start, end, end]), duration / 2)
    return plan


@pytest.fixture(scope="module")
def flown():
    return simulate(MISSION, reach_plan(), CERTIFICATE)


def test_trace_has_design_columns_and_uniform_samples(flown):
    trace = flown.trace
    assert trace.drone_names == MISSION.drone_names
    np.testing.assert_allclose(trace.t, 0.05 * np.arange(121))
    for name in trace.drone_names:
        for column in ("phi", "theta", "w1", "w2", "w3", "w4"):
            assert trace.extra[f"{name}.{column}"].shape == trace.t.shape
    np.testing.assert_allclose(trace.states[:, 0, 0:3], [d.start for d in MISSION.drones])
    assert np.all(np.isfinite(trace.states))


def test_trace_accelerations_are_the_derivative_of_the_velocities(flown):
    velocity, acceleration = flown.trace.states[0, :, 3:6], flown.trace.states[0, :, 6:9]
    central = (velocity[2:] - velocity[:-2]) / (2 * 0.05)
    assert np.abs(central - acceleration[1:-1]).max() < 0.05 * np.abs(acceleration).max()


def test_tracking_error_is_flown_minus_planned(flown):
    plan = reach_plan()
    for name, error in flown.tracking_error.items():
        index = MISSION.drone_names.index(name)
        planned = np.array([plan[name].value(t).ravel() for t in flown.trace.t])
        np.testing.assert_allclose(error[:, 0:3], flown.trace.states[index, :, 0:3] - planned)
        np.testing.assert_allclose(error[:, 6], flown.trace.extra[f"{name}.phi"])
    errors = flown.max_tracking_error()
    assert 0.01 < errors["uav1"]["position"] < 0.3
    assert flown.saturation_events == {"uav1": 0, "uav2": 0}
    assert flown.mixer_clamps == {"uav1": 0, "uav2": 0}


def test_ideal_model_flies_the_same_plan_closely(flown):
    ideal = simulate(MISSION, reach_plan(), CERTIFICATE, model="ideal")
    assert "uav1.w1" not in ideal.trace.extra
    gap = np.abs(ideal.trace.states[:, :, 0:3] - flown.trace.states[:, :, 0:3]).max()
    assert gap < 0.01


def test_hovering_on_a_constant_plan_has_no_error():
    plan = {d.name: rest_to_rest_min_jerk(np.array([d.start] * 2), 6.0) for d in MISSION.drones}
    result = simulate(MISSION, plan, CERTIFICATE)
    for error in result.tracking_error.values():
        assert np.abs(error).max() < 1e-9


def test_wind_stays_within_its_bound_and_is_seeded():
    winds = random_winds(("a", "b"), WindSettings(bound=0.5, seed=3), duration=6.0)
    dense = np.linspace(0, 6, 2001)
    values = np.hstack([winds["a"].vector_values(dense), winds["b"].vector_values(dense)])
    assert np.abs(values).max() <= 0.5 + 1e-12 and np.abs(values).max() > 0.3
    again = random_winds(("a", "b"), WindSettings(bound=0.5, seed=3), duration=6.0)
    np.testing.assert_array_equal(again["a"].vector_values(dense), winds["a"].vector_values(dense))


def test_wind_disturbs_the_flight(flown):
    windy = simulate(MISSION, reach_plan(), CERTIFICATE, wind=0.5, seed=1)
    assert windy.wind.bound == 0.5
    assert not np.allclose(windy.trace.states, flown.trace.states, atol=1e-3)


def test_certificate_for_other_parameters_is_refused():
    other = dataclasses.replace(
        CERTIFICATE, assumptions=dataclasses.replace(CERTIFICATE.assumptions, mass=0.8)
    )
    with pytest.raises(InputError, match=r"certificate:assumptions.mass: .*0.8"):
        simulate(MISSION, reach_plan(), other)


def test_trajectory_shorter_than_the_simulation_is_refused():
    with pytest.raises(InputError, match=r"plan:trajectories.uav1: .*ends at 4 s.*6 s"):
        simulate(MISSION, reach_plan(duration=4.0), CERTIFICATE)


def test_negative_wind_is_refused():
    with pytest.raises(InputError, match=r"--wind: must be a finite number >= 0"):
        simulate(MISSION, reach_plan(), CERTIFICATE, wind=-0.1)


def test_a_flight_shorter_than_one_sample_is_refused():
    with pytest.raises(InputError, match=r"horizon: the flight lasts 0.01 s, less than one"):
        simulate(MISSION, reach_plan(), CERTIFICATE, duration=0.01)


def test_negative_seed_is_refused():
    with pytest.raises(InputError, match=r"--seed: must be an integer >= 0, got -3"):
        simulate(MISSION, reach_plan(), CERTIFICATE, wind=0.1, seed=-3)


def test_missing_trajectory_is_refused():
    plan = reach_plan()
    del plan["uav2"]
    with pytest.raises(InputError, match=r"plan:trajectories.uav2: no trajectory"):
        simulate(MISSION, plan, CERTIFICATE)


def test_non_finite_trajectory_is_refused():
    plan = reach_plan()
    plan["uav1"] = rest_to_rest_min_jerk(np.array([[0, 0, 1], [np.nan, 0, 1], [0, 0, 1.0]]), 3.0)
    with pytest.raises(InputError, match=r"plan:trajectories.uav1: .*non-finite"):
        simulate(MISSION, plan, CERTIFICATE)


@pytest.mark.parametrize("workers", [1, 2])
def test_non_finite_state_stops_the_simulation(workers):
    """A NaN in the controller makes uav2's state NaN: stopped at the first bad sample of
    the dense log (every 0.01 s, the control period), one control period in; the first UAV
    in mission order whether or not the UAVs flew in processes of their own."""
    controller = dict(CERTIFICATE.controller)
    thrust = controller["thrust"]
    controller["thrust"] = SparsePolynomial(thrust.exponents, thrust.coefficients * np.nan)
    bad = dataclasses.replace(CERTIFICATE, controller=controller)
    mission = dataclasses.replace(MISSION, drones=MISSION.drones[::-1])  # uav2 first
    with pytest.raises(SimulationDiverged, match=r"simulation:uav2 at t=0.010 s: .*not finite"):
        simulate(mission, reach_plan(), bad, workers=workers)


def test_workers_fly_the_same_flight(flown):
    """The groups shared out over two processes (this one and a forked child) fly exactly
    the flight of one process."""
    shared = simulate(MISSION, reach_plan(), CERTIFICATE, workers=2)
    np.testing.assert_array_equal(shared.trace.states, flown.trace.states)
    np.testing.assert_array_equal(shared.dense_trace.states, flown.dense_trace.states)
    for name in MISSION.drone_names:
        np.testing.assert_array_equal(shared.commands[name], flown.commands[name])
        np.testing.assert_array_equal(shared.dense_lyapunov[name], flown.dense_lyapunov[name])
    assert shared.trace.drone_names == flown.trace.drone_names
    assert shared.saturation_events == flown.saturation_events
    assert shared.mixer_clamps == flown.mixer_clamps
    with pytest.raises(ValueError, match="workers"):
        simulate(MISSION, reach_plan(), CERTIFICATE, duration=1.0, workers=0)


def test_a_failing_worker_is_an_error(monkeypatch):
    """An exception in a forked worker reaches the caller as one RuntimeError naming it."""
    from drake_codesign import lockstep

    parent, real = os.getpid(), lockstep.fly_share

    def failing_in_children(groups, instants, max_tilt, progress=None):
        if os.getpid() != parent:
            raise RuntimeError("injected")
        return real(groups, instants, max_tilt, progress)

    monkeypatch.setattr(lockstep, "fly_share", failing_in_children)
    with pytest.raises(RuntimeError, match="worker failed: RuntimeError: injected"):
        simulate(MISSION, reach_plan(), CERTIFICATE, duration=1.0, workers=2)


def test_trace_round_trips_through_sim_csv(flown, tmp_path):
    write_trace(tmp_path / "sim.csv", flown.trace)
    header = (tmp_path / "sim.csv").read_text().splitlines()[0].split(",")
    assert header[:4] == ["t", "uav1.x", "uav1.y", "uav1.z"]
    assert {"uav1.phi", "uav1.theta", "uav2.w4", "uav2.az"} <= set(header)
    again = read_trace(tmp_path / "sim.csv")
    np.testing.assert_allclose(again.states, flown.trace.states, atol=1e-9)
    np.testing.assert_allclose(again.extra["uav2.w3"], flown.trace.extra["uav2.w3"], rtol=1e-9)


def test_diverging_simulation_names_the_uav_and_the_time():
    """Positive feedback on uav's roll: it flips; the error says who and when."""
    destabilized = dict(CERTIFICATE.controller)
    u_x = CERTIFICATE.controller["u_x"]
    destabilized["u_x"] = SparsePolynomial(u_x.exponents, -u_x.coefficients)
    bad = dataclasses.replace(CERTIFICATE, controller=destabilized)
    plan = reach_plan()
    with pytest.raises(SimulationDiverged, match=r"simulation:uav1 at t=\d+\.\d+ s: ") as error:
        simulate(MISSION, plan, bad)
    assert error.value.drone == "uav1" and 0.0 < error.value.time < 6.0


def improved_lqr_certificate():
    """The LQR controller written as an improved-mode certificate (it ignores the 3 extra
    variables f_ref, phi_ref_rate, theta_ref_rate; only its attitude error changes meaning)."""
    paper = lqr_certificate()

    def padded(polynomial: SparsePolynomial) -> SparsePolynomial:
        extra = np.zeros((len(polynomial.exponents), 3), int)
        return SparsePolynomial(np.hstack([polynomial.exponents, extra]), polynomial.coefficients)

    return dataclasses.replace(
        paper,
        mode="improved",
        variables=paper.variables + ("f_ref", "phi_ref_rate", "theta_ref_rate"),
        controller={name: padded(polynomial) for name, polynomial in paper.controller.items()},
        V=padded(paper.V),  # V, like the controller, is a polynomial in all the variables
    )


def test_improved_mode_attitude_error_is_relative_to_the_reference_attitude():
    """The errors the deltas bound: e7 = phi - phi_ref, e8 = theta - theta_ref (by hand)."""
    flown = simulate(MISSION, reach_plan(), improved_lqr_certificate(), model="ideal")
    g = CERTIFICATE.assumptions.g
    for name, error in flown.tracking_error.items():
        a = np.array([reach_plan()[name].EvalDerivative(t, 2).ravel() for t in flown.trace.t])
        phi_ref = np.arctan2(-a[:, 1], np.hypot(a[:, 0], a[:, 2] + g))
        theta_ref = np.arctan2(a[:, 0], a[:, 2] + g)
        np.testing.assert_allclose(error[:, 6], flown.trace.extra[f"{name}.phi"] - phi_ref,
                                   atol=1e-12)  # fmt: skip
        np.testing.assert_allclose(error[:, 7], flown.trace.extra[f"{name}.theta"] - theta_ref,
                                   atol=1e-12)  # fmt: skip
        assert np.abs(phi_ref).max() > 0.01  # the plan does tilt the reference
        assert flown.max_tracking_error()[name]["attitude"] == np.abs(error[:, 6:8]).max()
