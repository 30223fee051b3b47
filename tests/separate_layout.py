"""The flight stack wired as three systems: the reference the fused FlightComputer must equal.

``controller -> attitude_loop -> mixer`` (:class:`~drake_codesign.systems.tracking_controller.
TrackingController`, :class:`~drake_codesign.systems.attitude_loop.AttitudeLoop`,
:class:`~drake_codesign.systems.mixer.Mixer`) around the full plant::

    reference -> controller -> attitude_loop -> mixer -> plant
                     ^              ^                      |
                     |           plant_state <-------------+
                     +---- state8 (selector) <-------------+

The simulator flies only the fused :class:`~drake_codesign.systems.flight_computer.
FlightComputer` (one update per sample instead of three); this wiring, built from the
parts of :mod:`drake_codesign.systems.diagram`, is what it must equal bit for bit
(tests/test_systems_flight_computer.py). :func:`flying_separate` makes ``simulate`` build
every UAV with it.
"""

from __future__ import annotations

import contextlib
from collections.abc import Iterator
from unittest import mock

from pydrake.systems.framework import Diagram
from pydrake.trajectories import PiecewisePolynomial

from drake_codesign.systems import diagram
from drake_codesign.systems.attitude_loop import AttitudeLoop
from drake_codesign.systems.diagram import FlightStack
from drake_codesign.systems.mixer import Mixer


def make_separate_closed_loop(
    name: str,
    trajectory: PiecewisePolynomial,
    stack: FlightStack,
    wind: bool = True,
    monitors: bool = True,
) -> Diagram:
    """The full-model closed loop of :func:`drake_codesign.systems.diagram.make_uav_closed_loop`
    (same arguments, same exported ports but ``held``) with the three systems of the module
    docstring instead of the flight computer; the ``state8`` selector is always there (the
    controller reads it)."""
    if stack.model != "full":
        raise ValueError("the separate wiring is the full model's")
    builder, _, reference = diagram.start_closed_loop(trajectory, stack)
    plant = diagram.add_full_plant(builder, stack, wind, rotor_inputs=False, monitors=monitors)
    selector = diagram.add_state8_selector(builder, plant)
    controller = diagram.add_tracking_controller(builder, stack, reference)
    attitude = builder.AddNamedSystem("attitude_loop", AttitudeLoop(stack.parameters, stack.gains))
    mixer = builder.AddNamedSystem("mixer", Mixer(stack.parameters, stack.timing.attitude_period))
    builder.Connect(selector.get_output_port(), controller.GetInputPort("state8"))
    builder.Connect(plant.GetOutputPort("state"), attitude.GetInputPort("plant_state"))
    builder.Connect(controller.GetOutputPort("command"), attitude.GetInputPort("command"))
    builder.Connect(attitude.GetOutputPort("wrench"), mixer.GetInputPort("wrench"))
    diagram.connect_rotors(builder, mixer, plant, "rotor_speeds")
    return diagram.finish_closed_loop(builder, name, plant, reference, controller)


@contextlib.contextmanager
def flying_separate() -> Iterator[list[str]]:
    """Within it, every fleet :func:`drake_codesign.sim.simulate` builds wires its UAVs with
    :func:`make_separate_closed_loop` (the fleet's log then reads the ``command`` and
    ``rotor_speeds`` ports instead of the flight computer's ``held`` rows).

    Yields the names of the UAVs built so (filled as they are), so that a test can check
    the wiring it compares with was flown.
    """
    built: list[str] = []

    def build(name: str, *args, **kwargs) -> Diagram:
        built.append(name)
        return make_separate_closed_loop(name, *args, **kwargs)

    with mock.patch.object(diagram, "make_uav_closed_loop", build):
        yield built
