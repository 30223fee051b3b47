"""The certificate of a flat-rate synthesis (:mod:`drake_codesign.control.synthesis.rate_axes`).

Mode ``flat-rate`` (an extension of DESIGN.md's format): variables e1..e10
(:data:`~drake_codesign.control.flat_rate.FLAT_RATE_VARIABLES`), V = max(V_x, V_y, V_z)
with eta = 1, and the controller's three polynomials are the FEEDBACK
``[k_t (N), v_x, v_y (1/s^2)] = K e``; the flight stack turns them into the wrench with
the law of :func:`~drake_codesign.control.flat_rate.flat_rate_wrench`, whose constants
(rigid body, rotors, yaw hold) are ``notes.rate_law``. ``assumptions.input_lower/upper``
are the certified feedback bounds (-kappa, -V, -V) .. (kappa, V, V); the rotor budget
(``notes.rotor_budget``) proves that on the set every rotor speed stays inside its range.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from drake_codesign.control.certificate import Certificate
from drake_codesign.control.delta import group_bounds
from drake_codesign.control.flat_rate import FLAT_RATE_VARIABLES
from drake_codesign.control.polynomial import MaxOfPolynomials, SparsePolynomial
from drake_codesign.control.rate_blocks import budget as rate_axes_budget
from drake_codesign.control.rate_blocks import law_parameters
from drake_codesign.control.synthesis.engine import step_notes
from drake_codesign.control.synthesis.rate_axes import RateSynthesisResult

_COMMON = (
    "proof for the true rigid-body dynamics (12 states, Newton-Euler, any yaw) under the "
    "flat-rate law, with the wrench realized exactly: the law makes every axis an exact "
    "linear chain (x: e1, e4, e8, e9; y: e2, e5, e7, e10; z: e3, e6) with one gain interval "
    "and a proven bound on the thrust feedback leaking through the tilt "
    "(drake_codesign.control.flat_rate); the rotor budget proves that on the set every "
    "squared rotor speed stays in [0, w_max^2], so the mixer reproduces the wrench exactly "
    "(no clamp); |w_z| <= Omega holds for Ix = Iy because dw_z = k_r (c - w_z) with |c| <= "
    "Omega (for Ix != Iy it is checked by simulation only; run checks it on the flight "
    "at the dense samples). Per-axis vertex conditions "
    "stated as SOS conditions through Drake's native SOS, re-checked with numpy. "
)
_SIMULATION = (
    "The simulated plant is integrated by fixed-step second-order Runge-Kutta at the "
    "inner-loop period (10 ms by default; drake_codesign.sim): its integration error is "
    "not bounded by the proof (the proof is for the exact rigid body), only measured "
    "against finer steps. Rotor speeds are set instantly in the plant (no rotor dynamics "
    "is simulated, so none is neglected)."
)

SOUNDNESS = (
    _COMMON + "The law is proven in continuous time. Not covered by the proof (checked by "
    "simulation only): the 100 Hz sample-and-hold of the law (the wrench is held for 10 "
    "ms; this certificate has no assumptions.hold_period, so no inter-sample allowance is "
    "proven: the proven allowance of drake_codesign.control.hold_allowance has no fixed "
    "point at 100 Hz at these limits, see docs/DESIGN.md; the planned snap, which jumps at "
    "every segment break, is held from the last sample, exact only with every break on the "
    "sample grid: run refuses a segment_duration that is not a whole number of control "
    "periods) and the reference's snap, which must be bounded (a min-snap plan; min-jerk "
    "plans' jerk jumps make the reference ratio rates jump). " + _SIMULATION
)


def hold_soundness(hold_period: float, crackle: float) -> str:
    """notes.soundness of a certificate that proves the sample-and-hold."""
    return (
        _COMMON + f"The sample-and-hold is proven: with the wrench held for at most "
        f"{hold_period:g} s (assumptions.hold_period) and a reference whose snap jumps only "
        f"at sample instants and changes by at most {crackle:g} m/s^5 per axis in between "
        "(assumptions.crackle; a min-snap plan with every segment break on the sample grid "
        "and 7 snap / segment_duration within it), every block carries the proven "
        "inter-sample allowance (notes.hold_allowance, drake_codesign.control."
        "hold_allowance: the held thrust's and torque's drift against the law's, bounded "
        "on the set by analytic bounds, not by sampling) as a bounded disturbance, and the "
        "allowance recomputed from the solved blocks is within the one they carry. The "
        "reference's snap must be bounded (a min-snap plan). " + _SIMULATION
    )


def quadratic_form(P: np.ndarray, indices: tuple[int, ...], n_vars: int) -> SparsePolynomial:
    """e_I' P e_I as a polynomial in ``n_vars`` variables (I = ``indices``)."""
    exponents, coefficients = [], []
    for a, i in enumerate(indices):
        for b in range(a, len(indices)):
            row = np.zeros(n_vars, dtype=np.int64)
            row[i] += 1
            row[indices[b]] += 1
            exponents.append(row)
            coefficients.append(P[a, a] if a == b else 2.0 * P[a, b])
    return SparsePolynomial(np.array(exponents), np.array(coefficients))


def linear_polynomial(gains: np.ndarray) -> SparsePolynomial:
    """sum_i gains[i] e_i (gains (n_vars,)); the zero polynomial when all gains vanish."""
    n = len(gains)
    support = [i for i in range(n) if gains[i] != 0.0]
    if not support:
        return SparsePolynomial.zero(n)
    return SparsePolynomial(np.eye(n, dtype=np.int64)[support], np.asarray(gains)[support])


def _certificate(result, parts, groups: dict, feedback_limit: float, notes: dict) -> Certificate:
    """The flat-rate Certificate of a synthesis ``result`` (its settings, (3, 10) gains K,
    solver, wall time): V = max of ``parts`` with eta = 1, the linear controller of K, the
    group bounds ``groups`` (m, m/s, ratio), the inputs bounded by the thrust deviation (N)
    and ``feedback_limit`` (1/s^2)."""
    s, kappa, V = result.settings, result.settings.thrust_deviation, feedback_limit
    controller = {
        "thrust": linear_polynomial(result.K[0]),
        "u_x": linear_polynomial(result.K[1]),
        "u_y": linear_polynomial(result.K[2]),
    }
    assumptions = replace(s.assumptions(), input_lower=(-kappa, -V, -V), input_upper=(kappa, V, V))
    if s.thrust_leak != "tilt":  # written only when set: "tilt" is what a note's absence means
        notes = {**notes, "thrust_leak": s.thrust_leak}
    return Certificate(
        mode="flat-rate",
        variables=FLAT_RATE_VARIABLES,
        V=MaxOfPolynomials(parts),
        eta=1.0,
        controller=controller,
        delta=groups["all"],
        delta_position=groups["position"],
        delta_velocity=groups["velocity"],
        delta_attitude=groups["attitude"],
        assumptions=assumptions,
        solver=result.solver,
        solve_time_s=round(result.wall_time_s, 3),
        notes=notes,
    )


def certificate_from_rate_axes(result: RateSynthesisResult) -> Certificate:
    """The flat-rate certificate of ``result`` (module docstring)."""
    s = result.settings
    n = len(FLAT_RATE_VARIABLES)
    parts = tuple(quadratic_form(b.P, b.block.indices, n) for b in result.blocks)
    bounds = result.error_bounds() * (1.0 + 1e-7)
    groups = group_bounds(bounds[:8])
    kappa, V = s.thrust_deviation, result.budget.feedback_limit
    notes = {
        "proof": True,
        "synthesis_model": "axes",
        "variables": "e1..e3 position error (m), e4..e6 velocity error (m/s), e7 = rho_y - "
        "r_y, e8 = r_x - rho_x (thrust-direction ratio errors, r = b3_xy / b3_z, rho = a_xy "
        "/ (g + a_z)), e9 = de8/dt, e10 = de7/dt (1/s); controller outputs [k_t (N), v_x, "
        "v_y (1/s^2)] (drake_codesign.control.flat_rate)",
        "set": "{V <= eta}, V = max(V_x, V_y, V_z): one ellipsoid per axis (x: e1, e4, e8, "
        "e9; y: e2, e5, e7, e10; z: e3, e6)",
        "soundness": (
            SOUNDNESS if result.allowance is None else hold_soundness(s.hold_period, s.crackle)
        ),
        "rate_law": law_parameters(s).to_json(),
        "thrust_limit_N": float(s.input_upper[0]),
        "rotor_budget": result.budget.to_json(),
        "angle_limit": s.angle_limit,
        "rate_limit_per_s": s.rate_limit,
        "thrust_deviation_N": kappa,
        "max_pole_radius": s.max_pole_radius,
        "delta_rate_per_s": float(bounds[8:].max()),
        "error_bounds": bounds.tolist(),
        "axes": {
            b.block.name: {
                "gain_interval": list(b.block.gains),
                "disturbance_bound": b.block.disturbance,
                "feedback_limit": b.block.feedback_limit,
                "multiplier": b.multiplier,
                "worst_margin": b.margin,
                "near_miss_shrink": b.shrink,
                "extents": b.extents.tolist(),
            }
            for b in result.blocks
        },
        "steps": step_notes(result.steps),
    }
    if result.allowance is not None:
        notes["hold_allowance"] = result.allowance.to_json()
        notes["hold_allowance_required"] = result.required.to_json()
        for b in result.blocks:
            notes["axes"][b.block.name]["ratio_drift_bound"] = b.block.input_disturbance
    return _certificate(result, parts, groups, V, notes)


def sampled_soundness(hold_period: float, crackle: float, levels, method: str = "triangle") -> str:
    """notes.soundness of a sampled-data certificate (:mod:`.sampled_rate`); ``method``:
    its in-between bound (settings.in_between_bound)."""
    how = (
        "a grid plus a Lipschitz bound over the hold"
        if method == "triangle"
        else "a grid plus a Lipschitz bound over the hold, at each grid point the S-lemma "
        "bound of the flow with the drift box grown to that instant"
    )
    return (
        _COMMON.replace(
            "stated as SOS conditions through Drake's native SOS",
            "of the one-hold map stated as PSD constraints (S-lemma)",
        )  # fmt: skip
        + f"The sample-and-hold is proven in discrete time: with the wrench held for at most "
        f"{hold_period:g} s (assumptions.hold_period) and a reference whose snap jumps only "
        f"at sample instants and changes by at most {crackle:g} m/s^5 per axis in between "
        "(assumptions.crackle; a min-snap plan with every segment break on the sample grid "
        "and 7 snap / segment_duration within it), the exact one-hold map of every chain "
        "(affine in the gain at the sample) with the held feedback, plus the proven bound "
        "of the integrated drift (held thrust and torque against the law's, the gain's "
        "change within the hold; notes.sampled.drift, analytic, not sampled), maps the "
        "sample-time set into itself; between samples the errors stay in the in-between "
        "set, which is V's set {V <= eta} (the sample-time set is {V_k <= 1 / c_k}, c = "
        f"notes.sampled.levels = {[round(c, 4) for c in levels]}, bounded by {how}). "
        "The deltas and error_bounds are those of {V <= "
        "eta}; the feedback bounds (assumptions.input_lower/upper) and the rotor budget are "
        "needed, and proven, at the samples only (the law is read there and held); the "
        "design bounds |e7|, |e8| <= angle_limit, |e9|, |e10| <= rate_limit hold on "
        "{V <= eta}. A flight must start in the sample-time set. " + _SIMULATION
    )


def certificate_from_sampled(result) -> Certificate:
    """The flat-rate certificate of a :class:`~drake_codesign.control.synthesis.sampled_rate.
    SampledSynthesisResult`: V = max_k e' P_k e / c_k with eta = 1 (the in-between set),
    ``notes.sampled`` the levels c_k, the drift bounds and the sample-time bounds."""
    s = result.settings
    n = len(FLAT_RATE_VARIABLES)
    # The stored levels are rounded up (V's parts are P / c: the round trip through the
    # file must not shrink c below what the proof needs); the extents grow by sqrt of it.
    levels = {b.block.name: b.level * (1.0 + 1e-9) for b in result.blocks}
    parts = tuple(
        quadratic_form(b.P / levels[b.block.name], b.block.indices, n) for b in result.blocks
    )
    bounds = result.error_bounds() * (1.0 + 1e-7)
    groups = group_bounds(bounds[:8])
    kappa = s.thrust_deviation
    V = result.blocks[0].block.feedback_limit
    rotors = rate_axes_budget(s)
    notes = {
        "proof": True,
        "synthesis_model": "axes-sampled",
        "variables": "as every flat-rate certificate (drake_codesign.control.flat_rate)",
        "set": "{V <= eta}, V = max(V_x, V_y, V_z), is the in-between set (every time); the "
        "samples stay in {V_k <= 1 / c_k} (notes.sampled)",
        "soundness": sampled_soundness(
            s.hold_period, s.crackle, [b.level for b in result.blocks], s.in_between_bound
        ),
        "rate_law": law_parameters(s).to_json(),
        "thrust_limit_N": float(s.input_upper[0]),
        "rotor_budget": rotors.to_json(),
        "angle_limit": s.angle_limit,
        "rate_limit_per_s": s.rate_limit,
        "thrust_deviation_N": kappa,
        "max_pole_radius": None,
        "delta_rate_per_s": float(bounds[8:].max()),
        "error_bounds": bounds.tolist(),
        "sampled": {
            "levels": levels,
            "drift": result.drift.to_json(),
            "sample_bounds": result.sample_bounds().tolist(),
            **(
                {"in_between_bound": s.in_between_bound} if s.in_between_bound != "triangle" else {}
            ),
        },
        "axes": {
            b.block.name: {
                "gain_interval": list(b.block.gains),
                "feedback_limit": b.block.feedback_limit,
                "multiplier": b.multiplier,
                "worst_margin": b.margin,
                "near_miss_shrink": b.shrink,
                "extents": b.extents.tolist(),
            }
            for b in result.blocks
        },
    }
    return _certificate(result, parts, groups, V, notes)
