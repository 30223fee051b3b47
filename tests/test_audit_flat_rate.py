"""Regression tests from the independent audit of the flat-rate certificates (issue 12).

Each test states a property the flat-rate claim needs; the ones that fail on the audited
code are ``xfail(strict=True)`` with the counterexample, so they turn into failures (to
be un-marked) the day the hole is closed. analysis/audit_flat_rate.py is the audit.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from pydrake.polynomial import Polynomial
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import ConstantVectorSource, TrajectorySource, VectorLogSink
from pydrake.trajectories import PiecewisePolynomial

from drake_codesign.control.flat_rate import flat_rate_error, state_from_error
from drake_codesign.control.polynomial import polynomial_parts
from drake_codesign.mission import load_mission
from drake_codesign.pipeline import load_certificate, mission_certificate
from drake_codesign.systems.flight_computer import FlightComputer
from drake_codesign.systems.parameters import (
    AttitudeLoopGains,
    ControlTiming,
    QuadrotorParameters,
)
from drake_codesign.systems.quadrotor import QuadrotorPlant

MISSIONS = Path(__file__).resolve().parents[1] / "drake_codesign" / "missions"


@pytest.mark.xfail(
    strict=True,
    reason="audit: a min-jerk mission that gives limits.snap is covered by a flat-rate "
    "certificate (check_covers compares the snap number only), but a min-jerk plan's jerk "
    "jumps at every waypoint (up to 22.5 |dp|/T^3), so the ratio-rate errors e9, e10 jump "
    "out of the certified set; fbl-reach-avoid with spline min-jerk and snap 40 picks "
    "flat-rate-map0-calm / flat-rate-map0-wind05",
)
def test_min_jerk_plan_is_never_flown_with_a_flat_rate_certificate(tmp_path):
    text = (MISSIONS / "fbl-reach-avoid.yaml").read_text()
    assert "spline: min-snap" in text and "snap: 40.0" in text
    path = tmp_path / "min-jerk-with-snap.yaml"
    path.write_text(text.replace("spline: min-snap", "spline: min-jerk"))
    mission = load_mission(str(path))
    assert mission.planner.spline == "min-jerk"
    for wind in (0.0, 0.5):
        try:
            _, certificate = mission_certificate(mission, wind=wind)
        except Exception:  # refusing the mission is a fix too
            continue
        assert certificate.mode != "flat-rate"


def _snap_steps(duration: float, dt: float, snap: float, jerk: float) -> PiecewisePolynomial:
    """x-axis plan: snap +-snap held for dt-long pieces in the pattern that ramps the jerk
    to +-jerk and back (|a| stays below 1 m/s^2 for the defaults), y and z at rest."""
    ramp = jerk / snap  # s to ramp the jerk from 0 to its bound
    pattern = [(+snap, ramp), (-snap, 2 * ramp), (+snap, ramp)]  # one jerk wave, a back to 0
    segments, breaks, x, t = [], [0.0], np.zeros(4), 0.0
    while t < duration:
        for s, length in pattern:
            p, v, a, j = x
            rows = [[Polynomial(np.array([p, v, a / 2, j / 6, s / 24]))],
                    [Polynomial(np.zeros(1))], [Polynomial(np.zeros(1))]]  # fmt: skip
            segments.append(np.array(rows, dtype=object))
            h = length
            x = np.array([p + v * h + a * h**2 / 2 + j * h**3 / 6 + s * h**4 / 24,
                          v + a * h + j * h**2 / 2 + s * h**3 / 6, a + j * h + s * h**2 / 2,
                          j + s * h])  # fmt: skip
            t += h
            breaks.append(t)
    return PiecewisePolynomial(segments, breaks)


def _fly_from_boundary(period: float) -> float:
    """max V/eta of flat-rate-map0-calm's 100 Hz (or ``period``) stack flown from a point of
    its set's boundary (the x block on its ellipsoid, along its worst eigen-direction)."""
    certificate = load_certificate("flat-rate-map0-calm")
    parameters = QuadrotorParameters()
    parts = polynomial_parts(certificate.V)
    x_part = parts[0]
    support = np.flatnonzero(x_part.exponents.sum(axis=0) > 0)
    hessian = np.zeros((len(support), len(support)))
    for row, coefficient in zip(x_part.exponents, x_part.coefficients, strict=True):
        i, j = (list(support).index(k) for k in np.repeat(np.arange(10), row))
        hessian[i, j] += coefficient if i == j else coefficient / 2
        if i != j:
            hessian[j, i] += coefficient / 2
    # The direction of largest ratio-rate error e9 on the ellipsoid (its extent).
    inverse = np.linalg.inv(hessian)
    direction = inverse[:, 3] / math.sqrt(inverse[3, 3])
    e = np.zeros(10)
    e[support] = direction
    trajectory = _snap_steps(2.0, 0.0, 40.0, 5.0)
    zero = np.zeros(3)
    start = state_from_error(e, zero, zero, zero, zero, 0.0, 0.0, parameters.g)
    builder = DiagramBuilder()
    plant = builder.AddSystem(QuadrotorPlant(parameters))
    computer = builder.AddSystem(
        FlightComputer(certificate, parameters, AttitudeLoopGains(), ControlTiming(period, period))
    )
    reference = builder.AddSystem(TrajectorySource(trajectory, output_derivative_order=3))
    snap = builder.AddSystem(TrajectorySource(trajectory.derivative(4)))
    calm = builder.AddSystem(ConstantVectorSource(np.zeros(3)))
    builder.Connect(calm.get_output_port(), plant.GetInputPort("wind"))
    builder.Connect(computer.GetOutputPort("rotor_speeds"), plant.GetInputPort("rotor_speeds"))
    builder.Connect(plant.GetOutputPort("state"), computer.GetInputPort("plant_state"))
    builder.Connect(reference.get_output_port(), computer.GetInputPort("reference"))
    builder.Connect(snap.get_output_port(), computer.GetInputPort("snap"))
    log = builder.AddSystem(VectorLogSink(12, 1e-3))
    builder.Connect(plant.GetOutputPort("state"), log.get_input_port())
    simulator = Simulator(builder.Build())
    context = simulator.get_mutable_context()
    plant.GetMyMutableContextFromRoot(context).SetContinuousState(start)
    simulator.get_mutable_integrator().set_target_accuracy(1e-9)
    simulator.get_mutable_integrator().set_maximum_step_size(1e-3)
    simulator.AdvanceTo(1.0)
    data = log.FindLog(context)
    times = data.sample_times()
    ref = np.vstack([trajectory.derivative(k).vector_values(times) for k in range(4)]).T
    errors = flat_rate_error(data.data().T, ref[:, 0:3], ref[:, 3:6], ref[:, 6:9], ref[:, 9:12],
                             parameters.g)  # fmt: skip
    return float(np.max(certificate.V(errors)) / certificate.eta)
