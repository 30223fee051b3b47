"""Drake systems of one UAV's flight stack and the diagram builders that wire them.

reference (TrajectorySource) -> TrackingController (certificate polynomial, clipped)
-> AttitudeLoop (roll/pitch-rate loop, yaw hold) -> Mixer (rotor equations, clamped)
-> QuadrotorPlant (rigid body, rotor speeds in; simulated on Drake's C++ QuadrotorPlant,
:mod:`.rigid_body`); FlightComputer samples the same
controller, attitude loop and mixer in one system (fewer Python callbacks per
simulated step); IdealQuadrotor8 is the paper's 8-state model the certificates
are proofs for. Parameters with units and sources are in :mod:`.parameters`.
"""

from drake_codesign.systems.attitude_loop import AttitudeLoop, attitude_wrench
from drake_codesign.systems.diagram import (
    Fleet,
    FlightStack,
    make_fleet_diagram,
    make_uav_closed_loop,
)
from drake_codesign.systems.flight_computer import FlightComputer
from drake_codesign.systems.mixer import Mixer, mix
from drake_codesign.systems.parameters import (
    AttitudeLoopGains,
    ControlTiming,
    QuadrotorParameters,
)
from drake_codesign.systems.quadrotor import (
    IdealQuadrotor8,
    IdealQuadrotor8_,
    IdealState,
    QuadrotorPlant,
    QuadrotorPlant_,
    QuadrotorState,
)
from drake_codesign.systems.reference import make_reference_source, rest_to_rest_min_jerk
from drake_codesign.systems.rigid_body import make_rigid_body_plant
from drake_codesign.systems.tracking_controller import (
    ClippedController,
    CompiledPolynomials,
    TrackingController,
)

__all__ = [
    "AttitudeLoop", "AttitudeLoopGains", "ClippedController", "CompiledPolynomials",
    "ControlTiming", "Fleet", "FlightComputer", "FlightStack", "IdealQuadrotor8",
    "IdealQuadrotor8_", "IdealState", "Mixer", "QuadrotorParameters", "QuadrotorPlant",
    "QuadrotorPlant_", "QuadrotorState",
    "TrackingController", "attitude_wrench", "make_fleet_diagram", "make_reference_source",
    "make_rigid_body_plant", "make_uav_closed_loop", "mix", "rest_to_rest_min_jerk",
]  # fmt: skip
