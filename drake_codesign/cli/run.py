"""``drake-codesign run``: the whole co-design procedure on one mission.

Exit codes: 0 the chain holds; 2 bad input (including a mission whose limits and wind
no shipped certificate covers, unless ``--synthesize`` or ``--controller`` is given, and a
``--controller`` file that is not a shipped certificate and fails a ``verify`` check);
3 the plan falls short of the margin or synthesis failed; 4 the guarantee chain does not
hold (e.g. a certificate flown beyond its wind, a UAV that left the certified set, or a
rotor-level certificate's flight whose mixer clamped a rotor speed; outputs are written),
or a UAV flipped or diverged in flight (nothing is written).
Outputs are written before exit 3. ``--workers N`` / ``--scheduler ADDRESS`` screen the
planner's starts on Dask (as ``plan``'s), checked before any work.
"""

from __future__ import annotations

import argparse
import fnmatch
import json
import logging
import math
import time
from dataclasses import replace
from pathlib import Path

from drake_codesign.cli.certificates import resolve_certificate
from drake_codesign.cli.progress import ProgressLine
from drake_codesign.cluster import check_cluster_options
from drake_codesign.control.certificate import Certificate, PlanFacts, shipped_certificates
from drake_codesign.control.modes import MODES
from drake_codesign.control.recheck import refuse_refuted
from drake_codesign.errors import ChainFailedError, InputError, NoSolutionError
from drake_codesign.mission import Mission, load_mission
from drake_codesign.outputs import staged_output
from drake_codesign.pipeline import (
    CodesignResult,
    RunOptions,
    check_flyable,
    control_period,
    is_sampled_data,
    mission_certificate,
    run_codesign,
    sampled_only,
    yaw_rate_limit,
)
from drake_codesign.report import build_report
from drake_codesign.sim import SimulationDiverged

log = logging.getLogger(__name__)

RUN_OUTPUTS = ("plan.csv", "sim.csv", "sim_dense.csv", "report.json", "replay.html", "*.png")
"""The entries a run writes into its folder (patterns); a folder holding others is refused."""


def owned_by_run(name: str) -> bool:
    """Whether ``name`` is an entry ``run`` writes (so a rerun may replace it)."""
    return any(fnmatch.fnmatchcase(name, pattern) for pattern in RUN_OUTPUTS)


def run(args: argparse.Namespace) -> int:
    """Loads, plans, simulates, checks; writes plan.csv, sim.csv, sim_dense.csv, report.json,
    replay, figures."""
    if not (math.isfinite(args.wind) and args.wind >= 0):
        raise InputError("--wind", "", f"expected a non-negative number, got {args.wind}")
    if args.seed < 0:
        raise InputError("--seed", "", f"expected a non-negative integer, got {args.seed}")
    if args.synthesize and args.controller:
        raise InputError("--synthesize", "", "give either --synthesize or --controller, not both")
    check_cluster_options(args.workers, args.scheduler)
    mission = load_mission(args.mission)
    # a horizon too long to plan is refused before any synthesis (the planner checks again)
    from drake_codesign.planning import PlannerOptions
    from drake_codesign.planning.memory import check_plan_memory

    check_plan_memory(mission, (_planner_options(args) or PlannerOptions()).continuous_density)
    out = Path(args.out) if args.out else Path("runs") / mission.name
    progress = ProgressLine(enabled=not args.quiet)
    chosen = None if args.synthesize else _certificate(args, mission)  # cheap: check first
    if chosen is not None:  # segment grid, levels, the UAV: cheap, before the re-check
        check_flyable(mission, chosen[1], chosen[0], control_period(RunOptions()))
    if args.controller:  # a file edited by hand is not flown as proven
        refuse_refuted(chosen[1], chosen[0])
    with staged_output(out, owned=owned_by_run) as staging:
        name, certificate, synthesis_s = chosen or _certificate(args, mission)
        try:
            result = run_codesign(
                mission,
                certificate,
                name,
                RunOptions(wind=args.wind, seed=args.seed, planner_options=_planner_options(args)),
                synthesis_time_s=synthesis_s,
                progress=progress,
            )
        except SimulationDiverged as error:  # not bad input: the chain broke in flight
            raise ChainFailedError(
                f"{mission.name}: the guarantee chain does not hold: {error} (no outputs written)"
            ) from None
        finally:
            progress.close()
        write_outputs(staging, result, html=not args.no_html)
    print(summary_table(result))
    log.info("outputs in %s", out)
    shortfall = result.margin - result.plan.robustness
    if not result.plan.robustness > result.margin:  # as plan's exit 3 (DESIGN: rho > delta)
        raise NoSolutionError(
            f"{mission.name}: the best plan's robustness {result.plan.robustness:.4f} does not "
            f"exceed the margin {result.margin:.4f} the controller needs (short by "
            f"{shortfall:.4f}; outputs written to {out})"
        )
    if not result.chain_holds:
        raise ChainFailedError(
            f"{mission.name}: the guarantee chain does not hold ({'; '.join(failed_links(result))})"
            f" (outputs written to {out})"
        )
    return 0


def _planner_options(args: argparse.Namespace):
    """``run``'s planner settings: the defaults, with the starts on Dask if asked."""
    if args.workers is None and args.scheduler is None:
        return None
    from drake_codesign.planning import PlannerOptions

    return PlannerOptions(workers=args.workers, scheduler=args.scheduler)


def _certificate(args: argparse.Namespace, mission: Mission) -> tuple[str, Certificate, float]:
    """The certificate to fly with: given, synthesized, or the mission's default one.

    Raises InputError (up front, before planning) when no shipped certificate covers the
    mission's limits and wind and neither --controller nor --synthesize is given.
    """
    if args.controller:
        name, certificate = resolve_certificate(args.controller)
        _check_limits_and_warn_wind(name, certificate, mission, args.wind, "add --synthesize to "
                                    "synthesize a certificate for it")  # fmt: skip
        return name, certificate, 0.0
    if args.synthesize:
        return _synthesize(mission, args.wind)
    name, certificate = mission_certificate(mission, wind=args.wind)
    _check_limits_and_warn_wind(name, certificate, mission, args.wind)  # its `controller` key
    return name, certificate, 0.0


def _check_limits_and_warn_wind(
    name: str, certificate: Certificate, mission: Mission, wind: float, advice: str = ""
) -> None:
    """Refuses (InputError, exit 2, before any work) a certificate whose assumptions do not
    cover the mission's limits and plan; warns, when they do, that a wind beyond its
    assumption makes the chain's wind link fail (exit 4)."""
    plan = PlanFacts.of(mission.planner)
    certificate.check_covers(mission.limits, plan, source=name)
    if not certificate.covers(mission.limits, plan, wind=wind):
        log.warning(
            "warning: %s assumes wind <= %g m/s^2, the flight has %g: the chain's wind link "
            "fails (exit 4)%s",
            name,
            certificate.assumptions.wind,
            wind,
            f"; {advice}" if advice else "",
        )


def _synthesize(mission: Mission, wind: float) -> tuple[str, Certificate, float]:
    """Synthesizes with the settings of the shipped certificate that covers the mission's
    limits (and the wind, when one does; else the one assuming the most wind, with the
    wind raised to the flight's)."""
    from drake_codesign.control.synthesis.assemble import synthesize_verified
    from drake_codesign.control.synthesis.engine import SynthesisError
    from drake_codesign.control.synthesis.settings import PRESETS

    try:
        name, _ = mission_certificate(mission, wind=wind)
        settings = PRESETS[name]
    except InputError:
        covering = [
            (Certificate.load(path), stem)
            for stem, path in shipped_certificates().items()
            if stem in PRESETS
        ]
        covering = [
            (c.assumptions.wind, -c.delta_position, stem)
            for c, stem in covering
            if c.covers(mission.limits, PlanFacts.of(mission.planner))
        ]
        if not covering:
            raise InputError(
                mission.source,
                "limits",
                "no shipped synthesis preset covers the mission's limits; write a settings "
                "file for them (drake-codesign synthesize --config FILE --out CERT.json) and "
                "fly it with --controller CERT.json",
            ) from None
        *_, name = max(covering)  # the most wind, then the tightest
        settings = replace(PRESETS[name], wind=max(PRESETS[name].wind, wind))
    log.info("synthesizing with the %s settings (wind %g m/s^2)", name, settings.wind)
    started = time.perf_counter()
    try:
        certificate, _, _ = synthesize_verified(settings)
    except SynthesisError as error:
        raise NoSolutionError(f"synthesis with the {name} settings failed: {error}") from None
    label = f"synthesized ({name} settings, wind {settings.wind:g})"
    return label, certificate, time.perf_counter() - started


def write_outputs(folder: Path, result: CodesignResult, html: bool) -> None:
    """Writes every output file of a run into ``folder``."""
    from drake_codesign.trace import write_trace
    from drake_codesign.viz.figures import save_figures

    write_trace(folder / "plan.csv", result.plan.to_trace())
    write_trace(folder / "sim.csv", result.simulation.trace)
    write_trace(folder / "sim_dense.csv", result.simulation.dense_trace)
    started = time.perf_counter()
    if html:
        from drake_codesign.viz.replay import save_replay_html

        save_replay_html(
            folder / "replay.html",
            result.mission,
            result.plan,
            result.simulation,
            delta_position=result.certificate.delta_position,
            certificate_name=result.certificate_name,
        )
    save_figures(
        folder,
        result.mission,
        result.plan,
        result.simulation,
        result.certificate,
        certificate_name=result.certificate_name,
    )
    result.times_s["report"] = time.perf_counter() - started
    report = build_report(result)
    (folder / "report.json").write_text(json.dumps(report, indent=1, allow_nan=False) + "\n")


def wind_line(result: CodesignResult) -> str:
    """The flight's wind against the certificate's assumption, for the text report: the
    declared bound, the flown exact max |w| and max |dw/dt|, and the assumed ones."""
    a, flown = result.certificate.assumptions, result.wind_extremes
    rate = "not assumed" if a.wind_rate is None else f"assumed <= {a.wind_rate:g}"
    return (
        f"wind {result.wind:g} m/s^2 (flown max {flown.max:.3g}, assumed <= {a.wind:g}; "
        f"flown max rate {flown.max_rate:.3g} m/s^3, {rate})"
    )


def failed_links(result: CodesignResult) -> list[str]:
    """The chain's links that failed, each with what failed (empty when the chain holds;
    :attr:`CodesignResult.chain_links`)."""
    return [link.detail for link in result.chain_links if link.status == "FAIL"]


def _cell(value: float, bound: float, width: int = 9) -> str:
    """``value`` right-aligned, with ``!`` when it exceeds ``bound``."""
    mark = "!" if not value <= bound else " "
    return f"{value:>{width - 1}.4f}{mark}"


def summary_table(result: CodesignResult) -> str:
    """The closing table: per UAV every error group against its bound, then the chain."""
    c = result.certificate
    period = result.simulation.dense_trace.sample_period  # the control period, s
    claim = result.proof_scope.claim
    attitude_unit = MODES[c.mode].attitude_unit
    lines = [
        f"mission {result.mission.name}: certificate {result.certificate_name} "
        f"({c.mode}, {claim}), {wind_line(result)}",
        f"  required margin {result.margin:.3f} m   planned robustness "
        f"{result.plan.robustness:.3f} (continuous >= {result.plan.robustness_continuous:.3f})"
        f"   simulated robustness {result.simulated_robustness:.3f}",
        f"  {'UAV':<10}{'pos m':>9}{'cont m':>9}{'vel m/s':>9}{'att ' + attitude_unit:>10}"
        f"{'V/eta':>9}{'saturated':>11}{'clamped':>9}",
        f"  {'bound':<10}{c.delta_position:>9.4f}{c.delta_position:>9.4f}"
        f"{c.delta_velocity:>9.4f}{c.delta_attitude:>10.4f}{1.0:>9.4f}{0:>11d}",
    ]
    for name, o in result.drones.items():
        lines.append(
            f"  {name:<10}{_cell(o.position_error, c.delta_position)}"
            f"{_cell(o.position_error_bound, c.delta_position)}"
            f"{_cell(o.velocity_error, c.delta_velocity)}"
            f"{_cell(o.attitude_error, c.delta_attitude, 10)}{_cell(o.max_V_ratio, 1.0)}"
            f"{o.saturation_events:>11d}{o.mixer_clamps:>9d}"
        )
    lines.append(
        f"  (max over the {period:g} s log; cont: position bound between its samples, checked;"
        f" {', '.join(sampled_only(c))}: checked at the samples only; ! above its bound)"
    )
    omega = yaw_rate_limit(c)
    if omega is not None:  # the flat-rate set assumes |w_z| <= Omega
        flown = ", ".join(
            f"{n} {_cell(o.max_yaw_rate, omega).strip()}" for n, o in result.drones.items()
        )
        lines.append(f"  body yaw rate |w_z| rad/s (bound {omega:.4f}, at the samples): {flown}")
    if is_sampled_data(c):  # the proof's induction assumes the sample-time set at every sample
        flown = ", ".join(
            f"{n} {_cell(o.max_sample_V_ratio, 1.0).strip()}" for n, o in result.drones.items()
        )
        lines.append(
            f"  sample-time set max_k c_k V_k (bound 1, at the {period:g} s control samples, "
            f"start included): {flown}"
        )
    links = ", ".join(f"{link.label} {link.status}" for link in result.chain_links)
    lines.append(f"  chain: {links} -> {'PASS' if result.chain_holds else 'FAIL'}")
    rotors = next(link for link in result.chain_links if link.label == "rotors")
    if not (rotors.checked or result.rotors_within_limits):
        lines.append(
            f"  note: the mixer clamped rotor speeds (column 'clamped'); rotors not checked: "
            f"{rotors.detail} (reported, below the certificate's model)"
        )
    return "\n".join(lines)
