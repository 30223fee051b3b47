"""What the proven sample-and-hold allowance costs: flat-rate syntheses per hold period.

For each case (a flat-rate preset, a hold period h, a pole radius) the synthesis carries the
proven inter-sample allowance of drake_codesign.control.hold_allowance (min-snap plans with
1 s segments: crackle 7 snap / 1 s) and prints the certified bounds, or why there is no
certificate (no fixed point of the allowance, or a block infeasible with it). One process,
sequentially (the machine is shared):

    .venv/bin/python analysis/hold_allowance_table.py
    .venv/bin/python analysis/hold_allowance_table.py --preset flat-rate-map0-calm \\
        --holds 0.01 0.002 --radii 20
"""

from __future__ import annotations

import argparse
import time
from dataclasses import replace

from drake_codesign.control.hold_allowance import min_snap_crackle
from drake_codesign.control.synthesis.engine import SynthesisError
from drake_codesign.control.synthesis.rate_axes import synthesize_rate_axes
from drake_codesign.control.synthesis.settings import PRESETS
from drake_codesign.control.synthesis.uncertain_model import InconsistentLimitsError


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument(
        "--preset", action="append", help="flat-rate presets (default: map0 and map1 calm)"
    )
    parser.add_argument("--holds", type=float, nargs="+", default=[0.01, 0.005, 0.002])
    parser.add_argument("--radii", type=float, nargs="+", default=[20.0, 10.0])
    parser.add_argument("--segment", type=float, default=1.0, help="segment duration, s")
    parser.add_argument(
        "--no-continuous", action="store_true", help="skip the rows without a hold (today's)"
    )
    args = parser.parse_args()
    presets = args.preset or ["flat-rate-map0-calm", "flat-rate-map1-calm"]
    print(
        "| preset | hold s | radius | delta_position m | velocity m/s | ratio | ratio rate "
        "1/s | ratio drift 1/s^2 | thrust drift m/s^2 | s |"
    )
    print("|---|---|---|---|---|---|---|---|---|---|")
    for name in presets:
        base = PRESETS[name]
        for radius in args.radii:
            for hold in ([] if args.no_continuous else [None]) + list(args.holds):
                settings = replace(base, max_pole_radius=radius)
                if hold is not None:
                    crackle = min_snap_crackle(base.snap, args.segment)
                    settings = replace(settings, hold_period=hold, crackle=crackle)
                label = f"| {name} | {'none' if hold is None else f'{hold:g}'} | {radius:g} |"
                began = time.perf_counter()
                try:
                    result = synthesize_rate_axes(settings)
                except (SynthesisError, InconsistentLimitsError) as error:
                    print(f"{label} no certificate: {str(error)[:150]} |||||| "
                          f"{time.perf_counter() - began:.0f} |", flush=True)  # fmt: skip
                    continue
                b = result.error_bounds()
                drift = result.allowance
                print(
                    f"{label} {b[:3].max():.4f} | {b[3:6].max():.3f} | {b[6:8].max():.3f} | "
                    f"{b[8:].max():.3f} | "
                    + ("- | - |" if drift is None else
                       f"{drift.ratio_drift:.3g} | {drift.thrust_drift:.3g} |")
                    + f" {time.perf_counter() - began:.0f} |",
                    flush=True,
                )  # fmt: skip


if __name__ == "__main__":
    main()
