"""The mixer: thrust and body torques -> rotor speeds, by solving the paper's rotor equations.

The rotor equations (paper Sec. III-E) are linear in the squared speeds s_i = w_i^2:
f_t = b (s1 + s2 + s3 + s4), T_x = b l (s3 - s1), T_y = b l (s4 - s2),
T_z = d (s2 + s4 - s1 - s3); :func:`squared_rotor_speeds` solves them in
closed form. Rotors cannot spin backwards or beyond w_max: when the exact
solution leaves [0, w_max^2], :func:`mix` clamps with priorities, as flight stacks
do: first the collective thrust (clipped to what four rotors can give), then roll and
pitch (scaled down together by the largest factor that leaves every s_i in range
with some yaw torque of the asked sign, possibly none), then yaw (the most of it that
still fits). The clamp is reported: when it acts, the
realized wrench differs from the asked one. Clamping each s_i on its own would
instead turn a torque the rotors cannot give into a thrust surge (two rotors at full
speed, two stopped), which lifts the UAV away from its reference; scaling all three
torques together lets the yaw loop, whose rotor-drag authority is about 1 rad/s^2,
take away the roll and pitch torques: with that policy the UAV flipped in wind 0.5
(fbl-reach-avoid and fbl-multi-mission, every certificate with pole radius >= 15).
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
    thrust is clipped to [0, 4 b w_max^2]; then the roll and pitch torques are scaled
    together by the largest factor c in [0, 1] for which some yaw factor in [0, 1] keeps
    every squared speed in [0, w_max^2]; then the yaw torque by the largest such factor.
    """
    limit = parameters.max_rotor_speed**2
    exact = squared_rotor_speeds(wrench, parameters)
    s1, s2, s3, s4 = exact
    # The usual case, no clamp; written out: a generator in all() costs more than the solve.
    if 0.0 <= s1 <= limit and 0.0 <= s2 <= limit and 0.0 <= s3 <= limit and 0.0 <= s4 <= limit:
        return [math.sqrt(s1), math.sqrt(s2), math.sqrt(s3), math.sqrt(s4)], False
    thrust, torque_x, torque_y, torque_z = wrench
    max_thrust = 4.0 * parameters.thrust_coefficient * limit
    # Clips and minima written as comparisons: the min/max builtins cost more than the rest.
    realizable_thrust = 0.0 if thrust < 0.0 else max_thrust if thrust > max_thrust else thrust
    base = 0.25 * (realizable_thrust / parameters.thrust_coefficient)  # each rotor's share
    tilt = squared_rotor_speeds((0.0, torque_x, torque_y, 0.0), parameters)
    yaw = squared_rotor_speeds((0.0, 0.0, 0.0, torque_z), parameters)
    tilt_scale = 1.0
    yaw_scale = _largest_yaw_scale(base, tilt, yaw, 1.0, limit)
    if yaw_scale is None:
        # Roll/pitch alone fit at c_low (yaw 0); bisect for the largest c with room for yaw.
        low, high = _largest_tilt_scale(base, tilt, limit), 1.0
        for _ in range(30):
            middle = 0.5 * (low + high)
            if _largest_yaw_scale(base, tilt, yaw, middle, limit) is None:
                high = middle
            else:
                low = middle
        tilt_scale = low
        yaw_scale = _largest_yaw_scale(base, tilt, yaw, low, limit) or 0.0
    speeds = []
    for t, y in zip(tilt, yaw, strict=True):
        value = base + tilt_scale * t + yaw_scale * y
        value = 0.0 if value < 0.0 else limit if value > limit else value
        speeds.append(math.sqrt(value))
    clamped = (
        realizable_thrust != thrust
        or tilt_scale < 1.0 - CLAMP_TOLERANCE
        or yaw_scale < 1.0 - CLAMP_TOLERANCE
    )
    return speeds, clamped


def _largest_tilt_scale(base: float, tilt, limit: float) -> float:
    """The largest c in [0, 1] with base + c tilt_i in [0, limit] for all i (base inside)."""
    scale = 1.0
    for d in tilt:
        bound = (limit - base) / d if d > 0.0 else -base / d if d < 0.0 else 1.0
        if bound < scale:
            scale = bound
    return 0.0 if scale < 0.0 else scale


def _largest_yaw_scale(base: float, tilt, yaw, tilt_scale: float, limit: float):
    """The largest y in [0, 1] with base + tilt_scale tilt_i + y yaw_i in [0, limit] for all
    i, or None when no y in [0, 1] fits."""
    low, high = 0.0, 1.0
    for t, d in zip(tilt, yaw, strict=True):
        start = base + tilt_scale * t
        if d == 0.0:
            if start < 0.0 or start > limit:
                return None
            continue
        first, second = -start / d, (limit - start) / d  # where the i-th speed hits 0, max
        if first > second:
            first, second = second, first
        if first > low:
            low = first
        if second < high:
            high = second
    return None if low > high else high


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
