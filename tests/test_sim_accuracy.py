"""The fixed-step RK2 integration of simulate() against a much finer integration."""

from __future__ import annotations

import numpy as np
from test_sim_simulate import CERTIFICATE, MISSION, reach_plan

from drake_codesign.sim import simulate


def test_rk2_at_the_inner_period_matches_fine_rk3():
    coarse = simulate(MISSION, reach_plan(), CERTIFICATE, wind=0.5, seed=2)
    fine = simulate(
        MISSION, reach_plan(), CERTIFICATE, wind=0.5, seed=2, integrator="runge_kutta3",
        max_step=0.001,
    )  # fmt: skip
    position_gap = np.abs(coarse.trace.states[:, :, 0:3] - fine.trace.states[:, :, 0:3]).max()
    velocity_gap = np.abs(coarse.trace.states[:, :, 3:6] - fine.trace.states[:, :, 3:6]).max()
    # measured: 0.03 mm and 0.07 mm/s at the default 100 Hz inner loop
    assert position_gap < 5e-4 and velocity_gap < 2e-3
    for name in MISSION.drone_names:
        assert (
            abs(
                coarse.max_tracking_error()[name]["position"]
                - fine.max_tracking_error()[name]["position"]
            )
            < 1e-4
        )
