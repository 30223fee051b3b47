"""Simulation speed: 1, 4 and 16 UAVs flying 20 s with the certificate's polynomial controller.

For each fleet size and model (``full``: rigid body + attitude loop + mixer;
``ideal``: the paper's 8-state model) the fleet flies rest-to-rest minimum-jerk
tours for --duration seconds; the table gives the median wall time of --repeats
runs, the real-time factor (simulated s per wall s, whole fleet) and the wall
time relative to the 1-UAV full-model run measured in the same invocation
(full model: the fused flight stack, :mod:`drake_codesign.systems.flight_computer`).
Full-model rows also fly the old plant (``rigid_body="python"``: the Python
QuadrotorPlant instead of Drake's C++ one, :mod:`drake_codesign.systems.rigid_body`),
interleaved with the new runs so both see the same load, and give its real-time
factor and the new time over the old one, in wall time and in this process's CPU
time (on a shared machine the CPU-time ratio is the steadier one; --no-baseline:
skip the old runs).
With --one-diagram, every row also flies the fleet as one Diagram (``group_size`` = its
size, as before :data:`drake_codesign.sim.FLEET_GROUP_SIZE` put each UAV in a Diagram of
its own) and gives the default's wall and CPU time over that (16 UAVs x 20 s, load 7 on
2 cores, medians of 3: 0.57-0.72 wall, 0.62-0.65 CPU, calm and wind 0.3; 1-4 UAVs: within
the noise of 1).
The "(cpu)" column is the real-time factor per CPU second of this process (steadier than
wall time on a shared machine); --workers N adds the wall-time factor with the fleet's
groups shared over N processes (``simulate(workers=N)``, forked children).
Target: 16 UAVs x 20 s at >= 20x real time. Measured on 2026-12-22, calm, medians of 3, on
the shared 2-core machine at load 13-22 (a process got a quarter to a half of a core),
alternating with main's code (bead9ca) in the same run: 1, 4, 16 UAVs at 10-13x, 2.6-3.5x,
0.7-1.0x wall (main: 6.0-6.5x, 1.3-2.1x, 0.2-0.3x), 126-134x, 33-35x, 8.1-9.0x per CPU
second; in 2 processes 5.0x (4 UAVs) and 0.9-1.4x (16) wall. CPU time over main's: 0.70, 0.59, 0.48
(:mod:`drake_codesign.sim` docstring). At load about 2 (one core mostly free), medians of
3-5: 210-301x, 65-77x, 15.6-19.1x wall (main: 186-242x, 49-61x, 7.7-9.6x), 16 UAVs in 2
processes 15.2-22.7x: the target is reached only in two processes with a free second core;
one process would need 31 us per UAV and step (33 us measured). After the flight computer's
held values went into one discrete-state group (:mod:`drake_codesign.sim` docstring), at load
about 4, alternating five times with the code before: 16 UAVs 5.0-10.1x wall (before
5.4-8.7x), 0.73-0.93x its CPU time, 0.84x its instructions; not measured on an idle core.
Where the rest of a step goes: analysis/ablate_sim.py (the FlightComputer's Python update is
half or more of it; the wind's source, drift and sum the next largest part).
On a machine shared with other jobs the timings swing by 2x from
run to run; instruction counts do not: ``valgrind --tool=callgrind
--collect-atstart=no --toggle-collect='drake::systems::Simulator<double>::AdvanceTo*'``
on a short flight counts the simulation loop alone (444M instructions for 16 UAVs x
1 s in wind 0.3, reproducible to 0.1 %).
"""

from __future__ import annotations

import argparse
import statistics
import time

import numpy as np

from drake_codesign.control.certificate import Certificate, PlanFacts, select_certificate
from drake_codesign.mission import fbl_reach_avoid
from drake_codesign.sim import LAWS, simulate
from drake_codesign.systems.reference import rest_to_rest_min_jerk


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--controller", help="certificate JSON (default: shipped, map0 limits)")
    parser.add_argument("--duration", type=float, default=20.0, help="simulated time, s")
    parser.add_argument("--repeats", type=int, default=5, help="runs per row (median)")
    parser.add_argument("--sizes", type=int, nargs="+", default=[1, 4, 16], help="fleet sizes")
    parser.add_argument(
        "--wind", type=float, default=0.0, help="random wind bound, m/s^2 (campaign flights)"
    )
    parser.add_argument("--models", nargs="+", default=["full", "ideal"], help="plant models")
    parser.add_argument(
        "--one-diagram", action="store_true",
        help="also fly each fleet as one Diagram (group_size = its size) for the groups/one column",
    )  # fmt: skip
    parser.add_argument(
        "--workers", type=int, default=1,
        help="also fly each fleet in this many processes (simulate(workers=N)): last column",
    )  # fmt: skip
    parser.add_argument(
        "--law", choices=LAWS, default="compiled",
        help="the flight computer's law (simulate's law; default compiled: numba's fixed cost "
        "per process is paid by a short flight before the timed ones and printed)",
    )  # fmt: skip
    parser.add_argument(
        "--no-baseline", dest="baseline", action="store_false",
        help="do not fly the old configuration (Python plant) for the new/old column",
    )  # fmt: skip
    args = parser.parse_args()

    if args.controller:
        name, certificate = args.controller, Certificate.load(args.controller)
    else:
        # the tours below are min-jerk, so no flat-rate (min-snap only) certificate
        name, certificate = select_certificate(
            fbl_reach_avoid(2).limits, PlanFacts(spline="min-jerk")
        )
    segment = 2.0
    n_segments = int(np.ceil(args.duration / segment))
    tour = np.array([[0, 0, 0], [0.6, 0, 0], [0.6, 0.6, -0.3], [0, 0.6, -0.3]])
    law = f"{args.law} law"
    if args.law == "compiled" and "full" in args.models:  # numba: import, compile or load
        mission = fbl_reach_avoid(1)
        drone = mission.drones[0]
        short = {drone.name: rest_to_rest_min_jerk(drone.start + tour[:2], segment)}
        started = time.perf_counter()
        simulate(mission, short, certificate, args.wind, seed=1, duration=0.1, law="compiled")
        law += f" (a first 0.1 s flight, untimed below: {time.perf_counter() - started:.2f} s)"
    print(f"controller {name} ({certificate.mode}), {law}, {args.duration:g} s, wind "
          f"{args.wind:g} m/s^2, median of {args.repeats}")  # fmt: skip
    print(f"{'model':<7}{'UAVs':>5}{'wall s':>9}{'x real time':>13}{'(cpu)':>7}{'vs 1 full':>11}"
          + (f"{'old x rt':>10}{'new/old':>9}{'(cpu)':>7}" if args.baseline else "")
          + (f"{'groups/one':>12}{'(cpu)':>7}" if args.one_diagram else "")
          + (f"{f'{args.workers} proc x rt':>13}" if args.workers > 1 else ""))  # fmt: skip
    baseline = None
    for model in args.models:
        for size in args.sizes:
            mission = fbl_reach_avoid(size)
            plan = {
                drone.name: rest_to_rest_min_jerk(
                    drone.start + np.array([tour[k % 4] for k in range(n_segments + 1)]), segment
                )
                for drone in mission.drones
            }

            variants: dict[str, dict] = {"fused": {}}
            if args.baseline and model == "full":
                variants["old"] = {"rigid_body": "python"}
            if args.one_diagram:
                variants["one"] = {"group_size": size}
            if args.workers > 1:
                variants["workers"] = {"workers": args.workers}
            walls = {variant: [] for variant in variants}
            cpus = {variant: [] for variant in variants}
            for _ in range(args.repeats):  # interleaved: every variant sees the same load
                for variant, options in variants.items():
                    flown = simulate(
                        mission, plan, certificate, args.wind, seed=1, model=model,
                        duration=args.duration, law=args.law, **options,
                    )  # fmt: skip
                    walls[variant].append(flown.wall_time_s)
                    cpus[variant].append(flown.cpu_time_s)
            wall = statistics.median(walls["fused"])
            baseline = baseline or wall
            cpu_rt = args.duration / statistics.median(cpus["fused"])
            row = (f"{model:<7}{size:>5}{wall:>9.3f}{args.duration / wall:>13.1f}{cpu_rt:>7.1f}"
                   f"{wall / baseline:>11.2f}")  # fmt: skip
            if args.baseline:
                if "old" in walls:
                    old = statistics.median(walls["old"])
                    cpu = statistics.median(cpus["fused"]) / statistics.median(cpus["old"])
                    row += f"{args.duration / old:>10.1f}{wall / old:>9.2f}{cpu:>7.2f}"
                else:
                    row += f"{'-':>10}{'-':>9}{'-':>7}"
            if args.one_diagram:
                one = statistics.median(walls["one"])
                cpu = statistics.median(cpus["fused"]) / statistics.median(cpus["one"])
                row += f"{wall / one:>12.2f}{cpu:>7.2f}"
            if args.workers > 1:
                row += f"{args.duration / statistics.median(walls['workers']):>13.1f}"
            print(row)


if __name__ == "__main__":
    main()
