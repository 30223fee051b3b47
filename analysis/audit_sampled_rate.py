"""Independent adversarial audit of the sampled-data flat-rate certificate (issue 12).

The claim of ``flat-rate-map0-calm-100hz``: the flat-rate law sampled and held at 10 ms
keeps the true rigid body's errors in {V <= eta} between samples and the samples in
{V_k <= 1 / c_k} per block (c = notes.sampled.levels), for any reference with |snap| <=
assumptions.snap, snap jumps only at sample instants and |d snap/dt| <= assumptions.crackle.

Built on analysis/audit_flat_rate.py (its own rotations, error map and inverse map; the
certificate's V parts; the law that flies, the real mixer and plant derivative), without
control/synthesis/sampled_rate.py's formulas except where a number is compared with it:

* ``arithmetic``: the one-hold map of each chain by scipy's matrix exponential of the
  augmented [[A, B], [0, 0]] (against sampled_checks.hold_map), the sample-time contraction
  ||M(h)||_P, the in-between level sup_s ||M(s)||_P^2 on a dense s grid (a lower bound of
  the true level, which must not exceed the stored c), and ||M(s)||_P at shorter holds
  (a period below hold_period is accepted by check_covers: is it proven?).
* ``holds``: one hold of the real stack (RateLaw -> mix -> rotor_wrench ->
  rigid_body_derivatives, RK4 at 0.05 ms) from points of the sample-time set, with a
  reference of constant crackle in the hold: the residual e_{k+1} - M(h, gamma_k) e_k per
  component against the stored effect box W, and V at the end and densely in between.
  Random, eigenvector and hill-climbed (Nelder-Mead) starts.
* ``flights``: the FlightComputer at 100 Hz in a Drake Diagram (RK3 at 1e-9), from the
  sample-time set's boundary, under a reference whose snap jumps (bang-bang +-snap) only
  at sample instants with crackle +-C in between, |a|, |j| inside the boxes: max V/eta on a
  0.1 ms log and max_k c_k V_k at the samples.

Sampling can refute a certificate, never prove it. Prints tables; exit 0 always.
"""

from __future__ import annotations

import argparse
import importlib.util
import math
from pathlib import Path

import numpy as np
from pydrake.polynomial import Polynomial
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import TrajectorySource, VectorLogSink
from pydrake.trajectories import PiecewisePolynomial
from scipy.linalg import expm
from scipy.optimize import minimize

from drake_codesign.control.certificate import CONTROLLER_OUTPUTS
from drake_codesign.systems.flight_computer import FlightComputer
from drake_codesign.systems.mixer import mix
from drake_codesign.systems.parameters import AttitudeLoopGains, ControlTiming
from drake_codesign.systems.quadrotor import QuadrotorPlant, rigid_body_derivatives, rotor_wrench

NAME = "flat-rate-map0-calm-100hz"
BLOCKS = ("x", "y", "z")


def _audit_module():
    path = Path(__file__).resolve().parent / "audit_flat_rate.py"
    spec = importlib.util.spec_from_file_location("audit_flat_rate", path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


base = _audit_module()


class SampledAudit(base.Audit):
    """The certificate with its sample-time matrices P_k (V_k = e' P_k e / c_k, eta = 1)."""

    def __init__(self, name: str = NAME):
        super().__init__(name)
        notes = self.certificate.notes["sampled"]
        self.levels = np.array([notes["levels"][b] for b in BLOCKS])
        self.P_sample = [P * c for P, c in zip(self.P, self.levels, strict=True)]
        self.h = self.certificate.assumptions.hold_period
        self.crackle = self.certificate.assumptions.crackle
        c = self.certificate
        self.K = np.array([[float(c.controller[k](row)) for row in np.eye(10)]
                           for k in CONTROLLER_OUTPUTS])  # fmt: skip
        self.drift = notes["drift"]

    def sample_values(self, e) -> np.ndarray:
        """e' P_k e (3,): <= 1 on the sample-time set."""
        return self.values(e) * self.levels

    def chain(self, k: int, gamma: float | None = None):
        """(A (n, n), B (n, 1), K (n,)) of block k at gain gamma (x: +, y: -; None: z)."""
        support = self.supports[k]
        n = len(support)
        A, B = np.zeros((n, n)), np.zeros((n, 1))
        A[0, 1] = 1.0
        if n == 2:
            B[1, 0] = 1.0 / self.params.mass
            output = 0
        else:
            A[1, 2], A[2, 3], B[3, 0] = gamma, 1.0, 1.0
            output = 2 if 7 in support else 1
        return A, B, self.K[output, support]

    def gains(self, k: int) -> list[float | None]:
        """The gain interval's ends of block k (notes.axes; None for z)."""
        if len(self.supports[k]) == 2:
            return [None]
        return list(self.certificate.notes["axes"][BLOCKS[k]]["gain_interval"])

    def block_gain(self, k: int, a_z: float, e) -> float | None:
        """The chain gain at the sample: g + a_z (x: +, y: -), plus the held thrust feedback
        k_t / m (k_t = K[0] e, e (10,) the sample's errors) for a certificate whose leak is
        ``notes.thrust_leak`` "split" (its (k_t/m) e8 is in the gain, not in W)."""
        if len(self.supports[k]) == 2:
            return None
        gain = self.params.g + a_z
        if self.certificate.notes.get("thrust_leak") == "split":
            gain += float(self.K[0] @ e) / self.params.mass
        return (1.0 if k == 0 else -1.0) * gain


def one_hold(A, B, K, s: float) -> np.ndarray:
    """M(s) = e^{A s} + int_0^s e^{A t} dt B K by the augmented matrix exponential."""
    n = A.shape[0]
    big = np.zeros((n + 1, n + 1))
    big[:n, :n], big[:n, n:] = A, B
    E = expm(big * s)
    return E[:n, :n] + E[:n, n:] @ K[None, :]


def p_norm(P, M) -> float:
    """||P^{1/2} M P^{-1/2}||_2 (the induced norm of e -> M e in the metric of P)."""
    values, vectors = np.linalg.eigh(P)
    half = vectors @ np.diag(np.sqrt(values)) @ vectors.T
    half_inv = vectors @ np.diag(1.0 / np.sqrt(values)) @ vectors.T
    return float(np.linalg.norm(half @ M @ half_inv, 2))


def arithmetic(audit: SampledAudit, grid: int = 2000) -> list[tuple]:
    """Per block and gain vertex: (block, gain, |hold_map - expm|, ||M(h)||_P,
    dense sup_s ||M(s)||_P^2, stored c, [||M(s)||_P at h/2, h/5, h/10])."""
    from drake_codesign.control.sampled_checks import hold_map

    rows = []
    for k in range(3):
        P = audit.P_sample[k]
        for gamma in audit.gains(k):
            A, B, K = audit.chain(k, gamma)
            Ad, Bd = hold_map(A, B, audit.h)
            mismatch = float(np.abs(Ad + Bd @ K[None, :] - one_hold(A, B, K, audit.h)).max())
            dense = max(p_norm(P, one_hold(A, B, K, s)) for s in np.linspace(0, audit.h, grid))
            short = [p_norm(P, one_hold(A, B, K, audit.h / d)) for d in (2, 5, 10)]
            rows.append((BLOCKS[k], gamma, mismatch, p_norm(P, one_hold(A, B, K, audit.h)),
                         dense**2, audit.levels[k], short))  # fmt: skip
    return rows


def effect_box(audit: SampledAudit, k: int, points: int = 400) -> np.ndarray:
    """W (n,): componentwise bound of the held disturbance's effect at the hold's end, from
    the stored drift rates (notes.sampled.drift: x/y velocity row d0 + d1 t, x/y last row
    R t, z velocity row f' t), by this script's own quadrature of
    int_0^h |e^{A (h - t)}| d(t) dt at the largest |gain|."""
    d = audit.drift
    n = len(audit.supports[k])
    d0, d1 = np.zeros(n), np.zeros(n)
    if n == 2:
        d0[1], d1[1] = d["z_velocity"]
        gamma = None
    else:
        d0[1], d1[1] = d["xy_velocity"]
        d1[3] = d["ratio_rate"]
        gamma = d["max_gain"]
    A, _, _ = audit.chain(k, gamma)
    t = np.linspace(0.0, audit.h, points + 1)
    values = np.array([np.abs(expm(A * (audit.h - ti))) @ (d0 + d1 * ti) for ti in t])
    return np.trapezoid(values, t, axis=0) * (1 + 1e-6)


# --- one hold of the real stack ------------------------------------------------------------


def fly_hold(audit: SampledAudit, e, a, j, s, crackle, psi, w_z, steps: int = 200,
             law_snap=None):  # fmt: skip
    """One hold of h s of the real stack from errors e (10,) against a reference (a, j, s
    (3,), constant crackle (3,)) at p = v = 0: errors (steps + 1, 10). ``law_snap`` (3,):
    the snap the law reads at the sample, when not the reference's (a stale segment)."""
    g = audit.params.g
    state = base.state_of(e, a, j, psi, w_z, g)
    _, _, wrench = audit.wrench(state, a, j, s if law_snap is None else law_snap)
    speeds, _ = mix(wrench.tolist(), audit.params)
    thrust, *torques = rotor_wrench(speeds, audit.params)

    def flow(x):
        rates = rigid_body_derivatives(
            x.tolist(), thrust, torques, [0.0] * 3, audit.params, sin=math.sin, cos=math.cos
        )
        return np.array(rates)

    dt = audit.h / steps
    x, out = state, [base.errors(state, np.zeros(3), np.zeros(3), a, j, g)]
    for i in range(steps):
        k1 = flow(x)
        k2 = flow(x + 0.5 * dt * k1)
        k3 = flow(x + 0.5 * dt * k2)
        k4 = flow(x + dt * k3)
        x = x + dt / 6.0 * (k1 + 2 * k2 + 2 * k3 + k4)
        t = (i + 1) * dt
        p = a * t**2 / 2 + j * t**3 / 6 + s * t**4 / 24 + crackle * t**5 / 120
        v = a * t + j * t**2 / 2 + s * t**3 / 6 + crackle * t**4 / 24
        out.append(base.errors(x, p, v, a + j * t + s * t**2 / 2 + crackle * t**3 / 6,
                               j + s * t + crackle * t**2 / 2, g))  # fmt: skip
    return np.array(out)


def hold_report(audit: SampledAudit, e, a, j, s, crackle, psi, w_z, steps: int = 200,
                law_snap=None):  # fmt: skip
    """(max_k c_k V_k at the hold's end (<= 1 claimed), max V/eta within (<= 1 claimed),
    max_j |residual_j| / W_j over the blocks (<= 1 claimed))."""
    trace = fly_hold(audit, e, a, j, s, crackle, psi, w_z, steps, law_snap)
    end = float(audit.sample_values(trace[-1]).max())
    within = float(max(audit.values(x).max() for x in trace))
    worst = 0.0
    for k in range(3):
        support = audit.supports[k]
        A, B, K = audit.chain(k, audit.block_gain(k, a[2], e))
        residual = trace[-1][support] - one_hold(A, B, K, audit.h) @ e[support]
        worst = max(worst, float((np.abs(residual) / audit.boxes[k]).max()))
    return end, within, worst


def decode(audit: SampledAudit, x):
    """Unbounded x (19,) -> (e on the sample-time boundary of every block, a, j, s, crackle,
    psi, w_z) inside the certificate's assumptions."""
    e = np.zeros(10)
    at = 0
    for support, P in zip(audit.supports, audit.P_sample, strict=True):
        u = x[at : at + len(support)]
        at += len(support)
        e[support] = u / math.sqrt(max(u @ P @ u, 1e-300))
    box = np.array([audit.box[0], audit.box[1], audit.box[2], audit.crackle])
    ref = np.tanh(x[at : at + 12]).reshape(4, 3) * box[:, None]
    psi = math.pi * math.tanh(x[at + 12])
    w_z = audit.omega * math.tanh(x[at + 13])
    return e, ref[0], ref[1], ref[2], ref[3], psi, w_z


def holds(audit: SampledAudit, n_random: int, n_climb: int, iterations: int, rng) -> dict:
    """Random + eigenvector starts on the boundary, then Nelder-Mead on each target."""
    audit.boxes = [effect_box(audit, k) for k in range(3)]
    size = 10 + 14
    best = {"end": (-math.inf, None), "within": (-math.inf, None), "residual": (-math.inf, None),
            "n": 0}  # fmt: skip

    def run(x):
        point = decode(audit, x)
        values = hold_report(audit, *point, steps=40)
        best["n"] += 1
        for key, value in zip(("end", "within", "residual"), values, strict=True):
            if value > best[key][0]:
                best[key] = (value, x.copy())
        return values

    starts = []
    for i in range(n_random):
        x = rng.standard_normal(size)
        x[10:22] = rng.choice([-4.0, 4.0], 12)
        if i < 10:  # eigenvector directions of every block's P (largest extent first)
            at = 0
            for P in audit.P_sample:
                vectors = np.linalg.eigh(P)[1]
                x[at : at + len(P)] = vectors[:, i % len(P)] * rng.choice([-1.0, 1.0])
                at += len(P)
        starts.append((run(x), x))
    for key in range(3):
        ranked = sorted(starts, key=lambda item, key=key: -item[0][key])
        for _, x0 in ranked[:n_climb]:
            minimize(lambda x, key=key: -run(x)[key], x0, method="Nelder-Mead",
                     options={"maxiter": iterations, "xatol": 1e-6, "fatol": 1e-12})  # fmt: skip
    # Re-evaluate the extremes at the fine step (the search used 40 steps).
    final = {}
    for key in ("end", "within", "residual"):
        point = decode(audit, best[key][1])
        final[key] = (hold_report(audit, *point, steps=200), point)
    final["n"] = best["n"]
    return final


# --- flights of the FlightComputer ----------------------------------------------------------


def grid_reference(
    audit: SampledAudit, duration: float, rng, a0, j0, late: bool = False
) -> PiecewisePolynomial:
    """Position (3, 1): on each 10 ms sample interval a snap s0 +- C t (quintic), s0 = +-snap
    (jumping only at sample instants), crackle +-C; |a|, |j| kept in their boxes by a
    limiter, then the whole plan scaled into the a/j/s boxes if it overshoots. ``late``:
    every break 1 ulp after its sample instant (as T * j can be after Drake's k * h)."""
    A, J, S = audit.box
    C, h = audit.crackle, audit.h
    n = int(round(duration / h))
    x = np.zeros((3, 4))
    x[:, 2], x[:, 3] = 0.9 * np.asarray(a0), 0.9 * np.asarray(j0)
    target = rng.choice([-1.0, 1.0], 3)
    segments, breaks = [], [0.0]
    for i in range(n):
        if rng.uniform() < 0.2:
            target = rng.choice([-1.0, 1.0], 3)
        rows = []
        for axis in range(3):
            p, v, a, j = x[axis]
            want = target[axis] * J
            stop = a + j * abs(j) / (2 * S)
            if abs(stop) > 0.95 * A:
                want = -math.copysign(J, stop)
            s0 = float(np.clip((want - j) / h, -S, S))
            s0 = math.copysign(S, s0) if abs(s0) > 0.5 * S else s0
            c = -math.copysign(C, s0) * rng.uniform(0.5, 1.0)  # ramps towards the other side
            c = float(np.clip(c, (-S - s0) / h, (S - s0) / h))
            rows.append([Polynomial(np.array([p, v, a / 2, j / 6, s0 / 24, c / 120]))])
            x[axis] = [p + v * h + a * h**2 / 2 + j * h**3 / 6 + s0 * h**4 / 24 + c * h**5 / 120,
                       v + a * h + j * h**2 / 2 + s0 * h**3 / 6 + c * h**4 / 24,
                       a + j * h + s0 * h**2 / 2 + c * h**3 / 6,
                       j + s0 * h + c * h**2 / 2]  # fmt: skip
        segments.append(np.array(rows, dtype=object))
        breaks.append(np.nextafter((i + 1) * h, np.inf) if late else (i + 1) * h)
    trajectory = PiecewisePolynomial(segments, breaks)
    t = np.linspace(0, duration, 40001)
    peaks = [np.abs(trajectory.derivative(k).vector_values(t)).max() for k in (2, 3, 4)]
    scale = min(1.0, *(b / p for p, b in zip(peaks, audit.box, strict=True))) * (1 - 1e-6)
    if scale < 1.0:
        trajectory = PiecewisePolynomial(
            [np.array([[Polynomial(np.array(trajectory.getPolynomial(i, r, 0).GetCoefficients())
                                   * scale)] for r in range(3)], dtype=object)
             for i in range(len(segments))], breaks)  # fmt: skip
    return trajectory


def reference_peaks(audit: SampledAudit, trajectory) -> tuple[float, float, float, float]:
    """(max |a|, |j|, |s|, |crackle|) of the plan on a dense grid."""
    t = np.linspace(trajectory.start_time(), trajectory.end_time(), 40001)
    return tuple(float(np.abs(trajectory.derivative(k).vector_values(t)).max())
                 for k in (2, 3, 4, 5))  # fmt: skip


def fly(audit: SampledAudit, start, trajectory, duration: float, log_period: float = 1e-4):
    """FlightComputer at the hold period, python plant, RK3 at 1e-9, calm: (max V/eta on the
    log, max c_k V_k at the samples t = k h (just before the sample's update), clamps, clips)."""
    builder = DiagramBuilder()
    plant = builder.AddSystem(QuadrotorPlant(audit.params))
    computer = builder.AddSystem(FlightComputer(audit.certificate, audit.params,
                                                AttitudeLoopGains(),
                                                ControlTiming(audit.h, audit.h)))  # fmt: skip
    reference = builder.AddSystem(TrajectorySource(trajectory, output_derivative_order=3))
    snap = builder.AddSystem(TrajectorySource(trajectory.derivative(4)))
    wind = builder.AddSystem(TrajectorySource(PiecewisePolynomial(np.zeros((3, 1)))))
    builder.Connect(wind.get_output_port(), plant.GetInputPort("wind"))
    builder.Connect(computer.GetOutputPort("rotor_speeds"), plant.GetInputPort("rotor_speeds"))
    builder.Connect(plant.GetOutputPort("state"), computer.GetInputPort("plant_state"))
    builder.Connect(reference.get_output_port(), computer.GetInputPort("reference"))
    builder.Connect(snap.get_output_port(), computer.GetInputPort("snap"))
    log = builder.AddSystem(VectorLogSink(12, log_period))
    builder.Connect(plant.GetOutputPort("state"), log.get_input_port())
    diagram = builder.Build()
    simulator = Simulator(diagram)
    context = simulator.get_mutable_context()
    plant.GetMyMutableContextFromRoot(context).SetContinuousState(start)
    integrator = simulator.get_mutable_integrator()
    integrator.set_target_accuracy(1e-9)
    integrator.set_maximum_step_size(log_period)
    simulator.AdvanceTo(duration)
    data = log.FindLog(context)
    g = audit.params.g
    dense, samples = [], []
    every = int(round(audit.h / log_period))
    for i, (t, x) in enumerate(zip(data.sample_times(), data.data().T, strict=True)):
        ref = [trajectory.derivative(k).value(t)[:, 0] for k in range(4)]
        e = base.errors(x, ref[0], ref[1], ref[2], ref[3], g)
        dense.append(audit.values(e).max())
        if i % every == 0:
            samples.append(audit.sample_values(e).max())
    root = computer.GetMyContextFromRoot(context)
    clamps = int(computer.GetOutputPort("clamp_events").Eval(root)[0])
    clips = int(computer.GetOutputPort("saturation_events").Eval(root)[0])
    return max(dense), max(samples), clamps, clips


def boundary_start(audit: SampledAudit, rng, trajectory, direction: str = "random"):
    """A plant state with every block on its sample-time boundary (e' P_k e = 1)."""
    e = np.zeros(10)
    for i, (support, P) in enumerate(zip(audit.supports, audit.P_sample, strict=True)):
        if direction == "random":
            u = rng.standard_normal(len(support))
        else:  # the largest-extent eigenvector
            u = np.linalg.eigh(P)[1][:, 0] * (1 if i % 2 == 0 else -1)
        e[support] = u / math.sqrt(u @ P @ u)
    a = trajectory.derivative(2).value(0.0)[:, 0]
    j = trajectory.derivative(3).value(0.0)[:, 0]
    psi, w_z = rng.uniform(-math.pi, math.pi), audit.omega * rng.uniform(-1.0, 1.0)
    return base.state_of(e, a, j, psi, w_z, audit.params.g)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--certificate", default=NAME)
    parser.add_argument("--random", type=int, default=60, help="random one-hold starts")
    parser.add_argument("--climb", type=int, default=2, help="Nelder-Mead starts per target")
    parser.add_argument("--iterations", type=int, default=300)
    parser.add_argument("--flights", type=int, default=3)
    parser.add_argument("--duration", type=float, default=1.0, help="flight length, s")
    parser.add_argument("--grid", type=int, default=2000, help="s points of the dense level")
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args()
    rng = np.random.default_rng(args.seed)
    audit = SampledAudit(args.certificate)
    print("| block | gain | hold_map - expm | ||M(h)||_P | dense sup_s ||M(s)||_P^2 | stored c "
          "| ||M(s)||_P at h/2, h/5, h/10 |")  # fmt: skip
    print("|---|---|---|---|---|---|---|")
    for block, gamma, mismatch, contraction, dense, level, short in arithmetic(audit, args.grid):
        print(f"| {block} | {gamma} | {mismatch:.1e} | {contraction:.6f} | {dense:.6f} | "
              f"{level:.6f} | {', '.join(f'{v:.6f}' for v in short)} |")  # fmt: skip
    if args.random > 0:
        out = holds(audit, args.random, args.climb, args.iterations, rng)
        print(f"\none-hold search ({out['n']} holds): worst of each target, re-flown at 0.05 ms")
        print("| target | max c_k V_k at h | max V/eta in [0, h] | max |residual| / W |")
        print("|---|---|---|---|")
        for key in ("end", "within", "residual"):
            (end, within, residual), _ = out[key]
            print(f"| {key} | {end:.6f} | {within:.6f} | {residual:.4f} |")
    print("\n| flight | start | max |a|, |j|, |s|, |crackle| | max V/eta (0.1 ms) | "
          "max c_k V_k at samples | clamps | clips |")  # fmt: skip
    print("|---|---|---|---|---|---|---|")
    for flight in range(args.flights):
        a0 = rng.uniform(-1, 1, 3) * audit.box[0]
        j0 = rng.uniform(-1, 1, 3) * audit.box[1]
        trajectory = grid_reference(audit, args.duration + 0.1, rng, a0, j0)
        direction = "eigen" if flight == 0 else "random"
        start = boundary_start(audit, rng, trajectory, direction)
        peaks = reference_peaks(audit, trajectory)
        dense, samples, clamps, clips = fly(audit, start, trajectory, args.duration)
        print(f"| {flight} | {direction} | {', '.join(f'{p:.3g}' for p in peaks)} | "
              f"{dense:.6f} | {samples:.6f} | {clamps} | {clips} |", flush=True)  # fmt: skip


if __name__ == "__main__":
    main()
