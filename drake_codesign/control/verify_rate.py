"""Numeric re-check of a flat-rate certificate: sampling on the 12-state rigid body, numpy
re-checks of its per-axis proof.

For points of the certified set {max(V_x, V_y, V_z) <= 1} (its boundary: one block on
its ellipsoid, the others anywhere inside; the blocks' axes and eigenvectors; then a
hill-climb from the worst points), random yaw angles, body yaw rates |w_z| <= Omega and
references (planned acceleration at the box's vertices and inside, jerk and snap at
their boxes' vertices), the check rebuilds the plant state
(:func:`~drake_codesign.control.flat_rate.state_from_error`), applies the certificate's
controller and the rate law of ``notes.rate_law``, integrates nothing but differentiates
the errors along the rigid body's own Newton-Euler derivative
(:func:`~drake_codesign.control.flat_rate.rigid_body_rates`, a central difference of the
error map along the state and the reference), and checks:

* invariance: dV_k/dt <= 0 for every block on its boundary, at the worst wind vertex;
* rotor range: every squared rotor speed of the wrench (the mixer's exact solution) is
  inside [0, w_max^2] on the set, so the mixer never clamps there;
* feedback bounds: [k_t, v_x, v_y] inside the certificate's input bounds;
* delta: the sampled set and the ellipsoids' exact extents inside the delta boxes;
* a continuous-time certificate (no hold period): its per-axis proof re-checked in numpy,
  the blocks rebuilt from its assumptions, design notes and own vehicle (rotor budget from
  ``notes.rate_law``, thrust cap :func:`thrust_limit`) and each block's vertex conditions
  (:func:`~drake_codesign.control.rate_blocks.recheck`) for the file's P and K.

A certificate that proves the sample-and-hold (``assumptions.hold_period``,
:mod:`drake_codesign.control.hold_allowance`) gets two more checks:

* hold allowance, a numpy re-check of the proof: the blocks rebuilt from the certificate
  with the allowance it carries (``notes.hold_allowance``) pass the vertex re-check of
  :func:`~drake_codesign.control.rate_blocks.recheck`, and the allowance recomputed from V's and
  the controller's matrices is within the carried one;
* the held law on the rigid body, sampled: from points of the set and references at their
  bounds (crackle at its vertices), the wrench of the sample is held for one hold period
  (RK4 of the rigid body) and the drift of the chain inputs against the law's at each
  substep stays inside the allowance.

Sampling can refute a certificate, not prove it; the numpy re-checks confirm or refute the
proof's stated vertex conditions, not the bounds the blocks are built from.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from drake_codesign.control.axis_blocks import off_block_gain
from drake_codesign.control.certificate import CONTROLLER_OUTPUTS, Certificate
from drake_codesign.control.delta import GROUPS
from drake_codesign.control.flat_rate import (
    FLAT_RATE_VARIABLES,
    THRUST_LEAKS,
    RateLawParameters,
    flat_rate_error,
    flat_rate_wrench,
    law_from_certificate,
    rigid_body_rates,
    state_from_error,
)
from drake_codesign.control.hold_allowance import HoldAllowance, HoldInfeasibleError
from drake_codesign.control.polynomial import polynomial_parts
from drake_codesign.control.rate_blocks import (
    INPUT_UPPER,
    RateLimits,
    allowance_of,
    law_parameters,
    rate_blocks,
    recheck,
)
from drake_codesign.control.sampled_checks import (
    SampledBlockSolution,
    check_sampled_block,
    sampled_drift,
)
from drake_codesign.control.verify import (
    CheckResult,
    VerificationReport,
    VerifyOptions,
    positive_note,
)
from drake_codesign.errors import InconsistentLimitsError, InputError
from drake_codesign.systems.mixer import squared_rotor_speeds
from drake_codesign.systems.parameters import QuadrotorParameters

_STEP = 1e-5  # s, central difference of the error map along the flow
_HOLD_SUBSTEPS = 16  # RK4 steps per hold period of the sampled held flight


def rotor_parameters(law: RateLawParameters) -> QuadrotorParameters:
    """The plant parameters the law's rotor constants describe."""
    return QuadrotorParameters(
        mass=law.mass, Ix=law.Ix, Iy=law.Iy, Iz=law.Iz, g=law.g,
        thrust_coefficient=law.thrust_coefficient, arm_length=law.arm_length,
        drag_coefficient=law.drag_coefficient, max_rotor_speed=law.max_rotor_speed,
    )  # fmt: skip


class _Problem:
    def __init__(self, certificate: Certificate, source: str):
        if tuple(certificate.variables) != FLAT_RATE_VARIABLES:
            raise InputError(source, "variables", f"mode flat-rate expects {FLAT_RATE_VARIABLES}")
        self.c = certificate
        self.a = certificate.assumptions
        if self.a.jerk is None or self.a.snap is None:
            raise InputError(source, "assumptions.snap", "flat-rate needs jerk and snap bounds")
        for name in CONTROLLER_OUTPUTS:  # the law's feedback is K e: feedback_gains reads K
            degrees = certificate.controller[name].exponents.sum(axis=1)
            if np.any(degrees != 1):
                raise InputError(
                    source,
                    f"controller.{name}",
                    "a flat-rate controller is the linear feedback K e; a term has degree "
                    f"{int(degrees[degrees != 1][0])}",
                )
        self.law = law_from_certificate(certificate, source)
        self.rotors = rotor_parameters(self.law)
        self.parts = polynomial_parts(certificate.V)
        self.blocks = []
        for k, part in enumerate(self.parts):
            if not np.all(part.exponents.sum(axis=1) == 2):
                raise InputError(source, f"V.max[{k}]", "expected a quadratic form")
            P = np.zeros((10, 10))
            for row, coefficient in zip(part.exponents, part.coefficients, strict=True):
                i, j = np.repeat(np.arange(10), row)
                P[i, j] += coefficient if i == j else coefficient / 2.0
                if i != j:
                    P[j, i] += coefficient / 2.0
            support = np.flatnonzero(np.abs(P).sum(axis=0) > 0)
            self.blocks.append((support, P[np.ix_(support, support)] / certificate.eta))
        self.lower = np.asarray(self.a.input_lower)
        self.upper = np.asarray(self.a.input_upper)
        self.winds = np.array(np.meshgrid(*[[-1.0, 1.0]] * 3)).reshape(3, -1).T * self.a.wind

    def values(self, e: np.ndarray) -> np.ndarray:
        """(n_blocks, n) V_k / eta at points e (n, 10)."""
        return np.stack([np.einsum("ni,ij,nj->n", e[:, s], B, e[:, s]) for s, B in self.blocks])

    def references(self, n: int, rng) -> tuple[np.ndarray, ...]:
        """n random references (a, j, s (n, 3)), yaw (n,) and body yaw rate (n,)."""
        a = self.a
        corners = rng.choice([-1.0, 1.0], (n, 3))
        acceleration = np.where(rng.uniform(size=(n, 1)) < 0.5, corners,
                                rng.uniform(-1, 1, (n, 3))) * a.acceleration  # fmt: skip
        jerk = rng.choice([-1.0, 1.0], (n, 3)) * a.jerk
        snap = rng.choice([-1.0, 1.0], (n, 3)) * a.snap
        psi = rng.uniform(-np.pi, np.pi, n)
        w_z = rng.choice([-1.0, 1.0, 0.0], n) * self.law.yaw_rate_limit
        return acceleration, jerk, snap, psi, w_z

    def evaluate(self, e: np.ndarray, reference) -> dict[str, np.ndarray]:
        """Worst dV/dt of the active blocks, rotor margin, feedback margin: each (n,)."""
        acceleration, jerk, snap, psi, w_z = reference
        n = len(e)
        zero = np.zeros((n, 3))
        g = self.law.g
        state = state_from_error(e, zero, zero, acceleration, jerk, psi, w_z, g)
        feedback = np.stack([np.asarray(self.c.controller[k](e)) for k in CONTROLLER_OUTPUTS], -1)
        wrench = flat_rate_wrench(state, feedback, acceleration, jerk, snap, self.law)
        flow = rigid_body_rates(state, wrench, np.zeros(3), self.law)

        def error_at(h: float) -> np.ndarray:
            # The reference moves along its own Taylor series (p_ref = v_ref = 0 at h = 0).
            p = 0.5 * h * h * acceleration
            v = h * acceleration + 0.5 * h * h * jerk
            return flat_rate_error(
                state + h * flow, p, v, acceleration + h * jerk + 0.5 * h * h * snap,
                jerk + h * snap, g,
            )  # fmt: skip

        rate = (error_at(_STEP) - error_at(-_STEP)) / (2 * _STEP)
        values = self.values(e)
        level = values.max(axis=0)
        worst = np.full(n, -np.inf)
        for (support, B), value in zip(self.blocks, values, strict=True):
            gradient = np.zeros((n, 10))
            gradient[:, support] = 2.0 * e[:, support] @ B
            change = np.einsum("ni,ni->n", gradient, rate)
            change = change + (gradient[:, 3:6] @ self.winds.T).max(axis=1)
            active = value >= level - 1e-9
            worst = np.maximum(worst, np.where(active, change, -np.inf))
        limit = self.rotors.max_rotor_speed**2
        speeds = np.array(squared_rotor_speeds(wrench.T, self.rotors)).T  # (n, 4)
        rotor = np.minimum(speeds, limit - speeds).min(axis=1) / limit
        bounds = np.minimum(feedback - self.lower, self.upper - feedback).min(axis=1)
        return {"derivative": worst, "rotor": rotor, "feedback": bounds}

    def boundary(self, n: int, rng) -> np.ndarray:
        """n points of the set's boundary: a random block on its ellipsoid, the others inside."""
        e = np.zeros((n, 10))
        on = rng.integers(0, len(self.blocks), n)
        for k, (support, B) in enumerate(self.blocks):
            u = rng.standard_normal((n, len(support)))
            u /= np.sqrt(np.einsum("ni,ij,nj->n", u, B, u))[:, None]
            radius = np.where(on == k, 1.0, rng.uniform(0, 1, n) ** (1.0 / len(support)))
            e[:, support] = u * radius[:, None]
        return e

    def special_points(self) -> np.ndarray:
        """Each block's axes and eigenvectors scaled to its boundary (others at zero)."""
        points = []
        for support, B in self.blocks:
            directions = np.vstack([np.eye(len(support)), np.linalg.eigh(B)[1].T])
            directions = np.vstack([directions, -directions])
            scale = np.sqrt(np.einsum("ni,ij,nj->n", directions, B, directions))
            block = np.zeros((len(directions), 10))
            block[:, support] = directions / scale[:, None]
            points.append(block)
        return np.vstack(points)


def feedback_gains(certificate: Certificate) -> np.ndarray:
    """(3, 10) K of the certificate's linear controller [k_t, v_x, v_y] = K e."""
    eye = np.eye(len(FLAT_RATE_VARIABLES))
    zero = np.zeros((1, len(FLAT_RATE_VARIABLES)))
    return np.stack(
        [np.asarray(certificate.controller[k](eye)) - np.asarray(certificate.controller[k](zero))
         for k in CONTROLLER_OUTPUTS]
    )  # fmt: skip


def held_flight(error, reference, crackle, gains, law: RateLawParameters, period, substeps):
    """The rigid body flown for ``period`` s with the law's wrench held, step by step.

    From plant states with errors ``error`` (n, 10) and the reference (a, j, s (n, 3), yaw
    psi (n,), body yaw rate w_z (n,)) at the sample, the wrench of the law with feedback
    ``gains`` (3, 10) is held while the reference moves with constant ``crackle`` (n, 3),
    m/s^5. Yields, after each of the ``substeps`` RK4 steps, the plant states x (n, 12), the
    held wrench, and the reference (p, v, a, j, s) relative to the sample's position and
    velocity (each (n, 3)).
    """
    acceleration, jerk, snap, psi, w_z = reference
    zero = np.zeros((len(error), 3))
    state = state_from_error(error, zero, zero, acceleration, jerk, psi, w_z, law.g)
    held = flat_rate_wrench(state, error @ gains.T, acceleration, jerk, snap, law)

    def flow(x):
        return rigid_body_rates(x, held, zero, law)

    dt = period / substeps
    x = state
    for k in range(substeps):
        k1 = flow(x)
        k2 = flow(x + 0.5 * dt * k1)
        k3 = flow(x + 0.5 * dt * k2)
        k4 = flow(x + dt * k3)
        x = x + dt / 6.0 * (k1 + 2 * k2 + 2 * k3 + k4)
        t, c = (k + 1) * dt, crackle
        p = acceleration * t**2 / 2 + jerk * t**3 / 6 + snap * t**4 / 24 + c * t**5 / 120
        v = acceleration * t + jerk * t**2 / 2 + snap * t**3 / 6 + c * t**4 / 24
        a = acceleration + jerk * t + snap * t**2 / 2 + c * t**3 / 6
        j = jerk + snap * t + c * t**2 / 2
        yield x, held, (p, v, a, j, snap + c * t)


def held_errors(
    error: np.ndarray,
    reference: tuple[np.ndarray, ...],
    crackle: np.ndarray,
    gains: np.ndarray,
    law: RateLawParameters,
    period: float,
    substeps: int = 20,
) -> np.ndarray:
    """(n, substeps + 1, 10) errors of the rigid body flown with the law's wrench held.

    From plant states with errors ``error`` (n, 10) and the reference (a, j, s (n, 3), yaw
    psi (n,), body yaw rate w_z (n,)) at the sample, the wrench of the law with feedback
    ``gains`` (3, 10) is held for ``period`` s while the reference moves with constant
    ``crackle`` (n, 3), m/s^5; RK4 with ``substeps`` steps, the errors at every step.
    """
    steps = held_flight(error, reference, crackle, gains, law, period, substeps)
    out = [error] + [flat_rate_error(x, p, v, a, j, law.g) for x, _, (p, v, a, j, _) in steps]
    return np.stack(out, axis=1)


def held_drift(
    error: np.ndarray,
    reference: tuple[np.ndarray, ...],
    crackle: np.ndarray,
    gains: np.ndarray,
    law: RateLawParameters,
    period: float,
    substeps: int = _HOLD_SUBSTEPS,
) -> dict[str, np.ndarray]:
    """The drift of the chain inputs within one hold on the rigid body, sampled.

    From plant states with errors ``error`` (n, 10) and the reference (a, j, s (n, 3), yaw
    psi (n,), body yaw rate w_z (n,)) at the sample, the law's wrench is held for
    ``period`` s while the reference moves with constant ``crackle`` (n, 3), m/s^5 (RK4,
    ``substeps`` steps). At every substep the error derivative under the held wrench is
    compared with the one under the law evaluated there (a central difference of the error
    map along the difference of the two plant derivatives; it is linear in it).

    Returns:
        per point (n,): ``ratio`` max |w| (1/s^2, the e9/e10 rows), ``thrust`` max
        |delta_f| (m/s^2, the e6 row), ``velocity`` max |delta_f r_x|, |delta_f r_y|.
    """
    n, g = len(error), law.g
    zero = np.zeros((n, 3))
    worst = {"ratio": np.zeros(n), "thrust": np.zeros(n), "velocity": np.zeros(n)}
    for x, held, (p, v, a, j, s) in held_flight(
        error, reference, crackle, gains, law, period, substeps
    ):
        e = flat_rate_error(x, p, v, a, j, g)
        law_wrench = flat_rate_wrench(x, e @ gains.T, a, j, s, law)
        change = rigid_body_rates(x, held, zero, law) - rigid_body_rates(x, law_wrench, zero, law)
        h = 1e-4
        d = (flat_rate_error(x + h * change, p, v, a, j, g)
             - flat_rate_error(x - h * change, p, v, a, j, g)) / (2 * h)  # fmt: skip
        worst["ratio"] = np.maximum(worst["ratio"], np.abs(d[:, 8:10]).max(axis=1))
        worst["thrust"] = np.maximum(worst["thrust"], np.abs(d[:, 5]))
        worst["velocity"] = np.maximum(worst["velocity"], np.abs(d[:, 3:5]).max(axis=1))
    return worst


def _held_references(problem, a, n: int, rng) -> tuple[tuple, np.ndarray]:
    """``n`` random references that stay within the assumptions ``a`` through a whole hold:
    the sample's acceleration, jerk and snap scaled down by what a crackle of
    ``a.crackle`` (m/s^5) adds over ``a.hold_period`` s; returns ((acceleration, jerk, snap,
    psi, w_z) as :meth:`problem.references` gives them, (n, 3) crackle of +-a.crackle)."""
    h = a.hold_period
    keep = {
        "acceleration": a.acceleration - (a.jerk * h + a.snap * h**2 / 2 + a.crackle * h**3 / 6),
        "jerk": a.jerk - (a.snap * h + a.crackle * h**2 / 2),
        "snap": a.snap - a.crackle * h,
    }
    acceleration, jerk, snap, psi, w_z = problem.references(n, rng)
    reference = (
        acceleration * max(keep["acceleration"], 0.0) / a.acceleration,
        jerk * max(keep["jerk"], 0.0) / a.jerk,
        snap * max(keep["snap"], 0.0) / a.snap,
        psi,
        w_z,
    )
    return reference, rng.choice([-1.0, 1.0], (n, 3)) * a.crackle


def _block_matrices(problem: _Problem, blocks, source: str) -> tuple[list, list]:
    """(P (n, n), K (n,)) of each of ``blocks`` from the certificate's V parts and gains.

    Raises:
        InputError: V is not max(V_x, V_y, V_z) on the blocks' variables.
    """
    gains = feedback_gains(problem.c)
    parts = {tuple(support): B for support, B in problem.blocks}
    if any(tuple(b.indices) not in parts for b in blocks):  # each block's indices are sorted
        raise InputError(source, "V", "expected V = max(V_x, V_y, V_z) on the axis blocks")
    P = [parts[tuple(b.indices)] for b in blocks]
    K = [gains[b.output, list(b.indices)] for b in blocks]
    return P, K


def _axes_recheck(problem: _Problem, source: str) -> CheckResult:
    """A continuous-time certificate's proof conditions re-checked in numpy: the blocks
    rebuilt from its assumptions, design notes and own vehicle (the rotor budget), each
    block's vertex conditions (:func:`~drake_codesign.control.rate_blocks.recheck`:
    invariance with its best multiplier, the feedback and state limits on its ellipsoid)
    for the file's P and K."""
    limits = _limits_of(problem, source, "notes")
    try:
        blocks = rate_blocks(limits)
    except InconsistentLimitsError as error:
        return _budget_failure(limits, error)
    P, K = _block_matrices(problem, blocks, source)
    margins = [recheck(b, p, k) for b, p, k in zip(blocks, P, K, strict=True)]
    between = off_block_gain(feedback_gains(problem.c), blocks)
    return CheckResult(
        "per-axis proof (numpy re-check of every block's vertex conditions, the rotor "
        "budget of its own vehicle)",
        len(margins),
        -1.0 if between else float(np.min(margins)),
        ", ".join(f"{b.name} {m:.3g}" for b, m in zip(blocks, margins, strict=True))
        + f"; feedback limit {blocks[0].feedback_limit:.4g} 1/s^2"
        + (f"; {between}" if between else ""),
    )


def _hold_checks(problem: _Problem, options: VerifyOptions, source: str, rng, say):
    """The two hold checks of the module docstring (a certificate with hold_period)."""
    c, a = problem.c, problem.a
    notes = c.notes
    limits = _limits_of(problem, source, "notes.hold_allowance")
    try:
        carried = HoldAllowance.from_json(notes["hold_allowance"])
    except (KeyError, TypeError, ValueError) as error:
        raise InputError(source, "notes.hold_allowance", f"bad or missing: {error}") from None
    say("hold allowance: numpy re-check of the blocks with it, and recomputed from V and K")
    try:
        blocks = rate_blocks(limits, carried)
    except InconsistentLimitsError as error:
        return (_budget_failure(limits, error),)
    P, K = _block_matrices(problem, blocks, source)
    margins = [recheck(b, p, k) for b, p, k in zip(blocks, P, K, strict=True)]
    detail = f"carried {carried.ratio_drift:.3g} 1/s^2, {carried.thrust_drift:.3g} m/s^2"
    between = off_block_gain(feedback_gains(c), blocks)
    if between:
        margins.append(-1.0)
        detail += f"; {between}"
    try:
        required = allowance_of(limits, blocks, P, K)
        margins += [
            carried.ratio_drift - required.ratio_drift,
            carried.thrust_drift - required.thrust_drift,
            carried.velocity_disturbance - required.velocity_disturbance,
        ]
        detail += f"; required {required.ratio_drift:.3g}, {required.thrust_drift:.3g}"
    except HoldInfeasibleError as error:
        margins.append(-1.0)
        detail += f"; {error}"
    proof = CheckResult(
        f"hold allowance (proof re-check, numpy): blocks invariant with the {a.hold_period:g} "
        "s hold's drift, recomputed allowance within the carried one",
        len(margins),
        float(np.min(margins)),  # np.min: a NaN margin fails, never drops out
        detail,
    )
    n = max(options.n_boundary // 4, 8)
    say(f"held law: {n} holds of {a.hold_period:g} s on the rigid body")
    inside = problem.boundary(n, rng) * rng.uniform(0.0, 0.98, (n, 1))
    h = a.hold_period
    reference, crackle = _held_references(problem, a, n, rng)
    drift = held_drift(inside, reference, crackle, feedback_gains(c), problem.law, h)
    margin = float(
        np.min(
            [
                (carried.ratio_drift - drift["ratio"]).min(),
                (carried.thrust_drift - drift["thrust"]).min(),
                (carried.velocity_disturbance - drift["velocity"]).min(),
            ]
        )
    )
    sampled = CheckResult(
        "held law on the rigid body (sampled): chain-input drift within the allowance",
        n * _HOLD_SUBSTEPS,
        margin,
        f"max ratio drift {drift['ratio'].max():.3g} of {carried.ratio_drift:.3g} 1/s^2, "
        f"thrust drift {drift['thrust'].max():.3g} of {carried.thrust_drift:.3g} m/s^2",
    )
    return proof, sampled


def thrust_limit(certificate: Certificate, source: str = "certificate") -> float:
    """The thrust cap (N) a flat-rate certificate's budget was sized under: its
    ``notes.thrust_limit_N`` (the synthesis' ``input_upper[0]``), or, in a file that
    predates that note, 2 m g of its own rigid body (the cap every such file was made with:
    :data:`~drake_codesign.control.rate_blocks.INPUT_UPPER`'s 9.81 N is 2 m g at 0.5 kg).
    ``assumptions.input_upper`` cannot say it: in this mode it holds the feedback bounds."""
    a = certificate.assumptions
    if "thrust_limit_N" not in certificate.notes:
        return 2.0 * a.mass * a.g
    return positive_note(certificate.notes, "thrust_limit_N", source)


def _budget_failure(limits: RateLimits, error: InconsistentLimitsError) -> CheckResult:
    """The failed check of a certificate whose vehicle's rotors cannot give what its set
    needs (the budget recomputed from its own ``notes.rate_law``)."""
    law = law_parameters(limits)
    return CheckResult(
        "rotor budget of the certificate's own vehicle (notes.rate_law, analytic)",
        1,
        -1.0,
        f"{error}; vehicle m {law.mass:g} kg, arm {law.arm_length:g} m, b "
        f"{law.thrust_coefficient:g} N s^2, w_max {law.max_rotor_speed:.6g} rad/s, thrust cap "
        f"{limits.input_upper[0]:g} N",
    )


_DESIGN_NOTES = ("angle_limit", "rate_limit_per_s", "thrust_deviation_N")
"""The design bounds a flat-rate certificate's re-check rebuilds its blocks from."""


def _limits_of(problem: _Problem, source: str, field: str) -> RateLimits:
    """The limits a flat-rate certificate's assumptions and notes describe (the blocks'
    :class:`~drake_codesign.control.rate_blocks.RateLimits`), about its own vehicle: the
    rate law ``notes.rate_law`` and the thrust cap :func:`thrust_limit`."""
    a, notes = problem.a, problem.c.notes
    leak = notes.get("thrust_leak", "tilt")
    if leak not in THRUST_LEAKS:
        raise InputError(source, "notes.thrust_leak", f"expected one of {THRUST_LEAKS}")
    design = {key: positive_note(notes, key, source) for key in _DESIGN_NOTES}
    try:
        return RateLimits(
            acceleration=a.acceleration, jerk=a.jerk, snap=a.snap, wind=a.wind, mass=a.mass,
            Ix=a.Ix, Iy=a.Iy, g=a.g, angle_limit=design["angle_limit"],
            rate_limit=design["rate_limit_per_s"],
            thrust_deviation=design["thrust_deviation_N"], thrust_leak=leak,
            hold_period=a.hold_period, crackle=a.crackle, law=problem.law,
            input_upper=(thrust_limit(problem.c, source), *INPUT_UPPER[1:]),
        )  # fmt: skip
    except (KeyError, TypeError, ValueError) as error:
        raise InputError(source, field, f"bad or missing: {error}") from None


def _sampled_checks(problem: _Problem, options: VerifyOptions, source: str, rng, say):
    """A sampled-data certificate's checks (:mod:`~drake_codesign.control.sampled_checks`):
    the discrete conditions and the in-between level re-checked in numpy from V, K and the
    drift recomputed from the assumptions; rotor range and feedback bounds on the
    sample-time set; the delta box; held flights on the rigid body from the sample-time
    set's boundary (they stay in {V <= eta} and end in the sample-time set)."""
    c, a = problem.c, problem.a
    if a.hold_period is None or a.crackle is None:
        raise InputError(source, "assumptions.hold_period", "a sampled certificate needs it")
    limits = _limits_of(problem, source, "notes")
    try:
        levels = c.notes["sampled"]["levels"]
        levels = {k: positive_note(levels, k, source, "notes.sampled.levels") for k in levels}
        blocks = rate_blocks(limits)
        drift = sampled_drift(limits)
    except InconsistentLimitsError as error:  # the vehicle's rotors do not fit the set
        return VerificationReport((_budget_failure(limits, error),))
    except (KeyError, TypeError, ValueError, AttributeError) as error:
        raise InputError(source, "notes.sampled", f"bad or missing: {error}") from None
    parts = {tuple(support): B for support, B in problem.blocks}
    if any(tuple(b.indices) not in parts for b in blocks) or set(levels) != {"x", "y", "z"}:
        raise InputError(source, "V", "a sampled certificate needs V = max(V_x, V_y, V_z)")
    say("sampled-data proof: one-hold conditions and in-between level, numpy")
    gains = feedback_gains(c)
    margins, details = [], []
    between = off_block_gain(gains, blocks)
    if between:
        margins.append(-1.0)
        details.append(between)
    sample_scale = np.ones(10)
    for b in blocks:
        level = levels[b.name]
        P = parts[tuple(b.indices)] * level
        K = gains[b.output, list(b.indices)]
        check = check_sampled_block(SampledBlockSolution(b, P, K, 0.0, 0.0, level), drift)
        margins += [check["margin"], level - check["level"]]
        details.append(f"{b.name}: c {level:.4f} needs {check['level']:.4f}")
        sample_scale[list(b.indices)] = 1.0 / np.sqrt(level)
    proof = CheckResult(
        f"sampled-data proof (numpy): {a.hold_period:g} s one-hold map keeps the sample-time "
        "set, in-between level within c",
        len(margins),
        float(np.min(margins)),  # np.min: a NaN margin fails, never drops out
        "; ".join(details),
    )
    n = options.n_boundary
    samples = problem.boundary(n, rng) * sample_scale
    inside = problem.evaluate(samples, problem.references(n, rng))
    rotor = CheckResult(
        "rotor speeds inside [0, w_max] on the sample-time set, sampled (no mixer clamp)",
        n,
        float(inside["rotor"].min()),
        "margin as a fraction of w_max^2",
    )
    feedback = CheckResult(
        "feedback bounds on the sample-time set, sampled",
        n,
        float(inside["feedback"].min()),
        f"bounds {problem.lower.tolist()} .. {problem.upper.tolist()}",
    )
    bounds = np.zeros(8)
    for name, part in GROUPS.items():
        bounds[part] = getattr(c, f"delta_{name}")
    bounds = np.minimum(bounds, c.delta)
    exact = np.zeros(10)
    for support, B in problem.blocks:
        exact[support] = np.maximum(exact[support], np.sqrt(np.diag(np.linalg.inv(B))))
    box = CheckResult(
        "delta box contains the in-between set {V <= eta} (exact extents)",
        8,
        float((bounds - exact[:8]).min()),
        f"extents {np.round(exact, 4).tolist()}",
    )
    m = max(options.n_boundary // 4, 8)
    say(f"held law: {m} holds of {a.hold_period:g} s on the rigid body")
    start = problem.boundary(m, rng) * sample_scale
    h = a.hold_period
    reference, crackle = _held_references(problem, a, m, rng)
    flights = held_errors(start, reference, crackle, gains, problem.law, h, _HOLD_SUBSTEPS)
    between = problem.values(flights.reshape(-1, 10)).max()
    last = flights[:, -1]
    end = np.stack([
        levels[b.name] * np.einsum("ni,ij,nj->n", last[:, list(b.indices)],
                                   parts[tuple(b.indices)], last[:, list(b.indices)])
        for b in blocks
    ])  # fmt: skip
    held = CheckResult(
        "held law on the rigid body (sampled): stays in {V <= eta}, ends in the sample set",
        m * _HOLD_SUBSTEPS,
        float(np.min([1.0 - between, 1.0 - end.max()])),
        f"max V/eta between samples {between:.4f}, max c_k V_k at the next sample {end.max():.4f}",
    )
    return VerificationReport((proof, rotor, feedback, box, held))


def verify_flat_rate(
    certificate: Certificate,
    options: VerifyOptions | None = None,
    source: str = "certificate",
    progress: Callable[[str], None] | None = None,
) -> VerificationReport:
    """The checks of the module docstring (never raises on a failed check)."""
    options = options or VerifyOptions()
    say = progress or (lambda line: None)
    problem = _Problem(certificate, source)
    rng = np.random.default_rng(options.seed)
    for _support, B in problem.blocks:
        if np.linalg.eigvalsh(B)[0] <= 0:
            return VerificationReport(
                (CheckResult("V positive definite", 1, float(np.linalg.eigvalsh(B)[0]), ""),)
            )
    if "sampled" in certificate.notes:
        return _sampled_checks(problem, options, source, rng, say)
    repeats = 4
    boundary = np.vstack([problem.boundary(options.n_boundary, rng), problem.special_points()])
    boundary = np.repeat(boundary, repeats, axis=0)
    reference = problem.references(len(boundary), rng)
    say(f"flat-rate invariance and rotor range at {len(boundary)} boundary samples")
    result = problem.evaluate(boundary, reference)
    say(f"hill-climbing from the {options.n_adversarial} worst samples")
    boundary, reference, result = _climb(problem, boundary, reference, result, options, rng)
    inside = problem.boundary(options.n_interior, rng) * rng.uniform(0, 1, (options.n_interior, 1))
    inner = problem.evaluate(inside, problem.references(len(inside), rng))
    points = np.vstack([boundary, inside])
    bounds = np.zeros(8)
    for name, part in GROUPS.items():
        bounds[part] = getattr(certificate, f"delta_{name}")
    bounds = np.minimum(bounds, certificate.delta)
    exact = np.zeros(10)
    for support, B in problem.blocks:
        exact[support] = np.maximum(exact[support], np.sqrt(np.diag(np.linalg.inv(B))))
    extent = np.abs(points).max(axis=0)
    rotor = np.concatenate([result["rotor"], inner["rotor"]])
    feedback = np.concatenate([result["feedback"], inner["feedback"]])
    checks = (
        CheckResult(
            "invariance on the rigid body, sampled (dV/dt <= 0 on V = eta)",
            len(boundary) * len(problem.winds),
            float(-result["derivative"].max()),
            f"{len(boundary)} boundary samples (random yaw, |w_z| <= Omega, reference "
            f"vertices) incl. {options.n_adversarial} hill-climbed, {len(problem.winds)} winds; "
            f"worst dV/dt {result['derivative'].max():.3e}",
        ),
        CheckResult(
            "rotor speeds inside [0, w_max] on the set, sampled (no mixer clamp)",
            len(rotor),
            float(rotor.min()),
            "margin as a fraction of w_max^2",
        ),
        CheckResult(
            "feedback bounds on the set, sampled",
            len(feedback),
            float(feedback.min()),
            f"bounds {problem.lower.tolist()} .. {problem.upper.tolist()}",
        ),
        CheckResult(
            "delta box contains the set (sampled and exact extents)",
            len(points) + 8,
            float(np.min([(bounds - extent[:8]).min(), (bounds - exact[:8]).min()])),
            f"extents {np.round(exact, 4).tolist()}",
        ),
    )
    if problem.a.hold_period is not None:
        checks += _hold_checks(problem, options, source, rng, say)
    else:
        checks += (_axes_recheck(problem, source),)
    return VerificationReport(checks)


def _climb(problem: _Problem, boundary, reference, result, options: VerifyOptions, rng):
    """Random-perturbation ascent of dV/dt (and of the rotor deficit) from the worst samples."""
    score = result["derivative"] - result["rotor"]
    order = np.argsort(score)[-options.n_adversarial :]
    e = boundary[order]
    ref = tuple(x[order] for x in reference)
    best = {k: v[order] for k, v in result.items()}
    current = score[order]
    a = problem.a
    for step in range(options.climb_steps):
        size = 0.3 * (1.0 - step / max(options.climb_steps, 1)) + 0.02
        trial = e + size * rng.standard_normal(e.shape) * np.abs(e).max(axis=0)
        values = problem.values(trial)
        trial = trial / np.sqrt(values.max(axis=0))[:, None]  # back onto the boundary
        acceleration = np.clip(ref[0] + size * a.acceleration * rng.standard_normal(ref[0].shape),
                               -a.acceleration, a.acceleration)  # fmt: skip
        trial_ref = (acceleration, ref[1], ref[2], ref[3] + size * rng.standard_normal(len(e)),
                     ref[4])  # fmt: skip
        out = problem.evaluate(trial, trial_ref)
        trial_score = out["derivative"] - out["rotor"]
        better = trial_score > current
        e = np.where(better[:, None], trial, e)
        ref = tuple(np.where(better[:, None] if x.ndim == 2 else better, t, x)
                    for x, t in zip(ref, trial_ref, strict=True))  # fmt: skip
        best = {k: np.where(better, out[k], best[k]) for k in best}
        current = np.where(better, trial_score, current)
    boundary = np.vstack([boundary, e])
    reference = tuple(np.concatenate([x, y]) for x, y in zip(reference, ref, strict=True))
    result = {k: np.concatenate([result[k], best[k]]) for k in result}
    return boundary, reference, result
