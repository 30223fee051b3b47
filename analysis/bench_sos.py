"""Benchmark of the SOS synthesis: wall time and peak memory per step and in total, per mode.

Each configuration is synthesized --runs times, every run in a fresh process (so the peak
resident memory is that run's own); the table gives medians, the solver, the resulting
delta values, and the ratio of delta_position to the LQR baseline measured in the same
run (Drake's LQR on the hover linearization at its smallest certified level under the same
model -- per block for the axes model; "none" when no level passes). The paper's figures
(delta 1.75, 1,750 s with MOSEK, SOSOPT) are printed alongside; MOSEK has no license here.

    .venv/bin/python analysis/bench_sos.py --runs 3
    .venv/bin/python analysis/bench_sos.py --wind-sweep   # sound per-axis bound vs wind
    .venv/bin/python analysis/bench_sos.py --degrees --budget 300   # paper-program degrees

``--degrees`` prints the degree study of the paper's program (model taylor): for V degree
2 and 4 and k degree 1 and 2, the problem size of the controller step (decision
variables, PSD blocks as size x count), the wall time, the peak memory, delta and
delta_position of the whole synthesis, each in a fresh process stopped after --budget
seconds ("over budget, stopped at N s"); V degree 4 runs the controller step only (its V
step is not implemented), next to the paper's row (delta 1.75, 1,750 s, MOSEK). Each case
runs with its address space limited to the 8 GiB memory budget (+2 GiB).

``--wind-sweep`` prints, per wind bound, for improved and flat mode and for map0 (a 1, j 5)
and map1 (a 2, j 10) limits, the smallest delta_position of a sound per-axis certificate
over a grid of angle limits and thrust deviations (pole radius 20 rad/s), or
"infeasible".
"""

from __future__ import annotations

import argparse
import resource
import statistics
import time
from concurrent.futures import ProcessPoolExecutor
from dataclasses import replace
from multiprocessing import get_context

import numpy as np

from drake_codesign.control.delta import error_bounds
from drake_codesign.control.synthesis.assemble import synthesize_certificate
from drake_codesign.control.synthesis.axes import search_axes
from drake_codesign.control.synthesis.lqr_baseline import lqr_axes_baseline, lqr_baseline
from drake_codesign.control.synthesis.settings import PRESETS

CONFIGURATIONS = {
    "paper (taylor model, proof)": PRESETS["paper"],
    "paper (hover model)": replace(
        PRESETS["paper"], model="hover", allowance=0.25, objective="volume", iterations=6
    ),
    "flat-map0 (flat, wind 0.5)": PRESETS["flat-map0"],
    "flat-map1 (flat, wind 0.5)": PRESETS["flat-map1"],
    "improved, axes, map0, wind 0.5": replace(
        PRESETS["improved-map0-wind025"], wind=0.5, angle_limit=0.16, thrust_deviation=1.0
    ),
    "improved-map0-wind025 (axes)": PRESETS["improved-map0-wind025"],
    "improved-map0-calm (axes)": PRESETS["improved-map0-calm"],
    "improved-map1-calm (axes)": PRESETS["improved-map1-calm"],
}


def _one_run(name: str) -> dict:
    settings = CONFIGURATIONS[name]
    began = time.perf_counter()
    try:
        certificate, result = synthesize_certificate(settings)
    except Exception as error:  # noqa: BLE001 -- a failed configuration is a table row
        return {"name": name, "failed": f"{type(error).__name__}: {str(error)[:80]}"}
    total = time.perf_counter() - began
    steps: dict[str, list[float]] = {}
    for step in result.steps:
        # The per-axis model's solves (axis-x, -y, -z) go in the "initial" column.
        key = "initial" if step.step.startswith("axis-") else step.step
        steps.setdefault(key, []).append(step.wall_time_s)
    lqr_began = time.perf_counter()
    if settings.model == "axes":
        lqr_position = lqr_axes_baseline(settings)
    elif settings.model == "taylor":
        lqr_position = None  # the LQR baseline has no taylor-model form
    else:
        baseline = lqr_baseline(settings)
        lqr_position = (
            float(error_bounds(baseline.P, 1.0)[:3].max()) if np.isfinite(baseline.eta) else None
        )
    lqr_time = time.perf_counter() - lqr_began
    return {
        "name": name,
        "total_s": total,
        "steps_s": {k: sum(v) for k, v in steps.items()},
        "n_steps": {k: len(v) for k, v in steps.items()},
        "peak_mib": max(step.peak_memory_mib for step in result.steps),
        "solver": result.solver,
        "delta": certificate.delta,
        "delta_position": certificate.delta_position,
        "delta_velocity": certificate.delta_velocity,
        "delta_attitude": certificate.delta_attitude,
        "lqr_position": lqr_position,
        "lqr_s": lqr_time,
    }


WIND_SWEEP = (0.0, 0.1, 0.2, 0.25, 0.3, 0.35, 0.4, 0.5)
SWEEP_THRUST = (0.15, 0.25, 0.4, 0.6, 0.8, 1.0)
#: angle limits swept per mode (flat mode's ratio errors reach further)
SWEEP_ANGLES = {
    "improved": (0.03, 0.05, 0.08, 0.12, 0.16, 0.2),
    "flat": (0.03, 0.05, 0.08, 0.12, 0.16, 0.2, 0.25, 0.3),
}


def wind_sweep() -> None:
    """The table of ``--wind-sweep`` (see the module docstring)."""
    columns = {
        f"{mode} {name}": (mode, acceleration, jerk)
        for mode in SWEEP_ANGLES
        for name, acceleration, jerk in (("map0", 1.0, 5.0), ("map1", 2.0, 10.0))
    }
    print(f"{'wind':>5s} " + " ".join(f"{name + ' d_pos (alpha, kappa)':>32s}" for name in columns))
    for wind in WIND_SWEEP:
        cells = []
        for mode, acceleration, jerk in columns.values():
            settings = replace(
                PRESETS["improved-map0-wind025"],
                mode=mode,
                acceleration=acceleration,
                jerk=jerk,
                wind=wind,
                max_pole_radius=20.0,
            )
            found = search_axes(settings, SWEEP_ANGLES[mode], SWEEP_THRUST)
            if found is None:
                cells.append(f"{'infeasible':>32s}")
                continue
            best, result = found
            bound = result.error_bounds()[:3].max()
            cells.append(
                f"{bound:>13.4f} ({best.angle_limit:.2f}, {best.thrust_deviation:.2f})".rjust(32)
            )
        print(f"{wind:5.2f} " + " ".join(cells), flush=True)


DEGREE_CASES = ((2, 1), (2, 2), (4, 1), (4, 2))


MEMORY_BUDGET_GIB = 8.0


def _degree_run(v_degree: int, k_degree: int, queue) -> None:
    """One degree-study case in this (fresh) process; puts its row dict on ``queue``.

    The process's address space is limited to the memory budget (plus 2 GiB for the
    interpreter and libraries), so that a case that needs more fails alone instead of
    making the kernel kill processes of other users of the machine.
    """
    limit = int((MEMORY_BUDGET_GIB + 2.0) * 2**30)
    resource.setrlimit(resource.RLIMIT_AS, (limit, limit))
    from drake_codesign.control.synthesis.engine import choose_solvers, peak_memory_mib
    from drake_codesign.control.synthesis.paper_program import (
        controller_step,
        initial_candidate,
        paper_problem,
        synthesize_paper,
    )

    settings = replace(PRESETS["paper"], v_degree=v_degree, k_degree=k_degree)
    problem = paper_problem(settings)
    V, k = initial_candidate(problem)
    _, _, _, size = controller_step(problem, V, k, None, build_only=True)
    queue.put({"size": size})
    began = time.perf_counter()
    usage = resource.getrusage(resource.RUSAGE_SELF)
    cpu_began = usage.ru_utime + usage.ru_stime
    if v_degree == 2:
        result = synthesize_paper(settings)
        extents = result.extents
        row = {"delta": float(extents.max()), "delta_position": float(extents[:3].max())}
    else:  # the controller step only, from the degree-2 start
        candidate, status, _, _ = controller_step(problem, V, k, choose_solvers("auto"))
        row = {"status": f"controller step only: {status}"}
    cpu = resource.getrusage(resource.RUSAGE_SELF)
    row.update(
        seconds=time.perf_counter() - began,
        cpu_s=cpu.ru_utime + cpu.ru_stime - cpu_began,
        peak_mib=peak_memory_mib(),
    )
    queue.put(row)


def degree_study(budget_s: float, cases=DEGREE_CASES) -> None:
    """The table of ``--degrees`` (see the module docstring)."""
    context = get_context("spawn")
    print(
        f"{'V deg':>5s} {'k deg':>5s} {'decision vars':>13s} {'PSD blocks (size x n)':34s} "
        f"{'wall s':>8s} {'cpu s':>7s} {'peak MiB':>8s} {'delta':>7s} {'d_pos m':>8s}  note"
    )
    print(
        f"{'2':>5s} {'2':>5s} {'':>13s} {'(paper: SOSOPT + MOSEK)':34s} {1750.0:8.0f} "
        f"{'':>7s} {'':>8s} {1.75:7.3f} {'n/a':>8s}  the paper's row"
    )
    for v_degree, k_degree in cases:
        queue = context.Queue()
        process = context.Process(target=_degree_run, args=(v_degree, k_degree, queue))
        began = time.perf_counter()
        process.start()
        size, row = None, None
        while process.is_alive() or not queue.empty():
            elapsed = time.perf_counter() - began
            try:
                item = queue.get(timeout=1.0)
            except Exception:  # noqa: BLE001 -- queue.Empty: keep waiting
                item = None
            if item is not None and "size" in item:
                size = item["size"]
            elif item is not None:
                row = item
            if elapsed > budget_s and process.is_alive():
                process.terminate()
                process.join()
                row = {"over": elapsed}
                break
        process.join()
        blocks = (
            ", ".join(f"{n}x{count}" for n, count in size["psd_blocks"].items()) if size else "?"
        )
        variables = f"{size['decision_variables']:13d}" if size else f"{'?':>13s}"
        if row is None:
            elapsed = time.perf_counter() - began
            note = (
                f"over the {MEMORY_BUDGET_GIB:g} GiB memory budget (exit {process.exitcode}), "
                f"stopped at {elapsed:.0f} s"
            )
            numbers = f"{'':>8s} {'':>7s} {'':>8s} {'':>7s} {'':>8s}"
        elif "over" in row:
            note = f"over budget, stopped at {row['over']:.0f} s"
            numbers = f"{'':>8s} {'':>7s} {'':>8s} {'':>7s} {'':>8s}"
        else:
            note = row.get("status", "whole synthesis")
            delta = f"{row['delta']:7.3f}" if "delta" in row else f"{'':>7s}"
            position = f"{row['delta_position']:8.4f}" if "delta_position" in row else f"{'':>8s}"
            numbers = (
                f"{row['seconds']:8.1f} {row['cpu_s']:7.1f} {row['peak_mib']:8.0f} {delta} "
                f"{position}"
            )
        print(f"{v_degree:5d} {k_degree:5d} {variables} {blocks[:34]:34s} {numbers}  {note}")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--runs", type=int, default=3, help="runs per configuration")
    parser.add_argument("--only", nargs="*", default=None, help="configuration names")
    parser.add_argument("--wind-sweep", action="store_true", help="per-axis bound vs wind")
    parser.add_argument("--degrees", action="store_true", help="paper-program degree study")
    parser.add_argument("--budget", type=float, default=300.0, help="--degrees: s per case")
    parser.add_argument(
        "--cases", nargs="*", default=None, metavar="V:K", help="--degrees: e.g. 4:1 4:2"
    )
    args = parser.parse_args()
    if args.degrees:
        cases = (
            tuple(tuple(int(x) for x in case.split(":")) for case in args.cases)
            if args.cases
            else DEGREE_CASES
        )
        degree_study(args.budget, cases)
        return
    if args.wind_sweep:
        wind_sweep()
        return
    names = args.only or list(CONFIGURATIONS)
    rows = []
    context = get_context("spawn")
    for name in names:
        runs = []
        for _ in range(args.runs):
            with ProcessPoolExecutor(max_workers=1, mp_context=context) as pool:
                runs.append(pool.submit(_one_run, name).result())
        rows.append(runs)

    header = (
        f"{'configuration':30s} {'solver':9s} {'total s':>8s} {'initial s':>9s} "
        f"{'ctrl s':>7s} {'V s':>6s} {'peak MiB':>8s} {'delta':>7s} {'d_pos':>7s} "
        f"{'d_vel':>7s} {'d_att':>7s} {'d_pos/LQR':>9s}"
    )
    print(header)
    print("-" * len(header))
    print(
        f"{'paper (SOSOPT + MOSEK)':30s} {'MOSEK':9s} {1750.0:8.0f} {'':>9s} {'':>7s} {'':>6s} "
        f"{'':>8s} {1.75:7.3f} {'n/a':>7s} {'n/a':>7s} {'n/a':>7s} {'':>9s}"
    )
    for runs in rows:
        ok = [r for r in runs if "failed" not in r]
        if not ok:
            print(f"{runs[0]['name']:30s} FAILED: {runs[0]['failed']}")
            continue

        def median(key, sub=None, rows=ok):
            values = [r[key][sub] if sub else r[key] for r in rows if not sub or sub in r[key]]
            return statistics.median(values) if values else float("nan")

        lqr = ok[0]["lqr_position"]
        ratio = f"{median('delta_position') / lqr:9.3f}" if lqr else f"{'none':>9s}"
        print(
            f"{ok[0]['name']:30s} {ok[0]['solver']:9s} {median('total_s'):8.2f} "
            f"{median('steps_s', 'initial'):9.2f} {median('steps_s', 'controller'):7.2f} "
            f"{median('steps_s', 'lyapunov'):6.2f} {median('peak_mib'):8.0f} "
            f"{median('delta'):7.3f} {median('delta_position'):7.4f} "
            f"{median('delta_velocity'):7.3f} {median('delta_attitude'):7.3f} {ratio}"
        )
    print(
        "\nTimes are medians over runs (initial = all initial-step solves of the multiplier "
        "search, or for the axes model all per-axis solves); peak MiB is the run's max "
        "resident set size."
    )


if __name__ == "__main__":
    main()
