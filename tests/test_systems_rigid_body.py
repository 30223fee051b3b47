"""The simulation plant on Drake's C++ QuadrotorPlant against the Python QuadrotorPlant model."""

from __future__ import annotations

import numpy as np
import pytest
from test_sim_simulate import CERTIFICATE, MISSION, reach_plan
from test_systems_quadrotor import plant_derivatives, random_states

from drake_codesign.sim import simulate
from drake_codesign.systems.parameters import QuadrotorParameters
from drake_codesign.systems.quadrotor import QuadrotorPlant, rigid_body_derivatives, rotor_wrench
from drake_codesign.systems.rigid_body import (
    DRAKE_ROTOR_ORDER,
    drake_rotor_inputs,
    linear_acceleration,
    make_rigid_body_plant,
    set_rigid_body_state,
)

OFFSET_ROWS = [0, 1, 2, 6, 7, 8]
"""QuadrotorState rows of the wind drift [p_w, v_w]."""


def fast_plant_derivatives(parameters, state, drift, speeds, wind):
    """d/dt of the flown state (12,) (rigid body + wind drift), and the acceleration output,
    with the rigid body at ``state`` - drift offset and the drift state ``drift`` (6,), or,
    for ``wind`` None, a calm plant (no wind input) at ``state``."""
    plant = make_rigid_body_plant(parameters, wind=wind is not None)
    context = plant.CreateDefaultContext()
    has_drift = plant.HasSubsystemNamed("wind_drift")
    offset = np.zeros(12)
    if has_drift:
        offset[OFFSET_ROWS] = drift
    set_rigid_body_state(plant, context, state - offset)
    if has_drift:
        drift_system = plant.GetSubsystemByName("wind_drift")
        drift_system.GetMyMutableContextFromRoot(context).SetContinuousState(drift)
    plant.GetInputPort("rotor_speeds").FixValue(context, speeds)
    if wind is not None:
        plant.GetInputPort("wind").FixValue(context, wind)
    np.testing.assert_allclose(plant.GetOutputPort("state").Eval(context), state, atol=1e-12)
    derivatives = plant.EvalTimeDerivatives(context).CopyToVector()
    rigid = plant.GetSubsystemByName("rigid_body").num_continuous_states()
    flown = derivatives[:rigid].copy()
    if has_drift:
        flown[OFFSET_ROWS] += derivatives[rigid:]
    return flown, plant.GetOutputPort("acceleration").Eval(context)


@pytest.mark.parametrize("windy", [True, False])
@pytest.mark.parametrize("g", [9.81, 9.0])
def test_drake_plant_has_the_python_plants_ode_at_random_states(g, windy):
    """Same derivative of the flown state and the same acceleration output, with wind and a
    wind drift already accumulated or calm, for Drake's g and another g."""
    parameters = QuadrotorParameters(g=g)
    rng = np.random.default_rng(4)
    states, speeds = random_states(20, seed=3)
    for state, speed in zip(states, speeds, strict=True):
        wind = rng.uniform(-0.5, 0.5, 3) if windy else None
        drift = rng.uniform(-1.0, 1.0, 6)
        expected = plant_derivatives(QuadrotorPlant(parameters), state, speed, wind)
        flown, acceleration = fast_plant_derivatives(parameters, state, drift, speed, wind)
        np.testing.assert_allclose(flown, expected, atol=1e-11)
        np.testing.assert_allclose(acceleration, expected[6:9], atol=1e-12)


def test_a_calm_plant_has_no_wind_input_and_no_drift_at_drakes_g():
    calm = make_rigid_body_plant(QuadrotorParameters(), wind=False)
    assert not calm.HasInputPort("wind") and calm.num_continuous_states() == 12
    windy = make_rigid_body_plant(QuadrotorParameters())
    assert windy.HasInputPort("wind") and windy.num_continuous_states() == 18
    assert (
        make_rigid_body_plant(QuadrotorParameters(g=9.0), wind=False).num_continuous_states() == 18
    )


def test_linear_acceleration_is_the_rigid_body_derivatives_translation():
    parameters = QuadrotorParameters()
    states, speeds = random_states(10, seed=5)
    for state, speed in zip(states, speeds, strict=True):
        thrust, *torques = rotor_wrench(speed, parameters)
        wind = (0.1, -0.2, 0.3)
        expected = rigid_body_derivatives(state, thrust, torques, wind, parameters)[6:9]
        np.testing.assert_allclose(
            linear_acceleration(state.tolist(), thrust, wind, parameters), expected, atol=1e-13
        )


@pytest.mark.parametrize("wind", [0.5, 0.0])
def test_flight_on_the_drake_plant_equals_the_python_plants(wind):
    """The whole flight, both plants, windy and calm: the same trace, errors and counters to
    rounding."""
    kwargs = {"wind": wind, "seed": 2, "duration": 6.0}
    fast = simulate(MISSION, reach_plan(), CERTIFICATE, rigid_body="drake", **kwargs)
    slow = simulate(MISSION, reach_plan(), CERTIFICATE, rigid_body="python", **kwargs)
    np.testing.assert_allclose(fast.trace.states, slow.trace.states, atol=1e-9)
    for name in MISSION.drone_names:
        np.testing.assert_allclose(
            fast.dense_tracking_error[name], slow.dense_tracking_error[name], atol=1e-9
        )
    assert fast.mixer_clamps == slow.mixer_clamps
    assert fast.saturation_events == slow.saturation_events


def test_drake_rotor_inputs_square_our_speeds_in_drakes_rotor_order():
    speeds = np.random.default_rng(4).uniform(0.0, 900.0, 4).tolist()
    assert drake_rotor_inputs(speeds) == [speeds[i] * speeds[i] for i in DRAKE_ROTOR_ORDER]
