"""The compiled flight-computer law (numba kernels) equals the Python law bit for bit.

At seeded random plant states, references and held commands, for a shipped certificate of
every mode that flies (paper, improved, flat: the 8-state law, attitude loop and mixer;
flat-rate: the rate law and mixer), with samples that clip the command, clamp the rotors and
take the mixer's bisection; and a whole flight with the kernels equals the one with the
Python law.
"""

from __future__ import annotations

import math
import subprocess
import sys

import numpy as np
import pytest

from drake_codesign.control.certificate import Certificate, shipped_certificates
from drake_codesign.control.modes import MODES
from drake_codesign.mission import fbl_reach_avoid
from drake_codesign.sim import compiled_law_pays, simulate
from drake_codesign.systems import compiled_law, mixer
from drake_codesign.systems.attitude_loop import RateLaw, attitude_wrench
from drake_codesign.systems.flight_computer import HELD_ROWS, HELD_SIZE, compiles
from drake_codesign.systems.mixer import mix
from drake_codesign.systems.parameters import (
    AttitudeLoopGains,
    ControlTiming,
    QuadrotorParameters,
)
from drake_codesign.systems.quadrotor import FULL_TO_IDEAL
from drake_codesign.systems.reference import rest_to_rest_min_jerk, rest_to_rest_min_snap
from drake_codesign.systems.rigid_body import drake_rotor_inputs
from drake_codesign.systems.tracking_controller import ClippedController

PARAMETERS = QuadrotorParameters()
GAINS = AttitudeLoopGains()
SAMPLES = 3000
CERTIFICATES = ("paper", "improved-map0-calm", "flat-map0", "flat-rate-map0-calm")
"""One shipped certificate of each mode that flies."""


def load(name: str) -> Certificate:
    return Certificate.load(shipped_certificates()[name])


def random_inputs(rng, rigid_body: bool):
    """A plant state (12,), reference (12,), snap (3,) and held group (HELD_SIZE,): at hover,
    near it, far (clipping) or tumbling fast (rotor clamps)."""
    scale = rng.choice([1e-4, 0.05, 1.0, 4.0])
    state = rng.normal(size=12) * scale
    state[3:5] = np.clip(state[3:5], -1.2, 1.2)  # roll and pitch away from the ZYX singularity
    reference = rng.normal(size=12) * min(scale, 1.0)
    if not rigid_body:  # a planned acceleration the 8-state variables are defined at
        reference[8] = rng.uniform(-5.0, 5.0)
    held = np.concatenate([
        [rng.uniform(0.0, 12.0)], rng.normal(size=2) * rng.choice([0.1, 3.0]),
        rng.uniform(0.0, 1000.0, 8), rng.integers(0, 5, 2),
    ])  # fmt: skip
    return state, reference, rng.normal(size=3) * 10.0, held


def python_sample(law, state, reference, held):
    """FlightComputer._sample's arithmetic on Python floats: the held group after the sample."""
    speeds, clamped = mix(
        attitude_wrench(state.tolist(), held[0:3].tolist(), PARAMETERS, GAINS), PARAMETERS
    )
    command, clipped = law(state[list(FULL_TO_IDEAL)].tolist(), reference.tolist())
    expected = held.copy()
    expected[0:11] = command + speeds + drake_rotor_inputs(speeds)
    expected[11] += clipped
    expected[12] += clamped
    return expected, clipped, clamped


def python_rate_sample(law, state, reference, snap, held):
    """FlightComputer._sample_rate_law's arithmetic on Python floats."""
    feedback, clipped, wrench = law(state.tolist(), reference.tolist(), snap.tolist())
    speeds, clamped = mix(wrench, PARAMETERS)
    expected = held.copy()
    expected[0:11] = feedback + speeds + drake_rotor_inputs(speeds)
    expected[11] += clipped
    expected[12] += clamped
    return expected, clipped, clamped


def assert_same_bits(got: np.ndarray, expected: np.ndarray) -> None:
    """Equal as IEEE doubles, NaN for NaN and the sign of zero included."""
    assert got.tobytes() == expected.tobytes(), (got, expected)


@pytest.mark.parametrize("name", CERTIFICATES)
def test_kernel_sample_is_the_python_sample(name):
    certificate = load(name)
    rigid_body = MODES[certificate.mode].rigid_body
    arrays = compiled_law.law_arrays(certificate, PARAMETERS, GAINS)
    law = RateLaw(certificate, PARAMETERS) if rigid_body else ClippedController(certificate)
    rng = np.random.default_rng(11)
    clips = clamps = 0
    for _ in range(SAMPLES):
        state, reference, snap, held = random_inputs(rng, rigid_body)
        got = held.copy()
        if rigid_body:
            expected, clipped, clamped = python_rate_sample(law, state, reference, snap, held)
            compiled_law.sample_rate_law(
                state, reference, snap, got, arrays.factors, arrays.coefficients, arrays.constants
            )
        else:
            expected, clipped, clamped = python_sample(law, state, reference, held)
            compiled_law.sample(
                state, reference, got, arrays.factors, arrays.coefficients, arrays.constants,
                arrays.n_variables,
            )  # fmt: skip
        assert_same_bits(got, expected)
        clips += clipped
        clamps += clamped
    assert 0 < clips < SAMPLES and 0 < clamps < SAMPLES  # both branches of both, exercised


@pytest.mark.parametrize("name", ["paper", "flat-map0"])
def test_two_rate_kernels_are_the_python_samples(name):
    """The outer sample (counted or, at initialization, not) and the inner one on their own."""
    certificate = load(name)
    arrays = compiled_law.law_arrays(certificate, PARAMETERS, GAINS)
    law = ClippedController(certificate)
    rng = np.random.default_rng(12)
    for _ in range(500):
        state, reference, _, held = random_inputs(rng, False)
        command, clipped = law(state[list(FULL_TO_IDEAL)].tolist(), reference.tolist())
        for count in (False, True):
            expected = held.copy()
            expected[0:3] = command
            expected[11] += clipped and count
            got = held.copy()
            compiled_law.sample_command(
                state, reference, got, arrays.factors, arrays.coefficients, arrays.constants,
                arrays.n_variables, count,
            )  # fmt: skip
            assert_same_bits(got, expected)
        held_command = rng.normal(size=3) * 2.0
        speeds, clamped = mix(
            attitude_wrench(state.tolist(), held_command.tolist(), PARAMETERS, GAINS), PARAMETERS
        )
        expected = held.copy()
        expected[3:11] = speeds + drake_rotor_inputs(speeds)
        expected[12] += clamped
        got = held.copy()
        compiled_law.sample_speeds(state, held_command, got, arrays.constants)
        assert_same_bits(got, expected)


def test_kernel_mixer_is_the_python_mixer_in_every_branch():
    """Random wrenches: no clamp, thrust clipped, roll/pitch scaled, the yaw bisection."""
    constants = compiled_law.law_arrays(load("paper"), PARAMETERS, GAINS).constants
    limit = PARAMETERS.max_rotor_speed**2
    rng = np.random.default_rng(13)
    branches = {"inside": 0, "clamped": 0, "bisection": 0}
    for _ in range(5000):
        wrench = rng.normal(size=4) * [10.0, 20.0, 20.0, 1.0] * rng.choice([0.01, 1.0, 10.0])
        wrench[0] = abs(wrench[0]) if rng.random() < 0.9 else wrench[0]
        speeds, clamped = mix(wrench.tolist(), PARAMETERS)
        got = compiled_law._mix(*wrench.tolist(), constants)
        assert_same_bits(np.array(got[:4]), np.array(speeds))
        assert got[4] == clamped
        exact = mixer.squared_rotor_speeds(wrench.tolist(), PARAMETERS)
        if all(0.0 <= s <= limit for s in exact):
            branches["inside"] += 1
            continue
        branches["clamped"] += clamped
        thrust = min(max(wrench[0], 0.0), 4.0 * PARAMETERS.thrust_coefficient * limit)
        base = 0.25 * (thrust / PARAMETERS.thrust_coefficient)
        tilt = mixer.squared_rotor_speeds((0.0, wrench[1], wrench[2], 0.0), PARAMETERS)
        yaw = mixer.squared_rotor_speeds((0.0, 0.0, 0.0, wrench[3]), PARAMETERS)
        branches["bisection"] += mixer._largest_yaw_scale(base, tilt, yaw, 1.0, limit) is None
    assert min(branches.values()) > 50, branches


def test_hypot_is_pythons():
    """CPython computes math.hypot itself (the C library's hypot differs in the last bit for
    about 1 in 1000 pairs): the kernels' hypot is CPython's algorithm, bit for bit."""
    rng = np.random.default_rng(14)
    pairs = rng.normal(size=(20000, 2)) * 10.0 ** rng.integers(-6, 6, (20000, 2))
    special = [(0.0, 0.0), (-0.0, 3.0), (5e-324, 1e-310), (1e300, 1e300), (9.81, 1e-9)]
    for x, y in [*pairs.tolist(), *special]:
        assert compiled_law._hypot(x, y) == math.hypot(x, y), (x, y)


def test_the_constants_are_the_python_laws():
    assert compiled_law._CLAMP_TOLERANCE == mixer.CLAMP_TOLERANCE
    assert all(compiles(load(name)) for name in CERTIFICATES)  # every mode that flies


def test_the_fleet_flies_the_compiled_law_when_it_pays():
    timing = ControlTiming()
    assert compiled_law_pays(16, 70.0, timing)  # 112k UAV-steps
    one_short_flight = subprocess.run(
        [sys.executable, "-c", "import sys; from drake_codesign.sim import compiled_law_pays;"
         "from drake_codesign.systems.parameters import ControlTiming as T;"
         "print(compiled_law_pays(2, 20.0, T()), 'numba' in sys.modules)"],
        capture_output=True, text=True, check=True,
    )  # fmt: skip
    assert one_short_flight.stdout.split() == ["False", "False"]


def fly(name: str, python_law: bool, law: str | None = None):
    certificate = load(name)
    mission = fbl_reach_avoid(2)
    spline = rest_to_rest_min_snap if MODES[certificate.mode].needs_snap else rest_to_rest_min_jerk
    tour = np.array([[0, 0, 0], [0.6, 0, 0], [0.6, 0.6, -0.3]])
    plan = {d.name: spline(d.start + tour, 2.0) for d in mission.drones}
    law = law or ("python" if python_law else "compiled")
    return simulate(mission, plan, certificate, 0.3, seed=3, duration=3.0, law=law)


@pytest.mark.parametrize("name", CERTIFICATES)
def test_a_flight_with_the_kernels_is_the_flight_with_the_python_law(name):
    compiled, python = fly(name, python_law=False), fly(name, python_law=True)
    assert compiled.trace.states.tobytes() == python.trace.states.tobytes()
    for column, values in python.trace.extra.items():
        assert compiled.trace.extra[column].tobytes() == values.tobytes(), column
    for drone, commands in python.commands.items():
        assert compiled.commands[drone].tobytes() == commands.tobytes()
    assert compiled.saturation_events == python.saturation_events
    assert compiled.mixer_clamps == python.mixer_clamps


def test_the_kernels_write_the_held_groups_rows():
    rows = {name: (r.start, r.stop) for name, r in HELD_ROWS.items()}
    law = compiled_law
    assert rows == {
        "command": (law._COMMAND, law._COMMAND + 3),
        "rotor_speeds": (law._SPEEDS, law._SPEEDS + 4),
        "rotor_inputs": (law._INPUTS, law._INPUTS + 4),
        "saturation_events": (law._SATURATIONS, law._SATURATIONS + 1),
        "clamp_events": (law._CLAMPS, law._CLAMPS + 1),
    }
    assert HELD_SIZE == law._CLAMPS + 1


def test_an_unknown_law_is_refused():
    with pytest.raises(ValueError, match="law must be one of auto, compiled, python"):
        fly("paper", python_law=False, law="numba")
