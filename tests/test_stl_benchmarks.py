"""stlpy's multitarget and door puzzle, as translated in analysis/stl_benchmarks/, are
satisfied by the planner as ``plan --delta 0`` ranks (the spec's robustness at its samples).

With 1 s segments neither was satisfied (best found -0.047 / -0.010 m at 1 s, -0.071 / -0.095 m
at 0.05 s): the min-jerk segment's zero acceleration at the waypoints caps the velocity change
at 0.25 m/s per s. The translations use 3 s segments (multitarget, both periods), 1.5 s (door
puzzle at 0.05 s) and 2 s with 8 random starts (door puzzle at 1 s, its own file).
"""

import dataclasses
from pathlib import Path

import pytest

from drake_codesign.mission import load_mission
from drake_codesign.planning import PlannerOptions, plan
from drake_codesign.planning.problem import build_problem

BENCHMARKS = Path(__file__).resolve().parents[1] / "analysis" / "stl_benchmarks"


def sampled_at(name: str, period: float | None):
    mission = load_mission(str(BENCHMARKS / f"stlpy-{name}.yaml"))
    if period is None:
        return mission
    planner = dataclasses.replace(mission.planner, sample_period=period)
    return dataclasses.replace(mission, planner=planner)


def satisfied(mission) -> float:
    result = plan(mission, 0.0, PlannerOptions(selection="sampled"), progress=lambda line: None)
    # re-evaluated on the plan's own waypoints, independently of the planner's bookkeeping
    problem = build_problem(mission)
    x = result.waypoints[:, 1:, :].ravel()
    assert problem.is_feasible(x)
    assert problem.exact_robustness(x) == pytest.approx(result.robustness, abs=1e-12)
    return result.robustness


def test_multitarget_is_satisfied_at_1_s():
    assert satisfied(sampled_at("multitarget", 1.0)) > 0.0


@pytest.mark.slow
def test_multitarget_is_satisfied_at_its_0_05_s():
    assert satisfied(sampled_at("multitarget", None)) > 0.0


@pytest.mark.slow
@pytest.mark.parametrize("name", ["door-puzzle", "door-puzzle-1s"])
def test_door_puzzle_is_satisfied_at_both_periods(name):
    mission = sampled_at(name, None)
    assert mission.planner.sample_period == (1.0 if name.endswith("1s") else 0.05)
    assert satisfied(mission) > 0.0
