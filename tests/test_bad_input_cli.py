"""Bad input found by a fresh-eyes fuzz of the command line (one line, exit 2, no traceback;
nothing already written lost), and the verify verdicts of certificates whose numbers broke
its arithmetic. Each case was a traceback, a wrong exit code or a misleading message."""

from __future__ import annotations

import hashlib
import json
import os
import subprocess
import sys
import textwrap
from pathlib import Path

import numpy as np
import pytest

from drake_codesign.cli import verify as verify_command
from drake_codesign.cli.main import _interrupted, main
from drake_codesign.control.certificate import shipped_certificates
from drake_codesign.control.verify import VerifyOptions, verify_certificate
from drake_codesign.mission import builtin_missions

TRACE = str(builtin_missions()["reach-avoid"].parent / "examples" / "reach-avoid.csv")

MISSION = textwrap.dedent("""\
    drones:
      uav1: {start: [0, 0, 1]}
      uav2: {start: [3, 3, 1]}
    regions:
      goal: {lower: [1, 1, 0], upper: [2, 2, 2]}
    spec: eventually[0,3] (uav1 in goal)
    """)


def _error(capsys, argv: list[str]) -> str:
    """Runs the CLI, asserts exit 2 and one stderr line (a spec error's caret lines
    aside), returns that line."""
    capsys.readouterr()
    assert main(argv) == 2
    captured = capsys.readouterr()
    assert captured.out == ""
    lines = captured.err.splitlines()
    assert lines and lines[0].startswith("error: "), captured.err
    assert len(lines) == 1, captured.err
    return lines[0]


def _edit(old: str, new: str) -> str:
    assert old in MISSION
    return MISSION.replace(old, new)


BAD_MISSIONS = [
    # was "trace:spec: ..." from inside the planner, naming no file
    (
        _edit("eventually[0,3]", "eventually[0.01,0.02]"),
        "m.yaml:spec: interval [0.01, 0.02] holds no sample at sample period 0.05 s "
        "(planner.sample_period) (line 6)",
    ),
    # were several lines (PyYAML's own message with its mark)
    (
        MISSION + "horizon: !!python/object:os.system ls\n",
        "m.yaml:horizon: bad value: could not determine a constructor for the tag "
        "'tag:yaml.org,2002:python/object:os.system' (line 7)",
    ),
    (
        _edit("  uav2:", "  !!python/name:os.system :"),
        "m.yaml:drones: bad value: could not determine a constructor",
    ),
    (MISSION + "horizon: 3\0\n", "m.yaml:line 7: not valid YAML: character #x0000"),
    # YAML 1.1 reads a bare off/no as false: say so
    (
        MISSION + "name: off\n",
        "m.yaml:name: expected a non-empty text, got false (YAML reads a bare yes, no, on, off",
    ),
    (_edit("  uav2:", "  no:"), "m.yaml:drones: keys must be names, got false (YAML reads"),
]


@pytest.mark.parametrize(("text", "expected"), BAD_MISSIONS)
def test_bad_mission_files_are_one_line(tmp_path, capsys, text, expected):
    path = tmp_path / "m.yaml"
    path.write_text(text)
    line = _error(capsys, ["check", "--mission", str(path), "--trace", TRACE])
    assert line.startswith(f"error: {tmp_path}/")
    assert expected in line.replace(f"{tmp_path}/", ""), line


def test_a_folder_given_as_a_mission_is_named_a_folder(tmp_path, capsys):
    line = _error(capsys, ["plan", str(tmp_path), "--delta", "0"])
    assert line == f"error: {tmp_path}: is a folder, expected a mission YAML file"


def test_an_off_grid_interval_is_refused_before_plan_writes(tmp_path, capsys):
    path = tmp_path / "m.yaml"
    path.write_text(_edit("eventually[0,3]", "eventually[0.01,0.02]"))
    out = tmp_path / "out"
    line = _error(capsys, ["plan", str(path), "--delta", "0", "--out", str(out)])
    assert "m.yaml:spec: interval [0.01, 0.02]" in line
    assert not out.exists()


def _certificate(tmp_path, name: str, edit) -> str:
    data = json.loads(shipped_certificates()[name].read_text())
    edit(data)
    path = tmp_path / "c.json"
    path.write_text(json.dumps(data))
    return str(path)


def _set(path: str, value):
    def edit(data):
        keys = path.split(".")
        node = data
        for key in keys[:-1]:
            node = node[key] if isinstance(node, dict) else node[int(key)]
        last = int(keys[-1]) if isinstance(node, list) else keys[-1]
        if value is _DELETE:
            del node[last]
        else:
            node[last] = value

    return edit


_DELETE = object()

BAD_CERTIFICATES = [
    # improved/flat modes feed the jerk forward: no bound made check_covers accept any
    # jerk while verify sampled jerk 0 (then crashed in its optimizer)
    ("improved-map0-calm", "assumptions.jerk", None, "assumptions.jerk: missing: mode improved"),
    ("flat-map0", "assumptions.jerk", _DELETE, "assumptions.jerk: missing: mode flat"),
    # an empty V was an IndexError in verify
    ("paper", "V", [], "V: a polynomial with no terms"),
    ("flat-rate-map0-calm-100hz", "V.max.0", [], "V.max[0]: a polynomial with no terms"),
]


@pytest.mark.parametrize(("name", "key", "value", "expected"), BAD_CERTIFICATES)
def test_bad_certificates_are_one_line_exit_2(tmp_path, capsys, name, key, value, expected):
    path = _certificate(tmp_path, name, _set(key, value))
    for argv in (["verify", path], ["plan", "fbl-reach-avoid", "--controller", path]):
        line = _error(capsys, argv)
        assert line.startswith(f"error: {path}:{expected}"), line


@pytest.fixture
def quick_verify(monkeypatch):
    """verify with fewer samples (the verdicts here do not depend on the sample count)."""
    quick = VerifyOptions(n_boundary=500, n_interior=300, n_adversarial=8, n_optimized=2)
    monkeypatch.setattr(
        verify_command,
        "verify_certificate",
        lambda certificate, **kwargs: verify_certificate(certificate, quick, **kwargs),
    )


@pytest.mark.parametrize("key", ["assumptions.jerk", "assumptions.acceleration"])
def test_a_zero_reference_bound_verifies_without_a_traceback(tmp_path, capsys, quick_verify, key):
    """A zero bound fixes the optimizer's reference variables, which scipy then dropped from
    the points handed to the batched gradient (a broadcast ValueError). A certificate for a
    smaller box than its proof's is a weaker, still true, claim."""
    path = _certificate(tmp_path, "improved-map0-calm", _set(key, 0.0))
    assert main(["-q", "verify", path]) == 0
    assert capsys.readouterr().out.splitlines()[-1].startswith("verified")


@pytest.mark.parametrize(
    ("key", "value"),
    [("eta", 1e308), ("assumptions.acceleration", 1e308), ("assumptions.wind", 1e308)],
)
def test_numbers_that_break_a_check_are_not_verified(tmp_path, capsys, quick_verify, key, value):
    """Were tracebacks (LinAlgError, OverflowError): now NOT VERIFIED, exit 1, never 0."""
    path = _certificate(tmp_path, "flat-rate-map0-calm-100hz", _set(key, value))
    assert main(["-q", "verify", path]) == 1
    out = capsys.readouterr().out
    assert out.splitlines()[-1].startswith("NOT VERIFIED (a check could not be evaluated: ")


def test_verify_takes_a_shipped_name_as_every_cert_argument_does(capsys, quick_verify):
    assert main(["-q", "verify", "paper"]) == 0
    assert capsys.readouterr().out.startswith("paper: mode paper")
    line = _error(capsys, ["verify", "no-such-certificate"])
    assert line.startswith("error: CERT: 'no-such-certificate' is neither a certificate file")


@pytest.mark.parametrize(
    ("argv", "option"),
    [
        (["run", "fbl-reach-avoid", "--out", ""], "--out"),  # was the default folder
        (["plan", "fbl-reach-avoid", "--out", ""], "--out"),
        (["run", "fbl-reach-avoid", "--controller", ""], "--controller"),  # was the default
        (["verify", ""], "CERT"),  # was "'.': cannot read certificate: Is a directory"
        (["plan", ""], "MISSION"),
        (["check", "--mission", "reach-avoid", "--trace", ""], "--trace"),
        (["synthesize", "--out", ""], "--out"),
        (["campaign", ""], "FILE"),
    ],
)
def test_empty_arguments_are_refused(capsys, argv, option):
    assert _error(capsys, argv) == f"error: {option}: empty, expected a path or a name"


@pytest.mark.parametrize("command", ["run", "plan", "campaign"])
def test_an_output_folder_below_a_file_names_the_file(tmp_path, capsys, monkeypatch, command):
    """Was "cannot write the output folder: File exists" (run) or "Not a directory"."""
    monkeypatch.chdir(tmp_path)
    (tmp_path / "notes.txt").write_text("mine")
    (tmp_path / "c.yaml").write_text("missions: [fbl-reach-avoid]\n")
    target = "c.yaml" if command == "campaign" else "fbl-reach-avoid"
    line = _error(capsys, [command, target, "--out", "notes.txt/out"])
    assert line == "error: notes.txt/out: 'notes.txt' is a file, not a folder"
    assert (tmp_path / "notes.txt").read_text() == "mine"


def _digests(folder) -> dict[str, str]:
    return {p.name: hashlib.sha256(p.read_bytes()).hexdigest() for p in folder.iterdir()}


def test_a_run_failing_mid_way_leaves_the_earlier_outputs_as_they_were(tmp_path, capsys):
    out = tmp_path / "out"
    assert main(["-q", "run", "fbl-reach-avoid", "--no-html", "--out", str(out)]) == 0
    before = _digests(out)
    far = tmp_path / "far.yaml"  # loads, then the planner finds no waypoint within limits
    far.write_text(
        builtin_missions()["fbl-reach-avoid"]
        .read_text()
        .replace("workspace: {lower: [-2.0, -2.0, 0.45], upper: [2.0, 2.0, 2.0]}", "")
        .replace("uav2: {start: [1.25, -1.25, 1.75]}", "uav2: {start: [1.0e+20, -1.25, 1.75]}")
    )
    line = _error(capsys, ["-q", "run", str(far), "--controller", "flat-rate-map0-calm-100hz",
                           "--out", str(out)])  # fmt: skip
    assert "no waypoints meet the kinematic limits" in line
    assert _digests(out) == before
    assert [p.name for p in tmp_path.iterdir() if ".partial-" in p.name] == []


def test_a_ctrl_c_inside_drake_or_an_import_is_interrupted_not_a_traceback(capsys, monkeypatch):
    """A Ctrl-C in SNOPT's Python cost came back as pydrake's RuntimeError naming it, one in
    ``import pydrake`` as "ImportError: initialization failed" caused by it: both were
    tracebacks with exit 1."""
    from drake_codesign.cli import missions

    snopt = RuntimeError("Exception while evaluating SNOPT costs: 'KeyboardInterrupt: ...'")
    try:
        raise ImportError("initialization failed") from KeyboardInterrupt()
    except ImportError as error:
        cut_short = error
    for error in (snopt, cut_short):
        assert _interrupted(error)

        def interrupted(args, error=error):
            raise error

        monkeypatch.setattr(missions, "run", interrupted)
        assert main(["missions"]) == 130
        assert capsys.readouterr().err == "error: interrupted\n"
    other = RuntimeError("a bug")
    assert not _interrupted(other)
    monkeypatch.setattr(missions, "run", lambda args: (_ for _ in ()).throw(other))
    with pytest.raises(RuntimeError, match="a bug"):
        main(["missions"])


def _run_module(folder: Path, source: str, *args: str) -> subprocess.CompletedProcess:
    """Runs ``source`` as ``python -m`` of a module in ``folder`` (this checkout importable)."""
    (folder / "cli_under_test.py").write_text(source)
    repo = str(Path(__file__).resolve().parents[1])
    environment = dict(os.environ, PYTHONPATH=os.pathsep.join([repo, str(folder)]))
    return subprocess.run(
        [sys.executable, "-m", "cli_under_test", *args],
        env=environment,
        capture_output=True,
        text=True,
        timeout=120,
    )


_SIGNAL_IN_EXEC = """
import sys
from drake_codesign.cli import main as cli, missions

def run(args):  # the SIGINT arrives inside code run from a string, as a dataclass's methods
    exec("import os, signal\\nos.kill(os.getpid(), signal.SIGINT)\\nwhile True: pass")

missions.run = run
if __name__ == "__main__":
    sys.exit(cli.main(["missions"]))
"""


def test_a_sigint_inside_exec_exits_130_under_python_m(tmp_path):
    """``python -m`` ended killed by SIGINT (-2) after printing "error: interrupted": the
    caught KeyboardInterrupt had set CPython's unhandled-interrupt flag inside exec."""
    completed = _run_module(tmp_path, _SIGNAL_IN_EXEC)
    assert (completed.returncode, completed.stderr) == (130, "error: interrupted\n")


_SIGNAL_IN_TEARDOWN = """
import os, signal, sys, time
from drake_codesign.cli import main as cli

class SignalsInTeardown:
    def __del__(self):  # runs as the interpreter tears this module down, after main
        os.kill(os.getpid(), signal.SIGINT)
        time.sleep(0.2)

keeper = SignalsInTeardown()
if __name__ == "__main__":
    sys.exit(getattr(cli, sys.argv[1])(["missions"]))
"""


@pytest.mark.parametrize(("entry", "returncode"), [("main", -2), ("console", 0)])
def test_a_sigint_after_the_command_keeps_its_exit_code(tmp_path, entry, returncode):
    """A Ctrl-C during the interpreter's teardown killed the process by SIGINT (-2), the
    console script's old behaviour (it called ``main``); ``console`` exits with main's code."""
    completed = _run_module(tmp_path, _SIGNAL_IN_TEARDOWN, entry)
    assert completed.returncode == returncode


@pytest.mark.parametrize(
    ("lower", "upper"),
    [([0, 0, 1], [1000, 1e-6, 2]), ([-2, -2, 0.45], [1e20, 2, 2])],
)
def test_a_thin_or_huge_workspace_keeps_the_route_grid_small(lower, upper):
    """Were 16 GB and minutes (1 um thin workspace) or a 1.6 PiB MemoryError (a start at
    1e20 m stretching the default workspace) before any planning."""
    from drake_codesign.planning.routes import MAX_CELLS, RouteMap

    grid = RouteMap(np.array(lower, dtype=float), np.array(upper, dtype=float))
    assert len(grid.centres) <= 8 * MAX_CELLS  # 2 points on each thin axis


def test_a_certificate_without_mode_or_with_renamed_variables_is_refused(tmp_path, capsys):
    """No ``mode`` means the paper's: an improved file without it was a traceback in ``run``
    (an IndexError in the controller), as was a renamed variable."""
    path = _certificate(tmp_path, "improved-map0-calm", _set("mode", _DELETE))
    line = _error(capsys, ["run", "fbl-reach-avoid", "--controller", path])
    assert line.startswith(f"error: {path}:variables: mode paper (no 'mode' key: the paper's)")
    path = _certificate(tmp_path, "flat-map0", _set("variables.0", "x"))
    line = _error(capsys, ["run", "fbl-reach-avoid", "--controller", path])
    assert line.startswith(f"error: {path}:variables: mode flat expects e1, e2")


def test_a_uav_flipping_through_gimbal_lock_fails_the_chain(tmp_path, capsys, monkeypatch):
    """A controller gain of 1e308 flips the UAV: was Drake's gimbal-lock RuntimeError, a
    traceback; now exit 4 naming the UAV, and nothing written. ``run`` refuses such a file
    before planning (verify's checks cannot be evaluated on it: exit 2, one line); the flip
    path is exercised with that re-check bypassed."""
    path = _certificate(tmp_path, "improved-map0-calm", _set("controller.u_y.0.1", 1e308))
    out = tmp_path / "out"
    argv = ["-q", "run", "fbl-reach-avoid", "--no-html", "--controller", path, "--out", str(out)]
    line = _error(capsys, argv)
    assert line.startswith(f"error: {path}: a verify check could not be evaluated")
    assert not out.exists()
    monkeypatch.setattr("drake_codesign.cli.run.refuse_refuted", lambda *args: None)
    assert main(argv) == 4
    err = capsys.readouterr().err
    assert "simulation:uav1 at t=" in err and "flipped" in err and err.count("\n") == 1
    assert not out.exists()


def test_a_robustness_that_overflows_is_refused_not_printed_as_infinity(tmp_path, capsys):
    """Was ``{"robustness": Infinity, ...}`` (not JSON) after a RuntimeWarning, exit 0."""
    rows = "".join(f"{k * 0.5},{(-1) ** k * 1e308},0,1,1,1,1\n" for k in range(20))
    trace = tmp_path / "big.csv"
    trace.write_text("t,uav1.x,uav1.y,uav1.z,uav2.x,uav2.y,uav2.z\n" + rows)
    spec = "always[0,8] dist(uav1, uav2) >= -1e308"
    argv = ["check", "--mission", "reach-avoid", "--trace", str(trace), "--spec", spec, "--json"]
    line = _error(capsys, argv)
    assert line == f"error: {trace}: the robustness overflows a float: its values (or the " + (
        "spec's thresholds) are too large"
    )


def test_a_window_end_beyond_the_sample_cap_is_the_cap_error_not_an_overflow(tmp_path, capsys):
    """The off-grid window check divides window ends by the sample period: before the
    sample cap, a 1e308 s window was an OverflowError traceback."""
    path = tmp_path / "m.yaml"
    path.write_text(_edit("eventually[0,3]", "eventually[0,1e308]"))
    line = _error(capsys, ["check", "--mission", str(path), "--trace", TRACE])
    assert line.endswith("m.yaml:spec: 1e+308 s at a sample period of 0.05 s is more than "
                         "1000000 samples (line 6)")  # fmt: skip
