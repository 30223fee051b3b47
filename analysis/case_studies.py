"""The paper's case studies and Fly-by-Logic's original missions, end to end, next to the paper.

Runs the co-design procedure (plan with the certificate's margin, fly the rotor-level
Drake Diagram, check every link of the guarantee chain) once per row of ROWS: a mission,
a certificate and a random wind bound (m/s^2 per axis, seed 1). A row's certificate is
a shipped certificate's name, a mode (its tightest shipped certificate covering the
mission, as ``select_certificate``) or ``auto``: the one ``drake-codesign run`` picks
for the mission and wind. Rows that resolve to the same (mission, certificate, wind)
are flown once and shown once.

Each row writes ``run``'s outputs (plan.csv, sim.csv, sim_dense.csv, report.json,
figures, replay.html) under ``--out/<mission>-<certificate>[-wind<w>]``, and its line of
the table is read from that report.json alone: per group (position, velocity, attitude
in the certificate's coordinates, yaw rate for flat-rate certificates) the largest error
flown over the UAVs against the certificate's bound, max V/eta, the sampled-data
certificates' sample-time ratio, mixer clamps and saturation events over the UAVs, the
robustness (margin, planned, flown) and the chain's verdict, and whether the
certificate's proof covers the flown stack ("proven") or the flight is "checked, not
proven" (report.json ``certificate.proof_covers_flight`` and ``claim``).

``--rows PATTERN...`` keeps the rows matching a pattern (fnmatch) on
``mission:certificate:wind`` (the certificate as written in ROWS or as resolved, e.g.
``'fbl-*:auto:0.5'``), or, without a colon, on the mission or certificate name.
``--reports DIR`` keeps a copy of each row's report.json as ``DIR/<row>.json``
(the README's table: docs/case_studies/); ``--reuse`` reads a row's earlier report
there or in ``--out/<row>/report.json`` when it is the same mission, certificate and
wind, instead of flying it again. ``--markdown FILE`` writes the table as README "Case
studies" shows it, with its legend. ``--workers N`` / ``--scheduler ADDRESS`` fly the
rows as independent Dask tasks (``drake_codesign.cluster``; a remote cluster needs
``--out`` on a file system the workers share).

The paper's maps, limits and input bounds are not published, so its robustness values
are not expected to match to the digit; see README "Case studies" and docs/RESEARCH.md.
"""

from __future__ import annotations

import argparse
import fnmatch
import json
from contextlib import nullcontext
from pathlib import Path

from drake_codesign.cluster import check_cluster_options, dask_client
from drake_codesign.control.certificate import (
    Certificate,
    PlanFacts,
    select_certificate,
    shipped_certificates,
)
from drake_codesign.control.modes import MODES
from drake_codesign.errors import InputError
from drake_codesign.mission import Mission, load_mission
from drake_codesign.pipeline import RunOptions, control_period, mission_certificate

PAPER = {"reach-avoid": 1.88, "multi-mission": 1.85}  # the paper's planned robustness, m
PLACE = {
    "reach-avoid": "paper scale",
    "multi-mission": "paper scale",
    "fbl-reach-avoid": "map0",
    "fbl-multi-mission": "map1",
}
ROWS = (  # (mission, certificate: shipped name, mode or "auto", wind bound m/s^2)
    ("reach-avoid", "auto", 0.0),
    ("reach-avoid", "paper", 0.0),
    ("reach-avoid", "improved", 0.0),
    ("multi-mission", "auto", 0.0),
    ("multi-mission", "paper", 0.0),
    ("multi-mission", "improved", 0.0),
    ("fbl-reach-avoid", "paper", 0.0),
    ("fbl-reach-avoid", "improved", 0.0),
    ("fbl-reach-avoid", "flat-rate-map0-calm", 0.0),  # continuous-time flat-rate
    ("fbl-reach-avoid", "auto", 0.0),  # flat-rate-map0-calm-100hz today
    ("fbl-multi-mission", "paper", 0.0),
    ("fbl-multi-mission", "improved", 0.0),
    ("fbl-multi-mission", "flat-rate-map1-calm", 0.0),
    ("fbl-multi-mission", "auto", 0.0),  # flat-rate-map1-calm-100hz today
    ("fbl-reach-avoid", "flat", 0.5),
    ("fbl-reach-avoid", "auto", 0.5),  # flat-map0 today
    ("fbl-multi-mission", "flat", 0.5),
    ("fbl-multi-mission", "auto", 0.5),  # flat-map1 today
)
WIND_SEED = 1
COLUMNS = (
    "mission", "certificate", "proof", "wind", "delta", "pos m", "pos cont m", "vel m/s",
    "att", "yaw rate rad/s", "V/eta", "sample V", "clamps", "sat", "margin",
    "planned (cont)", "paper", "flown", "chain",
)  # fmt: skip
LEGEND = """\
One row per (mission, certificate, wind), flown on the rotor-level plant (rigid body,
100 Hz rate loop, mixer); every number is read from the row's report.json. Group cells
are "flown / bound": the largest error over the UAVs (the log at the control period)
and the certificate's bound, in the certificate's error coordinates: pos (m; pos cont: the
continuous-time position bound, dense maximum plus the between-samples allowance, which
the chain checks against the same bound), vel (m/s), att (rad; "ratio" for the flat and
flat-rate certificates, whose attitude error is the thrust-direction ratio error), yaw
rate |w_z| (rad/s, the flat-rate set's Omega), V/eta (the largest V/eta, bound 1) and
sample V (sampled-data certificates: max_k c_k V_k at the control samples, bound 1; -
for the others). clamps / sat: mixer samples with a rotor speed clamped / controller
samples with an input clipped, summed over the UAVs. delta: the certificate's bound on
all components; margin: the robustness the plan needs; planned: the plan's robustness at
the samples and (cont) its certified continuous-time lower bound; paper: the paper's
planned robustness; flown: the flight's robustness (m). chain: PASS when every link held
(wind, margin, every group of every UAV, inputs, rotors for the flat-rate certificates,
whose model keeps the rotor speeds in range, spec), else FAIL and the links that
failed. proof: "proven" when the certificate's proof is about the flown stack (the rigid
body under the rate law sampled and held, up to the simulator's integration error,
which no certificate bounds); "checked, not proven" when it is about a model of it
(footnote: its claim) and the flight is only checked. "(auto)": the certificate
`drake-codesign run` picks for that mission and wind. Wind: random, bounded per axis,
seed 1. The rows' reports are in docs/case_studies/; regenerate every row with
`python analysis/case_studies.py --reports docs/case_studies --markdown
docs/case_studies/table.md` and paste the file here. After new certificates ship (e.g.
windy flat-rate ones that `run` picks), the same command with `--reuse` flies only the
rows whose certificate changed (the "auto" wind rows) and reads the others' reports."""


def resolve(mission: Mission, which: str, wind: float) -> tuple[str, Certificate]:
    """The certificate a row flies: ``auto`` (run's choice), a mode's tightest covering
    shipped certificate, or a shipped one by name.

    Raises:
        InputError: none covers the mission's limits and the wind.
    """
    if which == "auto":
        return mission_certificate(mission, wind=wind)
    plan = PlanFacts.of(mission.planner, control_period(RunOptions()))
    if which in MODES:
        return select_certificate(mission.limits, plan, wind=wind, mode=which)
    certificate = Certificate.load(shipped_certificates()[which])
    certificate.check_covers(mission.limits, plan, source=which)
    if not certificate.covers(mission.limits, plan, wind=wind):
        raise InputError(which, "assumptions.wind", f"assumes less wind than {wind:g} m/s^2")
    return which, certificate


def selected(patterns: list[str] | None, mission: str, names: list[str], wind: float) -> bool:
    """Whether a row (mission, its certificate as written and resolved, wind) matches."""
    if not patterns:
        return True
    keys = [f"{mission}:{name}:{wind:g}" for name in names] + [mission, *names]
    return any(fnmatch.fnmatchcase(key, p) for p in patterns for key in keys)


def fly(mission: Mission, name: str, certificate: Certificate, wind: float, out: Path,
        html: bool) -> dict:  # fmt: skip
    """Runs the co-design procedure as ``run`` does, writes its outputs into ``out`` and
    returns the report.json object."""
    from drake_codesign.cli.run import write_outputs
    from drake_codesign.pipeline import run_codesign

    result = run_codesign(mission, certificate, name, RunOptions(wind=wind, seed=WIND_SEED))
    out.mkdir(parents=True, exist_ok=True)
    write_outputs(out, result, html=html)
    return json.loads((out / "report.json").read_text())


def declared_wind(report: dict) -> float:
    """The row's wind bound (``--wind``, m/s^2) from report.json: ``wind.bound`` (``wind.max``
    is the flown winds' exact max since issue 12; reports written before kept the bound
    there)."""
    wind = report["wind"]
    return wind.get("bound", wind["max"])


def reusable(path: Path, mission: str, name: str, wind: float) -> dict | None:
    """The report.json object at ``path`` when it is this row's (mission, certificate,
    wind); None when absent or another row's."""
    if not path.is_file():
        return None
    report = json.loads(path.read_text())
    same = (report["mission"], report["certificate"]["name"], declared_wind(report))
    return report if same == (mission, name, wind) else None


def _most(report: dict, key: str) -> float | None:
    """The largest of a per-UAV number in report.json (None: not recorded)."""
    values = [v for v in report.get(key, {}).values() if v is not None]
    return max(values) if values else None


def _flown(value: float | None, bound: float | None, digits: int = 4) -> str:
    """A "flown / bound" cell, with the flown value in bold above the bound."""
    if value is None or bound is None:
        return "-"
    text = f"{value:.{digits}f}"
    return f"{text if value <= bound else f'**{text}**'} / {bound:.{digits}f}"


def verdict(report: dict) -> str:
    """PASS, or FAIL and the links that failed (report.json ``chain.links``: the statuses of
    ``CodesignResult.chain_links``), the tracking link with the groups outside the set."""
    chain = report["chain"]
    if chain["holds"]:
        return "PASS"
    outside = sorted(
        {
            group
            for checks in report["tracking_checks"].values()
            for group, ok in checks.items()
            if not ok
        }  # fmt: skip
    )
    labels = {
        "margin": "no plan: planned < margin",
        "tracking": "outside the set: " + ", ".join(outside),
        "rotors": "rotors clamped",
    }
    failed = [labels.get(link, link) for link, status in chain["links"].items() if status == "FAIL"]
    return "FAIL (" + "; ".join(failed) + ")"


def table_row(report: dict, auto: bool, footnotes: dict[str, str]) -> list[str]:
    """One table line from a run's report.json; a "checked, not proven" claim gets a
    footnote (its text keyed in ``footnotes``, letters in order of appearance)."""
    certificate, bounds = report["certificate"], report["error_bounds"]
    errors = report["max_tracking_error"]
    most = {g: max(e[g] for e in errors.values()) for g in ("position", "velocity", "attitude")}
    if certificate["proof_covers_flight"]:
        proof = "proven"
    else:
        mark = footnotes.setdefault(certificate["claim"], "abcdefghij"[len(footnotes)])
        proof = f"checked, not proven ({mark})"
    sample = _most(report, "max_sample_V_ratio")
    planning = report["planning"]
    paper = PAPER.get(report["mission"])
    return [
        f"{report['mission']} ({PLACE.get(report['mission'], '')})",
        certificate["name"] + (" (auto)" if auto else ""),
        proof,
        f"{declared_wind(report):g}",
        f"{report['delta']:.3f}",
        _flown(most["position"], bounds["position"]),
        _flown(max(report["tracking_error_bound"].values()), bounds["position"]),
        _flown(most["velocity"], bounds["velocity"]),
        _flown(most["attitude"], bounds["attitude"])
        + f" {MODES[certificate['mode']].attitude_unit}",
        _flown(_most(report, "max_yaw_rate"), bounds.get("yaw_rate"), 3),
        _flown(_most(report, "max_V_ratio"), bounds["V_ratio"], 3),
        _flown(sample, bounds.get("sample_V_ratio"), 3),
        str(sum(report["mixer_clamps"].values())),
        str(sum(report["saturation_events"].values())),
        f"{report['required_margin']:.3f}",
        f"{planning['planned_robustness']:.3f} ({planning['planned_robustness_continuous']:.3f})",
        "-" if paper is None else f"{paper:.2f}",
        f"{report['simulated_robustness']:.3f}",
        verdict(report),
    ]


def markdown(lines: list[list[str]], footnotes: dict[str, str]) -> str:
    """The table, its footnotes and the legend, as README "Case studies" shows them."""
    text = ["| " + " | ".join(COLUMNS) + " |", "|" + "---|" * len(COLUMNS)]
    text += ["| " + " | ".join(cells) + " |" for cells in lines]
    text += [""] + [f"({mark}) {claim}." for claim, mark in footnotes.items()]
    return "\n".join(text + ["", LEGEND, ""])


def planned_rows(rows) -> list[tuple[Mission, str, float, list[str], Certificate | None, str]]:
    """ROWS resolved, those flying the same (mission, certificate, wind) merged: per row
    (mission, certificate name or as written, wind, the names it is written as in ROWS,
    the certificate or None, why none covers it)."""
    merged: dict[tuple[str, str, float], tuple] = {}
    for mission_name, which, wind in rows:
        mission = load_mission(mission_name)
        try:
            name, certificate = resolve(mission, which, wind)
            reason = ""
        except InputError as error:  # a mode's: select_certificate's generic advice
            generic = f"no shipped {which} certificate covers its limits and wind {wind:g}"
            name, certificate, reason = which, None, generic if which in MODES else error.what
        entry = merged.setdefault(
            (mission_name, name, wind), (mission, name, wind, [], certificate, reason)
        )
        entry[3].append(which)
    return list(merged.values())


def folder_name(mission: str, name: str, wind: float) -> str:
    """A row's folder under --out (and its report's stem under --reports)."""
    return f"{mission}-{name}" + (f"-wind{wind:g}" if wind else "")


def _note(mission: Mission, name: str, wind: float, text: str) -> list[str]:
    """A line for a row that was not flown: the reason in the chain column."""
    cells = [f"{mission.name} ({PLACE[mission.name]})", name, "", f"{wind:g}"]
    return cells + [""] * (len(COLUMNS) - 5) + [text]


def build_table(rows, report_of, patterns: list[str] | None = None) -> str:
    """The markdown table (:func:`markdown`) of the rows of :func:`planned_rows` matching
    ``patterns``; ``report_of(mission, name, certificate, wind)`` gives a row's report.json
    object (raises InputError when it cannot fly)."""
    lines: list[list[str]] = []
    footnotes: dict[str, str] = {}
    for mission, name, wind, written, certificate, reason in rows:
        if not selected(patterns, mission.name, [name, *written], wind):
            continue
        if certificate is None:
            lines.append(_note(mission, name, wind, f"no certificate: {reason}"))
            continue
        try:
            report = report_of(mission, name, certificate, wind)
        except InputError as error:  # e.g. a UAV that diverged: nothing written
            lines.append(_note(mission, name, wind, f"failed: {error}"))
            continue
        lines.append(table_row(report, "auto" in written, footnotes))
        print("| " + " | ".join(lines[-1]) + " |", flush=True)  # progress: one row at a time
    return markdown(lines, footnotes)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--out", type=Path, default=Path("out/case_studies"))
    parser.add_argument("--no-html", action="store_true", help="skip the Meshcat replays")
    parser.add_argument("--rows", nargs="*", help="patterns of the rows to show (default: all)")
    parser.add_argument("--reports", type=Path, help="keep a copy of each row's report.json here")
    parser.add_argument(
        "--reuse",
        action="store_true",
        help="read a row's earlier report (--reports or --out) instead of flying",
    )
    parser.add_argument("--markdown", type=Path, help="write the table and legend to FILE")
    parser.add_argument("--workers", type=int, help="fly the rows on N local Dask workers")
    parser.add_argument(
        "--scheduler", help="fly the rows on the Dask scheduler at ADDRESS (--out shared)"
    )
    args = parser.parse_args()
    check_cluster_options(args.workers, args.scheduler)

    def earlier(mission: Mission, name: str, wind: float) -> dict | None:
        """The row's report from an earlier run (--reuse): its --reports copy, then --out."""
        folder = folder_name(mission.name, name, wind)
        paths = [args.out / folder / "report.json"]
        if args.reports is not None:
            paths.insert(0, args.reports / f"{folder}.json")
        for path in paths if args.reuse else []:
            report = reusable(path, mission.name, name, wind)
            if report is not None:
                return report
        return None

    def flight(mission: Mission, name: str, certificate: Certificate, wind: float):
        """The arguments of :func:`fly` for a row."""
        out = args.out / folder_name(mission.name, name, wind)
        return mission, name, certificate, wind, out, not args.no_html

    rows = planned_rows(ROWS)
    to_fly = [
        (mission, name, certificate, wind)
        for mission, name, wind, written, certificate, _ in rows
        if certificate is not None
        and selected(args.rows, mission.name, [name, *written], wind)
        and earlier(mission, name, wind) is None
    ]
    on_dask = args.workers is not None or args.scheduler is not None
    cluster = dask_client(workers=args.workers, scheduler=args.scheduler) if on_dask else None
    with cluster or nullcontext() as client:
        flights = {  # (mission, certificate, wind) -> its flight on Dask (rows are independent)
            (row[0].name, row[1], row[3]): client.submit(fly, *flight(*row), pure=False)
            for row in (to_fly if on_dask else [])
        }

        def report_of(mission: Mission, name: str, certificate: Certificate, wind: float):
            report = earlier(mission, name, wind)
            if report is None and (mission.name, name, wind) in flights:
                report = flights[mission.name, name, wind].result()  # re-raises InputError
            if report is None:
                report = fly(*flight(mission, name, certificate, wind))
            if args.reports is not None:
                args.reports.mkdir(parents=True, exist_ok=True)
                copy = args.reports / f"{folder_name(mission.name, name, wind)}.json"
                copy.write_text(json.dumps(report, indent=1, allow_nan=False) + "\n")
            return report

        table = build_table(rows, report_of, args.rows)
    print(table)
    if args.markdown:
        args.markdown.write_text(table)


if __name__ == "__main__":
    main()
