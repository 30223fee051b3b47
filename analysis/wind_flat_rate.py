"""Why wind costs the 100 Hz flat-rate certificates so much: budgets, drifts, relaxations.

For one flat-rate sampled-data point (a preset with overrides: wind, angle_limit,
rate_limit, thrust_deviation, thrust_leak, in_between_bound) this prints what the x block
has to work with (the rotor budget's feedback limit V, the tilt T, the ratio drift rate R
and its size R h at the end of a hold, the velocity-row disturbance d0) and then solves the
x block of drake_codesign.control.synthesis.sampled_rate as it is and with one of its limits
removed at a time (V raised to 50 1/s^2, the ratio-rate bound dropped, the ratio bound
dropped, R = 0, d0 = the calm value): the limit whose removal brings the position extent
down is the one that binds. ``--full`` synthesizes all three blocks instead. Every solve
runs in its own process (Clarabel can abort on an ill-conditioned program):

    .venv/bin/python analysis/wind_flat_rate.py --preset flat-rate-map0-calm-100hz \\
        --set wind=0.5 angle_limit=0.2 rate_limit=0.5 thrust_deviation=0.36 \\
        thrust_leak=split in_between_bound=s-lemma
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
from dataclasses import replace

RELAXATIONS = {
    "as is": {},
    "V = 50": {"feedback_limit": 50.0},
    "no rate bound": {"state_limits": "angle"},
    "no ratio bound": {"state_limits": "rate"},
    "R = 0": {"ratio_rate": 0.0},
    "calm d0": {"calm_d0": True},
}


def _parse(pairs: list[str]) -> dict:
    values = {}
    for pair in pairs:
        key, _, text = pair.partition("=")
        try:
            values[key] = float(text)
        except ValueError:
            values[key] = text
    return values


def _one(preset: str, overrides: dict, relaxation: dict, full: bool) -> dict:
    """One solve in this process: the x block under ``relaxation`` (or all blocks)."""
    from drake_codesign.control.rate_blocks import rate_blocks
    from drake_codesign.control.sampled_checks import sampled_drift
    from drake_codesign.control.synthesis import engine
    from drake_codesign.control.synthesis.engine import SynthesisError
    from drake_codesign.control.synthesis.sampled_rate import (
        solve_sampled_block,
        synthesize_sampled,
    )
    from drake_codesign.control.synthesis.settings import PRESETS
    from drake_codesign.control.synthesis.uncertain_model import InconsistentLimitsError

    settings = replace(PRESETS[preset], **overrides)
    try:
        if full:
            result = synthesize_sampled(settings)
            bounds = result.error_bounds()
            return {"position": float(bounds[:3].max()), "levels": [b.level for b in result.blocks]}
        drift = sampled_drift(settings)
        block = rate_blocks(settings)[0]
        if "ratio_rate" in relaxation:
            drift = replace(drift, ratio_rate=relaxation["ratio_rate"])
        if relaxation.get("calm_d0"):
            calm = sampled_drift(replace(settings, wind=0.0))
            drift = replace(drift, xy_velocity=(calm.xy_velocity[0], drift.xy_velocity[1]))
        if "feedback_limit" in relaxation:
            block = replace(block, feedback_limit=relaxation["feedback_limit"])
        if "state_limits" in relaxation:
            keep = 2 if relaxation["state_limits"] == "angle" else 3
            block = replace(
                block, state_limits=tuple(x for x in block.state_limits if x[0] == keep)
            )
        solution = solve_sampled_block(block, drift, settings, engine.choose_solvers("auto"))
    except (SynthesisError, InconsistentLimitsError) as error:
        return {"error": str(error)[:90]}
    if solution is None:
        return {"error": "no certificate on the multiplier grid"}
    return {"extents": solution.extents.tolist(), "level": solution.level}


def _budget_line(preset: str, overrides: dict) -> str:
    from drake_codesign.control.rate_blocks import budget, rate_blocks
    from drake_codesign.control.sampled_checks import sampled_drift
    from drake_codesign.control.synthesis.settings import PRESETS

    s = replace(PRESETS[preset], **overrides)
    b, d, x = budget(s), sampled_drift(s), rate_blocks(s)[0]
    return (
        f"V {b.feedback_limit:.2f} 1/s^2 (torque {b.torque:.2f} N m at thrust "
        f"{b.thrust_low:.2f}..{b.thrust_high:.2f} N, feed-forward {b.ratio_acceleration:.2f} "
        f"1/s^2), tilt {b.tilt:.3f}, R {d.ratio_rate:.0f} 1/s^3 (R h = "
        f"{d.ratio_rate * d.hold_period:.2f} 1/s^2), d0 {d.xy_velocity[0]:.3f} m/s^2, "
        f"d1 {d.xy_velocity[1]:.2f} m/s^3, gains {x.gains[0]:.2f}..{x.gains[1]:.2f}"
    )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--preset", default="flat-rate-map0-calm-100hz")
    parser.add_argument("--set", nargs="*", default=[], metavar="KEY=VALUE")
    parser.add_argument("--full", action="store_true", help="all three blocks, no relaxations")
    parser.add_argument("--only", nargs="*", help="relaxations to run (names as printed)")
    parser.add_argument("--one", help=argparse.SUPPRESS)  # internal: one solve, JSON out
    args = parser.parse_args()
    overrides = _parse(args.set)
    if args.one:
        relaxation, full = json.loads(args.one)
        print(json.dumps(_one(args.preset, overrides, relaxation, full)))
        return
    print(f"{args.preset} {overrides}")
    print("  " + _budget_line(args.preset, overrides))
    cases = {"all blocks": {}} if args.full else RELAXATIONS
    for name, relaxation in cases.items():
        if args.only and name not in args.only:
            continue
        command = [sys.executable, __file__, "--preset", args.preset, "--set", *args.set,
                   "--one", json.dumps([relaxation, args.full])]  # fmt: skip
        done = subprocess.run(command, capture_output=True, text=True)
        lines = done.stdout.strip().splitlines()
        if done.returncode != 0 or not lines:
            print(f"  {name:<15} solver process failed (exit {done.returncode})")
            continue
        out = json.loads(lines[-1])
        if "error" in out:
            print(f"  {name:<15} {out['error']}")
        elif "extents" in out:
            e = out["extents"]
            print(f"  {name:<15} x extents: position {e[0]:.4f} m, velocity {e[1]:.3f} m/s, "
                  f"ratio {e[2]:.3f}, ratio rate {e[3]:.3f} 1/s; level "
                  f"{out['level']:.4f}")  # fmt: skip
        else:
            print(f"  {name:<15} delta_position {out['position']:.4f} m, levels "
                  f"{[round(c, 4) for c in out['levels']]}")  # fmt: skip


if __name__ == "__main__":
    main()
