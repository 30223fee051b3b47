"""The project's core test: on every built-in mission, the guarantee chain holds in simulation.

For each mission, with its default certificate (its ``controller`` key, else the
tightest shipped certificate that covers its limits):
the plan's exact and certified continuous-time robustness reach the margin the
certificate requires (re-checked here on an independent 1 ms resampling); every
UAV, flown in the Drake Diagram with the rotor-level plant, stays within
delta_position of its plan with no input beyond its bound; and the flown
trajectories satisfy the specification (robustness > 0 on the simulated trace).

The certificate's claim is about the paper's continuous-time 8-state model, so
it is also checked on that model (IdealQuadrotor8 in the same Diagram) with the
controller sampled at 500 Hz: without wind for every mission, and under bounded
random wind inside the assumption with the certificate that covers the wind;
wind beyond the assumption must be flagged.
"""

from __future__ import annotations

import numpy as np
import pytest

from drake_codesign.control.certificate import (
    Certificate,
    PlanFacts,
    select_certificate,
    shipped_certificates,
)
from drake_codesign.errors import InputError
from drake_codesign.mission import builtin_missions, load_mission
from drake_codesign.pipeline import (
    RunOptions,
    fly_and_check,
    mission_certificate,
    plan_for_certificate,
    rotor_level,
)
from drake_codesign.stl import robustness

MISSIONS = sorted(builtin_missions())
WIND = 0.5
CLAIM_PERIOD = 0.002  # s: the claim is in continuous time; 500 Hz stays close to it


@pytest.fixture(scope="module", params=MISSIONS)
def planned(request):
    """(mission, certificate name, certificate, margin, plan) for one built-in mission."""
    mission = load_mission(request.param)
    name, certificate = mission_certificate(mission)
    margin, plan, _ = plan_for_certificate(mission, certificate, name)
    return mission, name, certificate, margin, plan


def test_plan_reaches_the_certified_margin(planned):
    mission, _, certificate, margin, plan = planned
    assert margin >= certificate.delta_position
    assert plan.robustness >= margin
    assert plan.robustness_continuous >= margin
    assert plan.robustness_continuous <= plan.robustness + 1e-12


def test_plan_holds_on_an_independent_dense_resampling(planned):
    """Recompute the plan's robustness from its polynomials at 1 ms, independent of the planner."""
    mission, _, _, margin, plan = planned
    period = 0.001
    t = np.arange(0.0, plan.sample_times[-1] + period / 2, period)
    states = np.zeros((len(mission.drone_names), len(t), 9))
    for i, name in enumerate(mission.drone_names):
        position = plan.trajectories[name]
        curves = (position, position.derivative(1), position.derivative(2))
        for k, curve in enumerate(curves):
            states[i, :, 3 * k : 3 * k + 3] = np.column_stack([curve.value(s) for s in t]).T
    dense = robustness(mission.spec, states, mission.drone_names, mission.regions, period)
    assert dense >= margin - 1e-9


#: Flights on the rotor-level plant that leave the certified set (measured), as strict xfails.
#: Empty since issue 12: fbl-multi-mission flies flat-rate-map1-calm (the rotor-level model)
#: calm, and its min-snap plan keeps flat-map1 inside its set in wind 0.5 (seed 1).
LEAVE_THE_CERTIFIED_SET: dict[tuple[str, str, float], str] = {}


def _expect_outside_the_certified_set(request, mission, name, wind):
    reason = LEAVE_THE_CERTIFIED_SET.get((mission.name, name, wind))
    if reason is not None:
        request.applymarker(pytest.mark.xfail(strict=True, reason=reason))


#: Whether run's calm pick for a built-in mission is a rotor-level certificate (issue 12):
#: the Fly-by-Logic missions plan min-snap and fly flat-rate-map*-calm-100hz; the paper-scale
#: ones plan min-jerk and fly `paper` (their `controller` key), an 8-state certificate, so
#: their rotors link is "not checked" (a flat-rate certificate covers min-snap plans only).
ROTOR_LEVEL_PICK = {
    "fbl-reach-avoid": True,
    "fbl-multi-mission": True,
    "reach-avoid": False,
    "multi-mission": False,
}


def assert_inside_every_bound_without_a_clamp(result) -> None:
    """Issue 12's calm flight list: the chain holds; every UAV's every group (position in
    continuous time, velocity, attitude, V, and the flat-rate and sampled-data groups)
    inside the certificate's own bound; zero mixer clamps, zero saturation events; the
    rotors link "ok" for a rotor-level certificate, "not checked" for an 8-state one."""
    c = result.certificate
    for drone, outcome in result.drones.items():
        assert all(outcome.within(c).values()), (drone, outcome.within(c))
        assert outcome.position_error_bound <= c.delta_position, drone
        assert outcome.velocity_error <= c.delta_velocity, drone
        assert outcome.attitude_error <= c.delta_attitude, drone
        assert outcome.mixer_clamps == 0 and outcome.saturation_events == 0, drone
    links = {link.label: link.status for link in result.chain_links}
    rotors = "ok" if rotor_level(c) else "not checked"
    assert links == {"wind": "ok", "margin": "ok", "tracking": "ok", "inputs": "ok",
                     "rotors": rotors, "spec": "ok"}  # fmt: skip
    assert result.simulated_robustness > 0
    assert result.chain_holds


def test_flight_satisfies_the_spec_within_the_bounds(planned, request):
    mission, name, certificate, margin, plan = planned
    _expect_outside_the_certified_set(request, mission, name, 0.0)
    assert rotor_level(certificate) == ROTOR_LEVEL_PICK[mission.name], name
    result = fly_and_check(mission, certificate, name, margin, plan)
    assert_inside_every_bound_without_a_clamp(result)


def test_certificate_claim_holds_on_the_8_state_model(planned):
    """The certificate's own model, in the Diagram, without wind: the 8-state model, or for
    a flat-rate certificate (whose model is the rigid body under its law) the rotor-level
    plant with the law sampled at 500 Hz."""
    mission, name, certificate, margin, plan = planned
    model = "full" if certificate.mode == "flat-rate" else "ideal"
    result = fly_and_check(
        mission,
        certificate,
        name,
        margin,
        plan,
        RunOptions(model=model, control_period=CLAIM_PERIOD),
    )
    assert result.chain_holds


@pytest.fixture(scope="module", params=MISSIONS)
def planned_for_wind(request):
    """Like ``planned``, with the certificate that covers the wind; skips where none does."""
    mission = load_mission(request.param)
    try:
        name, certificate = select_certificate(mission.limits, PlanFacts(), wind=WIND)
    except InputError:
        pytest.skip(f"no shipped certificate covers {mission.name}'s limits with wind {WIND}")
    margin, plan, _ = plan_for_certificate(mission, certificate, name)
    if plan.robustness_continuous < margin:
        pytest.skip(f"{name}'s margin {margin:.2f} is beyond what {mission.name} allows")
    return mission, name, certificate, margin, plan


@pytest.mark.parametrize("seed", [1, 2, 3])
def test_chain_holds_under_bounded_random_wind(planned_for_wind, seed):
    mission, name, certificate, margin, plan = planned_for_wind
    options = RunOptions(wind=WIND, seed=seed, model="ideal", control_period=CLAIM_PERIOD)
    result = fly_and_check(mission, certificate, name, margin, plan, options)
    assert result.wind_within_assumption
    assert result.tracking_within_bound
    assert result.satisfied
    assert result.chain_holds


def test_wind_beyond_the_assumption_is_flagged(planned):
    mission, name, certificate, margin, plan = planned
    # The certificate's own model; the rotor-level one of a flat-rate certificate flips in
    # wind 1 beyond a calm assumption (its torques are bounded), so it gets wind 0.25 beyond.
    flat_rate = certificate.mode == "flat-rate"
    too_strong = certificate.assumptions.wind + (0.25 if flat_rate else 1.0)
    model = "full" if flat_rate else "ideal"
    options = RunOptions(wind=too_strong, seed=7, model=model, control_period=CLAIM_PERIOD)
    result = fly_and_check(mission, certificate, name, margin, plan, options)
    assert not result.wind_within_assumption
    assert not result.chain_holds


ROTOR_LEVEL_WIND = [  # (mission, wind m/s^2, certificate, seeds): per-axis proofs
    ("fbl-reach-avoid", 0.25, "improved-map0-wind025", (1, 2)),  # improved mode
    ("fbl-reach-avoid", 0.5, "flat-map0", (1, 2)),  # flat mode, map0 limits
    ("fbl-multi-mission", 0.5, "flat-map1", (1,)),  # flat mode, map1 (a 2, min-snap j 5)
]


@pytest.fixture(scope="module", params=ROTOR_LEVEL_WIND, ids=lambda c: f"{c[0]}-{c[2]}")
def planned_for_sound_wind(request):
    """A mission planned for a shipped certificate that covers its wind, and the seeds."""
    mission_name, wind, name, seeds = request.param
    mission = load_mission(mission_name)
    certificate = Certificate.load(shipped_certificates()[name])
    margin, plan, _ = plan_for_certificate(mission, certificate, name)
    return mission, name, certificate, margin, plan, wind, seeds


def test_sound_certificate_holds_under_wind_on_the_rotor_level_plant(
    planned_for_sound_wind, request
):
    """The per-axis certificate (a proof for the 8-state model) also carries the rotor-level
    plant through bounded random wind: every link of the chain, no input beyond its bound."""
    mission, name, certificate, margin, plan, wind, seeds = planned_for_sound_wind
    _expect_outside_the_certified_set(request, mission, name, wind)
    assert certificate.notes["soundness"].startswith("proof")
    assert certificate.assumptions.wind >= wind
    for seed in seeds:
        options = RunOptions(wind=wind, seed=seed, model="full")
        result = fly_and_check(mission, certificate, name, margin, plan, options)
        assert result.wind_within_assumption
        for drone, outcome in result.drones.items():
            assert outcome.position_error <= certificate.delta_position, (seed, drone)
            assert outcome.saturation_events == 0, (seed, drone)
        assert result.simulated_robustness > 0
        assert result.chain_holds, seed
