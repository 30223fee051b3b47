"""``drake-codesign check``: robustness of a mission's spec (or another) on a recorded trace."""

from __future__ import annotations

import argparse
import json
import math

import numpy as np

from drake_codesign import stl
from drake_codesign.errors import InputError
from drake_codesign.mission import load_mission
from drake_codesign.trace import read_trace

#: Conjuncts listed in the text report, weakest first.
WEAKEST_SHOWN = 3
#: Exit code when the spec is violated (robustness <= 0).
EXIT_VIOLATED = 1


def run(args: argparse.Namespace) -> int:
    """Prints the robustness at t = 0 (text, or JSON with ``--json``).

    Exit code 0 when the spec is satisfied (robustness > 0), 1 when it is violated. The
    JSON object is DESIGN.md's ``{"robustness", "satisfied", "horizon"}`` plus ``weakest``:
    the conjuncts the text lists, weakest first, as ``{"robustness", "part"}`` (empty when
    the spec is not a conjunction). The spec may name any drone of the trace and any
    region of the mission. Raises InputError for a bad mission, trace or spec (exit 2).
    """
    mission = load_mission(args.mission)
    trace = read_trace(args.trace)
    if args.spec is not None:
        spec = stl.parse(args.spec, source="--spec")
        stl.validate(spec, trace.drone_names, mission.regions, source="--spec")
    else:
        spec = mission.spec
        for drone in sorted({name for name, _ in stl.used_signals(spec)}):
            if drone not in trace.drone_names:
                raise InputError(
                    args.trace, "line 1", f"no columns for drone {drone}, which the spec uses"
                )
    horizon = stl.horizon(spec)
    with np.errstate(over="ignore", invalid="ignore"):  # refused below when not finite
        value = stl.robustness(
            spec,
            trace.states,
            trace.drone_names,
            mission.regions,
            trace.sample_period,
            source=args.trace,
        )
        weakest = _weakest_parts(spec, trace, mission, args.trace)
    if not all(math.isfinite(v) for v in [value, *(v for v, _ in weakest)]):
        # e.g. positions of 1e308 m against a threshold of -1e308: --json would print the
        # invalid token Infinity, and no verdict on a trace like this means anything
        raise InputError(
            args.trace, "", "the robustness overflows a float: its values (or the spec's "
            "thresholds) are too large",
        )  # fmt: skip
    code = 0 if value > 0 else EXIT_VIOLATED
    if args.json:
        parts = [{"robustness": v, "part": str(part)} for v, part in weakest]
        print(
            json.dumps(
                {"robustness": value, "satisfied": value > 0, "horizon": horizon, "weakest": parts}
            )
        )
        return code
    verdict = "satisfied" if value > 0 else "VIOLATED"
    print(
        f"robustness {value:.4f} at t = 0: {verdict} (horizon {horizon:g} s; trace "
        f"{trace.n_samples} samples of {trace.sample_period:g} s)"
    )
    if weakest:
        print("weakest parts:")
        for part_value, part in weakest:
            print(f"  {part_value:9.4f}  {part}")
    return code


def _weakest_parts(spec, trace, mission, source: str) -> list[tuple[float, object]]:
    """The :data:`WEAKEST_SHOWN` conjuncts of a top-level ``and`` with the lowest robustness
    (value, formula), weakest first; empty for any other spec."""
    if not isinstance(spec, stl.And):
        return []
    parts = [
        (
            stl.robustness(
                part, trace.states, trace.drone_names, mission.regions, trace.sample_period,
                source=source,
            ),
            part,
        )
        for part in spec.operands
    ]  # fmt: skip
    return sorted(parts, key=lambda item: item[0])[:WEAKEST_SHOWN]
