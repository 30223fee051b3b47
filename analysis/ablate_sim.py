"""Where a fleet flight's time goes: the same flight with one part of the Diagram made free.

Each row flies the bench's fleet (analysis/bench_sim.py: rest-to-rest minimum-jerk tours,
the shipped map0 certificate, the full rotor-level model, RK2 at the 10 ms control period)
and times ``Simulator.AdvanceTo`` alone, in this process's CPU time (on a shared machine
steadier than wall time), median of --repeats runs interleaved so that every variant sees
the same load, and gives each variant's time over the unchanged flight's:

- ``base``: the flight as :func:`drake_codesign.sim.simulate` flies it with the compiled law
  (``law="compiled"``; numba's fixed cost is paid before the first timed run).
- ``python-law``: the flight computer samples the Python law instead (the same flight).
- ``free-law``: every FlightComputer sample is a Python callback that returns at once (the
  held command and rotor speeds stay as they are): what the flight stack's arithmetic costs,
  hence the most a faster law (numba, C++) could save; the Drake callback remains.
- ``no-logs``: the fleet log records only the flight computer's held values (command, rotor
  speeds, rotor inputs and counters, one 13-vector per UAV, ``held``): the cost of logging the
  state and reference every control period.
- ``calm`` (rows with --wind > 0): no wind sources and no wind drift in the plant.

The ablated flights fly differently (a free law hovers at the start), so only their step
cost is comparable, not their trajectories. Measured on 2026-12-22 (after the single log,
the flight computer holding Drake's rotor inputs and the UAVs built without monitors) with
the machine shared (load 11-15 on 2 cores), 4 and 16 UAVs, 4 s, wind 0.3, medians of 3:
free-law 0.36-0.47, no-logs 0.89-0.94, calm 0.38-0.66 of the base flight's CPU time (132-144
us per UAV and step): the law is half or more of a step, the wind's source, drift and sum
the next largest part, the log a tenth. (On 2026-12-16, before those changes, at load 7:
free-law 0.57-0.66, no-logs 0.78-0.85, calm 0.74.)
"""

from __future__ import annotations

import argparse
import statistics
import time
from unittest import mock

import numpy as np
from pydrake.systems.analysis import ResetIntegratorFromFlags, Simulator
from pydrake.systems.framework import EventStatus

from drake_codesign.control.certificate import Certificate, PlanFacts, select_certificate
from drake_codesign.mission import fbl_reach_avoid
from drake_codesign.sim import WindSettings, random_winds
from drake_codesign.systems import diagram
from drake_codesign.systems.diagram import FlightStack, make_fleet_diagram
from drake_codesign.systems.flight_computer import FlightComputer
from drake_codesign.systems.quadrotor import QuadrotorState
from drake_codesign.systems.reference import rest_to_rest_min_jerk
from drake_codesign.systems.rigid_body import set_rigid_body_state


def _return_at_once(self, context, discrete_state) -> EventStatus:
    return EventStatus.Succeeded()


def _advance_cpu_s(mission, plan, certificate, winds, duration: float, variant: str) -> float:
    """CPU time (s) of AdvanceTo(duration) for the fleet built with ``variant``'s ablation."""
    patches = []
    if variant == "free-law":
        patches.append(mock.patch.object(FlightComputer, "_sample", _return_at_once))
        patches.append(mock.patch.object(FlightComputer, "_compiled_sample", _return_at_once))
    if variant == "no-logs":
        patches.append(mock.patch.object(diagram, "LOGGED_PORTS", ("command",)))
    for patch in patches:
        patch.start()
    try:
        stack = FlightStack(certificate, compiled_law=variant != "python-law")
        fleet = make_fleet_diagram(plan, stack, 0.01, None if variant == "calm" else winds)
    finally:
        for patch in reversed(patches):
            patch.stop()
    simulator = Simulator(fleet.diagram)
    ResetIntegratorFromFlags(simulator, "runge_kutta2", 0.01)
    context = simulator.get_mutable_context()
    for drone in mission.drones:
        state = QuadrotorState.Zero()
        state.x, state.y, state.z = drone.start
        plant = fleet.uavs[drone.name].GetSubsystemByName("plant")
        set_rigid_body_state(plant, context, state[:])
    simulator.Initialize()
    started = time.process_time()
    simulator.AdvanceTo(duration)
    return time.process_time() - started


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--controller", help="certificate JSON (default: shipped, map0 limits)")
    parser.add_argument("--duration", type=float, default=4.0, help="simulated time, s")
    parser.add_argument("--repeats", type=int, default=4, help="runs per variant (median)")
    parser.add_argument("--sizes", type=int, nargs="+", default=[1, 4, 16], help="fleet sizes")
    parser.add_argument("--wind", type=float, default=0.3, help="random wind bound, m/s^2")
    args = parser.parse_args()

    if args.controller:
        name, certificate = args.controller, Certificate.load(args.controller)
    else:
        name, certificate = select_certificate(
            fbl_reach_avoid(2).limits, PlanFacts(spline="min-jerk")
        )
    variants = ["base", "python-law", "free-law", "no-logs"] + (["calm"] if args.wind > 0 else [])
    tour = np.array([[0, 0, 0], [0.6, 0, 0], [0.6, 0.6, -0.3], [0, 0.6, -0.3]])
    n_segments = int(np.ceil(args.duration / 2.0))
    print(f"controller {name} ({certificate.mode}), full model, {args.duration:g} s, wind "
          f"{args.wind:g} m/s^2, CPU time of AdvanceTo, median of {args.repeats}")  # fmt: skip
    print(f"{'UAVs':>5}{'base cpu s':>12}{'us/UAV-step':>13}"
          + "".join(f"{v + '/base':>17}" for v in variants[1:]))  # fmt: skip
    for size in args.sizes:
        mission = fbl_reach_avoid(size)
        plan = {
            drone.name: rest_to_rest_min_jerk(
                drone.start + np.array([tour[k % 4] for k in range(n_segments + 1)]), 2.0
            )
            for drone in mission.drones
        }
        winds = None
        if args.wind > 0:
            winds = random_winds(mission.drone_names, WindSettings(args.wind, 1), args.duration)
        cpu = {variant: [] for variant in variants}
        _advance_cpu_s(mission, plan, certificate, winds, 0.02, "base")  # numba's fixed cost
        for _ in range(args.repeats):
            for variant in variants:
                cpu[variant].append(
                    _advance_cpu_s(mission, plan, certificate, winds, args.duration, variant)
                )
        base = statistics.median(cpu["base"])
        steps = size * args.duration / 0.01
        row = f"{size:>5}{base:>12.3f}{1e6 * base / steps:>13.1f}"
        row += "".join(f"{statistics.median(cpu[v]) / base:>17.2f}" for v in variants[1:])
        print(row)


if __name__ == "__main__":
    main()
