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

The law's arithmetic runs either in Python (the reference implementation) or compiled
(:mod:`.compiled_law`: one numba kernel call per sample that writes the held group in place;
the same floats, less CPU time per simulated step after numba's fixed cost per process:
measured in docs/RESEARCH.md, "Simulation speed").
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
    "rotor_inputs": slice(7, 11),
    "saturation_events": slice(11, 12),
    "clamp_events": slice(12, 13),
}
"""Rows of the flight computer's ``held`` output (:data:`HELD_SIZE`,) that each of its output
ports of that name copies. Command, rotor speeds and rotor inputs are consecutive: a sample
writes them with one assignment."""
HELD_SIZE = max(rows.stop for rows in HELD_ROWS.values())
_COMMAND = HELD_ROWS["command"]
_SPEEDS = HELD_ROWS["rotor_speeds"]
_SPEEDS_AND_INPUTS = slice(_SPEEDS.start, HELD_ROWS["rotor_inputs"].stop)
_SAMPLED = slice(_COMMAND.start, HELD_ROWS["rotor_inputs"].stop)
_SATURATIONS, _CLAMPS = HELD_ROWS["saturation_events"].start, HELD_ROWS["clamp_events"].start


def _count(held: np.ndarray, clipped: bool, clamped: bool) -> None:
    """Adds one to the held group's (``held``, its mutable view inside an update) saturation
    counter if ``clipped`` and to its clamp counter if ``clamped``."""
    if clipped:
        held[_SATURATIONS] += 1.0
    if clamped:
        held[_CLAMPS] += 1.0


def compiles(certificate: Certificate) -> bool:
    """Whether :mod:`.compiled_law`'s kernels implement the certificate's mode (paper,
    improved, flat and flat-rate do; for another the Python law flies)."""
    return MODES[certificate.mode].rigid_body or certificate.mode in COMPILED_VARIABLES


COMPILED_VARIABLES = ("paper", "improved", "flat")
"""The 8-state modes whose controller variables :mod:`.compiled_law` computes."""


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
        held: (:data:`HELD_SIZE`,) the five above it, stacked (:data:`HELD_ROWS`): one
            discrete-state group, which the fleet's log reads and from whose rows a C++
            ``Demultiplexer`` feeds Drake's plant
            (:func:`~drake_codesign.systems.diagram.make_uav_closed_loop`); those five ports
            copy their rows of it in a Python callback, for other readers. One group written
            by one assignment per sample, instead of one Drake call per group (each about as
            costly as the attitude loop's arithmetic), cost less (measured, callgrind:
            docs/RESEARCH.md, "Simulation speed").

    Args:
        compiled: sample the law with :mod:`.compiled_law`'s kernels (one numba call per
            sample, the same floats as the Python law; numba is imported when the first such
            system is built) where they implement the certificate's mode (:func:`compiles`);
            False: the Python law.
    """

    def __init__(
        self,
        certificate: Certificate,
        parameters: QuadrotorParameters,
        gains: AttitudeLoopGains,
        timing: ControlTiming,
        compiled: bool = True,
    ):
        super().__init__()
        self._parameters = parameters
        self._compiled = compiled and compiles(certificate)
        if self._compiled:  # imported here: numba's import costs a third of a second
            from drake_codesign.systems import compiled_law

            self._kernels = compiled_law
            arrays = compiled_law.law_arrays(certificate, parameters, gains)
            self._arrays = (arrays.factors, arrays.coefficients, arrays.constants)
            self._n_variables = arrays.n_variables
        self._state_port = self.DeclareVectorInputPort("plant_state", 12)
        self._reference_port = self.DeclareVectorInputPort("reference", 12)
        if MODES[certificate.mode].rigid_body:  # the certified law from the plant state
            if timing.tracking_period != timing.attitude_period:
                raise ValueError("a flat-rate certificate's law runs at one period (both equal)")
            self._rate_law = RateLaw(certificate, parameters)
            self._snap_port = self.DeclareVectorInputPort("snap", 3)
            self._declare_held(np.zeros(3), parameters)
            self.DeclarePeriodicDiscreteUpdateEvent(
                timing.attitude_period,
                0.0,
                self._compiled_rate_law if self._compiled else self._sample_rate_law,
            )
            return
        self._law = ClippedController(certificate)
        self._gains = gains
        self._declare_held(np.array(self._law.hover_command), parameters)
        compiled = self._compiled
        if timing.tracking_period == timing.attitude_period:
            self.DeclarePeriodicDiscreteUpdateEvent(
                timing.attitude_period, 0.0, self._compiled_sample if compiled else self._sample
            )
        else:
            self.DeclarePeriodicDiscreteUpdateEvent(
                timing.tracking_period,
                0.0,
                self._compiled_controller if compiled else self._sample_controller,
            )
            self.DeclarePeriodicDiscreteUpdateEvent(
                timing.attitude_period,
                0.0,
                self._compiled_mixer if compiled else self._sample_mixer,
            )
        self.DeclareInitializationDiscreteUpdateEvent(
            self._compiled_initialize if compiled else self._initialize
        )

    def _declare_held(self, command: np.ndarray, parameters: QuadrotorParameters) -> None:
        """The held group (:data:`HELD_SIZE`: ``command`` (3,), hover speeds and their rotor
        inputs, zero counters to start) and the output ports."""
        hover = np.full(4, parameters.hover_rotor_speed)
        inputs = drake_rotor_inputs(hover.tolist())
        self._held = self.DeclareDiscreteState(np.concatenate([command, hover, inputs, [0, 0]]))
        self.DeclareStateOutputPort("held", self._held)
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
        held[_SAMPLED] = feedback + speeds + drake_rotor_inputs(speeds)
        _count(held, clipped, clamped)
        return _SUCCEEDED

    def _command(self, state: list[float], context) -> tuple[list[float], bool]:
        """Outer sample for plant ``state`` (12,): the clipped command (3,), whether clipped."""
        return self._law(_select_state8(state), self._reference_port.Eval(context).tolist())

    def _rotor_speeds(self, state: list[float], command: list[float]) -> tuple[list[float], bool]:
        """Inner sample: the mixed rotor speeds (4,) rad/s, whether clamped.

        For plant ``state`` (12,) and the ``command`` (3,) held before the sample.
        """
        return mix(attitude_wrench(state, command, self._parameters, self._gains), self._parameters)

    def _initialize(self, context, discrete_state) -> EventStatus:
        command, _ = self._command(self._state_port.Eval(context).tolist(), context)
        discrete_state.get_mutable_value(self._held)[HELD_ROWS["command"]] = command
        return _SUCCEEDED

    def _sample(self, context, discrete_state) -> EventStatus:
        """Inner and outer sample at once; ``discrete_state`` starts as a copy of the state.

        :meth:`_rotor_speeds` and :meth:`_command` written out, the same calls on the same
        floats: this runs at every step of every UAV, where each
        Python call and attribute look-up is a measurable part of the step; command, speeds
        and rotor inputs written by one assignment (the held rows are consecutive).
        """
        state = self._state_port.Eval(context).tolist()
        held = discrete_state.get_mutable_value(self._held)
        parameters = self._parameters
        speeds, clamped = mix(
            attitude_wrench(state, held[_COMMAND].tolist(), parameters, self._gains), parameters
        )  # the held command, read before it is replaced
        command, clipped = self._law(
            _select_state8(state), self._reference_port.Eval(context).tolist()
        )
        held[_SAMPLED] = command + speeds + drake_rotor_inputs(speeds)
        if clipped or clamped:
            _count(held, clipped, clamped)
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
        held[_SPEEDS_AND_INPUTS] = speeds + drake_rotor_inputs(speeds)
        _count(held, False, clamped)
        return _SUCCEEDED

    # The same samples by the compiled kernels (compiled_law: the same floats).

    def _compiled_sample(self, context, discrete_state) -> EventStatus:
        """:meth:`_sample` in one kernel call (:func:`.compiled_law.sample`)."""
        self._kernels.sample(
            self._state_port.Eval(context),
            self._reference_port.Eval(context),
            discrete_state.get_mutable_value(self._held),
            *self._arrays,
            self._n_variables,
        )
        return _SUCCEEDED

    def _compiled_command(self, context, discrete_state, count: bool) -> EventStatus:
        """An outer sample alone (:func:`.compiled_law.sample_command`); a clip is counted if
        ``count``."""
        self._kernels.sample_command(
            self._state_port.Eval(context),
            self._reference_port.Eval(context),
            discrete_state.get_mutable_value(self._held),
            *self._arrays,
            self._n_variables,
            count,
        )
        return _SUCCEEDED

    def _compiled_initialize(self, context, discrete_state) -> EventStatus:
        return self._compiled_command(context, discrete_state, False)

    def _compiled_controller(self, context, discrete_state) -> EventStatus:
        return self._compiled_command(context, discrete_state, True)

    def _compiled_mixer(self, context, discrete_state) -> EventStatus:
        # The held command from the context, as _sample_mixer.
        self._kernels.sample_speeds(
            self._state_port.Eval(context),
            context.get_discrete_state(self._held).value()[_COMMAND],
            discrete_state.get_mutable_value(self._held),
            self._arrays[2],
        )
        return _SUCCEEDED

    def _compiled_rate_law(self, context, discrete_state) -> EventStatus:
        self._kernels.sample_rate_law(
            self._state_port.Eval(context),
            self._reference_port.Eval(context),
            self._snap_port.Eval(context),
            discrete_state.get_mutable_value(self._held),
            *self._arrays,
        )
        return _SUCCEEDED
