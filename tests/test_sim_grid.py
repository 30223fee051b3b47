"""sim.csv and the dense log share their instants exactly (issue 12): the trace's sample j is
the dense log's sample 5 j, the same number (5 j) * 0.01 s as the flight computer's sample
instant, not j * 0.05 s (3 * 0.05 != 15 * 0.01 in floating point: the sampled log then
forced ~4e-16 s extra steps and, at those samples, held the rotor speeds and commands from
after the loops' update while the dense log held those from before, up to 650 rad/s apart).
"""

from __future__ import annotations

import numpy as np
import pytest

from drake_codesign.control.certificate import Certificate, shipped_certificates
from drake_codesign.mission import fbl_reach_avoid
from drake_codesign.sim import log_period, simulate
from drake_codesign.systems.parameters import ControlTiming
from drake_codesign.systems.reference import rest_to_rest_min_snap
from drake_codesign.trace import read_trace, write_trace

STRIDE = 5  # 0.05 s mission samples / 0.01 s control period
OFF_GRID = [j for j in range(61) if j * 0.05 != (STRIDE * j) * 0.01]


@pytest.fixture(scope="module")
def flown():
    mission = fbl_reach_avoid(2)
    tour = np.array([[0, 0, 0], [0.6, 0, 0], [0.6, 0.6, -0.3], [0, 0.6, -0.3]])
    plan = {d.name: rest_to_rest_min_snap(d.start + tour, 1.0) for d in mission.drones}
    certificate = Certificate.load(shipped_certificates()["flat-rate-map0-calm-100hz"])
    return simulate(mission, plan, certificate, 0.3, seed=2, duration=3.0)


def test_the_dense_log_is_on_the_flight_computers_sample_instants(flown):
    timing = ControlTiming()
    assert log_period(0.05, timing) == timing.attitude_period
    m = flown.dense_trace.n_samples
    np.testing.assert_array_equal(flown.dense_trace.t, timing.attitude_period * np.arange(m))
    np.testing.assert_array_equal(flown.trace.t, flown.dense_trace.t[::STRIDE])
    assert len(OFF_GRID) == 12 and flown.trace.t[3] == 15 * 0.01 != 3 * 0.05


def test_sim_csv_agrees_with_the_dense_log_at_every_shared_instant(flown, tmp_path):
    write_trace(tmp_path / "sim.csv", flown.trace)
    write_trace(tmp_path / "sim_dense.csv", flown.dense_trace)
    sampled, dense = read_trace(tmp_path / "sim.csv"), read_trace(tmp_path / "sim_dense.csv")
    np.testing.assert_array_equal(sampled.t, dense.t[::STRIDE])
    np.testing.assert_array_equal(sampled.states[:, :, 0:6], dense.states[:, ::STRIDE, 0:6])
    rotors = [k for k in dense.extra if ".w" in k]
    assert len(rotors) == 8 and set(dense.extra) <= set(sampled.extra)
    for key, column in dense.extra.items():  # attitude and rotor speeds, every sample
        np.testing.assert_array_equal(sampled.extra[key], column[::STRIDE], err_msg=key)
    # the rotor speeds change at the loops' updates (the comparison is not of constants)
    for key in rotors:
        assert np.ptp(dense.extra[key][OFF_GRID[0] * STRIDE :]) > 1.0
    # the errors and V at the trace's samples are the dense log's there, too
    for name in flown.trace.drone_names:
        np.testing.assert_array_equal(
            flown.tracking_error[name], flown.dense_tracking_error[name][::STRIDE]
        )
