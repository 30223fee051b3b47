"""``drake-codesign campaign``: many flights of the chain on Dask (see drake_codesign.campaign).

Exit codes: 0 every flight flew and held its chain; 2 bad input (campaign file,
a mission or certificate it names, options, output folder, scheduler address),
nothing flown; 4 at least one flight failed its chain or its task failed (all
outputs written; summary.json counts them); 130 interrupted (results.csv keeps
every finished flight: continue with ``--resume``).
"""

from __future__ import annotations

import argparse
import logging
import math
from pathlib import Path

from drake_codesign.campaign import load_campaign
from drake_codesign.campaign import run as run_campaign
from drake_codesign.campaign.results import ResultsTable
from drake_codesign.campaign.summary import ratio
from drake_codesign.cli.main import EXIT_CHAIN_FAILED, EXIT_OK
from drake_codesign.cluster import quiet_dask_logs

log = logging.getLogger(__name__)


def run(args: argparse.Namespace) -> int:
    """Runs the campaign, prints its table; 0 when every flight held its chain, else 4."""
    quiet_dask_logs()
    spec = load_campaign(args.file)
    out = Path(args.out) if args.out else Path("campaigns") / spec.name
    table = run_campaign(
        spec,
        out=out,
        resume=args.resume,
        workers=args.workers,
        scheduler=args.scheduler,
        progress=not args.quiet,
    )
    print(summary_table(table))
    log.info("outputs in %s", out)
    held = sum(row.chain_holds for row in table)
    return EXIT_OK if held == len(table) else EXIT_CHAIN_FAILED


def _worst(rows: ResultsTable, group: str) -> str:
    values = [ratio(r, group) for r in rows if not r.failed]
    values = [v for v in values if math.isfinite(v)]
    return f"{max(values):.3f}" if values else "-"


def summary_table(table: ResultsTable) -> str:
    """Per mission, limits and wind: flights, held, chain failures, errors, worst ratios."""
    lines = [
        f"{'mission':<22}{'limits v/a/j':>14}{'wind':>6}{'flights':>8}{'held':>6}{'failed':>8}"
        f"{'errors':>8}{'pos/bound':>11}{'vel/bound':>11}{'slack m':>9}"
    ]
    groups = dict.fromkeys((r.mission, r.velocity, r.acceleration, r.jerk, r.wind) for r in table)
    for mission, v, a, j, wind in groups:
        rows = table.where(mission=mission, velocity=v, acceleration=a, jerk=j, wind=wind)
        held = sum(r.chain_holds for r in rows)
        errors = sum(r.failed for r in rows)
        slacks = [r.certified_slack for r in rows if math.isfinite(r.certified_slack)]
        slack = f"{min(slacks):.4f}" if slacks else "-"
        lines.append(
            f"{mission:<22}{f'{v:g}/{a:g}/{j:g}':>14}{wind:>6g}{len(rows):>8d}{held:>6d}"
            f"{len(rows) - held - errors:>8d}{errors:>8d}{_worst(rows, 'position'):>11}"
            f"{_worst(rows, 'velocity'):>11}{slack:>9}"
        )
    held = sum(r.chain_holds for r in table)
    lines.append(
        f"{held} of {len(table)} flights held the chain"
        + ("" if held == len(table) else " -> FAIL (see results.csv: failed_links, error)")
    )
    return "\n".join(lines)
