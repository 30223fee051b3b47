"""Campaign files: the YAML of ``drake-codesign campaign`` as a typed, validated spec.

A campaign flies missions many times: every mission, at every sweep point (a
replacement of the mission's kinematic limits), under every wind bound and every
seed of the random wind, with one controller choice::

    name: wind-sweep
    missions: [fbl-reach-avoid, reach-avoid]   # built-in names or paths
    controller: auto          # auto, a shipped certificate, a path, or synthesize
    wind: [0.0, 0.3]          # per-axis max, m/s^2
    seeds: 3                  # seeds 1..3 for each (mission, wind), or a list
    sweep:                    # optional: each entry replaces the mission's limits
      - {velocity: 0.75, acceleration: 1.0, jerk: 5.0}

Keys (only ``missions`` is required):

- ``name``: default the file name without extension; ``description``: free text.
- ``missions``: a non-empty list of built-in mission names or mission files (paths
  relative to the campaign file's folder); their ``name``\\ s must differ.
- ``controller``: ``auto`` (default: as ``run``, the mission's ``controller`` key,
  else the shipped certificate with the smallest position bound covering the limits
  and the wind), a shipped certificate name, a certificate file (relative to the
  campaign file; one that is not a shipped certificate is re-checked with ``verify``
  and refused when a check fails, :func:`~drake_codesign.control.recheck.refuse_refuted`),
  or ``synthesize``: one certificate per (mission preset, sweep
  point), made by :func:`drake_codesign.control.synthesis.assemble.synthesize_certificate`.
- ``synthesis``: only with ``controller: synthesize``: settings overriding the preset
  (the keys of a ``synthesize --config`` file, e.g. ``preset``, ``wind``,
  ``angle_limit``, but not the limits, which come from the mission or the sweep
  point). Default preset: the one the mission's default certificate was made with
  at the campaign's largest wind; default wind: the campaign's largest wind.
- ``wind``: a number or a non-empty list of numbers >= 0 (default ``[0.0]``).
- ``seeds``: N >= 1 (seeds 1..N) or a non-empty list of distinct integers >= 0
  (default 1). At wind 0 every seed flies the same flight.
- ``sweep``: a non-empty list of limits, each a mapping with any of ``velocity``,
  ``acceleration``, ``jerk`` (> 0; a missing key keeps the mission's value).
- ``model``: ``full`` (default, the rotor-level plant) or ``ideal``.

Every problem raises :class:`~drake_codesign.errors.InputError` naming the file,
the key path and the line: ``c.yaml:wind[1]: must be >= 0, got -0.3 (line 4)``.
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from drake_codesign.control.certificate import (
    RENAMED,
    Certificate,
    current_name,
    shipped_certificates,
)
from drake_codesign.control.recheck import refuse_refuted
from drake_codesign.errors import InputError
from drake_codesign.mission import (
    Limits,
    Mission,
    _compose,
    _describe,
    _Reader,
    builtin_missions,
    load_mission,
    read_name_and_description,
)

CONTROLLER_CHOICES = ("auto", "synthesize")
MODELS = ("full", "ideal")
LIMIT_KEYS = ("velocity", "acceleration", "jerk")
#: Most flights one campaign file may ask for (missions x sweep points x winds x seeds).
MAX_FLIGHTS = 1_000_000

_TOP_KEYS = (
    "name",
    "description",
    "missions",
    "controller",
    "synthesis",
    "wind",
    "seeds",
    "sweep",
    "model",
)


@dataclass(frozen=True)
class SweepPoint:
    """A replacement of a mission's limits; None keeps the mission's value.

    Attributes:
        velocity: per-axis |v| bound, m/s.  acceleration: m/s^2.  jerk: m/s^3.
    """

    velocity: float | None = None
    acceleration: float | None = None
    jerk: float | None = None

    def limits_for(self, base: Limits) -> Limits:
        """The limits this point gives a mission whose own limits are ``base``."""
        return dataclasses.replace(
            base,
            **{key: getattr(self, key) for key in LIMIT_KEYS if getattr(self, key) is not None},
        )


@dataclass(frozen=True)
class CampaignSpec:
    """A validated campaign (see the module docstring).

    Attributes:
        name: the campaign's name.  description: free text.
        missions: the missions, in file order (distinct names).
        controller: ``"auto"``, ``"synthesize"``, a shipped certificate name or a
            certificate path (as written in the file).
        certificate: the loaded certificate for a shipped name or a path, else None.
        synthesis: ``synthesis`` overrides (controller ``synthesize`` only).
        winds: per-axis wind bounds, m/s^2.  seeds: wind seeds.
        sweep: sweep points; empty: every mission flies with its own limits.
        model: ``"full"`` or ``"ideal"``.
        source: the file (or label) the spec came from.
    """

    name: str
    missions: tuple[Mission, ...]
    controller: str = "auto"
    certificate: Certificate | None = None
    synthesis: dict[str, Any] = field(default_factory=dict)
    winds: tuple[float, ...] = (0.0,)
    seeds: tuple[int, ...] = (1,)
    sweep: tuple[SweepPoint, ...] = ()
    model: str = "full"
    source: str = "campaign"
    description: str = ""

    @property
    def points(self) -> tuple[SweepPoint | None, ...]:
        """The sweep points, or (None,) (each mission's own limits) without a sweep."""
        return self.sweep or (None,)

    @property
    def n_flights(self) -> int:
        """Flights the campaign asks for: missions x points x winds x seeds."""
        return len(self.missions) * len(self.points) * len(self.winds) * len(self.seeds)

    def fingerprint(self) -> str:
        """A hash of everything the flights depend on (missions as loaded, controller,
        synthesis settings, winds, seeds, sweep, model); ``--resume`` compares it."""
        certificate = None if self.certificate is None else self.certificate.to_json()
        content = {
            "missions": [repr(m) for m in self.missions],
            "controller": self.controller,
            "certificate": certificate,
            "synthesis": self.synthesis,
            "winds": list(self.winds),
            "seeds": list(self.seeds),
            "sweep": [dataclasses.asdict(p) for p in self.sweep],
            "model": self.model,
        }
        text = json.dumps(content, sort_keys=True, default=str)
        return hashlib.sha256(text.encode()).hexdigest()

    def describe(self) -> dict[str, Any]:
        """The spec as plain data (campaign.json in the output folder)."""
        return {
            "name": self.name,
            "description": self.description,
            "source": self.source,
            "missions": [{"name": m.name, "source": m.source} for m in self.missions],
            "controller": self.controller,
            "synthesis": self.synthesis,
            "wind": list(self.winds),
            "seeds": list(self.seeds),
            "sweep": [dataclasses.asdict(p) for p in self.sweep],
            "model": self.model,
            "flights": self.n_flights,
            "fingerprint": self.fingerprint(),
        }


def load_campaign(path: str | Path) -> CampaignSpec:
    """Reads and validates a campaign file (paths inside are relative to its folder).

    Raises:
        InputError: the file is missing or unreadable, or any problem in it or in a
            mission or certificate it names.
    """
    path = Path(path)
    source = str(path)
    if not path.is_file():
        raise InputError(source, "", "no such campaign file")
    try:
        text = path.read_text(encoding="utf-8-sig")
    except (OSError, UnicodeDecodeError) as error:
        raise InputError(source, "", f"cannot read the file ({error})") from None
    return parse_campaign(text, source, base_dir=path.parent)


def parse_campaign(text: str, source: str, base_dir: str | Path = ".") -> CampaignSpec:
    """Parses campaign YAML text; ``source`` is named in errors, relative paths are taken
    from ``base_dir``."""
    data, lines = _compose(text, source)
    if not isinstance(data, dict):
        raise InputError(
            source, "", f"expected a YAML mapping (missions:, wind:, ...), got {_describe(data)}"
        )
    return campaign_from_data(data, source, base_dir, lines)


def campaign_from_data(
    data: Any, source: str, base_dir: str | Path = ".", lines: dict[str, int] | None = None
) -> CampaignSpec:
    """Validates plain campaign data (as ``yaml.safe_load`` gives) into a :class:`CampaignSpec`.

    Args:
        data: the campaign mapping.
        source: named in errors.
        base_dir: folder that relative mission and certificate paths start from.
        lines: optional key path -> line number, for error messages.
    """
    read = _Reader(source, lines or {})
    base_dir = Path(base_dir)
    top = read.mapping(data, "", _TOP_KEYS, ("missions",))
    name, description = read_name_and_description(read, top, source)
    missions = _read_missions(read, top["missions"], base_dir)
    winds = _read_winds(read, top.get("wind", [0.0]))
    seeds = _read_seeds(read, top.get("seeds", 1))
    sweep = _read_sweep(read, top.get("sweep"), missions)
    model = top.get("model", "full")
    if model not in MODELS:
        raise read.fail("model", f"expected one of {', '.join(MODELS)}, got {_describe(model)}")
    controller, certificate = _read_controller(read, top.get("controller", "auto"), base_dir)
    synthesis = _read_synthesis(read, top.get("synthesis"), controller, missions, sweep, winds)
    spec = CampaignSpec(
        name=name,
        missions=missions,
        controller=controller,
        certificate=certificate,
        synthesis=synthesis,
        winds=winds,
        seeds=seeds,
        sweep=sweep,
        model=model,
        source=source,
        description=description,
    )
    if spec.n_flights > MAX_FLIGHTS:
        raise read.fail("", f"{spec.n_flights} flights is more than {MAX_FLIGHTS}")
    return spec


def _read_missions(read: _Reader, value: Any, base_dir: Path) -> tuple[Mission, ...]:
    if not isinstance(value, list) or not value:
        raise read.fail("missions", "expected a non-empty list of mission names or files")
    builtins = builtin_missions()
    missions: list[Mission] = []
    for i, entry in enumerate(value):
        path = f"missions[{i}]"
        if not isinstance(entry, str) or not entry:
            raise read.fail(path, f"expected a mission name or file, got {_describe(entry)}")
        if entry in builtins:
            mission = load_mission(entry)
        else:
            file = Path(entry) if Path(entry).is_absolute() else base_dir / entry
            if not file.is_file():
                raise read.fail(
                    path,
                    f"no such file or built-in mission '{entry}' (built-ins: "
                    f"{', '.join(builtins)})",
                )
            mission = load_mission(file)
        if any(m.name == mission.name for m in missions):
            raise read.fail(path, f"a mission named '{mission.name}' is already in the list")
        missions.append(mission)
    return tuple(missions)


def _nonnegative(read: _Reader, value: Any, path: str) -> float:
    number = read.number(value, path)
    if number < 0:
        raise read.fail(path, f"must be >= 0, got {number:g}")
    return number


def _read_winds(read: _Reader, value: Any) -> tuple[float, ...]:
    if not isinstance(value, list):
        return (_nonnegative(read, value, "wind"),)
    if not value:
        raise read.fail("wind", "expected a number or a non-empty list of numbers")
    winds = tuple(_nonnegative(read, w, f"wind[{i}]") for i, w in enumerate(value))
    for i, wind in enumerate(winds):
        if wind in winds[:i]:
            raise read.fail(f"wind[{i}]", f"wind {wind:g} is already in the list")
    return winds


def _integer(read: _Reader, value: Any, path: str, minimum: int) -> int:
    if isinstance(value, bool) or not isinstance(value, int):
        raise read.fail(path, f"expected an integer, got {_describe(value)}")
    if value < minimum:
        raise read.fail(path, f"must be >= {minimum}, got {value}")
    return value


def _read_seeds(read: _Reader, value: Any) -> tuple[int, ...]:
    if not isinstance(value, list):
        count = _integer(read, value, "seeds", 1)
        if count > MAX_FLIGHTS:  # before the tuple is built (1e11 seeds: a MemoryError)
            raise read.fail("seeds", f"{count} seeds is more than {MAX_FLIGHTS} flights")
        return tuple(range(1, count + 1))
    if not value:
        raise read.fail("seeds", "expected a count or a non-empty list of seeds")
    seeds = tuple(_integer(read, s, f"seeds[{i}]", 0) for i, s in enumerate(value))
    for i, seed in enumerate(seeds):
        if seed in seeds[:i]:
            raise read.fail(f"seeds[{i}]", f"seed {seed} is already in the list")
    return seeds


def _read_sweep(read: _Reader, value: Any, missions: tuple[Mission, ...]) -> tuple[SweepPoint, ...]:
    if value is None:
        return ()
    if not isinstance(value, list) or not value:
        raise read.fail(
            "sweep", "expected a non-empty list of limits {velocity, acceleration, jerk}"
        )
    points: list[SweepPoint] = []
    for i, entry in enumerate(value):
        path = f"sweep[{i}]"
        data = read.mapping(entry, path, LIMIT_KEYS)
        if not data:
            raise read.fail(path, "expected at least one of velocity, acceleration, jerk")
        point = SweepPoint(
            **{key: read.number(v, f"{path}.{key}", positive=True) for key, v in data.items()}
        )
        if point in points:
            raise read.fail(path, "the same limits are already in the sweep")
        for mission in missions:
            velocity = point.limits_for(mission.limits).velocity
            for drone in mission.drones:
                if max(abs(drone.velocity)) > velocity:
                    raise read.fail(
                        path,
                        f"mission {mission.name}: {drone.name}'s start velocity "
                        f"{drone.velocity.tolist()} exceeds the velocity limit {velocity:g} m/s",
                    )
        points.append(point)
    return tuple(points)


def _read_controller(read: _Reader, value: Any, base_dir: Path) -> tuple[str, Certificate | None]:
    if not isinstance(value, str) or not value:
        raise read.fail("controller", f"expected a name or a file, got {_describe(value)}")
    if value in CONTROLLER_CHOICES:
        return value, None
    shipped = shipped_certificates()
    if value in RENAMED:
        value = current_name(value)
    if value in shipped:
        return value, Certificate.load(shipped[value])
    file = Path(value) if Path(value).is_absolute() else base_dir / value
    if not file.is_file():
        raise read.fail(
            "controller",
            f"expected auto, synthesize, a shipped certificate ({', '.join(shipped)}) or a "
            f"certificate file, got '{value}'",
        )
    certificate = Certificate.load(file)
    refuse_refuted(certificate, str(file))  # a file edited by hand is not flown as proven
    return value, certificate


def synthesis_preset(mission: Mission, wind: float, overrides: dict[str, Any]) -> str:
    """The preset a synthesized certificate starts from: ``overrides['preset']``, else the
    preset of the certificate the mission flies with by default at this wind (m/s^2)."""
    from drake_codesign.pipeline import mission_certificate

    if "preset" in overrides:
        return current_name(overrides["preset"])
    name, _ = mission_certificate(mission, wind=wind)
    return name


def synthesis_settings(mission: Mission, limits: Limits, winds: tuple[float, ...], overrides):
    """The :class:`~drake_codesign.control.synthesis.settings.SynthesisSettings` for one
    mission at one sweep point: its preset, the overrides, the limits and (unless overridden) the
    campaign's largest wind.

    Raises:
        InputError: the settings are invalid or inconsistent (``where`` names the key).
    """
    from drake_codesign.control.synthesis.settings import PRESETS, settings_from_mapping

    preset = synthesis_preset(mission, max(winds), overrides)
    if preset not in PRESETS:
        raise InputError(
            "synthesis", "preset", f"no synthesis preset for certificate '{preset}'; give one"
        )
    data = {"wind": max(winds), **overrides, "preset": preset}
    data.update({key: getattr(limits, key) for key in LIMIT_KEYS})
    return settings_from_mapping(data, "synthesis")


def _read_synthesis(
    read: _Reader,
    value: Any,
    controller: str,
    missions: tuple[Mission, ...],
    sweep: tuple[SweepPoint, ...],
    winds: tuple[float, ...],
) -> dict[str, Any]:
    if value is None:
        value = {}
    elif controller != "synthesize":
        raise read.fail("synthesis", "only with 'controller: synthesize'")
    if not isinstance(value, dict):
        raise read.fail("synthesis", f"expected a mapping of settings, got {_describe(value)}")
    for key in value:
        if key in LIMIT_KEYS:
            raise read.fail(
                f"synthesis.{key}", "the limits come from the missions and the sweep points"
            )
    if controller != "synthesize":
        return {}
    for mission in missions:
        for i, point in enumerate(sweep or (None,)):
            limits = mission.limits if point is None else point.limits_for(mission.limits)
            try:
                synthesis_settings(mission, limits, winds, value)
            except InputError as error:
                if error.where in LIMIT_KEYS and point is not None:
                    where = f"sweep[{i}].{error.where}"
                else:
                    where = f"synthesis.{error.where}" if error.where else "synthesis"
                raise read.fail(where, f"mission {mission.name}: {error.what}") from None
    return dict(value)
