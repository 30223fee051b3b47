"""Synthesis settings: the limits a certificate is made for and the knobs of the search.

A settings file (YAML or JSON, ``drake-codesign synthesize --config FILE``) is a mapping
whose keys are the fields of :class:`SynthesisSettings`; ``preset`` names a starting
point (:data:`PRESETS`) whose fields the other keys override::

    preset: flat-map1
    wind: 0.3
    solver: SCS

Input bounds (u = [f_t (N), u_x, u_y (N m)]) are the team's fixed choice
``[0, -1, -1] .. [9.81, 1, 1]`` (f_t up to 2 m g); the paper does not give them.
``angle_limit`` and ``thrust_deviation`` bound the attitude error and the thrust
feedback on the certified set; the proven bounds the syntheses use hold inside these
limits, and the synthesis enforces them, so they are design choices, not assumptions.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass, fields, replace
from pathlib import Path
from typing import Any

import yaml

from drake_codesign.control.certificate import Assumptions, current_name
from drake_codesign.control.flat_rate import THRUST_LEAKS
from drake_codesign.control.modes import MODE_NAMES, MODES
from drake_codesign.control.rate_blocks import INPUT_UPPER
from drake_codesign.control.sampled_checks import LEVEL_METHODS
from drake_codesign.errors import InputError
from drake_codesign.vehicle import DEFAULT_VEHICLE

OBJECTIVES = ("volume", "position", "delta")
#: z_objective values (model axes, modes improved and flat: :func:`~.axes.synthesize_axes`).
Z_OBJECTIVES = ("position", "volume")
MODELS = ("taylor", "hover", "axes", "sampled")
#: models a settings file may still name, and what replaced them (refused with this hint).
REMOVED_MODELS = {
    "sector": "the paper's program, model taylor, is paper mode's proof for the true dynamics",
}
SOLVERS = ("auto", "Clarabel", "SCS", "CSDP")
#: in_between_bound values.
IN_BETWEEN_BOUNDS = LEVEL_METHODS
#: settings only one model reads -> that model: with another model, such a setting given in
#: the file or carried away from its default by the preset is refused (it would be ignored).
MODEL_SETTINGS = {"v_degree": "taylor", "k_degree": "taylor", "in_between_bound": "sampled"}


@dataclass(frozen=True)
class SynthesisSettings:
    """Everything the synthesis depends on.

    Attributes:
        mode: ``"paper"`` (k(e), planned acceleration as disturbance), ``"improved"``
            (exact reference feed-forward, attitude error against the reference attitude)
            or ``"flat"`` (improved, with the attitude error as thrust-direction ratios and
            a linearizing controller, :mod:`drake_codesign.control.flat`; model ``axes``)
            or ``"flat-rate"`` (the rigid body with the roll/pitch rates as states and
            the torques from the rotors, :mod:`drake_codesign.control.flat_rate`; model
            ``axes``; needs ``snap``).
        velocity: per-axis |v_ref| bound the certificate claims, m/s (the error dynamics do
            not depend on it; recorded so that the planner's limits are checked).
        acceleration: per-axis |a_ref| bound, m/s^2.
        jerk: per-axis |j_ref| bound, m/s^3 (improved/flat: bounds the feed-forward rates).
        wind: per-axis bound of the wind acceleration, m/s^2.
        input_lower, input_upper: (3,) bounds of [f_t (N), u_x, u_y (N m)].
        mass (kg), Ix, Iy (kg m^2), g (m/s^2): the paper's model parameters (defaults:
            :data:`~drake_codesign.vehicle.DEFAULT_VEHICLE`).
        angle_limit: bound of |e7|, |e8| on the set, rad (paper: |phi|, |theta|; improved:
            the attitude error against the reference; flat: the ratio errors, no unit).
        thrust_deviation: bound of |f_t - f_feedforward| on the set, N (paper:
            f_feedforward = m g; improved: the reference thrust; flat: |k_t|, the vertical
            thrust feedback).
        model: ``"taylor"`` (paper mode: the paper's SOS program with a degree-3 model of
            the trigonometric terms and proven remainder bounds,
            :mod:`drake_codesign.control.synthesis.paper_program`: a proof for the true dynamics),
            ``"axes"`` (improved, flat and flat-rate modes: one ellipsoid per axis with the
            couplings as proven bounds, :mod:`~drake_codesign.control.synthesis.axes`: a
            proof for the true dynamics), ``"sampled"`` (flat-rate mode with
            ``hold_period``: the axes' chains as a sampled-data certificate of the held law,
            :mod:`~drake_codesign.control.synthesis.sampled_rate`: a proof of the hold) or
            ``"hover"`` (paper mode: the hover linearization with the disturbance box
            widened by ``allowance``, one ellipsoid,
            :mod:`~drake_codesign.control.synthesis.uncertain_model`: the true dynamics are
            then checked only numerically, by :mod:`drake_codesign.control.verify`; also
            the paper program's convex start). Which mode offers which:
            :attr:`~drake_codesign.control.modes.base.CoordinateMode.models`.
        allowance: hover model only: per-axis acceleration added to the disturbance box to
            absorb the neglected nonlinearity, m/s^2.
        objective: ``"volume"`` (the paper's; log det in the V step), ``"position"`` (the
            largest position bound) or ``"delta"`` (the largest bound over all 8 errors).
        max_pole_radius: every closed-loop pole of every vertex model lies in the disk
            |s| <= this, rad/s (a D-stability LMI sharing V's matrix), so that the outer
            loop stays well below the attitude loop's bandwidth; None: no limit.
        iterations: maximum number of alternations (controller step + V step).
        tolerance: stop when an alternation improves the objective by less than this
            fraction.
        lmi_margin: every vertex condition is required to hold with this slack (the
            derivative of V on the boundary is <= -lmi_margin (1 + |e|^2)).
        solver: ``"auto"`` (Clarabel, then SCS, then CSDP) or one solver by name.
        v_degree: degree of V (2; model ``taylor`` measures 4 in analysis/bench_sos.py).
        k_degree: degree of the controller in e (model ``taylor``: 1 or 2; the other
            models: 1).
        snap: per-axis |s_ref| bound, m/s^4 (flat-rate mode: the reference's snap enters
            the feed-forward of the ratio accelerations; a min-snap plan bounds it).
        rate_limit: flat-rate mode: bound of the ratio-rate errors |e9|, |e10| on the set,
            1/s (a design choice like angle_limit; it sizes the rotor budget).
        hold_period: flat-rate mode: the law's wrench is held for at most this long, s (the
            flight computer's sample period); the blocks then carry the proven inter-sample
            allowance (:mod:`drake_codesign.control.hold_allowance`). None: continuous-time
            law only (the hold is not covered).
        crackle: flat-rate mode with ``hold_period``: per-axis bound of the reference's
            snap rate between samples, m/s^5 (a min-snap plan: 7 snap / segment_duration).
        thrust_leak: flat-rate mode: how the x/y chains bound the thrust feedback k_t
            leaking through the tilt (:func:`~drake_codesign.control.flat_rate.thrust_leak`):
            ``"tilt"`` (a disturbance kappa T / m) or ``"split"`` (a disturbance kappa
            (a / (g - a)) / m and the chain gain widened by kappa / m); both are proofs.
        in_between_bound: model ``sampled``: how the in-between level c is bounded
            (:func:`~drake_codesign.control.sampled_checks.in_between_level`):
            ``"triangle"`` (||M||_P plus the drift box at the end of the hold) or
            ``"s-lemma"`` (the S-lemma bound with the drift box grown to each instant);
            both are proofs, the second is tighter.
        z_objective: model ``axes``, modes improved and flat: what the z block (e3, e6)
            optimizes (:func:`~drake_codesign.control.synthesis.axes.synthesize_axes`):
            ``"position"`` (its smallest position extent, like x and y) or ``"volume"``
            (its largest set, max log det, whose position and velocity extents stay within
            the x/y blocks': delta_position and delta_velocity are then the x/y blocks'
            alone, and the z set keeps room for what the 8-state model leaves out).
    """

    mode: str = "paper"
    velocity: float | None = None
    acceleration: float = 1.0
    jerk: float | None = None
    wind: float = 0.0
    input_lower: tuple[float, float, float] = (0.0, -1.0, -1.0)
    input_upper: tuple[float, float, float] = INPUT_UPPER
    mass: float = DEFAULT_VEHICLE.mass
    Ix: float = DEFAULT_VEHICLE.Ix
    Iy: float = DEFAULT_VEHICLE.Iy
    g: float = DEFAULT_VEHICLE.g
    angle_limit: float = 0.25
    thrust_deviation: float = 2.0
    model: str = "taylor"
    allowance: float = 0.0
    objective: str = "volume"
    max_pole_radius: float | None = None
    iterations: int = 6
    tolerance: float = 0.01
    lmi_margin: float = 1e-6
    solver: str = "auto"
    v_degree: int = 2
    k_degree: int = 2
    snap: float | None = None
    rate_limit: float = 0.3
    hold_period: float | None = None
    crackle: float | None = None
    thrust_leak: str = "tilt"
    in_between_bound: str = "triangle"
    z_objective: str = "position"

    def assumptions(self) -> Assumptions:
        """The assumptions a certificate made with these settings claims."""
        return Assumptions(
            velocity=self.velocity,
            acceleration=self.acceleration,
            jerk=self.jerk if MODES[self.mode].feeds_forward else None,
            snap=self.snap if MODES[self.mode].needs_snap else None,
            hold_period=self.hold_period if MODES[self.mode].needs_snap else None,
            crackle=self.crackle if MODES[self.mode].needs_snap else None,
            input_lower=tuple(self.input_lower),
            input_upper=tuple(self.input_upper),
            mass=self.mass,
            Ix=self.Ix,
            Iy=self.Iy,
            g=self.g,
            wind=self.wind,
        )


# Flat-rate mode (drake_codesign.control.flat_rate): roll/pitch rates are states, the
# torques come from the rotors (rotor budget). Needs a min-snap plan (snap bound).
# angle_limit, rate_limit, thrust_deviation and the pole radius by a grid search for
# the smallest delta_position (analysis/search_flat_rate.py). In wind 0.5 the best at
# map0 (angle 0.2, rate 0.8, thrust 0.36) bounds the position by 0.28 m, more than any
# built-in mission carries: not a preset (docs/DESIGN.md); none at map1. With the 100 Hz
# hold proven (model sampled, thrust_leak split, in_between_bound s-lemma) wind 0.5 gives
# 1.3 m at map0 (angle 0.2, rate 0.5, thrust 0.42) and none at map1; wind 0.1 20.6 mm at
# map0 (flat-rate-map0-wind01-100hz) and 0.29 m at map1. The binding limit is the ratio
# rate a sign-flipping wind needs (about 2 1/s) against the 0.5-0.8 1/s the rotor budget
# allows (analysis/wind_flat_rate.py, docs/DESIGN.md "Wind in the rotor-level model").
_FLAT_RATE_MAP0_CALM = SynthesisSettings(
    mode="flat-rate",
    acceleration=1.0,
    jerk=5.0,
    snap=40.0,
    wind=0.0,
    angle_limit=0.1,
    rate_limit=0.5,
    thrust_deviation=0.1,
    model="axes",
    objective="position",
    max_pole_radius=20.0,
)
_FLAT_RATE_MAP1_CALM = SynthesisSettings(
    mode="flat-rate",
    acceleration=2.0,
    jerk=5.0,
    snap=40.0,
    wind=0.0,
    angle_limit=0.1,
    rate_limit=0.5,
    thrust_deviation=0.1,
    model="axes",
    objective="position",
    max_pole_radius=20.0,
)
# The 100 Hz hold proven in discrete time (model "sampled"): min-snap plans with 1 s
# segments, crackle 7 * 40 m/s^5, a 10 ms hold; the sampled synthesis has no pole bound.
_HOLD = {"model": "sampled", "max_pole_radius": None, "hold_period": 0.01, "crackle": 280.0}
# The tighter of the sound leak and in-between bounds (flat_rate.thrust_leak,
# sampled_checks.in_between_level): calm map0 9.87 mm ("tilt", "triangle") -> 9.36 mm
# (s-lemma) -> 8.48 mm (both); map1 38.3 -> 33.0 -> 25.6 mm (docs/DESIGN.md).
_TIGHT = {"thrust_leak": "split", "in_between_bound": "s-lemma"}


# Measured choices (analysis/bench_sos.py, drake-codesign verify, full-plant flights of
# the built-in missions). Every improved certificate uses the per-axis model (`axes`):
# proofs for the true dynamics. angle_limit and thrust_deviation were chosen by a grid
# search for the smallest delta_position; max_pole_radius 10-20 rad/s keeps the loops
# well below the 100 Hz controller and the attitude loop. At wind 0.5 only flat mode is
# feasible (improved mode's thrust feedback leaking through the tilt and the tilt's loss
# of vertical thrust grow with the angle the wind needs; flat mode cancels the loss and
# bounds the leak by the tilt ratio). Pole radius 20 is the largest at which the
# rotor-level UAV flies fbl-reach-avoid (map0) and fbl-multi-mission (map1) in random
# wind 0.5 (seeds 1-3; 30 flips it at map0). The calm certificates keep radius 10:
# tighter ones (flat mode at 20: 0.5 mm) would be below what the rotor-level plant flies
# (about 1 mm, from the jerk steps of the min-jerk plans).
PRESETS: dict[str, SynthesisSettings] = {
    # The paper's program as a proof (drake_codesign.control.synthesis.paper_program): degree-2 V
    # and k, angle range 0.4 rad (certified by the set), three alternations.
    "paper": SynthesisSettings(
        mode="paper",
        acceleration=1.0,
        angle_limit=0.4,
        thrust_deviation=2.0,
        model="taylor",
        objective="delta",
        iterations=3,
    ),
    "flat-map0": SynthesisSettings(
        mode="flat",
        acceleration=1.0,
        jerk=5.0,
        wind=0.5,
        angle_limit=0.22,
        thrust_deviation=0.4,
        model="axes",
        objective="position",
        max_pole_radius=20.0,
    ),
    # z_objective volume: the z block takes the largest set within the x/y extents (z
    # position extent 0.0463 m, as x and y) instead of its smallest (3.6 mm, with the
    # near-miss shrink; 20.9 mm in the pre-engine file, whose solver missed the thrust
    # limit by ~1e-6 at every larger multiplier). The smallest flies fbl-multi-mission in
    # wind 0.5 seed 1 to V_z 1.03 on the rotor-level plant (chain FAIL); the largest keeps
    # V/eta <= 0.95 over seeds 1-3, with z tracking errors up to ~0.03 m (bound 0.0463).
    "flat-map1": SynthesisSettings(
        mode="flat",
        acceleration=2.0,
        jerk=10.0,
        wind=0.5,
        angle_limit=0.2,
        thrust_deviation=0.36,
        model="axes",
        objective="position",
        max_pole_radius=20.0,
        z_objective="volume",
    ),
    "improved-map0-wind025": SynthesisSettings(
        mode="improved",
        acceleration=1.0,
        jerk=5.0,
        wind=0.25,
        angle_limit=0.12,
        thrust_deviation=0.6,
        model="axes",
        objective="position",
        max_pole_radius=20.0,
    ),
    "improved-map0-calm": SynthesisSettings(
        mode="improved",
        acceleration=1.0,
        jerk=5.0,
        wind=0.0,
        angle_limit=0.05,
        thrust_deviation=0.4,
        model="axes",
        objective="position",
        max_pole_radius=10.0,
    ),
    "improved-map1-calm": SynthesisSettings(
        mode="improved",
        acceleration=2.0,
        jerk=10.0,
        wind=0.0,
        angle_limit=0.03,
        thrust_deviation=0.15,
        model="axes",
        objective="position",
        max_pole_radius=10.0,
    ),
    "flat-rate-map0-calm": _FLAT_RATE_MAP0_CALM,
    "flat-rate-map0-calm-100hz": replace(_FLAT_RATE_MAP0_CALM, **_HOLD, **_TIGHT),
    # At map1 only with jerk 3.5 (jerk 5: the x block is infeasible on every multiplier) and
    # rate_limit 0.3 (0.5: 71 mm, 0.2: 58 mm; both with "tilt", "triangle"). A min-snap plan
    # with 1 s segments and snap 40 has jerk <= 3.42 (its displacement bound 40 / 140 binds
    # before 3.5 / 11.96), so jerk 3.5 costs fbl-multi-mission nothing (docs/DESIGN.md).
    "flat-rate-map1-calm-100hz": replace(
        _FLAT_RATE_MAP1_CALM, jerk=3.5, rate_limit=0.3, **_HOLD, **_TIGHT
    ),
    "flat-rate-map1-calm": _FLAT_RATE_MAP1_CALM,
    # Wind 0.1 at map0 with the 100 Hz hold proven: the tighter leak and in-between bounds
    # (both proofs), thrust feedback 0.16 N for the vertical wind; delta_position 20.6 mm.
    # Wind 0.2: 67.8 mm, more than fbl-reach-avoid's margin allows (docs/DESIGN.md).
    "flat-rate-map0-wind01-100hz": replace(
        _FLAT_RATE_MAP0_CALM,
        **_HOLD,
        wind=0.1,
        thrust_deviation=0.16,
        thrust_leak="split",
        in_between_bound="s-lemma",
    ),  # fmt: skip
}


# V of degree 4 is measured by analysis/bench_sos.py --degrees (its controller step alone
# is over the time budget) but not offered: its V step is not implemented.
DEGREES = {"v_degree": (2,), "k_degree": (1, 2)}


def load_settings(path: str | Path | None) -> SynthesisSettings:
    """Reads a settings file (YAML or JSON); None gives the ``paper`` preset.

    Raises InputError naming the file and key on unknown keys or bad values.
    """
    if path is None:
        return PRESETS["paper"]
    source = str(path)
    try:
        text = Path(path).read_text(encoding="utf-8")
    except OSError as error:
        raise InputError(source, "", f"cannot read settings: {error.strerror}") from None
    except UnicodeDecodeError as error:
        raise InputError(source, f"byte {error.start}", "not UTF-8 text") from None
    try:
        data = json.loads(text) if source.endswith(".json") else yaml.safe_load(text)
    except (json.JSONDecodeError, yaml.YAMLError) as error:
        raise InputError(source, "", f"not valid YAML/JSON: {str(error).splitlines()[0]}") from None
    if data is None:
        data = {}
    if not isinstance(data, dict):
        raise InputError(source, "", "expected a mapping of settings")
    return settings_from_mapping(data, source)


def settings_from_mapping(data: dict[str, Any], source: str) -> SynthesisSettings:
    """Validates a settings mapping (see :func:`load_settings`)."""
    data = dict(data)
    mode = data.get("mode")
    mode = mode if isinstance(mode, str) else None  # _validated reports a bad one
    if "preset" not in data and mode in MODES:
        # fields the config leaves out come from that mode's own measured choices
        preset = MODES[mode].default_preset
    else:
        preset = current_name(data.pop("preset", "paper"))
    data.pop("preset", None)
    if not isinstance(preset, str) or preset not in PRESETS:
        raise InputError(source, "preset", f"expected one of {sorted(PRESETS)}, got {preset!r}")
    if mode in MODES and PRESETS[preset].mode != mode:
        raise InputError(
            source,
            "mode",
            f"preset {preset} is a {PRESETS[preset].mode}-mode preset; mode {mode} would take "
            f"its other settings from another mode (omit preset, or use one of "
            f"{sorted(n for n, p in PRESETS.items() if p.mode == mode)})",
        )
    known = {f.name: f for f in fields(SynthesisSettings)}
    changes: dict[str, Any] = {}
    for key, value in data.items():
        if key not in known:
            raise InputError(source, str(key), "unknown setting")
        changes[key] = _validated(key, value, source)
    settings = replace(PRESETS[preset], **changes)
    defaults = SynthesisSettings()
    for key, model in MODEL_SETTINGS.items():
        carried = getattr(settings, key) != getattr(defaults, key)
        if settings.model != model and (key in changes or carried):
            raise InputError(source, key, f"a setting of model {model} only")
    _check_consistency(settings, source)
    return settings


def _validated(key: str, value: Any, source: str) -> Any:
    if key == "mode":
        if not isinstance(value, str) or value not in MODES:
            raise InputError(source, key, f"expected one of {MODE_NAMES}, got {value!r}")
        return value
    if key == "model" and isinstance(value, str) and value in REMOVED_MODELS:
        raise InputError(source, key, f"model {value} was removed: {REMOVED_MODELS[value]}")
    choices = {
        "model": MODELS,
        "objective": OBJECTIVES,
        "thrust_leak": THRUST_LEAKS,
        "in_between_bound": IN_BETWEEN_BOUNDS,
        "z_objective": Z_OBJECTIVES,
        "solver": SOLVERS,
    }.get(key)
    if choices is not None:
        if value not in choices:
            raise InputError(source, key, f"expected one of {choices}, got {value!r}")
        return value
    if key in ("input_lower", "input_upper"):
        if not (isinstance(value, list) and len(value) == 3):
            raise InputError(source, key, "expected 3 numbers [f_t, u_x, u_y]")
        return tuple(_number(f"{key}[{i}]", v, source) for i, v in enumerate(value))
    if key in DEGREES:
        if isinstance(value, bool) or value not in DEGREES[key]:
            raise InputError(source, key, f"expected one of {DEGREES[key]}, got {value!r}")
        return int(value)
    if key == "iterations":
        if isinstance(value, bool) or not isinstance(value, int) or value < 0:
            raise InputError(source, key, f"expected a non-negative integer, got {value!r}")
        return value
    if key in ("velocity", "jerk", "snap", "max_pole_radius", "hold_period", "crackle") and (
        value is None
    ):
        return None
    number = _number(key, value, source)
    if number < 0 or (number == 0 and key not in ("wind", "acceleration", "allowance")):
        raise InputError(source, key, f"must be positive, got {number:g}")
    return number


def _number(key: str, value: Any, source: str) -> float:
    if isinstance(value, bool) or not isinstance(value, int | float) or not math.isfinite(value):
        raise InputError(source, key, f"expected a finite number, got {value!r}")
    return float(value)


def _check_consistency(settings: SynthesisSettings, source: str) -> None:
    if any(lo > hi for lo, hi in zip(settings.input_lower, settings.input_upper, strict=True)):
        raise InputError(source, "input_lower", "lower bound above upper bound")
    if settings.acceleration >= settings.g:
        raise InputError(source, "acceleration", "must be below g (the reference thrust > 0)")
    if settings.angle_limit >= 1.0:
        raise InputError(source, "angle_limit", "must be below 1 rad")
    mode = MODES[settings.mode]
    if mode.feeds_forward and settings.jerk is None:
        raise InputError(
            source, "jerk", f"{settings.mode} mode needs a jerk bound (feed-forward rates)"
        )
    if settings.model not in mode.models:
        offered = [name for name, m in MODES.items() if settings.model in m.models]
        raise InputError(
            source,
            "model",
            f"{settings.mode} mode has the model(s) {', '.join(mode.models)}; model "
            f"{settings.model} is offered in mode(s) {', '.join(offered)}",
        )
    if mode.needs_snap and settings.snap is None:
        raise InputError(
            source, "snap", f"{settings.mode} mode needs a snap bound (min-snap plans)"
        )
    if (settings.hold_period is None) != (settings.crackle is None):
        raise InputError(
            source,
            "hold_period" if settings.hold_period is None else "crackle",
            "the inter-sample allowance needs both hold_period and crackle",
        )
    if settings.model == "sampled" and settings.hold_period is None:
        raise InputError(source, "hold_period", "model sampled proves a hold: set its period")
    if settings.hold_period is not None and not mode.needs_snap:
        raise InputError(source, "hold_period", "a hold allowance is a flat-rate setting")
    if settings.thrust_leak != "tilt" and not mode.needs_snap:
        raise InputError(source, "thrust_leak", "the thrust leak model is a flat-rate setting")
    if settings.z_objective != "position" and (settings.model != "axes" or mode.rigid_body):
        raise InputError(
            source, "z_objective", "a setting of model axes in modes improved and flat only"
        )
