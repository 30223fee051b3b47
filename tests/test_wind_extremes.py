"""The flown wind's exact extremes and the chain's wind link on them (issue 12)."""

from __future__ import annotations

import json
from dataclasses import replace

import numpy as np
import pytest
from pydrake.trajectories import PiecewisePolynomial

from drake_codesign.cli.main import main
from drake_codesign.control.certificate import Certificate, PlanFacts, shipped_certificates
from drake_codesign.mission import load_mission
from drake_codesign.pipeline import wind_failures, wind_within
from drake_codesign.sim import WindSettings, random_winds
from drake_codesign.wind_extremes import WindExtremes, family_rate_bound, wind_extremes

WINDY = "flat-rate-map0-wind01-100hz"


def _dense_extremes(wind: PiecewisePolynomial) -> tuple[float, float]:
    t = np.linspace(wind.start_time(), wind.end_time(), 400_001)
    return (float(np.abs(wind.vector_values(t)).max()),
            float(np.abs(wind.derivative(1).vector_values(t)).max()))  # fmt: skip


@pytest.mark.parametrize("seed", [1, 2, 3])
def test_flown_extremes_are_exact(seed):
    winds = random_winds(("a", "b"), WindSettings(bound=0.5, seed=seed), 30.0)
    for wind in winds.values():
        exact = wind_extremes(wind)
        sampled_max, sampled_rate = _dense_extremes(wind)
        assert sampled_max <= exact.max <= sampled_max + 1e-6
        assert sampled_rate <= exact.max_rate <= sampled_rate + 1e-6
        assert exact.max <= 0.5  # the shape-preserving cubic stays within its knots


def test_family_rate_bound_is_attained_and_never_exceeded():
    W, period = 0.5, 0.5
    bound = family_rate_bound(W, period)
    assert bound == pytest.approx(3.0)
    # a piece from -W to W between two turning knots: its peak slope is 1.5 times the chord
    peak = PiecewisePolynomial.CubicShapePreserving(
        period * np.arange(4.0), np.array([[0.0, -W, W, 0.0]]), True
    )
    assert wind_extremes(peak).max_rate == pytest.approx(bound, rel=1e-12)
    rng = np.random.default_rng(0)
    for _ in range(300):
        knots = rng.uniform(-W, W, (1, 8))
        wind = PiecewisePolynomial.CubicShapePreserving(period * np.arange(8.0), knots, True)
        assert wind_extremes(wind).max_rate <= bound * (1 + 1e-12)


def _assumptions(wind_rate):
    shipped = Certificate.load(shipped_certificates()[WINDY])
    return replace(shipped.assumptions, wind_rate=wind_rate)


def test_wind_link_checks_the_rate_only_when_assumed():
    slow = wind_extremes(random_winds(("a",), WindSettings(0.1, 1), 30.0)["a"])
    fast = wind_extremes(random_winds(("a",), WindSettings(0.1, 1, knot_period=0.25), 30.0)["a"])
    assert slow.max_rate <= family_rate_bound(0.1) < fast.max_rate
    bound_only, with_rate = _assumptions(None), _assumptions(family_rate_bound(0.1))
    assert wind_within(bound_only, 0.1, fast)  # a bound-only certificate: as before
    assert wind_within(with_rate, 0.1, slow)
    assert not wind_within(with_rate, 0.1, fast)
    assert wind_failures(with_rate, 0.1, fast) == [
        f"wind rate {fast.max_rate:.3g} m/s^3 beyond the certificate's {family_rate_bound(0.1):g}"
    ]
    assert not wind_within(bound_only, 0.11, slow)  # the declared bound still counts
    assert not wind_within(bound_only, 0.1, WindExtremes(0.1 + 1e-6, 0.0))


def test_coverage_checks_the_family_rate():
    certificate = Certificate.load(shipped_certificates()[WINDY])
    rated = replace(certificate, assumptions=replace(certificate.assumptions, wind_rate=0.2))
    mission = load_mission("fbl-reach-avoid")
    plan = PlanFacts.of(mission.planner)
    assert rated.covers(mission.limits, plan, wind=0.05, wind_rate=family_rate_bound(0.05))
    assert not rated.covers(mission.limits, plan, wind=0.1, wind_rate=family_rate_bound(0.1))
    assert certificate.covers(mission.limits, plan, wind=0.1, wind_rate=family_rate_bound(0.1))


def test_round_trip_writes_wind_rate_only_when_set(tmp_path):
    certificate = Certificate.load(shipped_certificates()[WINDY])
    assert "wind_rate" not in certificate.to_json()["assumptions"]
    rated = replace(certificate, assumptions=replace(certificate.assumptions, wind_rate=0.3))
    path = tmp_path / "c.json"
    rated.save(path)
    assert Certificate.load(path).assumptions.wind_rate == 0.3


def test_a_faster_wind_than_assumed_fails_the_chain(tmp_path):
    """run fbl-reach-avoid --wind 0.1 --seed 2 with the shipped wind-0.1 certificate claiming
    |dw/dt| <= 0.2 (the flown wind reaches about 0.28): exit 4, only the wind link fails, and
    report.json carries the flown max and max rate against the assumed ones."""
    certificate = Certificate.load(shipped_certificates()[WINDY])
    rated = replace(certificate, assumptions=replace(certificate.assumptions, wind_rate=0.2))
    path = tmp_path / "rated.json"
    rated.save(path)
    out = tmp_path / "run"
    assert main(["-q", "run", "fbl-reach-avoid", "--wind", "0.1", "--seed", "2",
                 "--controller", str(path), "--no-html", "--out", str(out)]) == 4  # fmt: skip
    report = json.loads((out / "report.json").read_text())
    wind = report["wind"]
    assert wind["bound"] == 0.1 and wind["assumed"] == 0.1 and wind["assumed_rate"] == 0.2
    assert 0.0 < wind["max"] <= 0.1 and 0.2 < wind["max_rate"] <= family_rate_bound(0.1)
    assert wind["within_assumption"] is False
    chain = report["chain"]
    assert chain["wind_within_assumption"] is False and chain["holds"] is False
    assert chain["tracking_within_bound"] and chain["planned_margin_met"]
