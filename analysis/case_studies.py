"""The paper's case studies and Fly-by-Logic's original missions, end to end, next to the paper.

Runs the co-design procedure (plan with the certificate's margin, fly in the
Drake Diagram, check the specification on the flight) for:

- the paper's 2-UAV timed reach-avoid and 4-UAV multi-mission on the paper-scale
  maps (``reach-avoid``, ``multi-mission``), once with the paper-mode certificate
  (the paper's controller structure) and once with the improved one;
- Fly-by-Logic's original map0 reach-avoid and map1 multi-mission
  (``fbl-reach-avoid``, ``fbl-multi-mission``) with the improved certificate --
  with the paper's delta these cannot be certified at all, and the table says so --,
  with the flat-rate certificates (the rotor-level model; these missions plan min-snap)
  and with the flat-mode certificates in random wind 0.5 m/s^2.

It prints one table with the paper's numbers beside ours and writes each run's
outputs (plan.csv, sim.csv, report.json, figures, replay.html) under --out. Per row:
the largest position and attitude errors flown over the UAVs, the certificate's
attitude bound and the largest V/eta (above 1: the flight left the certified set, and
the chain FAILs, issue 12).
The paper's maps, limits and input bounds are not published, so its robustness
values are not expected to match to the digit; see README "Case studies".
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from drake_codesign.control.certificate import Certificate, PlanFacts, select_certificate
from drake_codesign.errors import InputError
from drake_codesign.mission import load_mission
from drake_codesign.pipeline import RunOptions, run_codesign
from drake_codesign.report import build_report
from drake_codesign.stl import required_margin

PAPER = {
    "reach-avoid": {"planned_robustness": 1.88, "delta": 1.75},
    "multi-mission": {"planned_robustness": 1.85, "delta": 1.75},
}
RUNS = [  # (mission, certificate mode, random wind bound m/s^2 on the rotor-level plant)
    ("reach-avoid", "paper", 0.0),
    ("reach-avoid", "improved", 0.0),
    ("multi-mission", "paper", 0.0),
    ("multi-mission", "improved", 0.0),
    ("fbl-reach-avoid", "paper", 0.0),
    ("fbl-reach-avoid", "improved", 0.0),
    ("fbl-multi-mission", "paper", 0.0),
    ("fbl-multi-mission", "improved", 0.0),
    ("fbl-reach-avoid", "flat-rate", 0.0),
    ("fbl-multi-mission", "flat-rate", 0.0),
    ("fbl-reach-avoid", "flat", 0.5),
    ("fbl-multi-mission", "flat", 0.5),
]
WIND_SEED = 1


def certificate_for(mission, mode: str, wind: float) -> tuple[str, Certificate] | None:
    """The tightest shipped certificate of ``mode`` covering the mission's limits and the
    wind, or None."""
    # No segment duration: a certificate proving the 100 Hz hold does not cover it, so the
    # table compares the continuous-time certificates (README lists the 100 Hz flights).
    plan = PlanFacts(spline=mission.planner.spline)
    try:
        return select_certificate(mission.limits, plan, wind=wind, mode=mode)
    except InputError:
        return None


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--out", type=Path, default=Path("out/case_studies"))
    parser.add_argument("--no-html", action="store_true", help="skip the Meshcat replays")
    parser.add_argument("--only", nargs="*", help="mission names to run (default: all)")
    args = parser.parse_args()

    from drake_codesign.trace import write_trace
    from drake_codesign.viz.figures import save_figures

    header = (
        f"{'mission':<18}{'controller':<20}{'wind':>5}{'delta':>7}{'d_pos':>7}{'margin':>8}"
        f"{'planned':>9}{'paper':>7}{'flown':>8}{'pos err':>9}{'att err':>9}{'d_att':>7}"
        f"{'V/eta':>7}{'chain':>9}"
    )
    rows = [header, "-" * len(header)]
    for mission_name, mode, wind in RUNS:
        if args.only and mission_name not in args.only:
            continue
        mission = load_mission(mission_name)
        chosen = certificate_for(mission, mode, wind)
        paper = PAPER.get(mission_name, {}).get("planned_robustness")
        paper_text = f"{paper:>7.2f}" if paper else f"{'-':>7}"
        if chosen is None:
            rows.append(f"{mission_name:<18}{mode:<20}  no shipped {mode} certificate covers it")
            continue
        name, certificate = chosen
        margin = required_margin(
            mission.spec, certificate.delta_position, certificate.delta_velocity
        )
        try:
            options = RunOptions(wind=wind, seed=WIND_SEED)
            result = run_codesign(mission, certificate, name, options)
        except InputError as error:
            rows.append(f"{mission_name:<18}{name:<20}  failed: {error}")
            continue
        suffix = f"-wind{wind:g}" if wind else ""
        out = args.out / f"{mission_name}-{mode}{suffix}"
        out.mkdir(parents=True, exist_ok=True)
        write_trace(out / "plan.csv", result.plan.to_trace())
        write_trace(out / "sim.csv", result.simulation.trace)
        save_figures(
            out, mission, result.plan, result.simulation, certificate, certificate_name=name
        )
        if not args.no_html:
            from drake_codesign.viz.replay import save_replay_html

            save_replay_html(
                out / "replay.html",
                mission,
                result.plan,
                result.simulation,
                delta_position=certificate.delta_position,
                certificate_name=name,
            )
        (out / "report.json").write_text(json.dumps(build_report(result), indent=1) + "\n")
        worst = max(d.position_error for d in result.drones.values())
        attitude = max(d.attitude_error for d in result.drones.values())
        ratio = max(d.max_V_ratio for d in result.drones.values())
        verdict = "PASS" if result.chain_holds else "FAIL"
        if result.plan.robustness < margin:
            verdict = "no plan"
        rows.append(
            f"{mission_name:<18}{name:<20}{wind:>5.2f}{certificate.delta:>7.3f}"
            f"{certificate.delta_position:>7.3f}{margin:>8.3f}{result.plan.robustness:>9.3f}"
            f"{paper_text}{result.simulated_robustness:>8.3f}{worst:>9.4f}{attitude:>9.4f}"
            f"{certificate.delta_attitude:>7.3f}{ratio:>7.2f}{verdict:>9}"
        )
    print("\n".join(rows))
    print(
        "\npaper: delta 1.75 (inf-norm, all components) with MOSEK in 1,750 s; planned "
        "robustness 1.88 (reach-avoid), 1.85 (multi-mission). wind: random, bounded per "
        f"axis, seed {WIND_SEED}, on the rotor-level plant."
    )


if __name__ == "__main__":
    main()
