"""The quadrotor's physical constants, in one place: :class:`QuadrotorConstants`.

Vehicle mass and roll/pitch inertia are the paper's (Sec. III-B: m = 0.5 kg,
Ix = Iy = 0.2 kg m^2); the paper cites Sabatino (2015) for the rotor constants b, l, d
without giving values, so we take them from the simulation parameters of T. Luukkonen,
"Modelling and control of quadcopter" (Aalto University, 2011), a commonly reused set.
The simulated UAV (:data:`drake_codesign.systems.parameters.QuadrotorParameters`), the
synthesis settings and a certificate's assumptions (their mass, Ix, Iy, g defaults) and
the flat-rate law's constants (:class:`drake_codesign.control.flat_rate.RateLawParameters`)
all take them from here.
"""

from __future__ import annotations

import math
from dataclasses import dataclass


@dataclass(frozen=True)
class QuadrotorConstants:
    """Rigid-body and rotor constants of one quadrotor (z-up world, ZYX Euler angles).

    Attributes:
        mass: kg (paper).
        Ix: roll inertia about body x, kg m^2 (paper).
        Iy: pitch inertia about body y, kg m^2 (paper).
        Iz: yaw inertia about body z, kg m^2; derived: Ix + Iy (perpendicular-axis
            theorem for a flat frame), since the paper gives no value.
        g: gravity, m/s^2 (paper).
        thrust_coefficient: b in f_i = b w_i^2, N s^2 (Luukkonen 2011).
        arm_length: l, rotor axis to centre of mass, m. Not Luukkonen's 0.225 m: the
            paper's Ix = Iy = 0.2 kg m^2 on a 0.5 kg vehicle is a radius of gyration of
            0.63 m, a large, light frame (e.g. four 25 g motors at 2 m: 2 * 0.025 * 2^2 =
            0.2 kg m^2 about each horizontal axis). Keeping the collective thrust, the
            rotors give at most l m g / 2 of roll torque at hover (a rotor cannot push
            below zero), so l sets the angular acceleration available for the rate loop.
            Measured on fbl-reach-avoid: with 0.225 m every certified controller flips
            the UAV; with 1 m the paper-mode one flies but the improved-mode one (whose
            feed-forward follows the planned jerk, which min-jerk splines make jump at
            every waypoint) still flips; with 1.5 m it flies with 27 clamped samples and
            2 m with 14, within 1 mm of the ideal 8-state model.
        drag_coefficient: d in the yaw torque d (w4^2 + w2^2 - w3^2 - w1^2), N m s^2
            (Luukkonen 2011).
        max_rotor_speed: w_max, rad/s; chosen so that the four rotors together lift
            four times the default weight (b w_max^2 = m g), a typical thrust-to-weight
            ratio; it leaves the controller's thrust bound 2 m g a margin for torques.
    """

    mass: float = 0.5
    Ix: float = 0.2
    Iy: float = 0.2
    Iz: float = 0.4
    g: float = 9.81
    thrust_coefficient: float = 2.98e-6
    arm_length: float = 2.0
    drag_coefficient: float = 1.14e-7
    max_rotor_speed: float = math.sqrt(0.5 * 9.81 / 2.98e-6)

    @property
    def hover_rotor_speed(self) -> float:
        """The rotor speed at which four rotors carry the weight, rad/s."""
        return math.sqrt(self.mass * self.g / (4.0 * self.thrust_coefficient))


DEFAULT_VEHICLE = QuadrotorConstants()
"""The paper's vehicle, whose constants are the defaults everywhere."""
