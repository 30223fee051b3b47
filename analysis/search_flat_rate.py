"""Grid search of the flat-rate design choices: the smallest delta_position per limits.

Flat-rate mode (drake_codesign.control.flat_rate) has four design choices the synthesis
does not pick itself: the ratio-error bound angle_limit, the ratio-rate bound rate_limit,
the thrust feedback bound thrust_deviation and the pole radius. Each sizes the rotor
budget (the feedback limit V the rotors leave) and the blocks' disturbances. This script
synthesizes every grid point (one process, sequentially: the machine is shared) and prints,
per case, every point's bounds and the best one, or "infeasible" with the rotor budget:

    .venv/bin/python analysis/search_flat_rate.py                       # the presets' cases
    .venv/bin/python analysis/search_flat_rate.py --case 2 5 20 0.5     # a j s wind

The presets of drake_codesign.control.synthesis.settings (flat-rate-*) are the best points found.
"""

from __future__ import annotations

import argparse
import itertools

from drake_codesign.control.flat_rate import rotor_budget
from drake_codesign.control.rate_blocks import law_parameters
from drake_codesign.control.synthesis.engine import SynthesisError
from drake_codesign.control.synthesis.rate_axes import synthesize_rate_axes
from drake_codesign.control.synthesis.settings import SynthesisSettings
from drake_codesign.control.synthesis.uncertain_model import InconsistentLimitsError

CASES = (  # acceleration, jerk, snap, wind
    (1.0, 5.0, 20.0, 0.5),
    (1.0, 5.0, 20.0, 0.0),
    (2.0, 5.0, 20.0, 0.5),
    (2.0, 5.0, 20.0, 0.0),
)


def search(acceleration: float, jerk: float, snap: float, wind: float, quick: bool = False):
    """Prints each grid point's bounds; returns (delta_position, settings) of the best."""
    alphas = (0.1, 0.15, 0.2, 0.25) if not quick else (0.15, 0.2)
    betas = (0.5, 0.8, 1.2) if not quick else (0.8,)
    kappas = (0.36, 0.45) if wind > 0 else (0.1, 0.2)
    best = None
    for alpha, beta, kappa, radius in itertools.product(alphas, betas, kappas, (10.0, 20.0)):
        settings = SynthesisSettings(
            mode="flat-rate", model="axes", acceleration=acceleration, jerk=jerk, snap=snap,
            wind=wind, angle_limit=alpha, rate_limit=beta, thrust_deviation=kappa,
            objective="position", max_pole_radius=radius,
        )  # fmt: skip
        label = f"  alpha {alpha:<5g} beta {beta:<4g} kappa {kappa:<5g} radius {radius:<4g}"
        try:
            result = synthesize_rate_axes(settings)
        except (SynthesisError, InconsistentLimitsError) as error:
            print(f"{label} infeasible: {str(error)[:70]}")
            continue
        b = result.error_bounds()
        position = float(b[:3].max())
        print(
            f"{label} position {position:.4f} m  velocity {b[3:6].max():.3f}  ratio "
            f"{b[6:8].max():.3f}  rate {b[8:].max():.3f}  V {result.budget.feedback_limit:.2f}"
        )
        if best is None or position < best[0]:
            best = (position, settings)
    return best


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--case", nargs=4, type=float, metavar=("A", "J", "S", "WIND"))
    parser.add_argument("--quick", action="store_true", help="a smaller grid")
    args = parser.parse_args()
    for a, j, s, w in [tuple(args.case)] if args.case else CASES:
        print(f"a {a:g} m/s^2, j {j:g} m/s^3, snap {s:g} m/s^4, wind {w:g} m/s^2")
        budget = rotor_budget(a, j, s, 0.2, 0.8, 0.36, law_parameters(SynthesisSettings()))
        print(f"  rotor budget at alpha 0.2, beta 0.8, kappa 0.36: V {budget.feedback_limit:.2f}")
        best = search(a, j, s, w, args.quick)
        if best is None:
            print("  best: infeasible")
        else:
            p, st = best
            print(f"  best: delta_position {p:.4f} m at alpha {st.angle_limit:g}, beta "
                  f"{st.rate_limit:g}, kappa {st.thrust_deviation:g}, radius "
                  f"{st.max_pole_radius:g}")  # fmt: skip


if __name__ == "__main__":
    main()
