"""Does INTEGRAL action bring wind 0.5 into the 100 Hz flat-rate model? (issue 12, screening)

The blocks of research_models.integral_rate: each axis' held law with a
discrete integral of its position error (z_{k+1} = z_k + h e1_k, u = K e + K_i z), the set
centred on the closed loop's equilibrium under the current wind (position error 0 there),
|w| <= W, |dw/dt| <= R. Gains by pole placement of the chain with the integral
(``--poles``: x/y: w1 z1 w2 z2 p, two complex pairs (rad/s, damping) and the real pole
-p; z block: w z p). For each configuration it prints the equilibrium (G W: the tilt and
the integral at rest), the room it leaves, and the slack sigma of the sample-time program
on the feedback and design bounds (0: an invariant ellipsoid exists; > 0: none of this
program at these gains, by how much their squares are short), best of 1 - lam in SCREENING_GRID at
level 1.01, with the position extent (a screening number). ``--validate`` re-checks a
feasible one (the program without slack at the screening's multiplier, its in-between
level and wind_rate.recheck's numpy margins); only those numbers are validated. ``--search N``:
Nelder-Mead over the poles (log of the rates) minimizing extent + 10 sigma. R defaults to
the simulator's family bound 3 W / knot_period. Each configuration runs in its own
process (Clarabel can abort)::

    .venv/bin/python analysis/integral_flat_rate.py --map map0 --wind 0.5 --block x \\
        --set angle_limit=0.15 thrust_deviation=0.36 --validate
"""

from __future__ import annotations

import argparse
import json
import math
from dataclasses import replace

MAPS = {  # the screened mission limits: preset + the wind link's tighter bounds
    "map0": {"preset": "flat-rate-map0-wind01-100hz"},
    "map1": {"preset": "flat-rate-map1-calm-100hz", "thrust_leak": "split",
             "in_between_bound": "s-lemma"},
}  # fmt: skip
BLOCKS = {"x": 0, "z": 2}
START = {"x": (9.61, 0.59, 7.19, 0.99, 3.0), "z": (4.0, 1.0, 2.0)}
RELAXATIONS = ("as is", "R = 0", "exact gain", "R = 0, exact gain")


def _poles(block: str, values) -> list[complex]:
    """The continuous-time poles of ``values`` (see --poles)."""
    import numpy as np

    pairs = values[:-1]
    poles = [-float(values[-1])]
    for w, zeta in zip(pairs[::2], pairs[1::2], strict=True):
        poles += list(np.roots([1.0, 2.0 * zeta * w, w * w]))
    return poles


def _block(args, relaxation: str, values):
    """(settings, IntegralRateBlock) of one configuration."""
    import yaml
    from research_models.integral_rate import (
        IntegralRateBlock,
        integral_pole_gains,
    )
    from research_models.wind_rate import middle_gain, wind_free_drift

    from drake_codesign.control.rate_blocks import rate_blocks
    from drake_codesign.control.synthesis.settings import settings_from_mapping

    mapping = dict(MAPS[args.map], wind=args.wind)
    mapping.update({k: yaml.safe_load(v) for k, _, v in (p.partition("=") for p in args.set)})
    settings = settings_from_mapping(mapping, "--set")
    block = rate_blocks(settings)[BLOCKS[args.block]]
    K = integral_pole_gains(block, _poles(args.block, values))
    if "exact gain" in relaxation:
        block = replace(block, gains=(middle_gain(block),) * 2)
    rate = 0.0 if "R = 0" in relaxation else args.rate
    return settings, IntegralRateBlock.of(block, K, args.wind, rate, wind_free_drift(settings))


def _solve_one(args, relaxation: str, values) -> dict:
    """In this process: the slack program's best (sigma, extent) (wind_rate.screen_shape)."""
    from research_models.wind_rate import screen_shape

    from drake_codesign.control.synthesis import engine

    settings, wb = _block(args, relaxation, values)
    solvers = engine.choose_solvers(args.solver)
    out = screen_shape(wb, settings, solvers)  # G_1 = 0: the extent is the ellipsoid's
    if out is None:
        return {"error": "no solution on the multiplier grid"}
    del out["Q"]
    sigma, one_minus = out["sigma"], out["one_minus_lambda"]
    if args.validate and sigma <= 1e-6:  # the solver's tolerance; the re-check decides
        out["validated"] = _validate(wb, 1.0 - one_minus, settings, solvers)
    return out


def _validate(wb, lam: float, settings, solvers) -> dict | None:
    """The program without slack at the screening's lam (wind_rate.solve_gains' check at
    one multiplier: the full grid's smallest 1 - lam abort Clarabel here), its in-between
    level and the numpy re-check at that level; None when it fails."""
    import numpy as np
    from research_models.wind_rate import (
        WindRateSolution,
        level_of,
        recheck,
        solve_shape,
    )

    P, _, _ = solve_shape(wb, 1.01, lam, settings, solvers)
    if P is None or not np.all(np.isfinite(P)):
        return None
    level = level_of(wb, P)
    margin = recheck(wb, P, lam, level)
    if margin < 0:
        return None
    solution = WindRateSolution(wb, P, lam, margin, level)
    return {"extents": solution.extents.tolist(), "level": level, "margin": margin}


def _in_subprocess(args, relaxation: str, values) -> dict:
    from wind_rate_flat_rate import run_one  # this script's directory (analysis/)

    options = ["--map", args.map, "--block", args.block]
    return run_one(__file__, args, options, [relaxation, list(values)])


def _describe(args, values) -> str:
    import numpy as np

    _, wb = _block(args, "as is", values)
    h = wb.drift.hold_period
    spread = max(float(np.abs(wb.offset_rate(A, h)).max()) for A, _ in wb.closed_maps(h))
    return (f"K_x {np.round(wb.K, 2).tolist()}, G W {np.round(wb.G * wb.wind, 4).tolist()}, "
            f"feedback room {wb.feedback_room():.2f} of {wb.block.feedback_limit:.2f}, design "
            f"room {[round(float(b), 4) for _, b in wb.limits()]}; per hold: max |r(h)| W "
            f"{spread * wb.wind:.2e}, |G| R h "
            f"{np.round(np.abs(wb.G) * wb.wind_rate * h, 5).tolist()}")  # fmt: skip


def _text(out: dict) -> str:
    if "error" in out:
        return out["error"]
    text = (f"sigma {out['sigma']:.3f}, position extent {out['extent']:.4f} m "
            f"(1 - lam {out['one_minus_lambda']:g}; bound shares {out['shares']})")  # fmt: skip
    validated = out.get("validated", "absent")
    if isinstance(validated, dict):
        text += (f"; VALIDATED: extents {[round(v, 4) for v in validated['extents']]}, level "
                 f"{validated['level']:.4f}, margin {validated['margin']:.2e}")  # fmt: skip
    elif validated is None:
        text += "; validated: none passes the re-checks"
    return text


def main() -> None:
    from wind_rate_flat_rate import parse_screening  # this script's directory (analysis/)

    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--map", choices=sorted(MAPS), default="map0")
    parser.add_argument("--block", choices=sorted(BLOCKS), default="x")
    parser.add_argument("--poles", type=float, nargs="+")
    args = parse_screening(parser)
    if args.one:
        relaxation, values = json.loads(args.one)
        print(json.dumps(_solve_one(args, relaxation, values)))
        return
    values = tuple(args.poles or START[args.block])
    print(f"{args.map} block {args.block} W {args.wind:g} R {args.rate:g} {args.set}")
    print(f"  poles {values}: {_describe(args, values)}", flush=True)
    if args.search:
        from scipy.optimize import minimize

        rates = [i for i in range(len(values)) if i % 2 == 0 or i == len(values) - 1]

        def unpack(x):
            return [float(math.exp(v) if i in rates else v) for i, v in enumerate(x)]

        def cost(x):
            out = _in_subprocess(args, "as is", unpack(x))
            print(f"  poles {[round(v, 3) for v in unpack(x)]}: {_text(out)}", flush=True)
            return 1e3 if "error" in out else out["extent"] + 10.0 * out["sigma"]

        x0 = [math.log(v) if i in rates else v for i, v in enumerate(values)]
        best = minimize(cost, x0, method="Nelder-Mead", options={"maxfev": args.search})
        print(f"  best {best.fun:.4f} at poles {[round(v, 3) for v in unpack(best.x)]}")
        return
    for relaxation in RELAXATIONS:
        if not args.only or relaxation in args.only:
            out = _in_subprocess(args, relaxation, values)
            print(f"  {relaxation:<18} {_text(out)}", flush=True)


if __name__ == "__main__":
    main()
