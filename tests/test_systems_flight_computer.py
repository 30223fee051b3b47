"""FlightComputer: the controller, attitude loop and mixer sampled in one update, bit for bit."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from pydrake.systems.analysis import Simulator
from separate_layout import flying_separate
from test_sim_simulate import MISSION
from test_sim_support import lqr_certificate

from drake_codesign.sim import simulate
from drake_codesign.systems.attitude_loop import attitude_wrench
from drake_codesign.systems.flight_computer import HELD_ROWS, HELD_SIZE, FlightComputer
from drake_codesign.systems.mixer import mix
from drake_codesign.systems.parameters import (
    AttitudeLoopGains,
    ControlTiming,
    QuadrotorParameters,
)
from drake_codesign.systems.quadrotor import FULL_TO_IDEAL
from drake_codesign.systems.reference import rest_to_rest_min_jerk
from drake_codesign.systems.rigid_body import drake_rotor_inputs
from drake_codesign.systems.tracking_controller import ClippedController

CERTIFICATE = lqr_certificate()
PARAMETERS = QuadrotorParameters()
GAINS = AttitudeLoopGains()


def make_computer(state, reference, timing: ControlTiming | None = None):
    computer = FlightComputer(CERTIFICATE, PARAMETERS, GAINS, timing or ControlTiming())
    simulator = Simulator(computer)
    context = simulator.get_mutable_context()
    state_input = computer.GetInputPort("plant_state").FixValue(context, state)
    computer.GetInputPort("reference").FixValue(context, reference)
    return computer, simulator, state_input


def outputs(computer, context):
    return {name: computer.GetOutputPort(name).Eval(context).tolist() for name in HELD_ROWS}


def test_a_sample_mixes_the_held_command_and_then_holds_a_new_one():
    """At a sample the mixer sees the command from the previous sample, not the new one."""
    rng = np.random.default_rng(0)
    first, second = rng.uniform(-0.02, 0.02, (2, 12))
    first[[5, 11]] = second[[5, 11]] = 0.0  # no yaw: the rotors' yaw torque is tiny
    reference = rng.uniform(-0.02, 0.02, 12)
    law = ClippedController(CERTIFICATE)

    def command(state):
        return law(state[list(FULL_TO_IDEAL)].tolist(), reference.tolist())[0]

    def speeds(state, held):
        return mix(attitude_wrench(state.tolist(), held, PARAMETERS, GAINS), PARAMETERS)[0]

    computer, simulator, state_input = make_computer(first, reference)
    simulator.Initialize()
    context = simulator.get_context()
    got = outputs(computer, context)
    assert got["command"] == command(first)
    assert got["rotor_speeds"] == [PARAMETERS.hover_rotor_speed] * 4
    simulator.AdvanceTo(0.005)  # the sample at t = 0
    assert outputs(computer, context)["rotor_speeds"] == speeds(first, command(first))
    state_input.GetMutableData().set_value(second)
    simulator.AdvanceTo(0.015)  # the sample at t = 0.01
    got = outputs(computer, context)
    assert got["rotor_speeds"] == speeds(second, command(first))
    assert got["command"] == command(second)
    assert got["saturation_events"] == got["clamp_events"] == [0.0]


def test_clipped_and_clamped_samples_are_counted():
    state = np.zeros(12)
    state[0:3] = [10.0, -10.0, -10.0]  # far from the reference: every input clipped
    computer, simulator, _ = make_computer(state, np.zeros(12))
    simulator.AdvanceTo(0.095)  # samples at 0, 0.01, ..., 0.09
    got = outputs(computer, simulator.get_context())
    assert got["command"][0] == 9.81 and abs(got["command"][1]) == 1.0
    assert got["saturation_events"] == [10.0]
    # a 1 N m roll-rate command asks for far more torque than the rotors give
    assert got["clamp_events"] == [10.0]


def test_separate_tracking_and_inner_periods_sample_on_their_own_clocks():
    state = np.zeros(12)
    state[0:3] = [10.0, -10.0, -10.0]
    computer, simulator, _ = make_computer(state, np.zeros(12), ControlTiming(0.02, 0.01))
    simulator.AdvanceTo(0.095)
    got = outputs(computer, simulator.get_context())
    assert got["saturation_events"] == [5.0]  # 0, 0.02, ..., 0.08
    assert got["clamp_events"] == [10.0]


@pytest.mark.parametrize("timing", [ControlTiming(), ControlTiming(0.02, 0.01)])
def test_the_held_output_stacks_the_five_held_ports(timing):
    """The log reads ``held``; the ports command, rotor_speeds, rotor_inputs and the counters
    are its rows, and the rotor inputs are the held speeds squared in Drake's rotor order."""
    state = np.zeros(12)
    state[0:3] = [10.0, -10.0, -10.0]  # clipped and clamped: the counters move
    computer, simulator, _ = make_computer(state, np.zeros(12), timing)
    simulator.AdvanceTo(0.095)
    context = simulator.get_context()
    held = computer.GetOutputPort("held").Eval(context)
    assert held.shape == (HELD_SIZE,)
    got = outputs(computer, context)
    assert got["saturation_events"] == [5.0 if timing.tracking_period == 0.02 else 10.0]
    for name, rows in HELD_ROWS.items():
        assert held[rows].tolist() == got[name]
    assert got["rotor_inputs"] == drake_rotor_inputs(got["rotor_speeds"])


@pytest.mark.parametrize("timing", [ControlTiming(), ControlTiming(0.02, 0.01)])
def test_fused_and_separate_layouts_fly_bit_for_bit_alike(timing):
    """With wind, clipped inputs and clamped rotors: the same flight and the same counters
    as the three systems of tests/separate_layout.py."""
    assumptions = dataclasses.replace(
        CERTIFICATE.assumptions, input_lower=(4.5, -0.5, -0.5), input_upper=(5.3, 0.5, 0.5)
    )
    tight = dataclasses.replace(CERTIFICATE, assumptions=assumptions)
    legs = np.array([[0, 0, 0], [1.5, 0, 0], [1.5, 1.5, -0.75], [0, 0, 0]])
    plan = {d.name: rest_to_rest_min_jerk(d.start + legs, 2.0) for d in MISSION.drones}
    fused = simulate(MISSION, plan, tight, wind=0.5, seed=4, timing=timing)
    with flying_separate() as built:
        separate = simulate(MISSION, plan, tight, wind=0.5, seed=4, timing=timing)
    assert built == list(MISSION.drone_names)  # the three-system wiring flew
    assert min(fused.saturation_events.values()) > 0 and min(fused.mixer_clamps.values()) > 0
    assert fused.saturation_events == separate.saturation_events
    assert fused.mixer_clamps == separate.mixer_clamps
    np.testing.assert_array_equal(fused.trace.states, separate.trace.states)
    for name in MISSION.drone_names:
        np.testing.assert_array_equal(fused.commands[name], separate.commands[name])
        np.testing.assert_array_equal(fused.tracking_error[name], separate.tracking_error[name])
    for column, values in fused.trace.extra.items():
        np.testing.assert_array_equal(values, separate.trace.extra[column])
