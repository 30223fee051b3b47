"""Headless smoke runs of the walkthrough notebooks (exported scripts) and analysis scripts."""

from __future__ import annotations

import os
import re
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
NOTEBOOKS = sorted((ROOT / "notebooks_export").glob("*.py"))


def _run(arguments: list[str], tmp_path: Path, timeout: float = 600) -> str:
    environment = {**os.environ, "MPLBACKEND": "Agg", "NOTEBOOK_OUT": str(tmp_path)}
    completed = subprocess.run(
        [sys.executable, *arguments],
        cwd=tmp_path,
        env=environment,
        capture_output=True,
        text=True,
        timeout=timeout,
    )
    assert completed.returncode == 0, completed.stderr[-3000:]
    return completed.stdout


@pytest.mark.parametrize("notebook", NOTEBOOKS, ids=[p.stem for p in NOTEBOOKS])
def test_notebook_script_runs(notebook, tmp_path):
    output = _run([str(notebook)], tmp_path)
    assert "chain holds: True" in output or "guarantee chain holds: True" in output
    assert list(tmp_path.glob("*.png"))


def test_case_studies_script_runs_one_row_and_writes_its_markdown(tmp_path):
    """One row (the certificate run picks for calm fbl-reach-avoid), its markdown table and
    legend; a second pass with --reuse reads the row's report.json instead of flying."""
    table = tmp_path / "table.md"
    arguments = [str(ROOT / "analysis" / "case_studies.py"), "--rows", "fbl-reach-avoid:auto:0",
                 "--no-html", "--out", str(tmp_path / "out"), "--markdown", str(table)]  # fmt: skip
    _run(arguments, tmp_path)
    lines = table.read_text().splitlines()
    assert lines[0].startswith("| mission | certificate | proof | wind |")
    rows = [line for line in lines[2:] if line.startswith("| ")]
    assert len(rows) == 1

    def cells(line: str) -> list[str]:
        return [cell.strip() for cell in line.strip().strip("|").split("|")]

    row = dict(zip(cells(lines[0]), cells(rows[0]), strict=True))
    assert row["certificate"] == "flat-rate-map0-calm-100hz (auto)"
    assert (row["proof"], row["chain"], row["clamps"], row["sat"]) == ("proven", "PASS", "0", "0")
    flown, bound = (float(x) for x in row["pos cont m"].split(" / "))
    assert 0 < flown <= bound
    assert "One row per (mission, certificate, wind)" in table.read_text()
    report = tmp_path / "out" / "fbl-reach-avoid-flat-rate-map0-calm-100hz" / "report.json"
    written = report.stat().st_mtime_ns
    _run([*arguments, "--reuse"], tmp_path)
    assert report.stat().st_mtime_ns == written and table.read_text().splitlines() == lines


def test_hold_allowance_table_runs(tmp_path):
    output = _run(
        [str(ROOT / "analysis" / "hold_allowance_table.py"), "--preset", "flat-rate-map0-calm",
         "--holds", "0.05", "--radii", "20", "--no-continuous"],
        tmp_path,
    )  # fmt: skip
    assert "| flat-rate-map0-calm | 0.05 | 20 | no certificate: axis x" in output


def test_wind_flat_rate_script_runs(tmp_path):
    output = _run(
        [str(ROOT / "analysis" / "wind_flat_rate.py"), "--preset", "flat-rate-map0-calm-100hz",
         "--only", "as is", "--set", "thrust_leak=tilt", "in_between_bound=triangle"],
        tmp_path,
    )  # fmt: skip
    assert "R 133 1/s^3" in output and "x extents: position 0.0099 m" in output


@pytest.mark.slow
def test_wind_rate_flat_rate_script_runs(tmp_path):
    """A constant, gain-exact wind 0.5 at map0 (the one relaxation that is feasible): the
    slack program finds an ellipsoid, the validated set bounds the position by 45.8 mm,
    32.1 mm of it the equilibrium offset G1 W (docs/DESIGN.md)."""
    output = _run(
        [str(ROOT / "analysis" / "wind_rate_flat_rate.py"), "--wind", "0.5",
         "--set", "thrust_deviation=0.36", "--only", "R = 0, exact gain", "--validate"],
        tmp_path,
    )  # fmt: skip
    assert "R 1.5 m/s^3" in output and "offset G1 W = 0.0321 m" in output
    assert "R = 0, exact gain  sigma 0.000" in output
    assert "validated: position 0.0458 m" in output


@pytest.mark.slow
def test_integral_flat_rate_script_runs(tmp_path):
    """The integral blocks at map0 wind 0.1 (poles all at -4): the equilibrium has no
    position offset (G W starts with 0.0) and the slack program finds an ellipsoid; at
    wind 0.5 the same gains do not (docs/DESIGN.md, "Integral action")."""
    script = str(ROOT / "analysis" / "integral_flat_rate.py")
    poles = ["--poles", "4", "1", "4", "1", "4", "--only", "as is"]
    output = _run(
        [script, "--wind", "0.1", "--set", "thrust_deviation=0.16", *poles], tmp_path
    )  # fmt: skip
    assert "R 0.3 " in output and re.search(r"G W \[-?0\.0, ", output)
    assert "as is              sigma 0.000" in output
    output = _run([script, "--set", "thrust_deviation=0.36", *poles], tmp_path)
    sigma = float(re.search(r"as is +sigma ([0-9.]+)", output).group(1))
    assert sigma > 10.0  # 28.0 measured: no ellipsoid of this program at wind 0.5


@pytest.mark.slow
def test_wind_levers_flat_rate_script_runs(tmp_path):
    """The two levers at map0 wind 0.5 (docs/DESIGN.md, "Two more levers"): the yaw
    what-if with f = sqrt 2 is the shipped budget (V 5.68), the yaw hold's cap is far
    below the coupling it would have to beat, and from the wind-rate search's best poles
    one alternation round leaves sigma near 2.07 (no ellipsoid of this program)."""
    output = _run(
        [str(ROOT / "analysis" / "wind_levers_flat_rate.py"), "--set", "angle_limit=0.15",
         "thrust_deviation=0.36", "--yaw-factor", str(2**0.5), "--rounds", "1"],
        tmp_path,
    )  # fmt: skip
    assert "0: 1.000" in output and "Omega 0.01 rad/s" in output
    assert "V 5.68," in output and "K step (feedback)" in output
    sigma = float(re.search(r"best: sigma ([0-9.]+)", output).group(1))
    assert 2.0 < sigma < 2.2  # 2.075 measured
