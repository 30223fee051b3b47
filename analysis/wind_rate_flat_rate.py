"""Does a wind-RATE assumption bring wind 0.5 into the 100 Hz flat-rate model? (issue 12)

The x block of research_models.wind_rate (the set centred on the closed
loop's equilibrium under the current wind, |w| <= W, |dw/dt| <= R) at fixed gains K: the
shipped wind-0.1 certificate's x gains, or a pole family (``--poles w1 z1 w2 z2``: two
complex pairs, rad/s and damping). For a preset with overrides (``--set``) it prints the
equilibrium offset G, the disturbance sizes the set must absorb (the centre's spread over
the gain interval r(h) W, the centre's move in a hold G R h, the velocity row's drift d0)
and then, for each relaxation (as is; R = 0: a constant wind; exact gain: the gain
interval shrunk to its middle, r = 0; both; no leak: d0 = 0), the slack sigma of the
program on the feedback and design bounds (0: an ellipsoid exists, > 0: none of this
program at these gains, by how much their squares are short) and the position extent
(of the slack program, at level 1.01: a screening number; ``--validate`` re-checks the
feasible ones with the in-between level and the numpy margins). ``--search N``:
Nelder-Mead over the poles for N evaluations of extent + 10 sigma. R defaults to the
simulator's family bound 3 W / knot_period (drake_codesign.wind_extremes). Every
configuration runs in its own process (Clarabel can abort)::

    .venv/bin/python analysis/wind_rate_flat_rate.py --wind 0.5 \\
        --set angle_limit=0.15 thrust_deviation=0.36
"""

from __future__ import annotations

import argparse
import json
import math
import subprocess
import sys
from dataclasses import replace

PRESET = "flat-rate-map0-wind01-100hz"
RELAXATIONS = ("as is", "R = 0", "exact gain", "R = 0, exact gain", "no leak")


def _overrides(pairs: list[str]) -> dict:
    """KEY=VALUE pairs as a settings mapping (each value read as YAML: numbers, names)."""
    import yaml

    return {key: yaml.safe_load(text) for key, _, text in (p.partition("=") for p in pairs)}


def _setup(args, relaxation: str, poles):
    import numpy as np
    from research_models.wind_rate import (
        WindRateBlock,
        middle_gain,
        pole_gains,
        wind_free_drift,
    )

    from drake_codesign.control.certificate import Certificate, shipped_certificates
    from drake_codesign.control.rate_blocks import rate_blocks
    from drake_codesign.control.synthesis.settings import settings_from_mapping

    settings = settings_from_mapping({"preset": args.preset, **_overrides(args.set)}, "--set")
    block = rate_blocks(settings)[0]
    if poles is None:
        shipped = Certificate.load(shipped_certificates()[PRESET])
        eye, zero = np.eye(10), np.zeros((1, 10))
        u_y = shipped.controller["u_y"]
        K = (np.asarray(u_y(eye)) - np.asarray(u_y(zero))).reshape(10)[list(block.indices)]
    else:
        w1, z1, w2, z2 = poles
        pairs = [np.roots([1.0, 2 * z * w, w * w]) for w, z in ((w1, z1), (w2, z2))]
        K = pole_gains(block, np.concatenate(pairs))
    drift = wind_free_drift(settings)
    rate = args.rate
    if "R = 0" in relaxation:
        rate = 0.0
    if "exact gain" in relaxation:
        gamma = middle_gain(block)
        block = replace(block, gains=(gamma, gamma))
    if relaxation == "no leak":
        drift = replace(drift, xy_velocity=(0.0, drift.xy_velocity[1]))
    return settings, WindRateBlock.of(block, K, args.wind, rate, drift)


def _one(args, relaxation: str, poles) -> dict:
    """One configuration in this process: sigma and extent at the best lam of
    wind_rate.SCREENING_GRID (wind_rate.screen_shape)."""
    from research_models.wind_rate import screen_shape, solve_gains

    from drake_codesign.control.synthesis import engine

    settings, wb = _setup(args, relaxation, poles)
    solvers = engine.choose_solvers(args.solver)
    best = screen_shape(wb, settings, solvers)
    if best is None:
        return {"error": "no solution on the multiplier grid"}
    best = {k: best[k] for k in ("sigma", "extent", "one_minus_lambda")}
    if args.validate and best["sigma"] <= 1e-9:
        solution = solve_gains(wb, settings, solvers)
        best["validated"] = None if solution is None else {
            "extents": solution.extents.tolist(), "level": solution.level,
            "margin": solution.margin,
        }  # fmt: skip
    return best


def _sizes(args) -> str:
    import numpy as np

    _, wb = _setup(args, "as is", args.poles)
    h = wb.drift.hold_period
    spread = max(float(np.abs(wb.offset_rate(A, h)).max()) for A, _ in wb.block.vertex_matrices())
    return (
        f"W {wb.wind:g} m/s^2, R {wb.wind_rate:g} m/s^3, K {np.round(wb.K, 2).tolist()}, "
        f"G {np.round(wb.G, 4).tolist()} (offset G1 W = {abs(wb.G[0]) * wb.wind:.4f} m), "
        f"feedback room {wb.feedback_room():.2f}, design room "
        f"{[round(float(b), 4) for _, b in wb.limits()]}; per hold: max |r(h)| W = "
        f"{spread * wb.wind:.2e}, |G| R h = {np.round(np.abs(wb.G) * wb.wind_rate * h, 5).tolist()}"
        f", d0 {wb.drift.xy_velocity[0]:.3f} m/s^2"
    )


def run_one(script: str, args, options: list[str], one) -> dict:
    """``script`` with ``options`` and the shared screening options on the configuration
    ``one`` (JSON) in a child process (Clarabel can abort it): its last line's JSON, or
    an error entry."""
    command = [sys.executable, script, *options, "--set", *args.set, "--wind", str(args.wind),
               "--rate", str(args.rate), "--solver", args.solver,
               "--one", json.dumps(one)]  # fmt: skip
    if args.validate:
        command.append("--validate")
    done = subprocess.run(command, capture_output=True, text=True)
    lines = done.stdout.strip().splitlines()
    if done.returncode != 0 or not lines:
        return {"error": f"solver process failed (exit {done.returncode})"}
    return json.loads(lines[-1])


def _run(args, relaxation: str, poles) -> dict:
    return run_one(__file__, args, ["--preset", args.preset], [relaxation, poles])


def _line(out: dict) -> str:
    if "error" in out:
        return out["error"]
    text = (f"sigma {out['sigma']:.3f}, position extent {out['extent']:.4f} m "
            f"(1 - lam {out['one_minus_lambda']:g})")  # fmt: skip
    if out.get("validated"):
        v = out["validated"]
        text += f"; validated: position {v['extents'][0]:.4f} m, level {v['level']:.4f}"
    elif "validated" in out:
        text += "; validated: none passes the re-checks"
    return text


def parse_screening(parser: argparse.ArgumentParser) -> argparse.Namespace:
    """Adds the options the wind screening scripts share (this one and
    integral_flat_rate.py) and parses; R defaults to the family bound of W."""
    from drake_codesign.wind_extremes import family_rate_bound

    parser.add_argument("--set", nargs="*", default=[], metavar="KEY=VALUE")
    parser.add_argument("--wind", type=float, default=0.5, help="W, m/s^2")
    parser.add_argument("--rate", type=float, help="R, m/s^3 (default 3 W / knot period)")
    parser.add_argument("--only", nargs="*", help="relaxations to run (names as printed)")
    parser.add_argument("--search", type=int, default=0, metavar="N")
    parser.add_argument("--validate", action="store_true")
    parser.add_argument("--solver", default="auto", help="auto, Clarabel, SCS (as synthesize)")
    parser.add_argument("--one", help=argparse.SUPPRESS)  # internal: one configuration
    args = parser.parse_args()
    if args.rate is None:
        args.rate = family_rate_bound(args.wind)
    return args


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--preset", default=PRESET)
    parser.add_argument("--poles", type=float, nargs=4, metavar=("W1", "Z1", "W2", "Z2"))
    args = parse_screening(parser)
    if args.one:
        relaxation, poles = json.loads(args.one)
        print(json.dumps(_one(args, relaxation, poles)))
        return
    print(f"{args.preset} {_overrides(args.set)}")
    print("  " + _sizes(args))
    if args.search:
        from scipy.optimize import minimize

        def poles_of(x):
            return [math.exp(x[0]), x[1], math.exp(x[2]), x[3]]

        def cost(x):
            out = _run(args, "as is", poles_of(x))
            value = 1e3 if "error" in out else out["extent"] + 10.0 * out["sigma"]
            print(f"  poles {[round(float(v), 3) for v in poles_of(x)]}: {_line(out)}", flush=True)
            return value

        start = args.poles or (9.61, 0.59, 7.19, 0.99)  # the shipped x gains' poles
        x0 = [math.log(start[0]), start[1], math.log(start[2]), start[3]]
        result = minimize(cost, x0, method="Nelder-Mead", options={"maxfev": args.search})
        best = [round(float(v), 3) for v in poles_of(result.x)]
        print(f"  best: {result.fun:.4f} at poles {best}")
        return
    for relaxation in RELAXATIONS:
        if args.only and relaxation not in args.only:
            continue
        print(f"  {relaxation:<18} {_line(_run(args, relaxation, args.poles))}", flush=True)


if __name__ == "__main__":
    main()
