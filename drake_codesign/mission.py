"""Missions: the YAML file of DESIGN.md as typed, validated dataclasses; built-in missions.

A mission file names the drones (start position, optional start velocity), the
axis-aligned regions its spec refers to, the workspace that bounds waypoints,
the per-axis kinematic limits, the planner settings, the horizon and the spec.
Only ``drones``, ``regions`` (may be empty) and ``spec`` are required; defaults:

- ``name``: the file name without extension;
- ``workspace``: the bounding box of all regions and starts, grown by
  :data:`DEFAULT_WORKSPACE_PADDING` on every side;
- ``limits``: :data:`DEFAULT_LIMITS` (each of the three keys separately); the
  optional ``snap`` limit defaults to none for ``planner.spline: min-jerk`` and
  to :data:`DEFAULT_MIN_SNAP_SNAP` for ``min-snap``;
- ``planner``: :class:`PlannerSettings` defaults (each key separately);
- ``horizon``: the spec's horizon (a given horizon must not be shorter);
- ``description``: empty (free text, for people);
- ``controller``: none; the name of a shipped certificate (``drake-codesign run``
  then flies with it unless ``--controller`` is given; without it, ``run`` takes
  the shipped certificate with the smallest position bound covering the limits).

Every problem raises :class:`~drake_codesign.errors.InputError` naming the file and
the key path, with the line in the file when known:
``m.yaml:drones.uav1.start: expected 3 numbers, got 2 (line 4)``.
"""

from __future__ import annotations

import importlib.resources
import logging
import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import yaml
from yaml.constructor import SafeConstructor

from drake_codesign import stl
from drake_codesign.errors import InputError
from drake_codesign.stl.exact import check_windows

_LOG = logging.getLogger(__name__)

#: Metres added on every side of the bounding box of regions and starts for the default workspace.
DEFAULT_WORKSPACE_PADDING = 1.0


def _vector3(values: Any, what: str) -> np.ndarray:
    vector = np.array(values, dtype=float)
    if vector.shape != (3,) or not np.all(np.isfinite(vector)):
        raise ValueError(f"{what} must be 3 finite numbers, got {values!r}")
    vector.setflags(write=False)
    return vector


@dataclass(frozen=True, eq=False)
class Box:
    """Axis-aligned box, corners ``lower`` <= ``upper``, each shape (3,), m."""

    lower: np.ndarray
    upper: np.ndarray

    def __post_init__(self) -> None:
        lower, upper = _vector3(self.lower, "lower"), _vector3(self.upper, "upper")
        if np.any(lower > upper):
            raise ValueError(f"box lower {lower.tolist()} exceeds upper {upper.tolist()}")
        object.__setattr__(self, "lower", lower)
        object.__setattr__(self, "upper", upper)

    @property
    def center(self) -> np.ndarray:
        """Centre, shape (3,), m."""
        return (self.lower + self.upper) / 2

    @property
    def half_width(self) -> np.ndarray:
        """Half side lengths, shape (3,), m."""
        return (self.upper - self.lower) / 2

    def contains(self, p: np.ndarray) -> bool | np.ndarray:
        """True where ``p`` (shape (3,) or (..., 3), m) lies in the closed box."""
        p = np.asarray(p, dtype=float)
        return np.all((p >= self.lower) & (p <= self.upper), axis=-1)

    def __eq__(self, other: object) -> bool:
        return (
            isinstance(other, Box)
            and np.array_equal(self.lower, other.lower)
            and np.array_equal(self.upper, other.upper)
        )

    def __hash__(self) -> int:
        return hash((tuple(self.lower), tuple(self.upper)))


@dataclass(frozen=True, eq=False)
class Drone:
    """A drone: identifier ``name``, ``start`` position (3,) m, start ``velocity`` (3,) m/s."""

    name: str
    start: np.ndarray
    velocity: np.ndarray = field(default_factory=lambda: np.zeros(3))

    def __post_init__(self) -> None:
        object.__setattr__(self, "start", _vector3(self.start, "start"))
        object.__setattr__(self, "velocity", _vector3(self.velocity, "velocity"))

    def __eq__(self, other: object) -> bool:
        return (
            isinstance(other, Drone)
            and self.name == other.name
            and np.array_equal(self.start, other.start)
            and np.array_equal(self.velocity, other.velocity)
        )

    def __hash__(self) -> int:
        return hash((self.name, tuple(self.start), tuple(self.velocity)))


@dataclass(frozen=True)
class Limits:
    """Per-axis kinematic bounds of planned trajectories: |v| m/s, |a| m/s^2, |j| m/s^3,
    and |snap| m/s^4 (None: no snap limit; the planner then bounds snap only through
    the acceleration and jerk limits, see ``planning.constraints``)."""

    velocity: float
    acceleration: float
    jerk: float
    snap: float | None = None


#: Limits of the paper's case studies, used when a mission file gives none.
DEFAULT_LIMITS = Limits(velocity=1.0, acceleration=1.0, jerk=5.0)

#: Snap limit (m/s^4, per axis) of a ``min-snap`` mission whose file gives none
#: (chosen by measurement, docs/DESIGN.md "Spline families").
DEFAULT_MIN_SNAP_SNAP = 40.0


#: Most random starts a mission may ask for (``planner.starts``).
MAX_RANDOM_STARTS = 1000


@dataclass(frozen=True)
class PlannerSettings:
    """Fly-by-Logic settings: min-jerk segment duration (s), sample period (s),
    log-sum-exp smoothing C (1/m), and ``starts``: how many random starts (perturbed
    tours) the planner tries besides its tours and hovering (an integer >= 0; the
    default 1 is chosen by measurement, see docs/DESIGN.md). The segment is a whole
    number of samples. ``spline``: the segment family, ``"min-jerk"`` (Fly-by-Logic's
    quintics) or ``"min-snap"`` (degree 7, jerk continuous; ``planning.shapes``)."""

    segment_duration: float = 1.0
    sample_period: float = 0.05
    smoothing: float = 50.0
    starts: int = 1
    spline: str = "min-jerk"


@dataclass(frozen=True, eq=False)
class Mission:
    """A validated mission (see the module docstring).

    Attributes:
        horizon: planning horizon, s (>= stl.horizon(spec)).
        spec_text: the spec as written; ``spec`` its parsed tree.
        source: where the mission came from (file path or built-in file name).
        description: free text.  controller: name of a shipped certificate to fly with.
    """

    name: str
    drones: tuple[Drone, ...]
    regions: dict[str, Box]
    workspace: Box
    limits: Limits
    planner: PlannerSettings
    horizon: float
    spec_text: str
    spec: stl.Formula
    source: str
    description: str = ""
    controller: str | None = None

    @property
    def drone_names(self) -> tuple[str, ...]:
        return tuple(drone.name for drone in self.drones)

    @property
    def region_names(self) -> tuple[str, ...]:
        return tuple(self.regions)


# -- YAML -> plain data, remembering the line of every key path ----------------------------

#: Most values (scalars and collections, aliases expanded) a mission file may hold.
MAX_YAML_VALUES = 100_000


def _compose(text: str, source: str) -> tuple[Any, dict[str, int]]:
    """Parses YAML into plain Python data and a map key path -> line (1-based)."""
    try:
        root = yaml.compose(text, Loader=yaml.SafeLoader)
    except RecursionError:
        raise InputError(source, "", "YAML nested too deeply") from None
    except yaml.reader.ReaderError as error:  # a character YAML does not allow (NUL...)
        line = text.count("\n", 0, error.position) + 1
        raise InputError(
            source,
            f"line {line}",
            f"not valid YAML: character #x{error.character:04x}: {error.reason}",
        ) from None
    except yaml.YAMLError as error:
        mark = getattr(error, "problem_mark", None)
        problem = getattr(error, "problem", None) or str(error).splitlines()[0]
        where = f"line {mark.line + 1}" if mark is not None else ""
        raise InputError(source, where, f"not valid YAML: {problem}") from None
    lines: dict[str, int] = {}
    constructor = SafeConstructor()
    ancestors: set[int] = set()  # ids of the collection nodes around the current one

    def convert(node: yaml.Node, path: str) -> Any:
        lines[path] = node.start_mark.line + 1
        if len(lines) > MAX_YAML_VALUES:
            raise InputError(source, path, f"more than {MAX_YAML_VALUES} values (alias bomb?)")
        if isinstance(node, yaml.CollectionNode):
            if id(node) in ancestors:
                raise InputError(source, path, f"an alias contains itself (line {lines[path]})")
            ancestors.add(id(node))
            try:
                return convert_collection(node, path)
            finally:
                ancestors.discard(id(node))
        return construct(node, path)

    def construct(node: yaml.Node, path: str) -> Any:
        """A scalar's value; a tag no safe loader knows (``!!python/...``) is one line."""
        try:
            return constructor.construct_object(node, deep=True)
        except yaml.YAMLError as error:
            problem = getattr(error, "problem", None) or str(error).splitlines()[0]
            line = node.start_mark.line + 1
            raise InputError(
                source, path or "top level", f"bad value: {problem} (line {line})"
            ) from None

    def convert_collection(node: yaml.CollectionNode, path: str) -> Any:
        if isinstance(node, yaml.MappingNode):
            data: dict[str, Any] = {}
            for key_node, value_node in node.value:
                key = construct(key_node, path)
                if not isinstance(key, str):
                    shown = _describe(key) if isinstance(key, bool) else repr(key)
                    raise InputError(
                        source,
                        path or "top level",
                        f"keys must be names, got {shown} (line {key_node.start_mark.line + 1})",
                    )
                child = f"{path}.{key}" if path else key
                if key in data:
                    raise InputError(
                        source, child, f"duplicate key (line {key_node.start_mark.line + 1})"
                    )
                data[key] = convert(value_node, child)
            return data
        return [convert(item, f"{path}[{i}]") for i, item in enumerate(node.value)]

    try:
        return (None if root is None else convert(root, "")), lines
    except RecursionError:
        raise InputError(source, "", "YAML nested too deeply") from None


class _Reader:
    """Typed access to plain mission data with error messages naming key paths."""

    def __init__(self, source: str, lines: Mapping[str, int]):
        self.source = source
        self._lines = lines

    def line(self, path: str) -> int | None:
        """The file line of ``path`` (1-based), when known."""
        return self._lines.get(path)

    def fail(self, path: str, what: str) -> InputError:
        line = self._lines.get(path)
        return InputError(
            self.source, path or "top level", what + (f" (line {line})" if line else "")
        )

    def mapping(
        self, value: Any, path: str, allowed: tuple[str, ...], required: tuple[str, ...] = ()
    ) -> dict:
        if not isinstance(value, dict):
            raise self.fail(path, f"expected a mapping, got {_describe(value)}")
        for key in value:
            if key not in allowed:
                raise self.fail(
                    _join(path, key), f"unknown key '{key}' (expected one of: {', '.join(allowed)})"
                )
        for key in required:
            if key not in value:
                raise self.fail(path, f"missing required key '{key}'")
        return value

    def number(self, value: Any, path: str, positive: bool = False) -> float:
        if isinstance(value, bool) or not isinstance(value, int | float | str):
            raise self.fail(path, f"expected a number, got {_describe(value)}")
        try:
            number = float(value)
        except ValueError:
            raise self.fail(path, f"expected a number, got '{value}'") from None
        if not math.isfinite(number):
            raise self.fail(path, f"expected a finite number, got {value}")
        if positive and number <= 0:
            raise self.fail(path, f"must be > 0, got {number:g}")
        return number

    def vector3(self, value: Any, path: str) -> np.ndarray:
        if not isinstance(value, list) or len(value) != 3:
            got = f"{len(value)}" if isinstance(value, list) else _describe(value)
            raise self.fail(path, f"expected 3 numbers, got {got}")
        return np.array([self.number(v, f"{path}[{i}]") for i, v in enumerate(value)])

    def name(self, value: Any, path: str, what: str) -> str:
        if not isinstance(value, str) or not value.isidentifier() or value in stl.KEYWORDS:
            raise self.fail(path, f"{what} '{value}' is not an identifier (letters, digits, _)")
        return value

    def box(self, value: Any, path: str) -> Box:
        data = self.mapping(value, path, ("lower", "upper"), ("lower", "upper"))
        lower = self.vector3(data["lower"], _join(path, "lower"))
        upper = self.vector3(data["upper"], _join(path, "upper"))
        if np.any(lower > upper):
            axis = "xyz"[int(np.argmax(lower > upper))]
            raise self.fail(path, f"lower exceeds upper on axis {axis}")
        return Box(lower, upper)


def read_name_and_description(read: _Reader, top: dict, source: str) -> tuple[str, str]:
    """A file's optional ``name`` (default: the file's stem) and ``description`` (text),
    checked; shared by mission and campaign files."""
    name = top.get("name", Path(source).stem)
    if not isinstance(name, str) or not name:
        raise read.fail("name", f"expected a non-empty text, got {_describe(name)}")
    if name in (".", "..") or any(c in name for c in "/\\\0"):
        raise read.fail(
            "name",
            f"{name!r} is not a folder name (no '/', '\\', '.' or '..'): it names the default "
            "output folder (runs/NAME, campaigns/NAME)",
        )
    description = top.get("description", "")
    if not isinstance(description, str):
        raise read.fail("description", "expected text")
    return name, description


def _join(path: str, key: str) -> str:
    return f"{path}.{key}" if path else key


def _describe(value: Any) -> str:
    if value is None:
        return "nothing"
    if isinstance(value, bool):  # a bare yes/no/on/off/true/false: YAML 1.1's booleans
        return f"{str(value).lower()} (YAML reads a bare yes, no, on, off as true/false: quote it)"
    if isinstance(value, dict):
        return "a mapping"
    if isinstance(value, list):
        return "a list"
    return f"'{value}'"


#: Most samples a mission's horizon may span (plans and flights are arrays of this length).
MAX_SAMPLES = 1_000_000

_TOP_KEYS = (
    "name",
    "description",
    "drones",
    "regions",
    "workspace",
    "limits",
    "planner",
    "horizon",
    "spec",
    "controller",
)


def mission_from_data(data: Any, source: str, lines: Mapping[str, int] | None = None) -> Mission:
    """Validates plain mission data (as ``yaml.safe_load`` gives) into a :class:`Mission`.

    Args:
        data: the mission mapping.
        source: named in errors (the file path).
        lines: optional key path -> line number, for error messages.

    Raises:
        InputError: on any problem, naming ``source`` and the key path.
    """
    read = _Reader(source, lines or {})
    top = read.mapping(data, "", _TOP_KEYS, ("drones", "regions", "spec"))
    name, description = read_name_and_description(read, top, source)
    controller = top.get("controller")
    if controller is not None:
        from drake_codesign.control.certificate import current_name, shipped_certificates

        controller = current_name(controller)
        names = sorted(shipped_certificates())
        if controller not in names:
            raise read.fail("controller", f"expected a shipped certificate: {', '.join(names)}")
    drones = _read_drones(read, top["drones"])
    regions = _read_regions(read, top["regions"], drones)
    if "workspace" in top:
        workspace = read.box(top["workspace"], "workspace")
    else:
        workspace = _default_workspace(drones, regions)
    limits = _read_limits(read, top.get("limits", {}))
    for drone in drones:
        if not workspace.contains(drone.start):
            raise read.fail(
                f"drones.{drone.name}.start",
                f"start {drone.start.tolist()} is outside the workspace "
                f"{workspace.lower.tolist()}..{workspace.upper.tolist()}",
            )
        if np.abs(drone.velocity).max() > limits.velocity:
            raise read.fail(
                f"drones.{drone.name}.velocity",
                f"start velocity {drone.velocity.tolist()} exceeds the velocity limit "
                f"{limits.velocity:g} m/s",
            )
    spec_text = top["spec"]
    if not isinstance(spec_text, str):
        raise read.fail("spec", f"expected the spec as text, got {_describe(spec_text)}")
    spec = stl.parse(spec_text, source=f"{source}:spec")
    stl.validate(spec, [d.name for d in drones], regions, source=f"{source}:spec")
    _warn_outside_workspace(read, regions, workspace, spec)
    planner = _read_planner(read, top.get("planner", {}))
    if planner.spline == "min-snap" and limits.snap is None:
        limits = Limits(limits.velocity, limits.acceleration, limits.jerk, DEFAULT_MIN_SNAP_SNAP)
    horizon = _read_horizon(read, top, stl.horizon(spec))
    if horizon / planner.sample_period > MAX_SAMPLES:
        raise read.fail(
            "horizon" if "horizon" in top else "spec",
            f"{horizon:g} s at a sample period of {planner.sample_period:g} s is more than "
            f"{MAX_SAMPLES} samples",
        )
    # The planner evaluates the spec at its sample period: every window needs a sample
    # (checked after the sample cap, which keeps every window end / period finite).
    try:
        check_windows(spec, planner.sample_period, source)
    except InputError as error:
        raise read.fail("spec", f"{error.what} (planner.sample_period)") from None
    return Mission(
        name=name,
        drones=drones,
        regions=regions,
        workspace=workspace,
        limits=limits,
        planner=planner,
        horizon=horizon,
        spec_text=spec_text,
        spec=spec,
        source=source,
        description=description,
        controller=controller,
    )


def _read_drones(read: _Reader, data: Any) -> tuple[Drone, ...]:
    if not isinstance(data, dict) or not data:
        raise read.fail(
            "drones", "expected a mapping of at least one drone name to {start: [x, y, z]}"
        )
    drones = []
    for name, value in data.items():
        path = f"drones.{name}"
        read.name(name, path, "drone name")
        entry = read.mapping(value, path, ("start", "velocity"), ("start",))
        start = read.vector3(entry["start"], f"{path}.start")
        velocity = read.vector3(entry.get("velocity", [0, 0, 0]), f"{path}.velocity")
        drones.append(Drone(name, start, velocity))
    return tuple(drones)


def _read_regions(read: _Reader, data: Any, drones: tuple[Drone, ...]) -> dict[str, Box]:
    data = {} if data is None else data
    if not isinstance(data, dict):
        raise read.fail(
            "regions", f"expected a mapping of region names to boxes, got {_describe(data)}"
        )
    regions = {}
    for name, value in data.items():
        read.name(name, f"regions.{name}", "region name")
        if name in {drone.name for drone in drones}:
            raise read.fail(f"regions.{name}", "a drone has the same name")
        regions[name] = read.box(value, f"regions.{name}")
    return regions


def _regions_to_reach(formula: stl.Formula, negated: bool = False) -> set[str]:
    """Regions a UAV must be in somewhere in the spec: ``in`` atoms under an even number
    of negations (the left side of ``implies`` counts as one)."""
    if isinstance(formula, stl.In):
        return set() if negated else {formula.region}
    if isinstance(formula, stl.Not):
        return _regions_to_reach(formula.phi, not negated)
    if isinstance(formula, stl.Implies):
        return _regions_to_reach(formula.left, not negated) | _regions_to_reach(
            formula.right, negated
        )
    children = getattr(formula, "operands", None) or [
        getattr(formula, name) for name in ("phi", "left", "right") if hasattr(formula, name)
    ]
    return set().union(*(_regions_to_reach(child, negated) for child in children))


def _warn_outside_workspace(
    read: _Reader, regions: dict[str, Box], workspace: Box, spec: stl.Formula
) -> None:
    """Logs a warning for any region entirely outside the workspace, and for a region the
    spec asks a UAV to reach whose centre (its deepest point, where the robustness of
    being in it peaks) is outside: the planner keeps waypoints inside the workspace."""
    to_reach = _regions_to_reach(spec)
    for name, box in regions.items():
        apart = bool(np.any(box.lower > workspace.upper) or np.any(box.upper < workspace.lower))
        if apart:
            how = "entirely outside the workspace"
        elif name in to_reach and not workspace.contains(box.center):
            how = "to be reached, but its centre is outside the workspace (waypoints stay inside)"
        else:
            continue
        line = read.line(f"regions.{name}")
        _LOG.warning(
            "warning: %s:regions.%s%s: the region is %s %s..%s",
            read.source,
            name,
            f" (line {line})" if line else "",
            how,
            workspace.lower.tolist(),
            workspace.upper.tolist(),
        )


def _read_limits(read: _Reader, data: Any) -> Limits:
    keys = ("velocity", "acceleration", "jerk")
    data = read.mapping(data, "limits", (*keys, "snap"))
    snap = read.number(data["snap"], "limits.snap", positive=True) if "snap" in data else None
    return Limits(
        **{
            key: read.number(
                data.get(key, getattr(DEFAULT_LIMITS, key)), f"limits.{key}", positive=True
            )
            for key in keys
        },
        snap=snap,
    )


def _read_planner(read: _Reader, data: Any) -> PlannerSettings:
    from drake_codesign.planning.shapes import SPLINE_NAMES

    keys = ("segment_duration", "sample_period", "smoothing")
    data = read.mapping(data, "planner", (*keys, "starts", "spline"))
    defaults = PlannerSettings()
    spline = data.get("spline", defaults.spline)
    if spline not in SPLINE_NAMES:
        raise read.fail(
            "planner.spline", f"expected one of {', '.join(SPLINE_NAMES)}, got {_describe(spline)}"
        )
    starts = data.get("starts", defaults.starts)
    if isinstance(starts, bool) or not isinstance(starts, int) or starts < 0:
        raise read.fail("planner.starts", f"expected a whole number >= 0, got {_describe(starts)}")
    if starts > MAX_RANDOM_STARTS:
        raise read.fail("planner.starts", f"at most {MAX_RANDOM_STARTS}, got {starts}")
    planner = PlannerSettings(
        **{
            key: read.number(data.get(key, getattr(defaults, key)), f"planner.{key}", positive=True)
            for key in keys
        },
        starts=starts,
        spline=spline,
    )

    per_segment = planner.segment_duration / planner.sample_period
    if abs(per_segment - round(per_segment)) > 1e-9 * per_segment:
        raise read.fail(
            "planner",
            f"segment_duration {planner.segment_duration:g} s is not a whole number of "
            f"sample periods ({planner.sample_period:g} s)",
        )
    return planner


def _read_horizon(read: _Reader, top: dict, spec_horizon: float) -> float:
    if "horizon" not in top:
        return spec_horizon
    horizon = read.number(top["horizon"], "horizon")
    if horizon < spec_horizon - 1e-9:
        raise read.fail(
            "horizon", f"{horizon:g} s is shorter than the spec's horizon {spec_horizon:g} s"
        )
    return horizon


def _default_workspace(drones: tuple[Drone, ...], regions: dict[str, Box]) -> Box:
    corners = (
        [d.start for d in drones]
        + [b.lower for b in regions.values()]
        + [b.upper for b in regions.values()]
    )
    points = np.array(corners)
    return Box(
        points.min(axis=0) - DEFAULT_WORKSPACE_PADDING,
        points.max(axis=0) + DEFAULT_WORKSPACE_PADDING,
    )


def parse_mission(text: str, source: str) -> Mission:
    """Parses mission YAML text; ``source`` is named in errors.

    An error in the spec names the file's line and column (not the position in the
    folded spec string) and carries the offending line with a caret as its ``context``.
    """
    data, lines = _compose(text, source)
    if not isinstance(data, dict):
        raise InputError(
            source, "", f"expected a YAML mapping (name:, drones:, ...), got {_describe(data)}"
        )
    try:
        return mission_from_data(data, source, lines)
    except InputError as error:
        located = _locate_spec_error(error, text, source)
        if located is None:
            raise
        raise located from None


def _locate_spec_error(error: InputError, text: str, source: str) -> InputError | None:
    """The spec error ``error`` (``source:spec`` at ``line:column`` of the spec string)
    re-stated at the file's line and column with the line and a caret; None when it is not
    a spec error or its place cannot be mapped back exactly."""
    if error.source != f"{source}:spec":
        return None
    try:
        line, column = (int(part) for part in error.where.split(":"))
        root = yaml.compose(text, Loader=yaml.SafeLoader)
    except (ValueError, yaml.YAMLError):
        return None
    node = next(
        (v for k, v in getattr(root, "value", ()) if getattr(k, "value", None) == "spec"), None
    )
    if not isinstance(node, yaml.ScalarNode):
        return None
    index = _file_index(text, node, line, column)
    if index is None:
        return None
    file_line = text.count("\n", 0, index) + 1
    line_start = text.rfind("\n", 0, index) + 1
    line_end = text.find("\n", index)
    file_column = index - line_start + 1
    shown = text[line_start : len(text) if line_end < 0 else line_end]
    gutter = f"  {file_line} | "
    context = f"{gutter}{shown}\n{' ' * (len(gutter) - 2)}| {' ' * (file_column - 1)}^"
    return InputError(source, f"{file_line}:{file_column}", f"spec: {error.what}", context)


def _file_index(text: str, node: yaml.ScalarNode, line: int, column: int) -> int | None:
    """The index in ``text`` of the spec string's ``line:column`` (1-based).

    The spec string (YAML's folded or plain value) and its text in the file hold the
    same non-blank characters in the same order; the k-th non-blank character of one is
    the k-th of the other. A place on a blank (or the end) maps to just after the
    preceding non-blank character. None when the two do not agree (e.g. escapes).
    """
    value = node.value
    offsets = [0]
    for part in value.split("\n"):
        offsets.append(offsets[-1] + len(part) + 1)
    if not 1 <= line < len(offsets):
        return None
    offset = offsets[line - 1] + column - 1
    start, end = node.start_mark.index, node.end_mark.index
    if node.style in (">", "|"):
        start = text.find("\n", start, end) + 1 or end  # skip the header line ('>', '|-')
    elif node.style in ("'", '"'):
        start += 1
    positions = [i for i in range(start, end) if not text[i].isspace()]
    value_blanks = [c for c in value if not c.isspace()]
    if [text[i] for i in positions] != value_blanks or not positions:
        return None
    before = sum(1 for c in value[:offset] if not c.isspace())
    if offset < len(value) and not value[offset].isspace():
        return positions[before]
    return positions[before - 1] + 1 if before else positions[0]


# -- built-in missions ------------------------------------------------------------------


def builtin_missions() -> dict[str, Path]:
    """Built-in mission names -> their YAML files (package data)."""
    folder = importlib.resources.files("drake_codesign.missions")
    return {
        Path(entry.name).stem: Path(str(entry))
        for entry in sorted(folder.iterdir(), key=lambda e: e.name)
        if entry.name.endswith(".yaml")
    }


def load_mission(name_or_path: str | Path) -> Mission:
    """Loads a built-in mission by name, or a mission YAML file by path.

    Raises:
        InputError: unknown name / missing file, or any problem in the file.
    """
    builtins = builtin_missions()
    key = str(name_or_path)
    if key in builtins:
        path, source = builtins[key], builtins[key].name
    else:
        path, source = Path(name_or_path), key
        if path.is_dir():
            raise InputError(key, "", "is a folder, expected a mission YAML file")
        if not path.is_file():
            raise InputError(
                key, "", f"no such file or built-in mission (built-ins: {', '.join(builtins)})"
            )
    try:
        text = path.read_text(encoding="utf-8-sig")
    except (OSError, UnicodeDecodeError) as error:
        raise InputError(source, "", f"cannot read the file ({error})") from None
    return parse_mission(text, source)


#: Start positions of Fly-by-Logic's map0 reach-avoid (the first 12 from its code;
#: 13-16 added here: inside the workspace, outside Unsafe, >= 0.5 m (inf-norm) from
#: every other start, and 0.75-1.25 m from the Goal box, so that the extra UAVs can
#: take their turn in the goal early. With 16 UAVs the planned robustness was 0.046
#: (continuous-time bound 0.033, analysis/bench_planner.py --cases map0:16; 0.038 and
#: 0.0275 since random starts are perturbed per axis' extent) instead of
#: 0.008 (0.0012) from the earlier starts (-1.75, 0.5, 1.75), (-1.75, 1.75, 1.75),
#: (0.5, -1.75, 1.75), (1.75, -1.75, 1.75), 3.25 m from the Goal box.
FBL_MAP0_STARTS = (
    (-1.25, -1.25, 1.75),
    (1.25, -1.25, 1.75),
    (1.25, 1.25, 1.75),
    (0.0, 1.25, 1.75),
    (1.25, 0.0, 1.75),
    (0.0, -1.25, 1.75),
    (-0.5, 1.25, 1.5),
    (1.75, 1.75, 1.75),
    (1.0, 1.0, 1.75),
    (0.0, 0.0, 1.75),
    (-1.25, -1.0, 1.75),
    (1.0, -1.0, 1.75),
    (1.75, 0.75, 1.75),
    (0.75, 1.75, 1.75),
    (1.75, 0.25, 1.25),
    (0.25, 1.75, 1.25),
)

#: Start positions of Fly-by-Logic's map1 multi-mission (its CaseStudyMain_iccps.m).
FBL_MAP1_STARTS = ((-4.0, -4.0, 3.0), (-4.0, 4.0, 2.0), (1.25, 0.0, 4.0), (-1.25, 0.0, 4.0))


def _separation_specs(names: list[str], d_min: float, horizon: float) -> list[str]:
    return [
        f"always[0,{horizon:g}] dist({a}, {b}) >= {d_min:g}"
        for i, a in enumerate(names)
        for b in names[i + 1 :]
    ]


def fbl_reach_avoid(n_drones: int = 2) -> Mission:
    """Fly-by-Logic's map0 reach-avoid with 1..16 drones (DESIGN.md limits for it).

    Each drone: eventually[0,5] always[0,1] in Goal, always[0,6] not in Unsafe;
    pairwise separation >= 0.2 m (inf-norm) over [0,6].
    """
    if not 1 <= n_drones <= len(FBL_MAP0_STARTS):
        raise InputError(
            "fbl-reach-avoid", "", f"n_drones must be 1..{len(FBL_MAP0_STARTS)}, got {n_drones}"
        )
    names = [f"uav{i + 1}" for i in range(n_drones)]
    parts = [
        f"eventually[0,5] always[0,1] ({d} in goal) and always[0,6] not ({d} in unsafe)"
        for d in names
    ]
    parts += _separation_specs(names, 0.2, 6.0)
    data = {
        "name": f"fbl-reach-avoid-{n_drones}",
        "drones": {d: {"start": list(FBL_MAP0_STARTS[i])} for i, d in enumerate(names)},
        "regions": {
            "goal": {"lower": [1.5, 1.5, 0.5], "upper": [2.0, 2.0, 1.0]},
            "unsafe": {"lower": [-1.0, -1.0, 0.0], "upper": [1.0, 1.0, 1.5]},
        },
        "workspace": {"lower": [-2.0, -2.0, 0.45], "upper": [2.0, 2.0, 2.0]},
        "limits": {"velocity": 0.75, "acceleration": 1.0, "jerk": 5.0, "snap": 40.0},
        "planner": {
            "segment_duration": 1.0,
            "sample_period": 0.05,
            "smoothing": 50.0,
            "spline": "min-snap",
        },  # fmt: skip
        "horizon": 6.0,
        "spec": "\nand ".join(parts),
    }
    return mission_from_data(data, f"fbl-reach-avoid({n_drones})")


def fbl_multi_mission(n_drones: int = 4) -> Mission:
    """Fly-by-Logic's map1 multi-mission with 2..4 drones.

    As in Fly-by-Logic's code, odd drones (uav1, uav3) deliver: eventually[0,10]
    in Deliver and eventually[10,20] in Base; even drones patrol: Zone1 in [0,5],
    Zone2 in [5,10], Zone1 in [10,15], Zone2 in [15,20]. All avoid Unsafe1/2 and keep
    0.1 m pairwise separation (inf-norm) over [0,20].
    """
    if not 2 <= n_drones <= len(FBL_MAP1_STARTS):
        raise InputError(
            "fbl-multi-mission", "", f"n_drones must be 2..{len(FBL_MAP1_STARTS)}, got {n_drones}"
        )
    names = [f"uav{i + 1}" for i in range(n_drones)]
    parts = []
    for i, d in enumerate(names):
        if i % 2 == 0:
            parts.append(f"eventually[0,10] ({d} in deliver) and eventually[10,20] ({d} in base)")
        else:
            parts.append(
                f"eventually[0,5] ({d} in zone1) and eventually[5,10] ({d} in zone2) and "
                f"eventually[10,15] ({d} in zone1) and eventually[15,20] ({d} in zone2)"
            )
        parts.append(f"always[0,20] not ({d} in unsafe1) and always[0,20] not ({d} in unsafe2)")
    parts += _separation_specs(names, 0.1, 20.0)

    def cube(center: tuple[float, float, float]) -> dict:
        return {"lower": [c - 0.5 for c in center], "upper": [c + 0.5 for c in center]}

    data = {
        "name": f"fbl-multi-mission-{n_drones}",
        "drones": {d: {"start": list(FBL_MAP1_STARTS[i])} for i, d in enumerate(names)},
        "regions": {
            "deliver": cube((4.0, 4.0, 2.0)),
            "zone1": cube((0.0, 0.0, 4.0)),
            "zone2": cube((4.0, -4.0, 2.0)),
            "base": cube((-4.0, 4.0, 1.0)),
            "unsafe1": {"lower": [-2.0, -2.0, 0.0], "upper": [-1.0, -1.0, 2.5]},
            "unsafe2": {"lower": [1.0, 1.0, 0.0], "upper": [2.0, 2.0, 4.0]},
        },
        "workspace": {"lower": [-5.0, -5.0, 0.0], "upper": [5.0, 5.0, 5.0]},
        "limits": {"velocity": 1.0, "acceleration": 2.0, "jerk": 3.5, "snap": 40.0},  # YAML
        "planner": {
            "segment_duration": 1.0,
            "sample_period": 0.05,
            "smoothing": 10.0,
            "spline": "min-snap",
        },  # fmt: skip
        "horizon": 20.0,
        "spec": "\nand ".join(parts),
    }
    return mission_from_data(data, f"fbl-multi-mission({n_drones})")
