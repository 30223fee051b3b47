"""Golden smooth robustness: value and gradient today equal those recorded in
tests/data/golden_smooth.npz (from main's code before the evaluation was sped up), to 1e-12.

The specs: Fly-by-Logic map0 with 2 and 4 UAVs and map1 (the planner's objective, every
window inside the trace), at the planner's smoothings, and random nested formulas of
and/or/not/implies/always/eventually/until over positions, velocities and accelerations
(windows truncated at the end of the trace, several windows per block), at seeded random
traces. A change in the arithmetic of :class:`~drake_codesign.stl.SmoothRobustness` that
changes a value or a gradient shows here; on the machine that recorded it the floats are
the same bit for bit (the speed-ups of the evaluation keep every sum's order).

Re-record (only for an intended change of the arithmetic, saying why in the commit):
``PYTHONPATH=. python tests/test_stl_smooth_golden.py --record``; recorded with
``PYTHONPATH`` pointing at the tree of commit d4e6d79.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np
import pytest
from test_stl_exact import DRONES, REGIONS, full_random_states, random_formula, random_mixed_formula

from drake_codesign import stl
from drake_codesign.mission import fbl_multi_mission, fbl_reach_avoid

FIXTURE = Path(__file__).resolve().parent / "data" / "golden_smooth.npz"
TOLERANCE = 1e-12
RANDOM_FORMULAS = 40
MISSIONS = {"map0_2": (fbl_reach_avoid, 2), "map0_4": (fbl_reach_avoid, 4), "map1": None}


def _cases():
    """(name, formula, SmoothRobustness, states) of every golden case, seeded."""
    rng = np.random.default_rng(20261222)
    for trial in range(RANDOM_FORMULAS):
        phi = random_mixed_formula(rng, depth=4) if trial % 2 else random_formula(rng, 4, 3, 4)
        n = int(stl.horizon(phi)) + int(rng.integers(1, 12))
        smoothing = float(rng.choice([2.0, 10.0, 50.0]))
        smooth = stl.SmoothRobustness(phi, DRONES, REGIONS, n, 1.0, smoothing)
        yield f"random_{trial}", phi, smooth, full_random_states(rng, n)
    for name, maker in MISSIONS.items():
        mission = fbl_multi_mission(4) if maker is None else maker[0](maker[1])
        dt = mission.planner.sample_period
        n = int(round(mission.horizon / dt)) + 1
        for smoothing in (50.0, 200.0):
            smooth = stl.SmoothRobustness(
                mission.spec, mission.drone_names, mission.regions, n, dt, smoothing
            )
            states = rng.uniform(-1.0, 5.0, size=(len(mission.drone_names), n, 9))
            yield f"{name}_{smoothing:g}", mission.spec, smooth, states


def _evaluate() -> dict[str, np.ndarray]:
    """Every case's [value, value (forward only), epsilon_over, epsilon_under] and gradient."""
    arrays = {}
    for name, _, smooth, states in _cases():
        value, gradient = smooth.value_and_gradient(states)
        figures = [value, smooth.value(states), smooth.epsilon_over, smooth.epsilon_under]
        arrays[f"{name}/figures"] = np.array(figures)
        arrays[f"{name}/gradient"] = gradient
    return arrays


@pytest.fixture(scope="module")
def golden() -> dict[str, np.ndarray]:
    with np.load(FIXTURE) as data:
        return dict(data)


def test_the_smooth_robustness_and_its_gradient_are_the_recorded_ones(golden):
    today = _evaluate()
    assert sorted(today) == sorted(golden)
    for key, recorded in golden.items():
        np.testing.assert_allclose(today[key], recorded, rtol=0, atol=TOLERANCE, err_msg=key)


def _kinds(phi: stl.Formula) -> set[str]:
    """The node types in ``phi``."""
    return {type(phi).__name__}.union(*(_kinds(child) for child in phi.children()))


def test_the_golden_cases_hold_every_kind_of_node():
    kinds = set().union(*(_kinds(phi) for _, phi, _, _ in _cases()))
    expected = {"And", "Or", "Not", "Implies", "Always", "Eventually", "Until"}
    assert expected | {"In", "Distance", "Compare"} <= kinds


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--record", action="store_true", help=f"write {FIXTURE}")
    args = parser.parse_args()
    if args.record:
        FIXTURE.parent.mkdir(exist_ok=True)
        np.savez_compressed(FIXTURE, **_evaluate())
        print(f"wrote {FIXTURE}")


if __name__ == "__main__":
    main()
