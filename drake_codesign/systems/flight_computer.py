"""The flight computer: tracking controller, attitude loop and mixer of one UAV as one system.

Wired as separate systems (:class:`~.tracking_controller.TrackingController`
-> :class:`~.attitude_loop.AttitudeLoop` -> :class:`~.mixer.Mixer`), the flight
stack costs three Python callbacks per UAV and sample, plus the port reads and
writes between them; in a simulation, where a Python callback costs about as
much as the arithmetic it runs, that is about a fifth of a full-model step
(analysis/bench_sim.py --separate). :class:`FlightComputer` samples the same
three laws (:class:`~.tracking_controller.ClippedController`,
:func:`~.attitude_loop.attitude_wrench`, :func:`~.mixer.mix`) in one periodic
update per sample, with the same sample-and-hold semantics, so a Diagram with
it flies bit for bit the same as one with the separate systems
(tests/test_systems_flight_computer.py).

Semantics (those of Drake discrete updates that share a sample time): every law
sees the values from before the sample. An inner (attitude-loop) sample mixes
the rotor speeds from the plant state and the command held from the previous
outer sample; an outer (tracking) sample holds a new command computed from the
plant state and the reference.
"""

from __future__ import annotations

from operator import itemgetter

import numpy as np
from pydrake.systems.framework import EventStatus, LeafSystem

from drake_codesign.control.certificate import Certificate
from drake_codesign.control.modes import MODES
from drake_codesign.systems.attitude_loop import RateLaw, attitude_wrench
from drake_codesign.systems.mixer import mix
from drake_codesign.systems.parameters import (
    AttitudeLoopGains,
    ControlTiming,
    QuadrotorParameters,
)
from drake_codesign.systems.quadrotor import FULL_TO_IDEAL
from drake_codesign.systems.rigid_body import drake_rotor_inputs
from drake_codesign.systems.tracking_controller import ClippedController

_select_state8 = itemgetter(*FULL_TO_IDEAL)
"""Plant state (12,) -> the 8-state [p, v, phi, theta] (a tuple)."""


_SUCCEEDED = EventStatus.Succeeded()
"""Every sample's status (one object: building it costs a pybind call per sample)."""


def _count(discrete_state, index: int) -> None:
    """Adds one to the (1,) counter in discrete-state group ``index`` (inside an update).

    Through the group's mutable numpy view: one pybind crossing instead of the three of
    :func:`~drake_codesign.systems.counters.count_event` (this runs in every clipped sample).
    """
    discrete_state.get_mutable_value(index)[0] += 1.0


class FlightComputer(LeafSystem):
    """Certificate controller, attitude loop and mixer of one UAV, sampled in one update.

    The tracking controller runs every ``timing.tracking_period`` s, the attitude
    loop and mixer every ``timing.attitude_period`` s (one update for both when the
    periods are equal, the default).

    A ``flat-rate`` certificate certifies the whole law from the plant state to the wrench
    (:class:`~drake_codesign.systems.attitude_loop.RateLaw`): every sample computes the
    feedback, the wrench and the rotor speeds from the state and reference at the
    sample (no held command in between, no rate loop of its own), at the one period
    both timings must then share; its extra input port ``snap`` (3,) is the planned
    snap (m/s^4) and ``command`` holds the clipped feedback [k_t, v_x, v_y].

    Input ports:
        plant_state: (12,) :data:`~drake_codesign.systems.quadrotor.QuadrotorState`.
        reference: (12,) planned [p, v, a, j] (m, m/s, m/s^2, m/s^3).
    Output ports:
        command: (3,) clipped [f_t (N), u_x, u_y] (N m), held between outer samples.
        saturation_events: (1,) number of outer samples at which any input was clipped.
        rotor_speeds: (4,) rad/s, held between inner samples (hover speed until the first).
        clamp_events: (1,) number of inner samples at which a rotor speed was clamped.
        rotor_inputs: (4,) the held rotor speeds squared, in the order of Drake's C++
            QuadrotorPlant (:func:`~drake_codesign.systems.rigid_body.drake_rotor_inputs`):
            its input, held with them (a separate system squaring them cost a Python
            callback per step, about a tenth of a step).
    """

    def __init__(
        self,
        certificate: Certificate,
        parameters: QuadrotorParameters,
        gains: AttitudeLoopGains,
        timing: ControlTiming,
    ):
        super().__init__()
        if MODES[certificate.mode].rigid_body:  # the certified law from the plant state
            self._declare_rate_law(certificate, parameters, timing)
            return
        self._law = ClippedController(certificate)
        self._parameters = parameters
        self._gains = gains
        self._state_port = self.DeclareVectorInputPort("plant_state", 12)
        self._reference_port = self.DeclareVectorInputPort("reference", 12)
        self._command = self.DeclareDiscreteState(np.array(self._law.hover_command))
        self._saturations = self.DeclareDiscreteState(1)
        self._declare_rotor_outputs(parameters)
        if timing.tracking_period == timing.attitude_period:
            self.DeclarePeriodicDiscreteUpdateEvent(timing.attitude_period, 0.0, self._sample)
        else:
            self.DeclarePeriodicDiscreteUpdateEvent(
                timing.tracking_period, 0.0, self._sample_controller
            )
            self.DeclarePeriodicDiscreteUpdateEvent(timing.attitude_period, 0.0, self._sample_mixer)
        self.DeclareInitializationDiscreteUpdateEvent(self._initialize)

    def _declare_rotor_outputs(self, parameters: QuadrotorParameters) -> None:
        """The held rotor speeds and clamp counter, and the outputs of every held group."""
        hover = np.full(4, parameters.hover_rotor_speed)
        self._rotor_speeds = self.DeclareDiscreteState(hover)
        self._clamps = self.DeclareDiscreteState(1)
        self._rotor_inputs = self.DeclareDiscreteState(drake_rotor_inputs(hover.tolist()))
        self.DeclareStateOutputPort("command", self._command)
        self.DeclareStateOutputPort("saturation_events", self._saturations)
        self.DeclareStateOutputPort("rotor_speeds", self._rotor_speeds)
        self.DeclareStateOutputPort("clamp_events", self._clamps)
        self.DeclareStateOutputPort("rotor_inputs", self._rotor_inputs)

    def _declare_rate_law(self, certificate, parameters, timing: ControlTiming) -> None:
        if timing.tracking_period != timing.attitude_period:
            raise ValueError("a flat-rate certificate's law runs at one period (both equal)")
        self._rate_law = RateLaw(certificate, parameters)
        self._parameters = parameters
        self._state_port = self.DeclareVectorInputPort("plant_state", 12)
        self._reference_port = self.DeclareVectorInputPort("reference", 12)
        self._snap_port = self.DeclareVectorInputPort("snap", 3)
        self._command = self.DeclareDiscreteState(3)
        self._saturations = self.DeclareDiscreteState(1)
        self._declare_rotor_outputs(parameters)
        self.DeclarePeriodicDiscreteUpdateEvent(timing.attitude_period, 0.0, self._sample_rate_law)

    def _sample_rate_law(self, context, discrete_state) -> EventStatus:
        """Flat-rate sample: feedback, wrench and rotor speeds from the state at the sample."""
        feedback, clipped, wrench = self._rate_law(
            self._state_port.Eval(context).tolist(),
            self._reference_port.Eval(context).tolist(),
            self._snap_port.Eval(context).tolist(),
        )
        discrete_state.set_value(self._command, np.array(feedback))
        speeds, clamped = mix(wrench, self._parameters)
        self._hold(speeds, discrete_state)
        if clipped:
            _count(discrete_state, self._saturations)
        if clamped:
            _count(discrete_state, self._clamps)
        return _SUCCEEDED

    def _hold_command(self, state: list[float], context, discrete_state) -> bool:
        """Outer sample for plant ``state`` (12,): holds the clipped command; True if clipped."""
        command, clipped = self._law(
            _select_state8(state), self._reference_port.Eval(context).tolist()
        )
        discrete_state.set_value(self._command, np.array(command))
        return clipped

    def _hold_rotor_speeds(self, state: list[float], command: list[float], discrete_state) -> bool:
        """Inner sample: holds the mixed rotor speeds; True if clamped.

        For plant ``state`` (12,) and the ``command`` (3,) held before the sample.
        """
        wrench = attitude_wrench(state, command, self._parameters, self._gains)
        speeds, clamped = mix(wrench, self._parameters)
        self._hold(speeds, discrete_state)
        return clamped

    def _hold(self, speeds: list[float], discrete_state) -> None:
        """Holds the rotor speeds (4,) rad/s and the plant's input made of them.

        Every held value goes to ``set_value`` as a numpy array: a list costs pybind's
        list-to-Eigen conversion, 2.5 us per call against 1.3 us for building the array and
        passing it (measured; three calls per UAV and step, the same floats).
        """
        discrete_state.set_value(self._rotor_speeds, np.array(speeds))
        discrete_state.set_value(self._rotor_inputs, np.array(drake_rotor_inputs(speeds)))

    def _initialize(self, context, discrete_state) -> EventStatus:
        self._hold_command(self._state_port.Eval(context).tolist(), context, discrete_state)
        return _SUCCEEDED

    def _sample(self, context, discrete_state) -> EventStatus:
        """Inner and outer sample at once; ``discrete_state`` starts as a copy of the state."""
        state = self._state_port.Eval(context).tolist()
        held_command = discrete_state.value(self._command).tolist()  # read before it is replaced
        if self._hold_rotor_speeds(state, held_command, discrete_state):
            _count(discrete_state, self._clamps)
        if self._hold_command(state, context, discrete_state):
            _count(discrete_state, self._saturations)
        return _SUCCEEDED

    def _sample_controller(self, context, discrete_state) -> EventStatus:
        if self._hold_command(self._state_port.Eval(context).tolist(), context, discrete_state):
            _count(discrete_state, self._saturations)
        return _SUCCEEDED

    def _sample_mixer(self, context, discrete_state) -> EventStatus:
        # From the context: an outer sample at the same time may already have replaced the
        # command in discrete_state.
        held_command = context.get_discrete_state(self._command).value().tolist()
        state = self._state_port.Eval(context).tolist()
        if self._hold_rotor_speeds(state, held_command, discrete_state):
            _count(discrete_state, self._clamps)
        return _SUCCEEDED
