"""Mission files: built-ins, defaults, and one clear error for every kind of bad file."""

from __future__ import annotations

import textwrap

import numpy as np
import pytest

from drake_codesign import stl
from drake_codesign.errors import InputError
from drake_codesign.mission import (
    DEFAULT_LIMITS,
    Box,
    PlannerSettings,
    builtin_missions,
    fbl_multi_mission,
    fbl_reach_avoid,
    load_mission,
    parse_mission,
)

MINIMAL = """\
drones:
  uav1: {start: [0, 0, 1]}
regions:
  goal: {lower: [1, 1, 0], upper: [2, 2, 2]}
spec: eventually[0,3] (uav1 in goal)
"""


def test_builtin_missions_load_with_the_team_limits():
    assert set(builtin_missions()) == {
        "reach-avoid",
        "multi-mission",
        "fbl-reach-avoid",
        "fbl-multi-mission",
    }
    expected = {
        # issue 12: the Fly-by-Logic missions plan min-snap (the flat-rate certificates)
        "fbl-reach-avoid": ((0.75, 1.0, 5.0, 40.0), 50.0, 6.0, 2, "min-snap"),
        "fbl-multi-mission": ((1.0, 2.0, 3.5, 40.0), 10.0, 20.0, 4, "min-snap"),
        "reach-avoid": ((1.0, 1.0, 5.0, None), 50.0, 8.0, 2, "min-jerk"),
        "multi-mission": ((1.0, 1.0, 5.0, None), 10.0, 20.0, 4, "min-jerk"),
    }
    for name, (limits, smoothing, horizon, n_drones, spline) in expected.items():
        mission = load_mission(name)
        assert (mission.limits.velocity, mission.limits.acceleration, mission.limits.jerk,
                mission.limits.snap) == limits  # fmt: skip
        assert mission.planner == PlannerSettings(1.0, 0.05, smoothing, spline=spline)
        assert mission.horizon == horizon == stl.horizon(mission.spec)
        assert len(mission.drones) == n_drones
        assert mission.source == f"{name}.yaml"
        for drone in mission.drones:
            assert mission.workspace.contains(drone.start)
            np.testing.assert_array_equal(drone.velocity, 0.0)


def test_paper_starts_and_the_fly_by_logic_geometry():
    reach_avoid = load_mission("reach-avoid")
    np.testing.assert_array_equal(
        [d.start for d in reach_avoid.drones], [[-5, 0, 2.75], [-5, 2, 4]]
    )
    fbl = load_mission("fbl-multi-mission")
    np.testing.assert_array_equal(fbl.regions["deliver"].center, [4, 4, 2])
    np.testing.assert_array_equal(fbl.regions["zone2"].half_width, [0.5, 0.5, 0.5])
    np.testing.assert_array_equal(fbl.regions["unsafe2"].upper, [2, 2, 4])


def test_builtin_fly_by_logic_files_equal_the_generated_missions():
    for from_file, generated in [
        (load_mission("fbl-reach-avoid"), fbl_reach_avoid(2)),
        (load_mission("fbl-multi-mission"), fbl_multi_mission(4)),
    ]:
        assert from_file.spec == generated.spec
        assert from_file.drones == generated.drones
        assert from_file.regions == generated.regions
        assert from_file.workspace == generated.workspace
        assert (from_file.limits, from_file.planner, from_file.horizon) == (
            generated.limits,
            generated.planner,
            generated.horizon,
        )


@pytest.mark.parametrize("n", [1, 2, 7, 16])
def test_fbl_reach_avoid_scales_to_16_drones(n):
    mission = fbl_reach_avoid(n)
    assert len(mission.drones) == n
    assert sum(isinstance(a, stl.Distance) for a in stl.atoms(mission.spec)) == n * (n - 1) // 2
    starts = np.array([d.start for d in mission.drones])
    for i in range(n):  # starts are outside unsafe and more than d_min apart
        assert not mission.regions["unsafe"].contains(starts[i])
        for j in range(i):
            assert np.abs(starts[i] - starts[j]).max() > 0.2


def test_fbl_reach_avoid_extra_starts_are_near_the_goal_and_apart():
    """Starts 13-16 (ours): in the workspace, outside Unsafe, >= 0.5 m from every other start
    (the 0.2 m separation plus room for any certified margin) and at most 1.25 m from Goal."""
    mission = fbl_reach_avoid(16)
    starts = np.array([d.start for d in mission.drones])
    goal = mission.regions["goal"]
    for i in range(12, 16):
        assert mission.workspace.contains(starts[i])
        assert not mission.regions["unsafe"].contains(starts[i])
        others = np.delete(starts, i, axis=0)
        assert np.abs(others - starts[i]).max(axis=1).min() >= 0.5
        outside = np.maximum(goal.lower - starts[i], starts[i] - goal.upper)
        assert outside.max() <= 1.25


def test_fbl_multi_mission_roles_follow_fly_by_logic():
    mission = fbl_multi_mission(3)
    assert mission.drone_names == ("uav1", "uav2", "uav3")
    regions_of = {
        d: {a.region for a in stl.atoms(mission.spec) if isinstance(a, stl.In) and a.drone == d}
        for d in mission.drone_names
    }
    assert regions_of["uav1"] == regions_of["uav3"] == {"deliver", "base", "unsafe1", "unsafe2"}
    assert regions_of["uav2"] == {"zone1", "zone2", "unsafe1", "unsafe2"}
    with pytest.raises(InputError, match="2..4"):
        fbl_multi_mission(5)


def test_defaults_of_a_minimal_file():
    mission = parse_mission(MINIMAL, "m.yaml")
    assert mission.name == "m"
    assert mission.limits == DEFAULT_LIMITS
    assert mission.planner == PlannerSettings()
    assert mission.horizon == 3.0
    # bounding box of starts and regions, grown by 1 m
    assert mission.workspace == Box([-1, -1, -1], [3, 3, 3])


def test_load_by_path_and_unknown_names(tmp_path):
    path = tmp_path / "mine.yaml"
    path.write_text(MINIMAL)
    assert load_mission(path).name == "mine"
    assert load_mission(str(path)).source == str(path)
    with pytest.raises(InputError, match="no such file or built-in mission"):
        load_mission("reach_avoid")


def edit(text: str, old: str, new: str) -> str:
    assert old in text
    return text.replace(old, new)


BAD_FILES = [
    ("[1, 2]", "m.yaml: expected a YAML mapping"),
    ("", "m.yaml: expected a YAML mapping (name:, drones:, ...), got nothing"),
    ("drones: {uav1: {start: [0, 0, 1]}\n", "m.yaml:line 2: not valid YAML"),
    (MINIMAL + "colour: red\n", "m.yaml:colour: unknown key 'colour'"),
    (edit(MINIMAL, "spec:", "spek:"), "m.yaml:spek: unknown key 'spek'"),
    (
        MINIMAL.replace("spec: eventually[0,3] (uav1 in goal)\n", ""),
        "m.yaml:top level: missing required key 'spec'",
    ),
    (
        edit(MINIMAL, "[0, 0, 1]}", "[0, 0]}"),
        "m.yaml:drones.uav1.start: expected 3 numbers, got 2 (line 2)",
    ),
    (
        edit(MINIMAL, "[0, 0, 1]}", "[0, zero, 1]}"),
        "m.yaml:drones.uav1.start[1]: expected a number, got 'zero'",
    ),
    (
        edit(MINIMAL, "[0, 0, 1]}", "[0, .nan, 1]}"),
        "m.yaml:drones.uav1.start[1]: expected a finite number",
    ),
    (
        edit(MINIMAL, "[0, 0, 1]}", "[0, true, 1]}"),
        "m.yaml:drones.uav1.start[1]: expected a number",
    ),
    (
        edit(MINIMAL, "{start: [0, 0, 1]}", "{begin: [0, 0, 1]}"),
        "m.yaml:drones.uav1.begin: unknown key",
    ),
    (
        edit(MINIMAL, "uav1: {start", "uav-1: {start"),
        "m.yaml:drones.uav-1: drone name 'uav-1' is not an identifier",
    ),
    (
        edit(MINIMAL, "uav1: {start", "and: {start"),
        "m.yaml:drones.and: drone name 'and' is not an identifier",
    ),
    (
        edit(MINIMAL, "upper: [2, 2, 2]", "upper: [2, 0.5, 2]"),
        "m.yaml:regions.goal: lower exceeds upper on axis y",
    ),
    (
        edit(MINIMAL, "regions:\n  goal: {lower: [1, 1, 0], upper: [2, 2, 2]}", "regions: [1]"),
        "m.yaml:regions: expected a mapping of region names to boxes, got a list",
    ),
    (
        edit(MINIMAL, "uav1 in goal", "uav2 in goal"),
        "m.yaml:5:24: spec: unknown drone 'uav2' (known: uav1)",
    ),
    (edit(MINIMAL, "uav1 in goal", "uav1 in moon"), "m.yaml:5:24: spec: unknown region 'moon'"),
    (
        edit(MINIMAL, "eventually[0,3]", "eventually[0,3"),
        "m.yaml:5:22: spec: expected ']' after interval",
    ),
    (
        edit(MINIMAL, "eventually[0,3]", "eventually[3,0]"),
        "m.yaml:5:17: spec: interval [3, 0] has start > end",
    ),
    (edit(MINIMAL, "eventually[0,3]", "eventually[-1,3]"), "m.yaml:5:17: spec: negative time"),
    (
        edit(MINIMAL, "spec: eventually[0,3] (uav1 in goal)", "spec: [1, 2]"),
        "m.yaml:spec: expected the spec as text",
    ),
    (MINIMAL + "horizon: 2\n", "m.yaml:horizon: 2 s is shorter than the spec's horizon 3 s"),
    (MINIMAL + "limits: {velocity: -1}\n", "m.yaml:limits.velocity: must be > 0, got -1"),
    (MINIMAL + "limits: {speed: 1}\n", "m.yaml:limits.speed: unknown key 'speed'"),
    (
        edit(MINIMAL, "{start: [0, 0, 1]}", "{start: [0, 0, 1], velocity: [0, 2, 0]}"),
        "m.yaml:drones.uav1.velocity: start velocity [0.0, 2.0, 0.0] exceeds the velocity limit 1",
    ),
    (
        MINIMAL + "planner: {sample_period: 0.3}\n",
        "m.yaml:planner: segment_duration 1 s is not a whole number",
    ),
    (
        MINIMAL + "workspace: {lower: [0.5, 0, 0], upper: [3, 3, 3]}\n",
        "m.yaml:drones.uav1.start: start [0.0, 0.0, 1.0] is outside the workspace",
    ),
    (MINIMAL + "drones: {}\n", "m.yaml:drones: duplicate key"),
    # The name is the default output folder (runs/NAME): never a path out of runs/.
    (MINIMAL + "name: /tmp/elsewhere\n", "m.yaml:name: '/tmp/elsewhere' is not a folder name"),
    (MINIMAL + "name: ../up\n", "m.yaml:name: '../up' is not a folder name"),
    (MINIMAL + "name: '..'\n", "m.yaml:name: '..' is not a folder name"),
    (
        edit(MINIMAL, "drones:\n  uav1: {start: [0, 0, 1]}", "drones: {}"),
        "m.yaml:drones: expected a mapping of at least one drone",
    ),
]


@pytest.mark.parametrize(("text", "message"), BAD_FILES)
def test_every_bad_file_gives_one_line_naming_file_and_key(text, message):
    with pytest.raises(InputError) as error:
        parse_mission(text, "m.yaml")
    assert str(error.value).startswith(message), str(error.value)
    assert "\n" not in str(error.value)


def test_spec_errors_name_the_file_line_and_column_with_a_caret():
    """Issue 15.10: an error deep in a folded multi-line spec names the file's line and
    column (not spec:1:583) and shows the offending line with a caret under the column."""
    text = textwrap.dedent("""\
        drones:
          uav1: {start: [0, 0, 1]}
        regions:
          goal: {lower: [1, 1, 0], upper: [2, 2, 2]}
        spec: >
          eventually[0,3] (uav1 in goal)
          and always[0,3]   (uav1.z >= 0.5)
          and always[0,3] (uav1.z >= 0.5 and uav1.q <= 3)
        """)
    with pytest.raises(InputError) as error:
        parse_mission(text, "m.yaml")
    assert str(error.value) == (
        "m.yaml:8:43: spec: expected a signal (x y z vx vy vz ax ay az), found 'q'"
    )
    line, caret = error.value.context.splitlines()
    assert line == "  8 |   and always[0,3] (uav1.z >= 0.5 and uav1.q <= 3)"
    assert caret.index("^") == line.index("uav1.q") + len("uav1.")
    # the end of the spec maps to just after its last character
    with pytest.raises(InputError, match=r"m.yaml:6:37: spec: expected a formula"):
        parse_mission(
            text.replace("  and always[0,3]   (uav1.z >= 0.5)\n", "")
            .replace("  and always[0,3] (uav1.z >= 0.5 and uav1.q <= 3)\n", "")
            .replace("(uav1 in goal)", "(uav1 in goal) and"),
            "m.yaml",
        )


def test_a_region_outside_the_workspace_is_a_warning(caplog):
    """Issue 15.10: a region entirely outside the workspace, or one to reach whose centre
    is outside it, is a warning naming file, key and line; the mission still loads."""
    text = (
        MINIMAL.replace("regions:\n", "regions:\n  far: {lower: [9, 9, 0], upper: [10, 10, 1]}\n")
        + "workspace: {lower: [-3, -3, 0], upper: [1.2, 3, 3]}\n"
    )
    with caplog.at_level("WARNING"):
        mission = parse_mission(text, "m.yaml")
    assert set(mission.regions) == {"far", "goal"}
    messages = [r.getMessage() for r in caplog.records]
    assert any("m.yaml:regions.far (line 4)" in m and "entirely outside" in m for m in messages)
    assert any("m.yaml:regions.goal (line 5)" in m and "centre" in m for m in messages)
    caplog.clear()
    with caplog.at_level("WARNING"):
        for name in builtin_missions():
            load_mission(name)
    assert not caplog.records  # the built-in missions are clean


def test_errors_carry_the_line_of_the_key():
    text = textwrap.dedent("""\
        name: x
        drones:
          uav1:
            start: [0, 0]
        regions: {}
        spec: uav1.z >= 0
        """)
    with pytest.raises(
        InputError, match=r"drones\.uav1\.start: expected 3 numbers, got 2 \(line 4\)"
    ):
        parse_mission(text, "m.yaml")


def test_box_helpers():
    box = Box([0, 0, 0], [2, 4, 6])
    np.testing.assert_array_equal(box.center, [1, 2, 3])
    np.testing.assert_array_equal(box.half_width, [1, 2, 3])
    assert box.contains([2, 4, 6]) and not box.contains([2.1, 0, 0])
    np.testing.assert_array_equal(box.contains(np.array([[1, 1, 1], [3, 1, 1]])), [True, False])
    with pytest.raises(ValueError, match="exceeds"):
        Box([1, 0, 0], [0, 1, 1])


def test_an_alias_bomb_is_refused_before_it_expands():
    lines = ["a: &a [1, 1, 1, 1, 1, 1, 1, 1, 1, 1]"]
    for level in range(8):  # 10^9 values once expanded
        previous = "a" if level == 0 else f"b{level - 1}"
        lines.append(f"b{level}: &b{level} [{', '.join([f'*{previous}'] * 10)}]")
    with pytest.raises(InputError, match="more than 100000 values"):
        parse_mission("\n".join(lines) + "\n", "bomb.yaml")


def test_a_horizon_of_too_many_samples_is_refused():
    text = (
        "drones: {uav1: {start: [0, 0, 1]}}\nregions: {}\n"
        "spec: always[0,1] uav1.z >= 0.5\nplanner: {sample_period: 1e-9, segment_duration: 1}\n"
    )
    with pytest.raises(InputError, match=r"m.yaml:spec: 1 s at a sample period of 1e-09 s is more"):
        parse_mission(text, "m.yaml")
