"""Typed parameters of the simulated UAV and its flight stack, with units and sources.

Every number a simulation depends on lives here (the vehicle's constants, with their
sources, in :mod:`drake_codesign.vehicle`), so a run is reproducible from its parameters
alone.
"""

from __future__ import annotations

from dataclasses import dataclass

from drake_codesign.vehicle import QuadrotorConstants

QuadrotorParameters = QuadrotorConstants
"""The simulated UAV's rigid-body and rotor constants: the one
:class:`~drake_codesign.vehicle.QuadrotorConstants` (synthesis settings, certificate
assumptions and the flat-rate law take their defaults from the same class)."""


@dataclass(frozen=True)
class AttitudeLoopGains:
    """Gains of the roll/pitch-rate and yaw-hold loop (see :mod:`.attitude_loop`).

    Attributes:
        rate_gain: bandwidth of the roll and pitch rate loops, 1/s: the commanded
            Euler-angle accelerations are rate_gain * (rate command - rate), so a
            rate error decays with time constant 1/rate_gain; sampled every inner
            period dt, a held rate error shrinks by (1 - rate_gain dt) per sample
            (0.2 at the defaults), which needs rate_gain dt < 2. 80 1/s at 100 Hz: with
            40 1/s the paper-mode certificate's flights clamp the mixer (measured).
        yaw_gain: yaw-angle stiffness, 1/s^2.
        yaw_rate_gain: yaw-rate damping, 1/s (critically damped with yaw_gain = 100).
    """

    rate_gain: float = 80.0
    yaw_gain: float = 100.0
    yaw_rate_gain: float = 20.0


@dataclass(frozen=True)
class ControlTiming:
    """Sample periods of the digital flight stack, s (zero-order hold between samples).

    The defaults (100 Hz for both loops) were chosen by measurement: at 50 Hz
    the rate loop cannot follow the SOS-certified controllers' rate commands
    and the paper-mode certificate's flights diverge within 3 s (with a 20 ms
    outer period the held command adds one period of latency); at 100 Hz the
    flown positions stay within 1 mm of the ideal 8-state model's. 50 Hz ran
    about 1.5x faster (analysis/bench_sim.py).

    Attributes:
        tracking_period: the certificate's tracking controller (outer loop). Where its
            samples coincide with the inner loop's, the inner loop uses the command
            held from the previous outer sample (one outer period of latency).
        attitude_period: the rate loop and mixer (inner loop); the plant is integrated
            with one Runge-Kutta step per inner period, during which rotor speeds are
            constant.
    """

    tracking_period: float = 0.01
    attitude_period: float = 0.01
