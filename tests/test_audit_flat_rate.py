"""Regression tests from the independent audit of the flat-rate certificates (issue 12).

Each test states a property the flat-rate claim needs; the ones that fail on the audited
code are ``xfail(strict=True)`` with the counterexample, so they turn into failures (to
be un-marked) the day the hole is closed. analysis/audit_flat_rate.py is the audit.
"""

from __future__ import annotations

import importlib.util
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from drake_codesign.control.certificate import Certificate, shipped_certificates
from drake_codesign.errors import InputError
from drake_codesign.mission import Limits, load_mission
from drake_codesign.pipeline import mission_certificate

ROOT = Path(__file__).resolve().parents[1]
MISSIONS = ROOT / "drake_codesign" / "missions"


def test_min_jerk_plan_is_never_flown_with_a_flat_rate_certificate(tmp_path):
    text = (MISSIONS / "fbl-reach-avoid.yaml").read_text()
    assert "spline: min-snap" in text and "snap: 40.0" in text
    path = tmp_path / "min-jerk-with-snap.yaml"
    path.write_text(text.replace("spline: min-snap", "spline: min-jerk"))
    mission = load_mission(str(path))
    assert mission.planner.spline == "min-jerk"
    for wind in (0.0, 0.5):
        try:
            _, certificate = mission_certificate(mission, wind=wind)
        except Exception:  # refusing the mission is a fix too
            continue
        assert certificate.mode != "flat-rate"
    _, certificate = mission_certificate(load_mission(str(MISSIONS / "fbl-reach-avoid.yaml")))
    assert certificate.mode == "flat-rate"  # the min-snap mission itself keeps it


def _audit_script():
    spec = importlib.util.spec_from_file_location("audit_flat_rate", ROOT / "analysis" /
                                                  "audit_flat_rate.py")  # fmt: skip
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def _fly_counterexample(
    period: float, switch: float = 0.0301, name: str = "flat-rate-map1-calm"
) -> tuple[float, int, int]:
    """The audit's counterexample on flat-rate-map1-calm: a point of the set's boundary
    (block y on its ellipsoid), a reference inside the a/j/s boxes (bang-bang snap switching
    every ``switch`` s, |a| <= 2, |j| <= 5, |s| <= 40, seed 2), calm; the FlightComputer at
    ``period``, RK3 at 1e-9. Returns (max V/eta on a 1 ms log, mixer clamps, feedback clips).
    """
    audit_flat_rate = _audit_script()
    audit = audit_flat_rate.Audit(name)
    e = np.array([0.00071, 0.0084, 3e-05, -0.00113, -0.00528, -0.0001, 0.01208, -0.00049,
                  -0.00188, -0.01945])  # fmt: skip
    e = e / np.sqrt(audit.values(e).max())
    a0, j0 = np.array([-1.999, -1.998, 1.999]), np.array([4.996, -5.0, -4.975])
    rng = np.random.default_rng(2)
    trajectory = audit_flat_rate.bang_bang_reference(audit.box, 1.2, switch, rng, a0, j0)
    a = trajectory.derivative(2).value(0.0)[:, 0]
    j = trajectory.derivative(3).value(0.0)[:, 0]
    start = audit_flat_rate.state_of(e, a, j, 3.127, 0.0095, audit.params.g)
    assert abs(audit.values(audit_flat_rate.errors(start, np.zeros(3), np.zeros(3), a, j,
                                                   audit.params.g)).max() - 1) < 1e-6  # fmt: skip
    peak, clamps, clips, _ = audit_flat_rate.fly(
        audit, start, trajectory, 0.37, period, 1.0, np.random.default_rng(2), "python"
    )
    return peak, clamps, clips


def test_audit_script_smoke(capsys, monkeypatch):
    audit_flat_rate = _audit_script()
    monkeypatch.setattr("sys.argv", ["audit_flat_rate.py", "--certificate", "flat-rate-map0-calm",
                                     "--random", "3", "--climb", "0", "--flights", "1",
                                     "--duration", "0.1", "--residual-points", "5"])  # fmt: skip
    audit_flat_rate.main()
    out = capsys.readouterr().out
    assert "| flat-rate-map0-calm | block x | True |" in out
    assert "| flat-rate-map0-calm | rotor budget | True |" in out
    assert out.count("| flat-rate-map0-calm | 0 |") == 3  # one flight, three stacks


def test_fast_sampled_law_stays_in_its_set_from_the_boundary():
    """The continuous-time claim, approximated by the law at 1 kHz: the set holds."""
    peak, clamps, clips = _fly_counterexample(0.001)
    assert peak <= 1.0 + 1e-6 and clamps == 0 and clips == 0


def test_a_hold_certificate_refuses_the_counterexample_reference():
    """(a) The counterexample's snap jumps every 30.1 ms, off the 10 ms sample grid (one
    0.6 ms after a sample): a certificate that proves the hold (assumptions.hold_period,
    crackle) does not cover it, as a plan of that segment duration or at its crackle."""
    base = Certificate.load(shipped_certificates()["flat-rate-map1-calm"])
    held = replace(base, assumptions=replace(base.assumptions, hold_period=0.01, crackle=280.0))
    limits = Limits(velocity=1.0, acceleration=2.0, jerk=5.0, snap=40.0)
    with pytest.raises(InputError, match="off the 0.01 s sample grid"):
        held.check_covers(limits, spline="min-snap", segment_duration=0.0301, control_period=0.01)
    with pytest.raises(InputError, match="assumptions.crackle|crackle"):
        held.check_covers(limits, spline="min-snap", segment_duration=0.03, control_period=0.01)
    held.check_covers(limits, spline="min-snap", segment_duration=1.0, control_period=0.01)


def test_100_hz_flight_with_snap_jumps_on_the_grid_stays_in_its_set():
    """(b), checked by simulation, not proven: the same boundary point and reference family,
    the snap switching every 30 ms (on the 10 ms grid, constant in between): the 100 Hz
    flight of flat-rate-map1-calm stays in its set (V/eta 1.0 at the start, never above)."""
    peak, clamps, clips = _fly_counterexample(0.01, switch=0.03)
    assert peak <= 1.0 + 1e-9 and clamps == 0 and clips == 0


@pytest.mark.xfail(
    strict=True,
    reason="audit: the 100 Hz sample-and-hold of the flat-rate law is not proven at map1 "
    "(flat-rate-map1-calm has no assumptions.hold_period: the proven allowance of "
    "control/hold_allowance.py has no fixed point at 100 Hz at these limits, the smallest "
    "proven hold at map1 is 2 ms with delta_position 86 mm; the sampled-data certificate of "
    "control/sampled_rate.py proves 10 ms at map0, flat-rate-map0-calm-100hz, 9.9 mm, but "
    "has no solution at map1 with jerk 5 at 10 or 5 ms; with jerk 3.5 it proves 10 ms, "
    "flat-rate-map1-calm-100hz, 38.3 mm). This counterexample's reference "
    "breaks the hold assumption (snap jumps at t = 0.1806 s, 0.6 ms after a sample; a hold "
    "certificate refuses it, test above) and reaches V/eta = 1.291 at t = 0.19 s (zero "
    "clamps, zero clips; at 500 Hz and 1 kHz it stays <= 1); with the snap jumps on the "
    "grid the 100 Hz flight stays <= 1 (test above, checked, not proven). Mechanism: the "
    "law holds the old snap's feed-forward d2rho/dt2 for 9.4 ms, so de10/dt is off by about "
    "80/gamma = 6.8 1/s^2 and e10 moves by 0.063 1/s (a third of its 0.2 1/s bound)",
)
def test_100_hz_law_stays_in_its_set_from_the_boundary():
    peak, _, _ = _fly_counterexample(0.01)
    assert peak <= 1.0 + 1e-9
