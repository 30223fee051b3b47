"""The flight computer: tracking controller, attitude loop and mixer of one UAV as one system.

Wired as separate systems (:class:`~.tracking_controller.TrackingController`
-> :class:`~.attitude_loop.AttitudeLoop` -> :class:`~.mixer.Mixer`), the flight
stack costs three Python callbacks per UAV and sample, plus the port reads and
writes between them; in a simulation, where a Python callback costs about as
much as the arithmetic it runs, that was about a fifth of a full-model step
(measured when the simulator could still fly them). :class:`FlightComputer` samples
the same three laws (:class:`~.tracking_controller.ClippedController`,
:func:`~.attitude_loop.attitude_wrench`, :func:`~.mixer.mix`) in one periodic
update per sample, with the same sample-and-hold semantics, so a Diagram with
it flies bit for bit the same as one with the separate systems (the simulator
flies only the flight computer; tests/separate_layout.py keeps the three-system
wiring as the reference of tests/test_systems_flight_computer.py).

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


HELD_ROWS = {
    "command": slice(0, 3),
    "rotor_speeds": slice(3, 7),
    "saturation_events": slice(7, 8),
    "clamp_events": slice(8, 9),
}
"""Rows of the flight computer's ``held`` output (:data:`HELD_SIZE`,) that each of its output
ports of that name copies."""
HELD_SIZE = max(rows.stop for rows in HELD_ROWS.values())
_COMMAND_AND_SPEEDS = slice(HELD_ROWS["command"].start, HELD_ROWS["rotor_speeds"].stop)
_SATURATIONS, _CLAMPS = HELD_ROWS["saturation_events"].start, HELD_ROWS["clamp_events"].start


def _count(held: np.ndarray, clipped: bool, clamped: bool) -> None:
    """Adds one to the held group's (``held``, its mutable view inside an update) saturation
    counter if ``clipped`` and to its clamp counter if ``clamped``."""
    if clipped:
        held[_SATURATIONS] += 1.0
    if clamped:
        held[_CLAMPS] += 1.0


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
        held: (:data:`HELD_SIZE`,) the four above it, stacked (:data:`HELD_ROWS`): one
            discrete-state group, which the fleet's log reads (those four ports copy their
            rows of it in a Python callback, for a reader other than the log). One group
            written in one update instead of four, each of them updated and invalidated by
            Drake at every step, cost less (measured, analysis/bench_sim.py).
    """

    def __init__(
        self,
        certificate: Certificate,
        parameters: QuadrotorParameters,
        gains: AttitudeLoopGains,
        timing: ControlTiming,
    ):
        super().__init__()
        self._parameters = parameters
        self._state_port = self.DeclareVectorInputPort("plant_state", 12)
        self._reference_port = self.DeclareVectorInputPort("reference", 12)
        if MODES[certificate.mode].rigid_body:  # the certified law from the plant state
            if timing.tracking_period != timing.attitude_period:
                raise ValueError("a flat-rate certificate's law runs at one period (both equal)")
            self._rate_law = RateLaw(certificate, parameters)
            self._snap_port = self.DeclareVectorInputPort("snap", 3)
            self._declare_held(np.zeros(3), parameters)
            self.DeclarePeriodicDiscreteUpdateEvent(
                timing.attitude_period, 0.0, self._sample_rate_law
            )
            return
        self._law = ClippedController(certificate)
        self._gains = gains
        self._declare_held(np.array(self._law.hover_command), parameters)
        if timing.tracking_period == timing.attitude_period:
            self.DeclarePeriodicDiscreteUpdateEvent(timing.attitude_period, 0.0, self._sample)
        else:
            self.DeclarePeriodicDiscreteUpdateEvent(
                timing.tracking_period, 0.0, self._sample_controller
            )
            self.DeclarePeriodicDiscreteUpdateEvent(timing.attitude_period, 0.0, self._sample_mixer)
        self.DeclareInitializationDiscreteUpdateEvent(self._initialize)

    def _declare_held(self, command: np.ndarray, parameters: QuadrotorParameters) -> None:
        """The held group (:data:`HELD_SIZE`: ``command`` (3,) and hover speeds to start),
        the held rotor inputs, and the output ports."""
        hover = np.full(4, parameters.hover_rotor_speed)
        self._held = self.DeclareDiscreteState(np.concatenate([command, hover, [0.0, 0.0]]))
        self._rotor_inputs = self.DeclareDiscreteState(drake_rotor_inputs(hover.tolist()))
        self.DeclareStateOutputPort("held", self._held)
        self.DeclareStateOutputPort("rotor_inputs", self._rotor_inputs)
        held_ticket = {self.discrete_state_ticket(self._held)}
        for name, rows in HELD_ROWS.items():
            self.DeclareVectorOutputPort(
                name, rows.stop - rows.start, self._held_rows_calc(rows), held_ticket
            )

    def _held_rows_calc(self, rows: slice):
        """The calc of an output port that copies ``rows`` of the held group."""

        def calc(context, output) -> None:
            output.SetFromVector(context.get_discrete_state(self._held).value()[rows])

        return calc

    def _sample_rate_law(self, context, discrete_state) -> EventStatus:
        """Flat-rate sample: feedback, wrench and rotor speeds from the state at the sample."""
        feedback, clipped, wrench = self._rate_law(
            self._state_port.Eval(context).tolist(),
            self._reference_port.Eval(context).tolist(),
            self._snap_port.Eval(context).tolist(),
        )
        speeds, clamped = mix(wrench, self._parameters)
        held = discrete_state.get_mutable_value(self._held)
        held[_COMMAND_AND_SPEEDS] = feedback + speeds
        _count(held, clipped, clamped)
        self._hold_rotor_inputs(speeds, discrete_state)
        return _SUCCEEDED

    def _command(self, state: list[float], context) -> tuple[list[float], bool]:
        """Outer sample for plant ``state`` (12,): the clipped command (3,), whether clipped."""
        return self._law(_select_state8(state), self._reference_port.Eval(context).tolist())

    def _rotor_speeds(self, state: list[float], command: list[float]) -> tuple[list[float], bool]:
        """Inner sample: the mixed rotor speeds (4,) rad/s, whether clamped.

        For plant ``state`` (12,) and the ``command`` (3,) held before the sample.
        """
        return mix(attitude_wrench(state, command, self._parameters, self._gains), self._parameters)

    def _hold_rotor_inputs(self, speeds: list[float], discrete_state) -> None:
        """Holds the plant's input made of the rotor speeds (4,) rad/s.

        As a numpy array: a list costs pybind's list-to-Eigen conversion, 2.5 us per call
        against 1.3 us for building the array and passing it (measured; the same floats).
        """
        discrete_state.set_value(self._rotor_inputs, np.array(drake_rotor_inputs(speeds)))

    def _initialize(self, context, discrete_state) -> EventStatus:
        command, _ = self._command(self._state_port.Eval(context).tolist(), context)
        discrete_state.get_mutable_value(self._held)[HELD_ROWS["command"]] = command
        return _SUCCEEDED

    def _sample(self, context, discrete_state) -> EventStatus:
        """Inner and outer sample at once; ``discrete_state`` starts as a copy of the state."""
        state = self._state_port.Eval(context).tolist()
        held = discrete_state.get_mutable_value(self._held)
        held_command = held[HELD_ROWS["command"]].tolist()  # read before it is replaced
        speeds, clamped = self._rotor_speeds(state, held_command)
        command, clipped = self._command(state, context)
        held[_COMMAND_AND_SPEEDS] = command + speeds
        _count(held, clipped, clamped)
        self._hold_rotor_inputs(speeds, discrete_state)
        return _SUCCEEDED

    def _sample_controller(self, context, discrete_state) -> EventStatus:
        command, clipped = self._command(self._state_port.Eval(context).tolist(), context)
        held = discrete_state.get_mutable_value(self._held)
        held[HELD_ROWS["command"]] = command
        _count(held, clipped, False)
        return _SUCCEEDED

    def _sample_mixer(self, context, discrete_state) -> EventStatus:
        # From the context: an outer sample at the same time may already have replaced the
        # command in discrete_state.
        held_command = context.get_discrete_state(self._held).value()[HELD_ROWS["command"]]
        state = self._state_port.Eval(context).tolist()
        speeds, clamped = self._rotor_speeds(state, held_command.tolist())
        held = discrete_state.get_mutable_value(self._held)
        held[HELD_ROWS["rotor_speeds"]] = speeds
        _count(held, False, clamped)
        self._hold_rotor_inputs(speeds, discrete_state)
        return _SUCCEEDED
