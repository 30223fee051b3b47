"""``drake-codesign plan``: plan with a robustness margin, write plan.csv and report.json.

The margin comes from ``--delta D`` (a position error bound, m; ``--delta 0`` plans
without a margin), from a controller certificate (``--controller CERT``, a path or a
shipped name: its deltas, after checking that its assumed limits cover the
mission's), and by default from the certificate ``run`` would fly the mission with
(its ``controller`` key, else the tightest shipped certificate covering its limits in
calm air); the first progress line says which. Outputs go to ``--out DIR`` (default
``runs/<mission>-plan``, not ``run``'s folder), which the command owns: it is
replaced as a whole, and refused when it holds files ``plan`` does not write.
``plan.csv`` (DESIGN.md trace format) and ``report.json`` with the planning part of
the report. When the best exact robustness does not exceed the margin, the outputs
are still written and the command exits with code 3, saying by how much the plan
falls short.

Plans are ranked by the spec's robustness as DESIGN.md defines it (at the
sample period, ``PlannerOptions(selection="sampled")``); the certified
continuous-time lower bound is reported beside it, with a one-line warning when
it does not exceed the margin (``run``'s guarantee chain requires the bound).

``--workers N`` / ``--scheduler ADDRESS`` screen the planner's starts on Dask (a
local cluster of N single-threaded workers, or a running scheduler), one task per
start; the plan is the serial one. Both are checked before any work.
"""

from __future__ import annotations

import argparse
import logging
import math
from pathlib import Path
from typing import Any

from drake_codesign.cli.certificates import resolve_certificate
from drake_codesign.cluster import check_cluster_options
from drake_codesign.control.certificate import PlanFacts, write_json_atomically
from drake_codesign.errors import InputError, NoSolutionError
from drake_codesign.mission import Mission, load_mission
from drake_codesign.outputs import check_owned, staged_output
from drake_codesign.pipeline import mission_certificate
from drake_codesign.planning import PlannerOptions, PlanResult, plan
from drake_codesign.planning.memory import check_plan_memory
from drake_codesign.report import versions
from drake_codesign.stl import required_margin
from drake_codesign.trace import write_trace

log = logging.getLogger(__name__)

PLAN_OUTPUTS = ("plan.csv", "report.json")
"""The files ``plan`` writes; its output folder may hold nothing else."""


def _owned(name: str) -> bool:
    return name in PLAN_OUTPUTS


def run(args: argparse.Namespace) -> int:
    """Plans ``args.mission`` with the margin of ``args.delta`` / ``args.controller``."""
    mission = load_mission(args.mission)
    out = Path(args.out) if args.out else Path("runs") / f"{mission.name}-plan"
    check_owned(out, _owned)  # refuse before any work
    check_cluster_options(args.workers, args.scheduler)
    options = PlannerOptions(selection="sampled", workers=args.workers, scheduler=args.scheduler)
    check_plan_memory(mission, options.continuous_density)  # before the margin line
    margin, deltas, source = _margin(args, mission)
    log.info("%s: planning with robustness margin %.4f m (%s)", mission.name, margin, source)
    result = plan(mission, margin, options, progress=log.debug)
    with staged_output(out, owned=_owned) as staging:
        write_trace(staging / "plan.csv", result.to_trace())
        write_json_atomically(staging / "report.json", planning_report(mission, result, deltas))
    log.info(
        "planned in %.2f s (solver %s, initial guess %s): robustness %.4f m at the samples "
        "(>= %.4f m in continuous time), epsilon %.4f",
        result.solve_time_s,
        result.solver,
        result.start,
        result.robustness,
        result.robustness_continuous,
        result.epsilon,
    )
    log.info("outputs in %s", out)
    if not result.margin_met:
        raise NoSolutionError(
            f"{mission.name}: the best plan's exact robustness {result.robustness:.4f} m is "
            f"{margin - result.robustness:.4f} m short of the required margin {margin:.4f} m "
            f"(outputs written to {out})"
        )
    if result.robustness_continuous <= margin:
        log.warning(
            "warning: the certified continuous-time robustness %.4f m does not exceed the "
            "margin %.4f m (the spec holds at the %g s samples; run's chain needs the bound)",
            result.robustness_continuous,
            margin,
            result.sample_period,
        )
    return 0


def _margin(
    args: argparse.Namespace, mission: Mission
) -> tuple[float, dict[str, float | None], str]:
    """The required robustness margin (m), the deltas it comes from, and where they come from."""
    if args.delta is not None:
        if not (math.isfinite(args.delta) and args.delta >= 0.0):
            raise InputError("--delta", "", f"expected a non-negative number, got {args.delta}")
        deltas = {"delta": args.delta, "delta_position": args.delta, "delta_velocity": None}
        return required_margin(mission.spec, args.delta), deltas, f"--delta {args.delta:g} m"
    if args.controller:
        name, certificate = resolve_certificate(args.controller)
        source = f"certificate {name}"
    else:
        name, certificate = mission_certificate(mission)
        source = f"the mission's default certificate {name}; --delta 0 plans without a margin"
    certificate.check_covers(mission.limits, PlanFacts.of(mission.planner), source=name)
    deltas = {
        "delta": certificate.delta,
        "delta_position": certificate.delta_position,
        "delta_velocity": certificate.delta_velocity,
    }
    margin = required_margin(mission.spec, certificate.delta_position, certificate.delta_velocity)
    return margin, deltas, source


def planning_report(
    mission: Mission, result: PlanResult, deltas: dict[str, float | None]
) -> dict[str, Any]:
    """The planning part of report.json (DESIGN.md keys, then ``planning`` details)."""
    fields = result.report_fields()
    return {
        "mission": mission.name,
        "delta": deltas["delta"],
        "delta_position": deltas["delta_position"],
        "epsilon": fields["epsilon"],
        "planned_robustness": fields["planned_robustness"],
        "planned_robustness_continuous": fields["planned_robustness_continuous"],
        "required_margin": result.margin,
        "times_s": {"planning": result.solve_time_s},
        "solvers": {"planning": result.solver},
        "versions": versions(),
        "planning": fields,
    }
