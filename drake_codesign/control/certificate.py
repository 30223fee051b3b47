"""The controller certificate: V, eta, the polynomial controller k, the bounds delta.

The JSON format is DESIGN.md's ``drake-codesign/certificate@1``. A certificate
claims that ``{z : V(z) <= eta}`` is forward invariant for the error dynamics of
the z-up 8-state model under the controller, for every planned trajectory within
``assumptions`` (per-axis |v|, |a|, |j| bounds, wind), with inputs inside
``[input_lower, input_upper]``, and that every error in that set is inside the
delta box. :mod:`drake_codesign.control.verify` re-checks the claim without a
solver.
"""

from __future__ import annotations

import json
import logging
import math
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from drake_codesign.control.modes import MODE_NAMES, MODES
from drake_codesign.control.polynomial import (
    MaxOfPolynomials,
    SparsePolynomial,
    lyapunov_from_json,
    polynomial_parts,
)
from drake_codesign.errors import InputError
from drake_codesign.outputs import write_text_atomically
from drake_codesign.vehicle import DEFAULT_VEHICLE
from drake_codesign.wind_extremes import family_rate_bound

FORMAT = "drake-codesign/certificate@1"
CONTROLLER_OUTPUTS = ("thrust", "u_x", "u_y")
RENAMED = {"improved-map0": "flat-map0", "improved-map1": "flat-map1"}
"""Old names of shipped certificates and their presets -> today's (they are flat mode);
the old names keep working (:func:`current_name`)."""
_LOG = logging.getLogger(__name__)
_LIMIT_TOLERANCE = 1e-9


@dataclass(frozen=True)
class PlanFacts:
    """What a coverage check (:meth:`Certificate.check_covers`) needs to know about a flight
    beyond its limits: built once per flight (:meth:`of`), passed whole to every check.

    Attributes:
        spline: the plan's spline family (``"min-jerk"``, ``"min-snap"``); None: unknown
            (a certificate with a snap assumption does not cover it).
        segment_duration: the plan's segment duration, s; None: unknown (a certificate
            that proves the sample-and-hold does not cover it).
        control_period: the flight computer's sample period, s; None: the default flight
            computer's (``ControlTiming().attitude_period``).
    """

    spline: str | None = None
    segment_duration: float | None = None
    control_period: float | None = None

    @classmethod
    def of(cls, planner, control_period: float | None = None) -> PlanFacts:
        """The facts of a mission's planner settings (a
        :class:`~drake_codesign.mission.PlannerSettings`: spline, segment_duration in s)
        flown at ``control_period`` s (None: the default flight computer's)."""
        return cls(planner.spline, float(planner.segment_duration), control_period)


@dataclass(frozen=True)
class Assumptions:
    """What the certificate assumes about the planned trajectory, the UAV and the wind.

    Attributes:
        velocity: per-axis |v_hat| bound, m/s; None where the certificate does not depend on it.
        acceleration: per-axis |a_hat| bound, m/s^2.
        jerk: per-axis |j_hat| bound, m/s^3; None where the certificate does not depend on it.
        input_lower: (3,) lower bounds of [f_t (N), u_x (N m), u_y (N m)].
        input_upper: (3,) upper bounds of the same.
        mass: kg.  Ix, Iy: roll and pitch inertia, kg m^2.  g: gravity, m/s^2 (defaults:
            :data:`~drake_codesign.vehicle.DEFAULT_VEHICLE`).
        wind: per-axis bound on the wind acceleration, m/s^2 (0: no wind assumed).
        snap: per-axis |s_hat| bound, m/s^4 (flat-rate certificates); None: not assumed
            (then not written to the file).
        hold_period: the law's wrench is held for at most this long, s (flat-rate
            certificates that prove the sample-and-hold,
            :mod:`drake_codesign.control.hold_allowance`); None: the continuous-time law
            only, the hold is not covered (not written to the file).
        crackle: with hold_period: per-axis bound of |d snap / dt| between samples, m/s^5;
            the snap may jump only at sample instants (not written when None).
        wind_rate: per-axis bound of the wind's rate |dw/dt|, m/s^3 (a certificate whose set
            moves with the wind: the research model analysis/research_models/wind_rate.py,
            which no shipped certificate uses yet); None:
            the wind is a bound only, it may change sign instantly (not written when None).
    """

    velocity: float | None
    acceleration: float
    jerk: float | None
    input_lower: tuple[float, float, float]
    input_upper: tuple[float, float, float]
    mass: float = DEFAULT_VEHICLE.mass
    Ix: float = DEFAULT_VEHICLE.Ix
    Iy: float = DEFAULT_VEHICLE.Iy
    g: float = DEFAULT_VEHICLE.g
    wind: float = 0.0
    snap: float | None = None
    hold_period: float | None = None
    crackle: float | None = None
    wind_rate: float | None = None


@dataclass(frozen=True)
class Certificate:
    """A tracking controller with its forward-invariant error set and error bounds.

    Attributes:
        mode: the name of its coordinate mode, :data:`drake_codesign.control.modes.MODES`
            (``"paper"``: k(e) only, variables e1..e8; ``"improved"``: feed-forward of the
            reference, the extra variables listed after e and documented in notes;
            ``"flat"``, ``"flat-rate"``: extensions of DESIGN.md, thrust-direction ratio
            errors).
        variables: names of the controller's and V's variables, in column order.
        V: the Lyapunov-like function, a polynomial in ``variables``, or the maximum of
            several (the set is then the intersection of their sublevel sets; file form
            ``{"max": [...]}``, an extension of DESIGN.md's format).
        eta: the level: the certified set is {V <= eta}.
        controller: ``thrust``, ``u_x``, ``u_y`` polynomials in ``variables``.
        delta: inf-norm bound over all 8 error components (m, m/s, rad mixed, as the paper).
        delta_position, delta_velocity, delta_attitude: per-group inf-norm bounds.
        assumptions: what the claim assumes.
        solver: the SOS solver(s) used.  solve_time_s: synthesis wall time, s.
        notes: free-form documentation (variable meanings, remainder bounds, checks done).
    """

    mode: str
    variables: tuple[str, ...]
    V: SparsePolynomial | MaxOfPolynomials
    eta: float
    controller: dict[str, SparsePolynomial]
    delta: float
    delta_position: float
    delta_velocity: float
    delta_attitude: float
    assumptions: Assumptions
    solver: str = ""
    solve_time_s: float = 0.0
    notes: dict[str, Any] = field(default_factory=dict)

    @property
    def proof(self) -> bool:
        """True: a proof for the true dynamics of the named model (``notes.proof``); False:
        numerically checked only (or not stated). A hover-model certificate is never a proof,
        whatever its flag says (its true dynamics are checked numerically only)."""
        return self.notes.get("proof") is True and self.notes.get("synthesis_model") != "hover"

    def to_json(self) -> dict[str, Any]:
        """The DESIGN.md JSON object."""
        assumptions = asdict(self.assumptions)
        assumptions["input_lower"] = list(self.assumptions.input_lower)
        assumptions["input_upper"] = list(self.assumptions.input_upper)
        for key in ("snap", "hold_period", "crackle", "wind_rate"):
            if assumptions[key] is None:
                del assumptions[key]
        return {
            "format": FORMAT,
            "mode": self.mode,
            "variables": list(self.variables),
            "V": self.V.to_json(),
            "eta": self.eta,
            "controller": {name: self.controller[name].to_json() for name in CONTROLLER_OUTPUTS},
            "delta": self.delta,
            "delta_position": self.delta_position,
            "delta_velocity": self.delta_velocity,
            "delta_attitude": self.delta_attitude,
            "assumptions": assumptions,
            "solver": self.solver,
            "solve_time_s": self.solve_time_s,
            "notes": self.notes,
        }

    def save(self, path: str | Path) -> None:
        """Writes the certificate atomically (a temporary file, then a rename)."""
        write_json_atomically(Path(path), self.to_json())

    @staticmethod
    def load(path: str | Path) -> Certificate:
        """Reads and validates a certificate file; raises InputError naming file and key."""
        path = Path(path)
        try:
            text = path.read_text(encoding="utf-8")
        except OSError as error:
            raise InputError(str(path), "", f"cannot read certificate: {error.strerror}") from None
        except UnicodeDecodeError as error:
            raise InputError(
                str(path), f"byte {error.start}", "not UTF-8 text (a certificate is JSON)"
            ) from None
        try:
            data = json.loads(text)
        except json.JSONDecodeError as error:
            raise InputError(
                str(path), f"{error.lineno}:{error.colno}", f"not JSON: {error.msg}"
            ) from None
        return certificate_from_json(data, str(path))

    def check_covers(
        self,
        limits,
        plan: PlanFacts,
        source: str = "certificate",
        wind: float | None = None,
        wind_rate: float | None = None,
    ) -> None:
        """Raises InputError unless the certificate's assumptions cover the mission's limits.

        Args:
            limits: a :class:`drake_codesign.mission.Limits` (per-axis v, a, j bounds).
            plan: the plan's spline family, segment duration and the flight's control
                period (:class:`PlanFacts`). A certificate with a snap assumption needs a
                jerk-continuous plan, so it covers ``plan.spline == "min-snap"`` only. A
                certificate with ``assumptions.hold_period`` (a proven sample-and-hold)
                covers a flight only when the segment duration is given, the period is at
                most hold_period, every segment break (where a min-snap plan's snap jumps)
                is a sample instant (segment_duration a whole number of periods) and the
                plan's crackle bound 7 snap / segment_duration is within
                ``assumptions.crackle``. Without hold_period they are not checked.
            source: the certificate's name for the message.
            wind: the wind bound the flight will see, m/s^2; None: not checked.
            wind_rate: the bound of the flight's wind rate, m/s^3, checked against
                ``assumptions.wind_rate`` when the certificate has one; None: not checked.
        """
        assumed = self.assumptions
        if assumed.hold_period is not None:
            _check_hold(assumed, limits, source, plan.segment_duration, plan.control_period)
        if assumed.snap is not None and plan.spline != "min-snap":
            raise InputError(
                source,
                "assumptions.snap",
                f"certificate assumes a jerk-continuous reference with |snap| <= "
                f"{assumed.snap:g} per axis: it covers min-snap plans only, the mission plans "
                f"{plan.spline or 'an unnamed spline family'} (whose jerk jumps at every waypoint)",
            )
        for name in ("velocity", "acceleration", "jerk", "snap"):
            bound = getattr(assumed, name)
            needed = getattr(limits, name, None)
            if bound is not None and needed is None:
                raise InputError(
                    source,
                    f"assumptions.{name}",
                    f"certificate assumes |{name}| <= {bound:g} per axis, the mission's "
                    f"plan does not bound it (a snap bound needs a min-snap plan)",
                )
            if bound is not None and needed > bound + _LIMIT_TOLERANCE:
                raise InputError(
                    source,
                    f"assumptions.{name}",
                    f"certificate assumes |{name}| <= {bound:g} per axis, "
                    f"the mission allows {needed:g}",
                )
        if wind is not None and wind > assumed.wind + _LIMIT_TOLERANCE:
            raise InputError(
                source,
                "assumptions.wind",
                f"certificate assumes wind <= {assumed.wind:g} m/s^2, asked for {wind:g}",
            )
        rate = assumed.wind_rate
        if rate is not None and wind_rate is not None and wind_rate > rate * (1 + 1e-9):
            raise InputError(
                source,
                "assumptions.wind_rate",
                f"certificate assumes |dw/dt| <= {rate:g} m/s^3, the flight's wind moves up "
                f"to {wind_rate:g}",
            )

    def covers(
        self, limits, plan: PlanFacts, wind: float | None = None, wind_rate: float | None = None
    ) -> bool:
        """True when :meth:`check_covers` would not raise."""
        try:
            self.check_covers(limits, plan, wind=wind, wind_rate=wind_rate)
        except InputError:
            return False
        return True


def _check_hold(assumed: Assumptions, limits, source, segment_duration, control_period) -> None:
    """The hold assumption of :meth:`Certificate.check_covers` (raises InputError)."""
    from drake_codesign.control.hold_allowance import min_snap_crackle

    h = assumed.hold_period
    if control_period is None:
        from drake_codesign.systems.parameters import ControlTiming

        control_period = float(ControlTiming().attitude_period)
    if segment_duration is None:
        raise InputError(
            source,
            "assumptions.hold_period",
            f"certificate proves a wrench held for at most {h:g} s with snap jumps on the "
            f"sample grid only: the plan's segment duration must be given to check it",
        )
    if control_period > h * (1.0 + _LIMIT_TOLERANCE):
        raise InputError(
            source,
            "assumptions.hold_period",
            f"certificate proves a hold of at most {h:g} s, the flight holds for "
            f"{control_period:g} s",
        )
    ratio = segment_duration / control_period
    if abs(ratio - round(ratio)) > 1e-9 * max(ratio, 1.0) or round(ratio) < 1:
        raise InputError(
            source,
            "assumptions.hold_period",
            f"the plan's snap jumps every {segment_duration:g} s, off the {control_period:g} s "
            f"sample grid: certificate assumes snap jumps only at sample instants",
        )
    snap = getattr(limits, "snap", None)
    crackle = None if snap is None else min_snap_crackle(snap, segment_duration)
    if crackle is None or crackle > assumed.crackle * (1.0 + _LIMIT_TOLERANCE):
        raise InputError(
            source,
            "assumptions.crackle",
            f"certificate assumes |d snap/dt| <= {assumed.crackle:g} m/s^5 per axis between "
            f"samples, the plan allows "
            + ("an unbounded snap" if crackle is None else f"{crackle:g} (7 snap / segment)"),
        )


def write_json_atomically(path: Path, data: Any) -> None:
    """Writes ``data`` as indented JSON to ``path``, complete or not at all."""
    write_text_atomically(path, json.dumps(data, indent=1, allow_nan=False) + "\n")


def certificate_from_json(data: Any, source: str) -> Certificate:
    """Validates the JSON object of a certificate; raises InputError naming the key."""
    if not isinstance(data, dict):
        raise InputError(source, "", "a certificate must be a JSON object")
    if data.get("format") != FORMAT:
        raise InputError(source, "format", f"expected {FORMAT!r}, got {data.get('format')!r}")
    known = {
        "format", "mode", "variables", "V", "eta", "controller", "delta", "delta_position",
        "delta_velocity", "delta_attitude", "assumptions", "solver", "solve_time_s", "notes",
    }  # fmt: skip
    unknown = sorted(set(data) - known)
    if unknown:
        raise InputError(source, unknown[0], "unknown key")
    mode = data.get("mode", "paper")
    if mode not in MODE_NAMES:
        raise InputError(source, "mode", f"expected one of {MODE_NAMES}, got {mode!r}")
    variables = data.get("variables")
    if not (
        isinstance(variables, list) and variables and all(isinstance(v, str) for v in variables)
    ):
        raise InputError(source, "variables", "expected a non-empty list of names")
    if len(set(variables)) != len(variables):
        raise InputError(source, "variables", "names must be unique")
    if tuple(variables) != MODES[mode].variables:  # else run reads columns that are not there
        implied = "" if "mode" in data else " (no 'mode' key: the paper's)"
        raise InputError(
            source,
            "variables",
            f"mode {mode}{implied} expects {', '.join(MODES[mode].variables)}",
        )

    def polynomial(key: str, terms: Any) -> SparsePolynomial:
        try:
            return SparsePolynomial.from_json(terms, len(variables))
        except ValueError as error:
            raise InputError(source, key, str(error)) from None

    def lyapunov(terms: Any) -> SparsePolynomial | MaxOfPolynomials:
        try:
            V = lyapunov_from_json(terms, len(variables))
        except ValueError as error:
            raise InputError(source, "V", str(error)) from None
        for k, part in enumerate(polynomial_parts(V)):
            if not len(part.coefficients):
                where = f"V.max[{k}]" if isinstance(V, MaxOfPolynomials) else "V"
                raise InputError(source, where, "a polynomial with no terms (V = 0)")
        return V

    def number(key: str, value: Any, minimum: float | None = None) -> float:
        if (
            isinstance(value, bool)
            or not isinstance(value, int | float)
            or not math.isfinite(value)
        ):
            raise InputError(source, key, f"expected a finite number, got {value!r}")
        if minimum is not None and value < minimum:
            raise InputError(source, key, f"must be >= {minimum:g}, got {value:g}")
        return float(value)

    for key in ("V", "eta", "controller", "delta", "delta_position", "assumptions"):
        if key not in data:
            raise InputError(source, key, "missing")
    controller_data = data["controller"]
    if not isinstance(controller_data, dict) or set(controller_data) != set(CONTROLLER_OUTPUTS):
        raise InputError(source, "controller", f"expected exactly the keys {CONTROLLER_OUTPUTS}")
    controller = {
        name: polynomial(f"controller.{name}", controller_data[name]) for name in CONTROLLER_OUTPUTS
    }
    eta = number("eta", data["eta"])
    if eta <= 0:
        raise InputError(source, "eta", "must be positive")
    deltas = {
        key: number(key, data.get(key, data["delta"]), minimum=0.0)
        for key in ("delta", "delta_position", "delta_velocity", "delta_attitude")
    }
    assumptions = _assumptions_from_json(data["assumptions"], source, number)
    if MODES[mode].feeds_forward and assumptions.jerk is None:
        # Without a jerk bound, check_covers would accept any plan's jerk while verify
        # samples only jerk 0: the file would claim more than verify checks.
        raise InputError(
            source,
            "assumptions.jerk",
            f"missing: mode {mode} feeds the reference's jerk forward, its claim needs a "
            "jerk bound",
        )
    notes = data.get("notes", {})
    if not isinstance(notes, dict):
        raise InputError(source, "notes", "expected an object")
    if "proof" in notes and not isinstance(notes["proof"], bool):
        raise InputError(source, "notes.proof", "expected true or false")
    if notes.get("proof") is True and notes.get("synthesis_model") == "hover":
        raise InputError(
            source, "notes.proof", "a hover-model certificate is checked numerically only"
        )
    solver = data.get("solver", "")
    if not isinstance(solver, str):
        raise InputError(source, "solver", "expected a string")
    certificate = Certificate(
        mode=mode,
        variables=tuple(variables),
        V=lyapunov(data["V"]),
        eta=eta,
        controller=controller,
        assumptions=assumptions,
        solver=solver,
        solve_time_s=number("solve_time_s", data.get("solve_time_s", 0.0), minimum=0.0),
        notes=notes,
        **deltas,
    )
    if MODES[mode].rigid_body:  # its rate law drives the flight: checked here, naming the file
        from drake_codesign.control.flat_rate import law_from_certificate

        law_from_certificate(certificate, source)
    return certificate


def _assumptions_from_json(data: Any, source: str, number) -> Assumptions:
    if not isinstance(data, dict):
        raise InputError(source, "assumptions", "expected an object")
    fields = set(Assumptions.__dataclass_fields__)
    unknown = sorted(set(data) - fields)
    if unknown:
        raise InputError(source, f"assumptions.{unknown[0]}", "unknown key")
    for key in ("acceleration", "input_lower", "input_upper"):
        if key not in data:
            raise InputError(source, f"assumptions.{key}", "missing")

    def optional(key: str) -> float | None:
        value = data.get(key)
        return None if value is None else number(f"assumptions.{key}", value, minimum=0.0)

    def triple(key: str) -> tuple[float, float, float]:
        value = data[key]
        if not (isinstance(value, list) and len(value) == 3):
            raise InputError(source, f"assumptions.{key}", "expected 3 numbers")
        return tuple(number(f"assumptions.{key}[{i}]", v) for i, v in enumerate(value))

    held = data.get("hold_period") is not None
    if held != (data.get("crackle") is not None):
        given, missing = ("hold_period", "crackle") if held else ("crackle", "hold_period")
        raise InputError(
            source,
            f"assumptions.{missing}",
            f"missing: a proven sample-and-hold needs both hold_period and crackle (the file "
            f"gives {given} only)",
        )
    lower, upper = triple("input_lower"), triple("input_upper")
    if np.any(np.asarray(lower) > np.asarray(upper)):
        raise InputError(source, "assumptions.input_lower", "lower bound above upper bound")
    defaults = Assumptions(None, 0.0, None, lower, upper)
    return Assumptions(
        velocity=optional("velocity"),
        acceleration=number("assumptions.acceleration", data["acceleration"], minimum=0.0),
        jerk=optional("jerk"),
        input_lower=lower,
        input_upper=upper,
        mass=number("assumptions.mass", data.get("mass", defaults.mass), minimum=1e-9),
        Ix=number("assumptions.Ix", data.get("Ix", defaults.Ix), minimum=1e-9),
        Iy=number("assumptions.Iy", data.get("Iy", defaults.Iy), minimum=1e-9),
        g=number("assumptions.g", data.get("g", defaults.g)),
        wind=number("assumptions.wind", data.get("wind", defaults.wind), minimum=0.0),
        snap=optional("snap"),
        hold_period=optional("hold_period"),
        crackle=optional("crackle"),
        wind_rate=optional("wind_rate"),
    )


def current_name(name: str) -> str:
    """Today's name of a shipped certificate or preset: ``name`` itself, or for an old name
    (:data:`RENAMED`) its new one, with one notice line on the log (stderr)."""
    new = RENAMED.get(name) if isinstance(name, str) else None
    if new is None:
        return name
    _LOG.warning(
        "note: '%s' is now named '%s' (a flat-mode certificate); the old name is an alias",
        name,
        new,
    )
    return new


def shipped_certificates() -> dict[str, Path]:
    """The certificates shipped as package data, by file stem (``paper``, ``flat-map0``...)."""
    folder = Path(__file__).resolve().parent.parent / "data"
    return {path.stem: path for path in sorted(folder.glob("*.json"))}


def select_certificate(
    limits, plan: PlanFacts, wind: float = 0.0, mode: str | None = None
) -> tuple[str, Certificate]:
    """The shipped certificate with the smallest delta_position that covers ``limits``,
    one that proves the sample-and-hold (``assumptions.hold_period``, which covers the
    plan only when the flight's sampling meets it) before one that does not.

    Args:
        limits: the mission's :class:`~drake_codesign.mission.Limits`.
        plan: the plan's spline family, segment duration and the flight's control period
            (see :meth:`Certificate.check_covers`).
        wind: the wind bound it must also cover, m/s^2 (and the rate of the simulator's
            wind of that bound, :func:`~drake_codesign.wind_extremes.family_rate_bound`, for
            a certificate that assumes one).
        mode: only certificates of this mode (a name of
            :data:`~drake_codesign.control.modes.MODES`); None: any.

    Raises InputError when no shipped certificate covers them.
    """
    candidates = []
    for name, path in shipped_certificates().items():
        certificate = Certificate.load(path)
        if mode not in (None, certificate.mode):
            continue
        if certificate.covers(limits, plan, wind=wind, wind_rate=family_rate_bound(wind)):
            unproven_hold = certificate.assumptions.hold_period is None
            candidates.append((unproven_hold, certificate.delta_position, name, certificate))
    if not candidates:
        raise InputError(
            "mission",
            "limits",
            "no shipped certificate covers these limits; synthesize one "
            "(drake-codesign synthesize) and pass it with --controller",
        )
    *_, name, certificate = min(candidates, key=lambda c: c[:3])
    return name, certificate
