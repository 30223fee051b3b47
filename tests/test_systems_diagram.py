"""Diagram builders: named subsystems and ports, closed-loop tracking, N-UAV fleets."""

from __future__ import annotations

import numpy as np
import pytest
from pydrake.systems.analysis import ResetIntegratorFromFlags, Simulator
from separate_layout import make_separate_closed_loop
from test_sim_support import lqr_certificate, square_reference

from drake_codesign.systems.diagram import (
    FlightStack,
    logged_acceleration,
    make_fleet_diagram,
    make_uav_closed_loop,
)
from drake_codesign.systems.quadrotor import FULL_TO_IDEAL

CERTIFICATE = lqr_certificate()


@pytest.mark.parametrize(
    "build, subsystems",
    [
        (make_separate_closed_loop,
         ("reference", "controller", "attitude_loop", "mixer", "plant", "state8")),
        (make_uav_closed_loop, ("reference", "flight_computer", "plant", "state8")),
    ],
)  # fmt: skip
def test_uav_subdiagram_has_named_subsystems_and_ports(build, subsystems):
    full = build("uav7", square_reference(), FlightStack(CERTIFICATE))
    assert full.get_name() == "uav7"
    for name in subsystems:
        full.GetSubsystemByName(name)
    assert full.GetInputPort("wind").size() == 3
    for port, size in [("state", 12), ("state8", 8), ("rotor_speeds", 4), ("command", 3),
                       ("reference", 12), ("acceleration", 3), ("clamp_events", 1),
                       ("saturation_events", 1)]:  # fmt: skip
        assert full.GetOutputPort(port).size() == size
    ideal = make_uav_closed_loop("uav7", square_reference(), FlightStack(CERTIFICATE, "ideal"))
    assert not ideal.HasOutputPort("rotor_speeds") and ideal.HasOutputPort("state8")


def test_unknown_model_is_refused():
    with pytest.raises(ValueError, match="model must be one of"):
        make_uav_closed_loop("uav7", square_reference(), FlightStack(CERTIFICATE, model="x"))


def fly(trajectories, model="full", duration=8.0):
    fleet = make_fleet_diagram(trajectories, FlightStack(CERTIFICATE, model), 0.05)
    simulator = Simulator(fleet.diagram)
    ResetIntegratorFromFlags(simulator, "runge_kutta2", 0.01)
    context = simulator.get_mutable_context()
    for name, uav in fleet.uavs.items():
        plant = uav.GetSubsystemByName("plant")
        state = np.zeros(plant.num_continuous_states())
        state[0:3] = trajectories[name].value(0.0).ravel()
        plant.GetMyMutableContextFromRoot(context).SetContinuousState(state)
    simulator.AdvanceTo(duration)
    errors = {}
    for name, logged in fleet.logs(context)[1].items():
        flown, planned = logged["state8"], logged["reference"]
        errors[name] = np.abs(flown[0:3] - planned[0:3]).max(axis=0)
    return fleet, errors


@pytest.mark.parametrize("model", ["full", "ideal"])
def test_closed_loop_tracks_a_min_jerk_reference(model):
    _, errors = fly({"uav1": square_reference()}, model, duration=12.0)
    error = errors["uav1"]
    assert error.max() < 0.3  # 1 m legs in 2 s, peak speed ~0.94 m/s
    assert error[-1] < 0.01  # settled on the last waypoint 4 s after the tour


def test_full_and_ideal_models_fly_alike():
    """The rate loop and rotors barely change this flight (the measured gap of the stack)."""
    _, full = fly({"uav1": square_reference()}, "full")
    _, ideal = fly({"uav1": square_reference()}, "ideal")
    assert abs(full["uav1"].max() - ideal["uav1"].max()) < 0.01


def test_fleet_of_three_builds_and_flies_independently():
    trajectories = {f"uav{i}": square_reference(offset=(2.0 * i, 0.0, 1.0)) for i in range(3)}
    fleet, errors = fly(trajectories, duration=4.0)
    assert list(fleet.uavs) == ["uav0", "uav1", "uav2"]
    assert fleet.diagram.GetSubsystemByName("uav2") is fleet.uavs["uav2"]
    # identical manoeuvres at different places: identical errors
    np.testing.assert_allclose(errors["uav0"], errors["uav2"], atol=1e-9)


def test_reference_breaks_are_put_on_the_sample_instants():
    """A break within 1e-9 of a sample instant k * period moves exactly onto it (3 * 1.05 s
    lies 1 ulp after 315 * 0.01 s), so a sample at the break reads the new segment; farther
    breaks and the segments' values stay; a trajectory already on the grid is returned as is."""
    from pydrake.trajectories import PiecewisePolynomial

    from drake_codesign.systems.reference import on_sample_grid, rest_to_rest_min_snap

    waypoints = np.array([[0.0, 0, 0], [0.3, 0, 0], [0.3, 0.2, 0], [0, 0.2, 0.1], [0, 0, 0]])
    plan = rest_to_rest_min_snap(waypoints, 1.05)
    assert plan.get_segment_times()[3] == 3.1500000000000004
    fixed = on_sample_grid(plan, 0.01)
    assert fixed.get_segment_times()[3] == 315 * 0.01
    for k, b in enumerate(fixed.get_segment_times()):
        assert b == round(b / 0.01) * 0.01, (k, b)
        assert abs(b - plan.get_segment_times()[k]) <= 1e-9 * max(1.0, b)
    for t in np.linspace(0.0, plan.end_time(), 97):
        np.testing.assert_allclose(fixed.value(t), plan.value(t), atol=1e-12)
    snap = fixed.derivative(4)
    assert snap.get_segment_index(3.15) == 3  # the sample at the break reads segment 3
    assert on_sample_grid(rest_to_rest_min_snap(waypoints, 1.0), 0.01) is not None
    odd = PiecewisePolynomial.FirstOrderHold([0.0, 1.005, 2.0], np.zeros((1, 3)))
    assert on_sample_grid(odd, 0.01).get_segment_times() == [0.0, 1.005, 2.0]


def test_fleet_uavs_fly_without_monitors_and_the_log_selects_state8():
    """A fleet's UAVs have no state8 selector and no accelerometer (nothing in the loop reads
    them); the log's state8 is the state's [p, v, phi, theta] rows."""
    fleet = make_fleet_diagram({"uav1": square_reference()}, FlightStack(CERTIFICATE), 0.01)
    uav = fleet.uavs["uav1"]
    assert not uav.HasOutputPort("state8") and not uav.HasOutputPort("acceleration")
    assert not uav.HasSubsystemNamed("state8")
    simulator = Simulator(fleet.diagram)
    ResetIntegratorFromFlags(simulator, "runge_kutta2", 0.01)
    simulator.AdvanceTo(0.5)
    times, logs = fleet.logs(simulator.get_context())
    assert times.shape == (51,)
    state, state8 = logs["uav1"]["state"], logs["uav1"]["state8"]
    np.testing.assert_array_equal(state8, state[list(FULL_TO_IDEAL)])
    assert np.ptp(state8[0]) > 0.0  # the UAV moved


@pytest.mark.parametrize("stack", [FlightStack(CERTIFICATE), FlightStack(CERTIFICATE, "ideal"),
                                   FlightStack(CERTIFICATE, rigid_body="python")])  # fmt: skip
def test_logged_acceleration_is_the_plants_acceleration_output(stack):
    """logged_acceleration at the logged ports is the monitored UAV's ``acceleration`` output,
    float for float, in wind."""
    uav = make_uav_closed_loop("uav1", square_reference(), stack)
    context = uav.CreateDefaultContext()
    wind = np.array([0.2, -0.1, 0.05])
    uav.GetInputPort("wind").FixValue(context, wind)
    simulator = Simulator(uav, context)
    ResetIntegratorFromFlags(simulator, "runge_kutta2", 0.01)
    simulator.AdvanceTo(0.73)
    ports = ("state", "state8", "rotor_speeds", "command")
    logged = {p: uav.GetOutputPort(p).Eval(context)[:, None] for p in ports if uav.HasOutputPort(p)}
    expected = uav.GetOutputPort("acceleration").Eval(context)
    np.testing.assert_array_equal(logged_acceleration(stack, logged, wind[:, None])[:, 0], expected)
    assert np.any(expected != 0.0)
