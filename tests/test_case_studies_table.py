"""analysis/case_studies.py's table lines from a report.json: every group against its
bound, and a verdict that names what failed (on committed reports, no flight)."""

from __future__ import annotations

import copy
import json
import runpy
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
REPORTS = ROOT / "docs" / "case_studies"


@pytest.fixture(scope="module")
def script():
    return runpy.run_path(str(ROOT / "analysis" / "case_studies.py"))


def _row(script, report: dict, footnotes: dict | None = None) -> dict[str, str]:
    cells = script["table_row"](report, False, {} if footnotes is None else footnotes)
    return dict(zip(script["COLUMNS"], cells, strict=True))


def test_a_row_shows_the_largest_error_of_every_group_against_its_bound(script):
    report = json.loads((REPORTS / "fbl-multi-mission-flat-rate-map1-calm-100hz.json").read_text())
    row = _row(script, report)
    errors = report["max_tracking_error"].values()
    bounds = report["error_bounds"]
    for column, group in (("pos m", "position"), ("vel m/s", "velocity")):
        assert row[column] == f"{max(e[group] for e in errors):.4f} / {bounds[group]:.4f}"
    assert row["att"].endswith(" ratio")
    assert row["sample V"] == f"{max(report['max_sample_V_ratio'].values()):.3f} / 1.000"
    assert (row["proof"], row["chain"]) == ("proven", "PASS")


def test_a_flight_outside_a_group_fails_and_is_marked(script):
    report = json.loads((REPORTS / "fbl-reach-avoid-flat-map0-wind0.5.json").read_text())
    broken = copy.deepcopy(report)
    drone = next(iter(broken["max_tracking_error"]))
    broken["max_tracking_error"][drone]["attitude"] = 2 * broken["error_bounds"]["attitude"]
    broken["tracking_checks"][drone]["attitude"] = False
    broken["chain"].update(tracking_within_bound=False, holds=False)
    broken["chain"]["links"]["tracking"] = "FAIL"
    footnotes: dict[str, str] = {}
    row = _row(script, broken, footnotes)
    assert row["chain"] == "FAIL (outside the set: attitude)"
    assert row["att"].startswith("**")  # above its bound
    assert row["proof"] == "checked, not proven (a)"
    assert footnotes == {
        "proof for the 8-state model; the rotor-level flight is checked, not proven": "a"
    }
    assert row["sample V"] == "-" and row["yaw rate rad/s"] == "-"


def test_the_verdict_names_a_failed_rotors_link_and_ignores_one_not_checked(script):
    report = json.loads((REPORTS / "fbl-reach-avoid-flat-rate-map0-calm-100hz.json").read_text())
    assert report["chain"]["links"]["rotors"] == "ok"
    clamped = copy.deepcopy(report)
    clamped["chain"].update(rotors_within_limits=False, holds=False)
    clamped["chain"]["links"]["rotors"] = "FAIL"
    assert _row(script, clamped)["chain"] == "FAIL (rotors clamped)"
    eight = json.loads((REPORTS / "reach-avoid-improved-map0-calm.json").read_text())
    assert eight["chain"]["links"]["rotors"] == "not checked" and sum(
        eight["mixer_clamps"].values()
    )
    assert _row(script, eight)["chain"] == "PASS"


def test_the_wind_cell_is_the_declared_bound_in_either_report_format(script):
    """Since issue 12 ``wind.max`` is the flown winds' max and ``wind.bound`` the row's bound;
    older reports kept the bound in ``max``: the row (and --reuse) read the bound."""
    report = json.loads((REPORTS / "fbl-multi-mission-flat-map1-wind0.5.json").read_text())
    assert report["wind"]["max"] < report["wind"]["bound"] == 0.5
    assert _row(script, report)["wind"] == "0.5"
    older = copy.deepcopy(report)
    older["wind"] = {"max": 0.5, "assumed": 0.5, "within_assumption": True}
    assert script["declared_wind"](older) == 0.5 and _row(script, older)["wind"] == "0.5"
