"""The mixer: thrust and body torques -> rotor speeds, by solving the paper's rotor equations.

The rotor equations (paper Sec. III-E) are linear in the squared speeds s_i = w_i^2:
f_t = b (s1 + s2 + s3 + s4), T_x = b l (s3 - s1), T_y = b l (s4 - s2),
T_z = d (s2 + s4 - s1 - s3); :func:`squared_rotor_speeds` solves them in
closed form. Rotors cannot spin backwards or beyond w_max: when the exact
solution leaves [0, w_max^2], :func:`mix` clamps with priority to the collective
thrust (as flight stacks do): the thrust is clipped to what four rotors can give,
then the three torques are scaled down together by the largest factor that keeps
every s_i in range. The clamp is reported: when it acts, the realized wrench
differs from the asked one. Clamping each s_i on its own would instead turn a
torque the rotors cannot give into a thrust surge (two rotors at full speed, two
stopped), which lifts the UAV away from its reference.
"""

from __future__ import annotations

import math

import numpy as np
from pydrake.systems.framework import EventStatus, LeafSystem

from drake_codesign.systems.counters import count_event
from drake_codesign.systems.parameters import QuadrotorParameters

CLAMP_TOLERANCE = 1e-9
"""Relative slack (of w_max^2) below which a squared speed outside its range is not a clamp."""


def squared_rotor_speeds(wrench, parameters: QuadrotorParameters) -> list[float]:
    """The exact solution s (4,) rad^2/s^2 of the rotor equations for wrench [f_t, T_x, T_y, T_z].

    No clamping: entries may be negative or above w_max^2.
    """
    thrust, torque_x, torque_y, torque_z = wrench
    b, l, d = parameters.thrust_coefficient, parameters.arm_length, parameters.drag_coefficient
    pair_13 = 0.5 * (thrust / b - torque_z / d)  # s1 + s3
    pair_24 = 0.5 * (thrust / b + torque_z / d)  # s2 + s4
    return [
        0.5 * (pair_13 - torque_x / (b * l)),
        0.5 * (pair_24 - torque_y / (b * l)),
        0.5 * (pair_13 + torque_x / (b * l)),
        0.5 * (pair_24 + torque_y / (b * l)),
    ]


def mix(wrench, parameters: QuadrotorParameters) -> tuple[list[float], bool]:
    """Rotor speeds (4,) rad/s realizing ``wrench`` [f_t N, T_x, T_y, T_z N m], and whether clamped.

    Inside the rotor limits the result reproduces the wrench exactly. Outside, the
    thrust is clipped to [0, 4 b w_max^2] and the torques are scaled by the largest
    factor in [0, 1] that keeps every squared speed in [0, w_max^2].
    """
    limit = parameters.max_rotor_speed**2
    thrust, *torques = wrench
    max_thrust = 4.0 * parameters.thrust_coefficient * limit
    # Clips and minima written as comparisons: the min/max builtins cost more than the rest.
    realizable_thrust = 0.0 if thrust < 0.0 else max_thrust if thrust > max_thrust else thrust
    base = 0.25 * (realizable_thrust / parameters.thrust_coefficient)  # each rotor's share
    differential = squared_rotor_speeds((0.0, *torques), parameters)
    scale = 1.0
    for delta in differential:
        # base + scale * delta must stay in [0, limit]; base is inside by construction.
        if delta > 0.0:
            bound = (limit - base) / delta
        elif delta < 0.0:
            bound = -base / delta
        else:
            continue
        if bound < scale:
            scale = bound
    if scale < 0.0:
        scale = 0.0
    speeds = []
    for delta in differential:
        squared = base + scale * delta
        squared = 0.0 if squared < 0.0 else limit if squared > limit else squared
        speeds.append(math.sqrt(squared))
    clamped = realizable_thrust != thrust or scale < 1.0 - CLAMP_TOLERANCE
    return speeds, clamped


class Mixer(LeafSystem):
    """Digital mixer: samples the wrench every ``period`` s, holds the rotor speeds, counts clamps.

    The held rotor speeds are the ESC set points; the sample also evaluates the
    :class:`~drake_codesign.systems.attitude_loop.AttitudeLoop` upstream, so
    ``period`` is the inner loop's period.

    Input ports:
        wrench: (4,) [f_t (N), T_x, T_y, T_z (N m)].
    Output ports:
        rotor_speeds: (4,) rad/s (hover speed until the first sample).
        clamp_events: (1,) number of samples at which a rotor speed was clamped.
    """

    def __init__(self, parameters: QuadrotorParameters, period: float):
        super().__init__()
        self._parameters = parameters
        self._wrench_port = self.DeclareVectorInputPort("wrench", 4)
        self._rotor_speeds = self.DeclareDiscreteState(np.full(4, parameters.hover_rotor_speed))
        self._clamp_events = self.DeclareDiscreteState(1)
        self.DeclareStateOutputPort("rotor_speeds", self._rotor_speeds)
        self.DeclareStateOutputPort("clamp_events", self._clamp_events)
        self.DeclarePeriodicDiscreteUpdateEvent(period, 0.0, self._update)

    def _update(self, context, discrete_state) -> EventStatus:
        """Periodic sample; ``discrete_state`` starts as a copy of the current state."""
        speeds, clamped = mix(self._wrench_port.Eval(context).tolist(), self._parameters)
        discrete_state.set_value(self._rotor_speeds, np.array(speeds))
        if clamped:
            count_event(discrete_state, self._clamp_events)
        return EventStatus.Succeeded()
