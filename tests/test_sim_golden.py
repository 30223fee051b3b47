"""Golden flights: the simulation flies today what it flew when tests/data/golden_flights.npz was
recorded (from main's code before the flight stack was sped up), to 1e-9.

Eight short flights of several UAVs on the rotor-level plant (and one on the 8-state model),
calm and windy, with 8-state certificates of every mode (flat, improved, paper) and a
flat-rate one and a two-rate flight stack: every sampled
trace column (positions, velocities, accelerations, attitude, rotor speeds), the held commands
and the clip and clamp counters. A change in the flight stack's arithmetic that changes a
flight shows here.

Re-record (only for an intended change of the flights, saying why in the commit):
``PYTHONPATH=. python tests/test_sim_golden.py --record``; this fixture was first recorded
with ``PYTHONPATH`` pointing at main's tree of commit 79dff42, and re-recorded once when the
sampled log moved onto the dense log's time grid (sim.csv's sample j at (5 j) * 0.01 s, not
j * 0.05 s): the flights differed from the first recording only at the 12 samples where the
two numbers differ (j = 3, 6, 12, ...), in the columns the loops' update at that instant
changes (accelerations, rotor speeds, commands: now the values from before the update, as
the dense log's), and elsewhere by rounding (positions and velocities 1e-14; rotor speeds
relative 1e-12, or 5e-6 rad/s at a rotor near 0 rad/s).
"""

from __future__ import annotations

import argparse
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pytest

from drake_codesign.control.certificate import Certificate, shipped_certificates
from drake_codesign.mission import fbl_reach_avoid
from drake_codesign.sim import simulate
from drake_codesign.systems.parameters import ControlTiming
from drake_codesign.systems.reference import rest_to_rest_min_jerk, rest_to_rest_min_snap

FIXTURE = Path(__file__).resolve().parent / "data" / "golden_flights.npz"
TOLERANCE = 1e-9
DURATION = 3.0
"""s; 61 samples at the mission's 0.05 s."""


@dataclass(frozen=True)
class GoldenFlight:
    """One recorded flight: certificate (shipped name), wind bound m/s^2, options of simulate."""

    certificate: str
    wind: float
    uavs: int = 3
    spline: str = "min-jerk"
    model: str = "full"
    tracking_period: float = 0.01


FLIGHTS = {
    "flat_calm": GoldenFlight("flat-map0", 0.0),  # a flat-mode (8-state) certificate
    "flat_wind": GoldenFlight("flat-map0", 0.5),
    "improved_wind": GoldenFlight("improved-map0-calm", 0.3, uavs=2),
    "flat_wind_six": GoldenFlight("flat-map0", 0.3, uavs=6),
    "flat_rate_calm": GoldenFlight("flat-rate-map0-calm", 0.0, spline="min-snap"),
    "flat_rate_wind": GoldenFlight("flat-rate-map0-calm", 0.3, spline="min-snap"),
    # Recorded with the flight stack wired as three systems (tests/separate_layout.py), which
    # flies bit for bit as the flight computer (tests/test_systems_flight_computer.py).
    "paper_two_rate_separate_wind": GoldenFlight("paper", 0.5, uavs=2, tracking_period=0.02),
    "flat_ideal_wind": GoldenFlight("flat-map0", 0.5, uavs=2, model="ideal"),
}


def fly(flight: GoldenFlight, law: str = "python") -> dict[str, np.ndarray]:
    """The flight's recorded arrays: trace states (drones, n, 9), extra columns (n,) by name,
    commands (n, 3) and counters (per drone, in mission order), flown with the flight
    computer's ``law`` (simulate's)."""
    mission = fbl_reach_avoid(flight.uavs)
    certificate = Certificate.load(shipped_certificates()[flight.certificate])
    tour = np.array([[0, 0, 0], [0.6, 0, 0], [0.6, 0.6, -0.3], [0, 0.6, -0.3]])
    spline = rest_to_rest_min_snap if flight.spline == "min-snap" else rest_to_rest_min_jerk
    plan = {  # each UAV its own tour size, 2 s per segment
        drone.name: spline(drone.start + (1.0 + 0.25 * i) * tour[[0, 1, 2]], 2.0)
        for i, drone in enumerate(mission.drones)
    }
    timing = ControlTiming(tracking_period=flight.tracking_period)
    result = simulate(
        mission, plan, certificate, flight.wind, seed=7, model=flight.model,
        duration=DURATION, timing=timing, law=law,
    )  # fmt: skip
    names = mission.drone_names
    arrays = {"states": result.trace.states}
    arrays.update({f"extra:{key}": value for key, value in result.trace.extra.items()})
    arrays["commands"] = np.stack([result.commands[name] for name in names])
    arrays["saturation_events"] = np.array([result.saturation_events[name] for name in names])
    arrays["mixer_clamps"] = np.array([result.mixer_clamps[name] for name in names])
    return arrays


@pytest.fixture(scope="module")
def golden() -> dict[str, np.ndarray]:
    with np.load(FIXTURE) as data:
        return {key: data[key] for key in data.files}


@pytest.mark.parametrize("law", ["python", "compiled"])
@pytest.mark.parametrize("flight", list(FLIGHTS))
def test_flight_reproduces_the_recorded_one(golden, flight, law):
    flown = fly(FLIGHTS[flight], law)
    recorded = {key.split("/", 1)[1]: value for key, value in golden.items()
                if key.startswith(f"{flight}/")}  # fmt: skip
    assert set(flown) == set(recorded)
    for key, value in recorded.items():
        np.testing.assert_allclose(flown[key], value, rtol=0.0, atol=TOLERANCE, err_msg=key)


def test_the_recorded_flights_exercise_clips_and_clamps(golden):
    """The fixture is not all hover: some flight clips its feedback, some clamps a rotor."""
    assert sum(int(golden[f"{f}/saturation_events"].sum()) for f in FLIGHTS) > 0
    assert sum(int(golden[f"{f}/mixer_clamps"].sum()) for f in FLIGHTS) > 0


def test_the_fleet_flies_the_same_in_groups_of_any_size():
    """A fleet flown as groups of UAVs, one Diagram each, flies exactly as one Diagram."""
    mission = fbl_reach_avoid(5)
    plan = {d.name: rest_to_rest_min_jerk(np.array([d.start, d.start + 0.3]), 2.0)
            for d in mission.drones}  # fmt: skip
    certificate = Certificate.load(shipped_certificates()["flat-map0"])
    flights = [simulate(mission, plan, certificate, 0.3, seed=3, duration=1.5, group_size=size)
               for size in (1, 2, 5)]  # fmt: skip
    for flight in flights[1:]:
        np.testing.assert_array_equal(flight.dense_trace.states, flights[0].dense_trace.states)
        np.testing.assert_array_equal(flight.trace.states, flights[0].trace.states)
        assert flight.trace.drone_names == mission.drone_names
        assert flight.mixer_clamps == flights[0].mixer_clamps
    with pytest.raises(ValueError, match="group_size"):
        simulate(mission, plan, certificate, duration=1.0, group_size=0)


def record() -> None:
    """Flies every golden flight and writes the fixture."""
    arrays = {}
    for name, flight in FLIGHTS.items():
        flown = fly(flight)
        arrays.update({f"{name}/{key}": value for key, value in flown.items()})
        counters = {key: value.tolist() for key, value in flown.items() if value.dtype.kind == "i"}
        print(name, counters)
    FIXTURE.parent.mkdir(exist_ok=True)
    np.savez_compressed(FIXTURE, **arrays)
    print(f"wrote {FIXTURE} ({FIXTURE.stat().st_size} bytes)")


if __name__ == "__main__":
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--record", action="store_true", help="(re)write the fixture")
    if parser.parse_args().record:
        record()
