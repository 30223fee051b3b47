"""Smoke test of analysis/bench_sim.py (short run, stand-in certificate)."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

from test_sim_support import lqr_certificate

SCRIPT = Path(__file__).resolve().parent.parent / "analysis" / "bench_sim.py"


def test_bench_sim_prints_its_table(tmp_path):
    certificate = tmp_path / "lqr.json"
    lqr_certificate().save(certificate)
    completed = subprocess.run(
        [sys.executable, str(SCRIPT), "--controller", str(certificate), "--duration", "1",
         "--repeats", "1", "--sizes", "1", "2"],
        capture_output=True, text=True, timeout=120, check=True,
    )  # fmt: skip
    lines = completed.stdout.splitlines()
    assert "x real time" in lines[1]
    rows = [line.split() for line in lines[2:]]
    assert [row[:2] for row in rows] == [
        ["full", "1"],
        ["full", "2"],
        ["ideal", "1"],
        ["ideal", "2"],
    ]
    # wall s, x real time, (cpu: simulated s per CPU s), vs 1 full
    assert float(rows[0][5]) == 1.0 and all(float(row[3]) > 0 < float(row[4]) for row in rows)


ABLATION = SCRIPT.parent / "ablate_sim.py"


def test_ablate_sim_prints_a_ratio_per_variant(tmp_path):
    certificate = tmp_path / "lqr.json"
    lqr_certificate().save(certificate)
    completed = subprocess.run(
        [sys.executable, str(ABLATION), "--controller", str(certificate), "--duration", "0.5",
         "--repeats", "1", "--sizes", "1", "2", "--wind", "0.3"],
        capture_output=True, text=True, timeout=120, check=True,
    )  # fmt: skip
    lines = completed.stdout.splitlines()
    assert lines[1].split()[-4:] == ["python-law/base", "free-law/base", "no-logs/base",
                                     "calm/base"]  # fmt: skip
    rows = [line.split() for line in lines[2:]]
    assert [row[0] for row in rows] == ["1", "2"]
    assert all(len(row) == 7 and all(float(v) > 0 for v in row[1:]) for row in rows)
