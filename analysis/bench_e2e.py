"""Wall time of each stage of ``drake-codesign run``, median of several runs, per mission.

Stages: synthesis (only with --synthesize; otherwise the shipped certificate is
loaded), planning, simulation (all UAVs in the Drake Diagram), report (figures,
and the Meshcat replay unless --no-html). Prints one table.
"""

from __future__ import annotations

import argparse
import statistics
import tempfile
import time
from pathlib import Path

from drake_codesign.mission import load_mission
from drake_codesign.pipeline import mission_certificate, run_codesign

MISSIONS = ("reach-avoid", "multi-mission", "fbl-reach-avoid", "fbl-multi-mission")


def time_once(mission_name: str, synthesize: bool, html: bool) -> dict[str, float]:
    """One run's stage times, s."""
    from drake_codesign.viz.figures import save_figures
    from drake_codesign.viz.replay import save_replay_html

    mission = load_mission(mission_name)
    synthesis_s = 0.0
    if synthesize:
        from drake_codesign.control.synthesis.assemble import synthesize_certificate
        from drake_codesign.control.synthesis.settings import PRESETS

        preset, _ = mission_certificate(mission)
        started = time.perf_counter()
        certificate, _ = synthesize_certificate(PRESETS[preset])
        synthesis_s = time.perf_counter() - started
        name = f"synthesized ({preset})"
    else:
        name, certificate = mission_certificate(mission)
    result = run_codesign(mission, certificate, name, synthesis_time_s=synthesis_s)
    started = time.perf_counter()
    with tempfile.TemporaryDirectory() as folder:
        save_figures(Path(folder), mission, result.plan, result.simulation, certificate)
        if html:
            save_replay_html(
                Path(folder) / "replay.html", mission, result.plan, result.simulation,
                delta_position=certificate.delta_position,
            )  # fmt: skip
    return {**result.times_s, "report": time.perf_counter() - started}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--runs", type=int, default=3, help="runs per mission (median)")
    parser.add_argument("--synthesize", action="store_true", help="include SOS synthesis")
    parser.add_argument("--no-html", action="store_true", help="skip the Meshcat replay")
    parser.add_argument("--missions", nargs="*", default=list(MISSIONS))
    args = parser.parse_args()

    stages = ("synthesis", "planning", "simulation", "report")
    print(f"{'mission':<20}" + "".join(f"{s + ' s':>13}" for s in stages) + f"{'total s':>10}")
    for mission_name in args.missions:
        runs = [
            time_once(mission_name, args.synthesize, not args.no_html) for _ in range(args.runs)
        ]
        medians = [statistics.median(r[s] for r in runs) for s in stages]
        print(
            f"{mission_name:<20}"
            + "".join(f"{m:>13.2f}" for m in medians)
            + f"{sum(medians):>10.2f}"
        )
    print(f"(median of {args.runs} runs per mission)")


if __name__ == "__main__":
    main()
