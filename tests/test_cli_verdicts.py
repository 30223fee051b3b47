"""Truthful verdicts (issues 15 and 12.1): exit codes, the chain's every error group, output
folders owned by their command, certificates by name, and what a user reads on stderr."""

from __future__ import annotations

import functools
import io
import json
import logging
import os
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest

from drake_codesign.cli import run as run_command
from drake_codesign.cli.certificates import resolve_certificate
from drake_codesign.cli.main import configure_logging, main
from drake_codesign.cli.progress import ProgressLine
from drake_codesign.control.certificate import Certificate, shipped_certificates
from drake_codesign.errors import InputError
from drake_codesign.mission import builtin_missions
from drake_codesign.outputs import staged_output
from drake_codesign.pipeline import CodesignResult, DroneOutcome, RunOptions
from drake_codesign.stl import required_margin

# -- issue 12.1: the tracking link checks every group and V <= eta ------------------------


def _outcome(certificate: Certificate, **changes) -> DroneOutcome:
    """A flight at half of every bound (V at half of eta), with ``changes``."""
    fields = {
        "position_error": certificate.delta_position / 2,
        "position_error_bound": certificate.delta_position / 2,
        "velocity_error": certificate.delta_velocity / 2,
        "attitude_error": certificate.delta_attitude / 2,
        "saturation_events": 0,
        "mixer_clamps": 0,
        "max_V_ratio": 0.5,
    }
    return DroneOutcome(**{**fields, **changes})


def _result(certificate: Certificate, outcome: DroneOutcome) -> CodesignResult:
    return CodesignResult(
        mission=None, certificate=certificate, certificate_name="c", margin=0.0,
        plan=SimpleNamespace(robustness_continuous=1.0), simulation=None,
        simulated_robustness=1.0, simulated_robustness_sampled=1.0,
        drones={"uav1": outcome}, wind=0.0, wind_within_assumption=True,
    )  # fmt: skip


@pytest.mark.parametrize(
    "changes, group",
    [
        ({"position_error_bound": 1.01}, "position"),
        ({"velocity_error": 1.01}, "velocity"),
        ({"attitude_error": 1.01}, "attitude"),
        ({"max_V_ratio": 1.01}, "V"),
        ({"max_V_ratio": float("nan")}, "V"),  # not recorded is not "ok"
    ],
)
def test_the_chain_fails_when_any_one_group_leaves_its_bound(changes, group):
    certificate = Certificate.load(shipped_certificates()["improved-map1-calm"])
    assert _result(certificate, _outcome(certificate)).chain_holds
    scale = {
        "position_error_bound": certificate.delta_position,
        "velocity_error": certificate.delta_velocity,
        "attitude_error": certificate.delta_attitude,
        "max_V_ratio": 1.0,
    }
    changes = {key: value * scale[key] for key, value in changes.items()}
    result = _result(certificate, _outcome(certificate, **changes))
    checks = result.tracking_checks["uav1"]
    assert [g for g, ok in checks.items() if not ok] == [group]
    assert not result.tracking_within_bound and not result.chain_holds
    assert run_command.failed_links(result) == [f"outside the certified set: uav1 {group}"]


@pytest.fixture(scope="module")
def slowed_rate_loop_run(tmp_path_factory):
    """fbl-reach-avoid as it was before issue 12 (min-jerk plans, no snap limit), flown with
    the 8-state certificate improved-map0-calm (its stack has a rate loop; a flat-rate
    certificate's law has none) and the rate loop slowed from 80 to 16 1/s: positions
    stay well within delta_position and the spec holds, but the attitude error leaves
    delta_attitude (measured 0.058 and 0.065 rad > 0.050)."""
    from drake_codesign.systems.parameters import AttitudeLoopGains

    folder = tmp_path_factory.mktemp("slowed")
    out = folder / "out"
    text = Path(builtin_missions()["fbl-reach-avoid"]).read_text()
    text = text.replace("jerk: 5.0, snap: 40.0}", "jerk: 5.0}")
    text = text.replace(", spline: min-snap}", "}")
    assert "min-snap" not in text and "snap:" not in text.split("limits:")[1].split("\n")[0]
    mission = folder / "fbl-reach-avoid.yaml"
    mission.write_text(text)
    patch = pytest.MonkeyPatch()
    slowed = AttitudeLoopGains(rate_gain=16.0)
    patch.setattr(run_command, "RunOptions", functools.partial(RunOptions, attitude_gains=slowed))
    try:
        code = main(["-q", "run", str(mission), "--controller", "improved-map0-calm",
                     "--no-html", "--out", str(out)])  # fmt: skip
    finally:
        patch.undo()
    return code, out


def test_a_flight_outside_the_attitude_bound_fails_the_chain_with_exit_4(slowed_rate_loop_run):
    code, out = slowed_rate_loop_run
    assert code == 4
    report = json.loads((out / "report.json").read_text())  # outputs are still written
    bounds = report["error_bounds"]
    assert report["satisfied"] is True and report["chain"]["inputs_within_bounds"] is True
    for name, errors in report["max_tracking_error"].items():
        assert report["tracking_error_bound"][name] <= bounds["position"]
        assert errors["attitude"] > bounds["attitude"], name
        assert report["tracking_checks"][name]["attitude"] is False
        assert report["tracking_checks"][name]["position"] is True
        assert report["max_V_ratio"][name] > 1.0
    assert report["chain"]["tracking_within_bound"] is False
    assert report["chain"]["holds"] is False
    assert set(report["checked_at_samples_only"]) == {"velocity", "attitude", "V"}


# -- issue 15.1: no silent swap of certificates; exit 4 when the chain fails ---------------


def test_no_shipped_certificate_for_the_wind_is_refused_up_front(tmp_path, capsys):
    out = tmp_path / "out"
    assert main(["run", "fbl-reach-avoid", "--wind", "0.8", "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "no shipped certificate covers wind 0.8" in err
    assert "--synthesize" in err and "0.5" in err
    assert not out.exists()


def test_synthesize_for_a_wind_no_preset_reaches_is_exit_3_not_another_certificate(
    tmp_path, capsys
):
    """Following the suggestion: --synthesize raises the preset's wind to the flight's; at
    0.8 m/s^2 the synthesis fails, and run says so (exit 3), writing nothing."""
    out = tmp_path / "out"
    argv = ["run", "fbl-reach-avoid", "--synthesize", "--wind", "0.8", "--out", str(out)]
    assert main(argv) == 3
    err = capsys.readouterr().err
    assert "synthesizing with the flat-map0 settings (wind 0.8 m/s^2)" in err
    assert err.splitlines()[-1].startswith("error: synthesis with the flat-map0 settings")
    assert not out.exists()


def test_a_certificate_flown_beyond_its_wind_exits_4_and_replaces_the_folder(tmp_path, capsys):
    """15.1 and 15.5: a named certificate beyond its wind is said up front, flown, reported
    FAIL with exit 4; the run replaces its folder as a whole (no stale replay.html)."""
    out = tmp_path / "out"
    out.mkdir()
    (out / "replay.html").write_text("stale")
    (out / "old-figure.png").write_text("stale")
    argv = ["run", "fbl-reach-avoid", "--controller", "improved-map0-calm", "--wind", "0.3",
            "--no-html", "--out", str(out)]  # fmt: skip
    capsys.readouterr()
    assert main(argv) == 4
    captured = capsys.readouterr()
    err_lines = captured.err.splitlines()
    assert err_lines[0].startswith("warning: improved-map0-calm assumes wind <= 0 m/s^2")
    assert err_lines[-1].startswith("error: fbl-reach-avoid: the guarantee chain does not hold")
    assert "wind 0.3 m/s^2 beyond the certificate's 0" in err_lines[-1]
    # 15.7: no Meshcat server line, no per-second progress lines, no solver enums
    for needle in ("Meshcat", "simulating:", "kSolution", "screened out", "tour 0"):
        assert needle not in captured.err, needle
    assert "chain: wind FAIL" in captured.out and "-> FAIL" in captured.out
    names = {p.name for p in out.iterdir()}
    assert {"plan.csv", "sim.csv", "sim_dense.csv", "report.json"} <= names
    assert "replay.html" not in names and "old-figure.png" not in names
    report = json.loads((out / "report.json").read_text())
    assert report["chain"]["wind_within_assumption"] is False
    assert report["chain"]["holds"] is False
    assert report["certificate"]["name"] == "improved-map0-calm"


# -- issue 15.5: plan's margin and folder ---------------------------------------------------


def test_plan_without_options_plans_at_the_default_certificate_margin(
    tmp_path, monkeypatch, capsys
):
    monkeypatch.chdir(tmp_path)
    assert main(["plan", "fbl-reach-avoid"]) == 0
    err = capsys.readouterr().err
    assert "(the mission's default certificate flat-rate-map0-calm-100hz" in err.splitlines()[0]
    folder = tmp_path / "runs" / "fbl-reach-avoid-plan"  # not run's runs/fbl-reach-avoid
    assert sorted(p.name for p in folder.iterdir()) == ["plan.csv", "report.json"]
    assert not (tmp_path / "runs" / "fbl-reach-avoid").exists()
    report = json.loads((folder / "report.json").read_text())
    certificate = Certificate.load(shipped_certificates()["flat-rate-map0-calm-100hz"])
    assert report["delta_position"] == certificate.delta_position
    from drake_codesign.mission import load_mission

    expected = required_margin(
        load_mission("fbl-reach-avoid").spec,
        certificate.delta_position,
        certificate.delta_velocity,
    )
    assert report["required_margin"] == pytest.approx(expected) and expected > 0
    # a folder with a file plan does not write is refused before any work, untouched
    (folder / "notes.txt").write_text("mine")
    assert main(["plan", "fbl-reach-avoid", "--delta", "0", "--out", str(folder)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "notes.txt" in err
    assert (folder / "notes.txt").read_text() == "mine"
    assert json.loads((folder / "report.json").read_text()) == report


# -- issue 15.6: certificates by name, and their list ---------------------------------------


def test_controller_accepts_shipped_names_and_paths(tmp_path):
    name, by_name = resolve_certificate("paper")
    assert name == "paper" and by_name.mode == "paper"
    path = str(shipped_certificates()["improved-map0-calm"])
    assert resolve_certificate(path)[0] == path
    with pytest.raises(InputError, match="neither a certificate file nor a shipped"):
        resolve_certificate("no-such-certificate")


def test_certificates_lists_every_shipped_one_and_never_calls_hover_a_proof(capsys):
    assert main(["certificates"]) == 0
    lines = capsys.readouterr().out.splitlines()
    rows = {line.split()[0]: line for line in lines[1:-1]}
    assert set(rows) == set(shipped_certificates())
    assert lines[0].split()[:2] == ["name", "mode"]
    for name, path in shipped_certificates().items():
        certificate = Certificate.load(path)
        assert f"{certificate.delta_position:.4f}" in rows[name]
        model = "rigid body" if certificate.mode == "flat-rate" else "8-state model"
        held = certificate.assumptions.hold_period
        hold = "" if held is None else f" + {held:g} s hold"  # the sample-and-hold proven too
        claim = f"proof ({model}){hold}" if certificate.proof else "numeric check only"
        assert f"{claim}" == rows[name].split("  ")[-1].strip()
    assert "proof (8-state model)" in rows["paper"]  # the paper's SOS program, issue 11
    hover = Certificate.load(shipped_certificates()["paper"])
    hover.notes["synthesis_model"] = "hover"
    hover.notes["proof"] = True  # even a wrong machine-readable flag does not make it one
    assert not hover.proof


# -- issue 15.7 and 15.12: stderr a user reads; -q anywhere ---------------------------------


def test_quiet_is_accepted_after_the_command(capsys):
    assert main(["missions", "-q"]) == 0
    assert main(["certificates", "--quiet"]) == 0
    assert main(["-q", "missions"]) == 0


def test_drake_info_lines_are_not_shown_but_its_warnings_are(capsys):
    configure_logging(quiet=False)
    logging.getLogger("drake").info("Meshcat listening for connections at http://localhost:7000")
    logging.getLogger("drake").warning("a real Drake warning")
    logging.getLogger("drake_codesign.x").info("our progress")
    err = capsys.readouterr().err
    assert "Meshcat" not in err
    assert "a real Drake warning" in err and "our progress" in err


class _Terminal(io.StringIO):
    def isatty(self) -> bool:
        return True


def test_progress_is_one_updating_line_on_a_terminal_and_silent_in_a_log():
    terminal = _Terminal()
    progress = ProgressLine(stream=terminal)
    for t in np.arange(1.0, 20.0):
        progress(t, 20.0)
    assert terminal.getvalue().endswith("simulating:  19.0 / 20 s")
    progress(20.0, 20.0)  # the end clears the line for the next message
    text = terminal.getvalue()
    assert "\n" not in text and text.count("\r") == 21 and "19.0 / 20 s" in text
    assert text.endswith("\r") and text.rsplit("\r", 2)[1].strip() == ""
    progress.close()  # closing again writes nothing
    assert terminal.getvalue() == text
    log = io.StringIO()
    quiet_log = ProgressLine(stream=log)
    quiet_log(1.0, 20.0)
    quiet_log.close()
    assert log.getvalue() == ""
    off = ProgressLine(stream=_Terminal(), enabled=False)
    off(1.0, 20.0)
    assert off.stream.getvalue() == ""


# -- issue 15.5: staged output folders owned by their command -------------------------------


def test_an_owned_folder_is_replaced_as_a_whole_or_refused(tmp_path):
    target = tmp_path / "out"
    target.mkdir()
    (target / "a.csv").write_text("old")
    (target / "stale.png").write_text("old")
    owned = functools.partial(lambda name: name.endswith((".csv", ".png")))
    with staged_output(target, owned=owned) as staging:
        (staging / "a.csv").write_text("new")
    assert sorted(p.name for p in target.iterdir()) == ["a.csv"]
    assert (target / "a.csv").read_text() == "new"
    umask = os.umask(0o022)
    os.umask(umask)
    assert target.stat().st_mode & 0o777 == 0o777 & ~umask
    with pytest.raises(RuntimeError), staged_output(target, owned=owned) as staging:
        (staging / "a.csv").write_text("half")
        raise RuntimeError("failed midway")
    assert (target / "a.csv").read_text() == "new"  # untouched on failure
    (target / "keep.txt").write_text("user's")
    with pytest.raises(InputError, match="keep.txt"), staged_output(target, owned=owned):
        pass
    assert sorted(p.name for p in target.iterdir()) == ["a.csv", "keep.txt"]
    assert not [p for p in tmp_path.iterdir() if p.name.startswith(".")]
