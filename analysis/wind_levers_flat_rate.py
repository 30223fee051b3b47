"""Two untried levers for wind 0.5 in the 100 Hz flat-rate model (issue 12, screening).

(a) **The yaw share.** The rotor budget (drake_codesign.control.flat_rate.rotor_budget)
bounds the per-axis body angular acceleration by the 2-norm of the two world-axis ratio
accelerations, because any yaw rotates them onto one body axis: the feedback limit is
V = (lam - Omega W) / f - 2 T W^2 - D with f = sqrt 2. A yaw bound |psi| <= psi_max in
the certified set would let f be the induced inf-norm of b3_z M^-1 on the set (M =
(I + r r') Rz(psi) Q0, flat_rate's notation), about cos psi_max + sin psi_max times a
tilt factor. ``--yaw-factor f`` screens the blocks with that V (a WHAT-IF: the budget's
V, and the hold drift that uses it, recomputed with f instead of sqrt 2; f = 1 is the
most the lever can give: no yaw, no tilt loss), and the first lines print what a yaw
bound would cost: the sampled f(psi_max) on the set, the kinematic yaw-rate coupling
psi' = (w_y sin phi + w_z cos phi) / cos theta the yaw hold would have to beat on the
set (|w_xy| <= W, tilt angle <= atan(sqrt 2 T)), and the yaw authority the rotors' drag
gives (4 d times the squared-speed share, over Iz) against the law's yaw-rate cap Omega.

(b) **Gains searched jointly with the set in the wind-RATE model**
(research_models.wind_rate: the set centred on the closed loop's
equilibrium under the current wind, |dw/dt| <= R), by alternation from a pole family:
the P step is wind_rate.solve_shape with slack at K fixed (sigma: how much the squares
of the feedback and design bounds must grow, 0 = an ellipsoid exists; the position
extent at level 1.01), the K step fixes Q and the centre G of the previous K and solves
for K, one S-lemma multiplier per vertex and the hold's level t <= 1 (xi_{k+1}' P
xi_{k+1} <= t on the ellipsoid): [[lam P, 0, M'], [0, t - lam, w'], [M, w, Q]] >= 0,
M = Ad + Bd K, minimizing (``--k-objective``) either the feedback's relative excess over
V (``feedback``) or, with the feedback held to the P step's slack, the level t
(``level``: room for the next P step to shrink the set; ``both``: alternately); the
previous K is feasible either way. With G fixed and K free the law's feedback at the
centre K G is no longer zero: the K step carries it exactly as a further segment Bd (K G)
w_k (linear in K) and in the feedback bound |K xi| + |K G| W; the next P step recomputes
G for the new K (K G = 0 again), so every sigma printed is wind_rate's own program.
``--bound-model`` instead solves the sampled model (wind as a bounded disturbance, joint
(Q, Y) synthesis, sampled_rate.solve_sampled_block) for the x block at the what-if V.

Every program runs in its own process (Clarabel can abort)::

    .venv/bin/python analysis/wind_levers_flat_rate.py --map map0 --wind 0.5 \\
        --set angle_limit=0.15 thrust_deviation=0.36 --yaw-factor 1.0 --rounds 4
"""

from __future__ import annotations

import argparse
import json
import math
import subprocess
import sys
from contextlib import contextmanager
from dataclasses import replace

MAPS = {  # the screened mission limits: preset + the wind link's tighter bounds
    "map0": {"preset": "flat-rate-map0-wind01-100hz"},
    "map1": {"preset": "flat-rate-map1-calm-100hz", "thrust_leak": "split",
             "in_between_bound": "s-lemma"},
}  # fmt: skip
START = (11.0, 0.67, 4.2, 1.12)  # the wind-rate search's best poles (docs/DESIGN.md)


def _settings(args):
    import yaml

    from drake_codesign.control.synthesis.settings import settings_from_mapping

    mapping = dict(MAPS[args.map], wind=args.wind)
    mapping.update({k: yaml.safe_load(v) for k, _, v in (p.partition("=") for p in args.set)})
    return settings_from_mapping(mapping, "--set")


@contextmanager
def _what_if(yaw_factor: float | None):
    """The rotor budget with f = ``yaw_factor`` instead of sqrt 2 (None: as shipped)."""
    from unittest import mock

    from drake_codesign.control import rate_blocks, sampled_checks

    if yaw_factor is None:
        yield
        return
    shipped = rate_blocks.budget

    def budget(limits):
        b = shipped(limits)
        T, W, D = b.tilt, b.body_rate, b.ratio_acceleration
        room = math.sqrt(2.0) * (b.feedback_limit + 2.0 * T * W * W + D)  # lam - Omega W
        return replace(b, feedback_limit=room / yaw_factor - 2.0 * T * W * W - D)

    with (mock.patch.object(rate_blocks, "budget", budget),
          mock.patch.object(sampled_checks, "budget", budget)):  # fmt: skip
        yield


def _gains(block, poles):
    import numpy as np
    from research_models.wind_rate import pole_gains

    w1, z1, w2, z2 = poles
    pairs = [np.roots([1.0, 2 * z * w, w * w]) for w, z in ((w1, z1), (w2, z2))]
    return pole_gains(block, np.concatenate(pairs))


def _wind_rate_block(args, K):
    from research_models.wind_rate import (
        WindRateBlock,
        middle_gain,
        wind_free_drift,
    )

    from drake_codesign.control.rate_blocks import rate_blocks

    settings = _settings(args)
    with _what_if(args.yaw_factor):
        block = rate_blocks(settings)[0]
        drift = wind_free_drift(settings)
    if args.exact_gain:  # a relaxation: the gain interval shrunk to its middle (r = 0)
        block = replace(block, gains=(middle_gain(block),) * 2)
    return settings, WindRateBlock.of(block, K, args.wind, args.rate, drift)


def _p_step(args, K) -> dict:
    """wind_rate's slack program at K (research_models.wind_rate.screen_shape), with its
    V and G."""
    from research_models.wind_rate import screen_shape

    from drake_codesign.control.synthesis import engine

    settings, wb = _wind_rate_block(args, K)
    out = screen_shape(wb, settings, engine.choose_solvers(args.solver))
    if out is None:
        return {"error": "no solution on the multiplier grid"}
    return {**out, "V": wb.block.feedback_limit, "G": wb.G.tolist()}


def _k_step(args, K, Q, objective: str, share: float) -> dict:
    """K at Q fixed (module docstring): the new K, the level t and the feedback excess."""
    import numpy as np
    from pydrake.solvers import MathematicalProgram

    from drake_codesign.control.synthesis import engine

    _, wb = _wind_rate_block(args, K)
    Q = np.asarray(Q)
    P = np.linalg.inv(Q)
    n, h, W = wb.block.size, wb.drift.hold_period, wb.wind
    prog = MathematicalProgram()
    k = prog.NewContinuousVariables(n, "K")
    t, excess = prog.NewContinuousVariables(2, "t")
    if objective == "level":  # the feedback may use what the P step's slack allowed
        prog.AddBoundingBoxConstraint(0.0, math.sqrt(share) - 1.0, excess)
    else:
        prog.AddBoundingBoxConstraint(0.0, math.inf, excess)
    kg = k @ wb.G  # the law's feedback at the (old) centre, per unit wind
    with np.errstate(invalid="ignore"):
        for A, _ in wb.closed_maps(h):
            Ad, Bd = _hold(A, wb.block, h)
            M = Ad + Bd @ k[None, :]
            for w0 in wb.hold_vertices(A, h):
                for sign in (1.0, -1.0):
                    w = w0 + sign * Bd[:, 0] * kg * W
                    lam = prog.NewContinuousVariables(1, "lam")[0]
                    prog.AddBoundingBoxConstraint(0.0, math.inf, lam)
                    S = np.block([
                        [lam * P, np.zeros((n, 1)), M.T],
                        [np.zeros((1, n)), np.array([[t - lam]]), w[None, :]],
                        [M, w[:, None], Q],
                    ])  # fmt: skip
                    prog.AddPositiveSemidefiniteConstraint(S - 1e-9 * np.eye(2 * n + 1))
        L = np.linalg.cholesky(Q)
        V = wb.block.feedback_limit
        for sign in (1.0, -1.0):
            prog.AddLorentzConeConstraint(np.concatenate([[V * (1 + excess) - sign * kg * W],
                                                          L.T @ k]))  # fmt: skip
    prog.AddBoundingBoxConstraint(-math.inf, 1.0, t)
    prog.AddLinearCost(t if objective == "level" else excess + 1e-3 * t)
    prog.SetInitialGuess(k, wb.K)
    result, _ = engine.solve(prog, engine.choose_solvers(args.solver))
    if not result.is_success():
        return {"error": result.get_solution_result().name}
    return {"K": result.GetSolution(k).tolist(), "t": float(result.GetSolution(t)),
            "excess": float(result.GetSolution(excess))}  # fmt: skip


def _hold(A, block, h):
    from drake_codesign.control.sampled_checks import hold_map

    B = next(b for a, b in block.vertex_matrices() if (a == A).all())
    return hold_map(A, B, h)


def _bound_model(args) -> dict:
    """The sampled model's x block (joint (Q, Y) synthesis) at the what-if V."""
    from drake_codesign.control.rate_blocks import rate_blocks
    from drake_codesign.control.sampled_checks import sampled_drift
    from drake_codesign.control.synthesis import engine
    from drake_codesign.control.synthesis.sampled_rate import solve_sampled_block

    settings = _settings(args)
    with _what_if(args.yaw_factor):
        block, drift = rate_blocks(settings)[0], sampled_drift(settings)
    solution = solve_sampled_block(block, drift, settings, engine.choose_solvers(args.solver))
    if solution is None:
        return {"error": "no certificate on the multiplier grid", "V": block.feedback_limit}
    return {"extents": solution.extents.tolist(), "level": solution.level,
            "V": block.feedback_limit}  # fmt: skip


def _child(args, step: str, payload) -> dict:
    command = [sys.executable, __file__, "--map", args.map, "--set", *args.set, "--wind",
               str(args.wind), "--rate", str(args.rate), "--solver", args.solver,
               "--one", json.dumps([step, payload])]  # fmt: skip
    if args.exact_gain:
        command.append("--exact-gain")
    if args.yaw_factor is not None:
        command += ["--yaw-factor", str(args.yaw_factor)]
    done = subprocess.run(command, capture_output=True, text=True)
    lines = done.stdout.strip().splitlines()
    if done.returncode != 0 or not lines:
        return {"error": f"solver process failed (exit {done.returncode})"}
    return json.loads(lines[-1])


def _yaw_lines(args) -> list[str]:
    """What a yaw bound would give (f on the set, sampled) and what it would take."""
    import numpy as np

    from drake_codesign.control.rate_blocks import budget, law_parameters

    settings = _settings(args)
    b, law = budget(settings), law_parameters(settings)
    T, W = b.tilt, b.body_rate
    rng = np.random.default_rng(0)
    r = rng.uniform(-T, T, (20000, 2))
    r[:4] = [[T, T], [T, -T], [-T, T], [-T, -T]]
    factors = []
    for psi_max in (0.0, 0.05, 0.1, 0.2, math.pi / 4):
        psi = rng.uniform(-psi_max, psi_max, len(r))
        psi[:4] = psi_max
        c, s = np.cos(psi), np.sin(psi)
        r0 = np.stack([c * r[:, 0] + s * r[:, 1], -s * r[:, 0] + c * r[:, 1]], -1)
        theta = np.arctan(r0[:, 0])
        phi = np.arctan(-r0[:, 1] * np.cos(theta))
        D1 = np.zeros((len(r), 2, 2))
        D1[:, 0, 0], D1[:, 1, 1] = np.cos(phi), np.cos(theta)
        D1[:, 0, 1] = -np.sin(theta) * np.sin(phi)
        Rz = np.stack([np.stack([c, s], -1), np.stack([-s, c], -1)], -2)  # Rz(-psi)
        inv = np.eye(2) - np.einsum("ni,nj->nij", r, r) / (1 + (r * r).sum(1))[:, None, None]
        N = D1 @ Rz @ inv
        factors.append(f"{psi_max:.3g}: {np.abs(N).sum(2).max():.3f}")
    tilt = math.atan(math.sqrt(2.0) * T)
    share = min(
        b.thrust_low / (4 * law.thrust_coefficient),
        law.max_rotor_speed**2 - b.thrust_high / (4 * law.thrust_coefficient),
    )
    yaw_accel = 4 * law.drag_coefficient * share / law.Iz
    return [
        "  yaw factor f(psi_max) on the set (sampled, 20000 points; sqrt 2 = 1.414 today): "
        + ", ".join(factors),
        f"  yaw coupling on the set: |w_y sin(phi) / cos(theta)| up to W tan(tilt) = "
        f"{W * math.tan(tilt):.3f} rad/s (W {W:.3f} rad/s, tilt angle {tilt:.3f} rad); the "
        f"law's yaw-rate cap Omega {law.yaw_rate_limit:g} rad/s; the rotors' drag gives at "
        f"most {yaw_accel:.3f} rad/s^2 of yaw with NO roll/pitch torque",
    ]


def _search(args, block) -> None:
    """Nelder-Mead over the two pole pairs (log rates), P step cost extent + 10 sigma."""
    from scipy.optimize import minimize

    def poles_of(x):
        return [math.exp(x[0]), x[1], math.exp(x[2]), x[3]]

    def cost(x):
        out = _child(args, "p", _gains(block, poles_of(x)).tolist())
        print(f"  poles {[round(v, 3) for v in poles_of(x)]}: {_text(out)}", flush=True)
        return 1e3 if "error" in out else out["extent"] + 10.0 * out["sigma"]

    p = args.poles
    x0 = [math.log(p[0]), p[1], math.log(p[2]), p[3]]
    best = minimize(cost, x0, method="Nelder-Mead", options={"maxfev": args.search})
    print(f"  best {best.fun:.4f} at poles {[round(v, 3) for v in poles_of(best.x)]}")


def _text(out: dict) -> str:
    if "error" in out:
        return out["error"]
    return (f"sigma {out['sigma']:.3f}, position extent {out['extent']:.4f} m (1 - lam "
            f"{out['one_minus_lambda']:g}, V {out['V']:.2f}, G1 {out['G'][0]:.4f} m per m/s^2,"
            f" shares {out['shares']})")  # fmt: skip


def main() -> None:
    from drake_codesign.wind_extremes import family_rate_bound

    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--map", choices=sorted(MAPS), default="map0")
    parser.add_argument("--set", nargs="*", default=[], metavar="KEY=VALUE")
    parser.add_argument("--wind", type=float, default=0.5, help="W, m/s^2")
    parser.add_argument("--rate", type=float, help="R, m/s^3 (default 3 W / knot period)")
    parser.add_argument("--yaw-factor", type=float, help="f instead of sqrt 2 (what-if)")
    parser.add_argument("--poles", type=float, nargs=4, default=START)
    parser.add_argument("--rounds", type=int, default=3, help="alternation rounds")
    parser.add_argument(
        "--k-objective",
        choices=("feedback", "level", "both"),
        default="both",
        help="what the K step minimizes",
    )
    parser.add_argument(
        "--search",
        type=int,
        default=0,
        metavar="N",
        help="Nelder-Mead over the poles (N P steps) instead of alternation",
    )
    parser.add_argument(
        "--exact-gain",
        action="store_true",
        help="relaxation: the gain interval shrunk to its middle (with "
        "--rate 0: the constant-wind, exact-gain lower screen)",
    )
    parser.add_argument("--bound-model", action="store_true")
    parser.add_argument("--solver", default="auto")
    parser.add_argument("--one", help=argparse.SUPPRESS)  # internal: one program, JSON out
    args = parser.parse_args()
    if args.rate is None:
        args.rate = family_rate_bound(args.wind)
    if args.one:
        step, payload = json.loads(args.one)
        steps = {"p": lambda: _p_step(args, payload), "k": lambda: _k_step(args, *payload),
                 "bound": lambda: _bound_model(args)}  # fmt: skip
        print(json.dumps(steps[step]()))
        return
    print(f"{args.map} W {args.wind:g} R {args.rate:g} {args.set} yaw factor "
          f"{args.yaw_factor or 'sqrt 2 (as shipped)'}"
          f"{', exact gain (relaxation)' if args.exact_gain else ''}")  # fmt: skip
    for line in _yaw_lines(args):
        print(line, flush=True)
    if args.bound_model:
        out = _child(args, "bound", None)
        text = out.get("error") or (f"extents {[round(e, 4) for e in out['extents']]}, level "
                                    f"{out['level']:.4f}")  # fmt: skip
        print(f"  bound model, x block (V {out.get('V', math.nan):.2f}): {text}")
        return
    import numpy as np

    from drake_codesign.control.rate_blocks import rate_blocks

    with _what_if(args.yaw_factor):
        block = rate_blocks(_settings(args))[0]
    if args.search:
        _search(args, block)
        return
    K = _gains(block, args.poles).tolist()
    best = None
    for round_ in range(args.rounds + 1):
        out = _child(args, "p", K)
        print(f"  round {round_} K {np.round(K, 2).tolist()}: {_text(out)}", flush=True)
        if "error" in out:
            break
        if best is None or (out["sigma"], out["extent"]) < (best[0], best[1]):
            best = (out["sigma"], out["extent"], K)
        if round_ == args.rounds:
            break
        objective = args.k_objective
        if objective == "both":
            objective = ("feedback", "level")[round_ % 2]
        share = max(out["shares"]["feedback"], 1.0) * (1 + 1e-6)
        step = _child(args, "k", [K, out["Q"], objective, share])
        if "error" in step:
            print(f"    K step: {step['error']}")
            break
        print(f"    K step ({objective}): level t {step['t']:.4f}, feedback excess "
              f"{step['excess']:.3f}")  # fmt: skip
        K = step["K"]
    if best is not None:
        print(f"  best: sigma {best[0]:.3f}, extent {best[1]:.4f} m at K "
              f"{np.round(best[2], 2).tolist()}")  # fmt: skip


if __name__ == "__main__":
    main()
