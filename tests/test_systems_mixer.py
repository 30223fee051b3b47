"""Mixer: exact inverse of the rotor equations inside the limits, clamps and counts outside."""

from __future__ import annotations

import numpy as np
import pytest
from pydrake.systems.analysis import Simulator

from drake_codesign.systems.mixer import Mixer, mix, squared_rotor_speeds
from drake_codesign.systems.parameters import QuadrotorParameters
from drake_codesign.systems.quadrotor import rotor_wrench

PARAMETERS = QuadrotorParameters()


def test_mixer_inverts_the_rotor_equations_inside_the_limits():
    rng = np.random.default_rng(0)
    for _ in range(50):
        speeds = rng.uniform(0.05, 0.95, 4) * PARAMETERS.max_rotor_speed
        wrench = rotor_wrench(speeds, PARAMETERS)
        mixed, clamped = mix(wrench, PARAMETERS)
        assert not clamped
        np.testing.assert_allclose(mixed, speeds, rtol=1e-12)
        np.testing.assert_allclose(rotor_wrench(mixed, PARAMETERS), wrench, rtol=1e-10, atol=1e-14)


def test_squared_speeds_solve_the_linear_system():
    """Against a generic linear solve of the paper's four equations."""
    b, l, d = PARAMETERS.thrust_coefficient, PARAMETERS.arm_length, PARAMETERS.drag_coefficient
    matrix = np.array([[b, b, b, b], [-b * l, 0, b * l, 0], [0, -b * l, 0, b * l], [-d, d, -d, d]])
    wrench = np.array([4.0, 0.3, -0.2, 0.01])
    np.testing.assert_allclose(
        squared_rotor_speeds(wrench, PARAMETERS), np.linalg.solve(matrix, wrench), rtol=1e-10
    )


def test_mixer_clamps_to_zero_and_to_max_speed():
    speeds, clamped = mix([100.0, 0.0, 0.0, 0.0], PARAMETERS)
    assert clamped
    np.testing.assert_allclose(speeds, PARAMETERS.max_rotor_speed)
    speeds, clamped = mix([-1.0, 0.0, 0.0, 0.0], PARAMETERS)
    assert clamped
    np.testing.assert_allclose(speeds, 0.0)
    # A roll torque too large for a hover thrust: rotor 1 would have to spin backwards.
    speeds, clamped = mix([4.9, 5.0, 0.0, 0.0], PARAMETERS)
    assert clamped and speeds[0] == 0.0 and max(speeds) <= PARAMETERS.max_rotor_speed


def test_clamping_keeps_the_thrust_then_the_roll_pitch_direction_then_yaw():
    """Priorities: the thrust, then roll and pitch scaled together, then yaw in what is
    left; an unrealizable torque is scaled down, never turned into lift."""
    rng = np.random.default_rng(1)
    hover = PARAMETERS.mass * PARAMETERS.g
    for _ in range(50):
        torque = rng.normal(size=3) * [20.0, 20.0, 0.5]
        speeds, clamped = mix([hover, *torque], PARAMETERS)
        assert clamped
        speeds = np.asarray(speeds)
        realized = np.asarray(rotor_wrench(speeds, PARAMETERS))
        assert realized[0] == pytest.approx(hover, rel=1e-9)
        scale = realized[1:3] / torque[:2]
        np.testing.assert_allclose(scale, scale[0], rtol=1e-6)
        assert 0.0 <= scale[0] <= 1.0 + 1e-9
        # A yaw demand never takes roll and pitch torque away (it may leave more room).
        tilt_only = np.asarray(rotor_wrench(mix([hover, *torque[:2], 0.0], PARAMETERS)[0],
                                            PARAMETERS))  # fmt: skip
        assert np.all(np.abs(realized[1:3]) >= np.abs(tilt_only[1:3]) * (1 - 1e-6))
        yaw_scale = realized[3] / torque[2]
        assert -1e-9 <= yaw_scale <= 1.0 + 1e-9
        assert np.all(speeds >= 0) and np.all(speeds <= PARAMETERS.max_rotor_speed * (1 + 1e-12))


def test_a_yaw_demand_beyond_the_rotors_leaves_roll_and_pitch_intact():
    """The case that flipped the UAV when all torques were scaled together."""
    hover = PARAMETERS.mass * PARAMETERS.g
    speeds, clamped = mix([hover, 1.0, -0.5, 50.0], PARAMETERS)
    realized = rotor_wrench(speeds, PARAMETERS)
    assert clamped
    np.testing.assert_allclose(realized[:3], [hover, 1.0, -0.5], rtol=1e-9)
    assert 0.0 < realized[3] < 50.0


def test_mixer_system_holds_speeds_and_counts_clamped_samples():
    mixer = Mixer(PARAMETERS, period=0.01)
    simulator = Simulator(mixer)
    context = simulator.get_mutable_context()
    port = mixer.GetInputPort("wrench").FixValue(context, [100.0, 0.0, 0.0, 0.0])
    simulator.AdvanceTo(0.095)  # samples at 0, 0.01, ..., 0.09
    assert mixer.GetOutputPort("clamp_events").Eval(context)[0] == 10
    np.testing.assert_allclose(
        mixer.GetOutputPort("rotor_speeds").Eval(context), PARAMETERS.max_rotor_speed
    )
    port.GetMutableData().set_value(np.array([4.0, 0.0, 0.0, 0.0]))
    simulator.AdvanceTo(0.195)
    assert mixer.GetOutputPort("clamp_events").Eval(context)[0] == 10
    np.testing.assert_allclose(
        mixer.GetOutputPort("rotor_speeds").Eval(context),
        np.sqrt(4.0 / (4 * PARAMETERS.thrust_coefficient)),
    )
