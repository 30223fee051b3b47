"""Regression tests from the independent audit of the flat-rate certificates (issue 12).

Each test states a property the flat-rate claim needs; the ones that fail on the audited
code are ``xfail(strict=True)`` with the counterexample, so they turn into failures (to
be un-marked) the day the hole is closed. analysis/audit_flat_rate.py is the audit.
"""

from __future__ import annotations

import importlib.util
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from drake_codesign.control.certificate import Certificate, PlanFacts, shipped_certificates
from drake_codesign.errors import InputError
from drake_codesign.mission import Limits, load_mission
from drake_codesign.pipeline import mission_certificate
from drake_codesign.systems.reference import on_sample_grid

ROOT = Path(__file__).resolve().parents[1]
MISSIONS = ROOT / "drake_codesign" / "missions"


def test_min_jerk_plan_is_never_flown_with_a_flat_rate_certificate(tmp_path):
    text = (MISSIONS / "fbl-reach-avoid.yaml").read_text()
    assert "spline: min-snap" in text and "snap: 40.0" in text
    path = tmp_path / "min-jerk-with-snap.yaml"
    path.write_text(text.replace("spline: min-snap", "spline: min-jerk"))
    mission = load_mission(str(path))
    assert mission.planner.spline == "min-jerk"
    for wind in (0.0, 0.5):
        try:
            _, certificate = mission_certificate(mission, wind=wind)
        except Exception:  # refusing the mission is a fix too
            continue
        assert certificate.mode != "flat-rate"
    _, certificate = mission_certificate(load_mission(str(MISSIONS / "fbl-reach-avoid.yaml")))
    assert certificate.mode == "flat-rate"  # the min-snap mission itself keeps it


def _audit_script():
    spec = importlib.util.spec_from_file_location("audit_flat_rate", ROOT / "analysis" /
                                                  "audit_flat_rate.py")  # fmt: skip
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def _fly_counterexample(
    period: float, switch: float = 0.0301, name: str = "flat-rate-map1-calm"
) -> tuple[float, int, int]:
    """The audit's counterexample on flat-rate-map1-calm: a point of the set's boundary
    (block y on its ellipsoid), a reference inside the a/j/s boxes (bang-bang snap switching
    every ``switch`` s, |a| <= 2, |j| <= 5, |s| <= 40, seed 2), calm; the FlightComputer at
    ``period``, RK3 at 1e-9. Returns (max V/eta on a 1 ms log, mixer clamps, feedback clips).
    """
    audit_flat_rate = _audit_script()
    audit = audit_flat_rate.Audit(name)
    e = np.array([0.00071, 0.0084, 3e-05, -0.00113, -0.00528, -0.0001, 0.01208, -0.00049,
                  -0.00188, -0.01945])  # fmt: skip
    e = e / np.sqrt(audit.values(e).max())
    a0, j0 = np.array([-1.999, -1.998, 1.999]), np.array([4.996, -5.0, -4.975])
    rng = np.random.default_rng(2)
    trajectory = audit_flat_rate.bang_bang_reference(audit.box, 1.2, switch, rng, a0, j0)
    a = trajectory.derivative(2).value(0.0)[:, 0]
    j = trajectory.derivative(3).value(0.0)[:, 0]
    start = audit_flat_rate.state_of(e, a, j, 3.127, 0.0095, audit.params.g)
    assert abs(audit.values(audit_flat_rate.errors(start, np.zeros(3), np.zeros(3), a, j,
                                                   audit.params.g)).max() - 1) < 1e-6  # fmt: skip
    peak, clamps, clips, _ = audit_flat_rate.fly(
        audit, start, trajectory, 0.37, period, 1.0, np.random.default_rng(2), "python"
    )
    return peak, clamps, clips


def test_audit_script_smoke(capsys, monkeypatch):
    audit_flat_rate = _audit_script()
    monkeypatch.setattr("sys.argv", ["audit_flat_rate.py", "--certificate", "flat-rate-map0-calm",
                                     "--random", "3", "--climb", "0", "--flights", "1",
                                     "--duration", "0.1", "--residual-points", "5"])  # fmt: skip
    audit_flat_rate.main()
    out = capsys.readouterr().out
    assert "| flat-rate-map0-calm | block x | True |" in out
    assert "| flat-rate-map0-calm | rotor budget | True |" in out
    assert out.count("| flat-rate-map0-calm | 0 |") == 3  # one flight, three stacks


def test_fast_sampled_law_stays_in_its_set_from_the_boundary():
    """The continuous-time claim, approximated by the law at 1 kHz: the set holds."""
    peak, clamps, clips = _fly_counterexample(0.001)
    assert peak <= 1.0 + 1e-6 and clamps == 0 and clips == 0


def test_a_hold_certificate_refuses_the_counterexample_reference():
    """(a) The counterexample's snap jumps every 30.1 ms, off the 10 ms sample grid (one
    0.6 ms after a sample): a certificate that proves the hold (assumptions.hold_period,
    crackle) does not cover it, as a plan of that segment duration or at its crackle."""
    base = Certificate.load(shipped_certificates()["flat-rate-map1-calm"])
    held = replace(base, assumptions=replace(base.assumptions, hold_period=0.01, crackle=280.0))
    limits = Limits(velocity=1.0, acceleration=2.0, jerk=5.0, snap=40.0)
    with pytest.raises(InputError, match="off the 0.01 s sample grid"):
        held.check_covers(limits, PlanFacts("min-snap", 0.0301, 0.01))
    with pytest.raises(InputError, match="assumptions.crackle|crackle"):
        held.check_covers(limits, PlanFacts("min-snap", 0.03, 0.01))
    held.check_covers(limits, PlanFacts("min-snap", 1.0, 0.01))


def test_100_hz_flight_with_snap_jumps_on_the_grid_stays_in_its_set():
    """(b), checked by simulation, not proven: the same boundary point and reference family,
    the snap switching every 30 ms (on the 10 ms grid, constant in between): the 100 Hz
    flight of flat-rate-map1-calm stays in its set (V/eta 1.0 at the start, never above)."""
    peak, clamps, clips = _fly_counterexample(0.01, switch=0.03)
    assert peak <= 1.0 + 1e-9 and clamps == 0 and clips == 0


@pytest.mark.xfail(
    strict=True,
    reason="audit: the 100 Hz sample-and-hold of the flat-rate law is not proven at map1 "
    "(flat-rate-map1-calm has no assumptions.hold_period: the proven allowance of "
    "control/hold_allowance.py has no fixed point at 100 Hz at these limits, the smallest "
    "proven hold at map1 is 2 ms with delta_position 86 mm; the sampled-data certificate of "
    "control/sampled_rate.py proves 10 ms at map0, flat-rate-map0-calm-100hz, 8.5 mm, but "
    "has no solution at map1 with jerk 5 at 10 or 5 ms; with jerk 3.5 it proves 10 ms, "
    "flat-rate-map1-calm-100hz, 25.6 mm). This counterexample's reference "
    "breaks the hold assumption (snap jumps at t = 0.1806 s, 0.6 ms after a sample; a hold "
    "certificate refuses it, test above) and reaches V/eta = 1.262 (zero "
    "clamps, zero clips; at 500 Hz and 1 kHz it stays <= 1); with the snap jumps on the "
    "grid the 100 Hz flight stays <= 1 (test above, checked, not proven). Mechanism: the "
    "law holds the old snap's feed-forward d2rho/dt2 for 9.4 ms, so de10/dt is off by about "
    "80/gamma = 6.8 1/s^2 and e10 moves by 0.063 1/s (a third of its 0.2 1/s bound)",
)
def test_100_hz_law_stays_in_its_set_from_the_boundary():
    peak, _, _ = _fly_counterexample(0.01)
    assert peak <= 1.0 + 1e-9


# --- audit of the sampled-data certificate (analysis/audit_sampled_rate.py)

SAMPLED = "flat-rate-map0-calm-100hz"


def _sampled_script():
    spec = importlib.util.spec_from_file_location("audit_sampled_rate", ROOT / "analysis" /
                                                  "audit_sampled_rate.py")  # fmt: skip
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


@pytest.fixture(scope="module")
def sampled():
    module = _sampled_script()
    return module, module.SampledAudit(SAMPLED)


def _s_lemma_margin(P, M, w, lams) -> float:
    """max over lam of min eig([[lam P, 0], [0, 1 - lam]] - [M w]' P [M w])."""
    n = len(P)
    F = np.hstack([M, w[:, None]])
    FPF = F.T @ P @ F
    best = -np.inf
    for lam in lams:
        G = np.zeros((n + 1, n + 1))
        G[:n, :n], G[n, n] = lam * P, 1.0 - lam
        best = max(best, float(np.linalg.eigvalsh(G - FPF)[0]))
    return best


def test_sampled_one_hold_map_and_levels(sampled):
    """The one-hold map (sampled_checks.hold_map's finite sums) equals scipy's expm of the
    augmented matrix; ||M(h)||_P < 1 at both gain ends; the stored in-between levels c are
    at least the dense (s grid of 100 points) sup_s ||M(s)||_P^2 of the undisturbed map."""
    module, audit = sampled
    rows = module.arithmetic(audit, grid=100)
    assert len(rows) == 5
    for _block, _gain, mismatch, contraction, dense, level, short in rows:
        assert mismatch < 1e-12
        assert contraction < 0.99
        assert dense <= level
        assert max(short) < 1.0


@pytest.mark.parametrize("fraction", [1, pytest.param(2, marks=pytest.mark.slow)])
def test_sampled_invariance_by_own_s_lemma(sampled, fraction):
    """The sample-time invariance re-derived: this test's own S-lemma margin (lam grid),
    with the audit's own quadrature of the stored drift rates (effect box W), at the hold
    (10 ms) and at half of it (check_covers accepts a 5 ms period under a 10 ms hold: not
    proven by the certificate, but it holds: margins ~3.6e-3 at 10 ms, ~5.6e-3 at 5 ms)."""
    import itertools

    module, audit = sampled
    h = audit.h / fraction
    saved, audit.h = audit.h, h
    try:
        lams = 1.0 - np.geomspace(1e-4, 0.3, 250)
        for k in range(3):
            W, P = module.effect_box(audit, k), audit.P_sample[k]
            for gain in audit.gains(k):
                M = module.one_hold(*audit.chain(k, gain), h)
                for signs in itertools.product((1.0, -1.0), repeat=len(W) - 1):
                    assert _s_lemma_margin(P, M, W * np.array((1.0, *signs)), lams) > 1e-4
    finally:
        audit.h = saved


def test_sampled_one_hold_of_the_real_stack_stays_in_its_sets(sampled):
    """One 10 ms hold of the real stack (RateLaw -> mix -> rotor_wrench -> the plant's
    derivative, RK4 at 0.05 ms) from points with every block on its sample-time boundary,
    references at the corners of the a/j/s/crackle boxes, any yaw: the next sample in
    {c_k V_k <= 1}, every point in between in {V <= eta}, the residual against the exact
    chain map inside the drift box W (audit run: worst 0.58 of W)."""
    module, audit = sampled
    audit.boxes = [module.effect_box(audit, k) for k in range(3)]
    rng = np.random.default_rng(7)
    for i in range(6):
        x = rng.standard_normal(24)
        x[10:22] = rng.choice([-4.0, 4.0], 12)
        if i < 4:
            at = 0
            for P in audit.P_sample:
                x[at : at + len(P)] = np.linalg.eigh(P)[1][:, i % len(P)]
                at += len(P)
        point = module.decode(audit, x)
        assert np.allclose(audit.sample_values(point[0]), 1.0)
        end, within, residual = module.hold_report(audit, *point, steps=100)
        assert end <= 1.0 and within <= 1.0 and residual <= 1.0


def test_sampled_certificate_coverage():
    """check_covers refuses what the proof does not cover (off-grid snap jumps, crackle too
    high, a longer hold, wind, no segment duration, min-jerk), accepts the mission's plan;
    run fbl-reach-avoid picks the 100 Hz certificate when calm; the crackle ratio 7 of the
    min-snap shape, re-derived from the shape polynomial."""
    certificate = Certificate.load(shipped_certificates()[SAMPLED])
    limits = Limits(velocity=0.75, acceleration=1.0, jerk=5.0, snap=40.0)
    ok = PlanFacts("min-snap", 1.0, 0.01)
    certificate.check_covers(limits, ok, wind=0.0)
    refused = [
        (replace(ok, segment_duration=1.005), 0.0, "off the 0.01 s sample grid"),
        (replace(ok, segment_duration=0.5), 0.0, "assumptions.crackle"),
        (replace(ok, control_period=0.02), 0.0, "hold of at most 0.01"),
        (replace(ok, control_period=0.003), 0.0, "off the 0.003 s sample grid"),
        (ok, 0.1, "assumptions.wind"),
        (replace(ok, segment_duration=None), 0.0, "segment duration must be given"),
        (replace(ok, spline="min-jerk"), 0.0, "min-snap plans only"),
    ]
    for plan, wind, message in refused:
        with pytest.raises(InputError, match=message):
            certificate.check_covers(limits, plan, wind=wind)
    with pytest.raises(InputError, match="assumptions.crackle"):
        certificate.check_covers(replace(limits, snap=41.0), ok)
    name, chosen = mission_certificate(load_mission(str(MISSIONS / "fbl-reach-avoid.yaml")))
    assert name == SAMPLED and chosen.assumptions.hold_period == 0.01
    shape = np.polynomial.Polynomial([0, 0, 0, 0, 35 / 6, -49 / 6, 35 / 9, -5 / 9])
    s = np.linspace(0.0, 1.0, 100001)
    ratio = np.abs(shape.deriv(5)(s)).max() / np.abs(shape.deriv(4)(s)).max()
    assert abs(ratio - 7.0) < 1e-9 and certificate.assumptions.crackle >= 7.0 * 40.0 / 1.0


def _sampled_flight(module, audit, seed: int, duration: float, direction: str):
    rng = np.random.default_rng(seed)
    a0 = rng.uniform(-1, 1, 3) * audit.box[0]
    j0 = rng.uniform(-1, 1, 3) * audit.box[1]
    trajectory = module.grid_reference(audit, duration + 0.1, rng, a0, j0)
    peaks = module.reference_peaks(audit, trajectory)
    assert peaks[0] <= 1.0 and peaks[1] <= 5.0 and peaks[2] <= 40.0 and peaks[3] <= 280.0
    start = module.boundary_start(audit, rng, trajectory, direction)
    return module.fly(audit, start, trajectory, duration)


def test_sampled_100_hz_flight_from_the_boundary(sampled):
    """The FlightComputer at 100 Hz from the sample-time boundary (largest-extent
    eigenvectors), snap +-40 jumping at sample instants, crackle up to 280: max V/eta on a
    0.1 ms log <= 1, the samples in {c_k V_k <= 1}, no clamp, no clip."""
    module, audit = sampled
    dense, samples, clamps, clips = _sampled_flight(module, audit, 3, 0.15, "eigen")
    assert dense <= 1.0 and samples <= 1.0 + 1e-9 and clamps == 0 and clips == 0


@pytest.mark.slow
@pytest.mark.parametrize("seed", [11, 12, 13])
def test_sampled_100_hz_long_flights_from_the_boundary(sampled, seed):
    module, audit = sampled
    dense, samples, clamps, clips = _sampled_flight(module, audit, seed, 1.5, "random")
    assert dense <= 1.0 and samples <= 1.0 + 1e-9 and clamps == 0 and clips == 0


def test_sampled_audit_script_smoke(capsys, monkeypatch):
    module = _sampled_script()
    argv = ["audit_sampled_rate.py", "--random", "2", "--climb", "0", "--flights", "1"]
    monkeypatch.setattr("sys.argv", [*argv, "--duration", "0.03", "--grid", "20"])
    module.main()
    out = capsys.readouterr().out
    low = Certificate.load(shipped_certificates()[SAMPLED]).notes["axes"]["x"]["gain_interval"][0]
    assert f"| x | {low} |" in out and "| 0 | eigen |" in out


def _break_sample_reads(
    segment_duration: float, segments: int = 8, on_grid: bool = False
) -> list[tuple]:
    """(t_k, segment index read, segment index due) at every sample that should be a break:
    a Drake periodic update at 10 ms reads a TrajectorySource of the plan's snap, whose
    breaks are T * j as the planner makes them (planning/minjerk.py)."""
    from pydrake.systems.analysis import Simulator
    from pydrake.systems.framework import DiagramBuilder, LeafSystem
    from pydrake.systems.primitives import TrajectorySource
    from pydrake.trajectories import PiecewisePolynomial

    breaks = segment_duration * np.arange(segments + 1, dtype=float)
    steps = PiecewisePolynomial.ZeroOrderHold(breaks, np.arange(segments + 1.0)[None, :])
    if on_grid:  # as the flight stack builds its sources (systems/diagram.py)
        steps = on_sample_grid(steps, 0.01)

    class Reader(LeafSystem):
        def __init__(self):
            super().__init__()
            self.port = self.DeclareVectorInputPort("snap", 1)
            self.DeclareDiscreteState(1)
            self.reads = []
            self.DeclarePeriodicDiscreteUpdateEvent(0.01, 0.0, self._read)

        def _read(self, context, state):
            self.reads.append((context.get_time(), self.port.Eval(context)[0]))

    builder = DiagramBuilder()
    source = builder.AddSystem(TrajectorySource(steps))
    reader = builder.AddSystem(Reader())
    builder.Connect(source.get_output_port(), reader.port)
    Simulator(builder.Build()).AdvanceTo(segments * segment_duration - 0.5)
    per = round(segment_duration / 0.01)
    return [(t, read, round(t / 0.01) // per) for t, read in reader.reads
            if round(t / 0.01) % per == 0]  # fmt: skip


def test_every_accepted_break_is_read_as_the_new_segment():
    certificate = Certificate.load(shipped_certificates()[SAMPLED])
    limits = Limits(velocity=0.75, acceleration=1.0, jerk=5.0, snap=40.0)
    certificate.check_covers(limits, PlanFacts("min-snap", 1.05, 0.01), wind=0.0)
    assert all(_break_sample_reads(1.0)[k][1] == _break_sample_reads(1.0)[k][2]
               for k in range(7))  # fmt: skip
    # The audit's finding: check_covers (and check_segment_grid, relative tolerance 1e-9)
    # accept 1.05 s at 10 ms, but the plan's break 3 * 1.05 = 3.1500000000000004 s lies 1 ulp
    # after Drake's 315th sample 3.15 s, which reads the OLD segment (also at 6.3 s; 288 of
    # the decimal durations 1.00..10.00 s have such breaks within 40 segments).
    raw = _break_sample_reads(1.05)
    assert any(read != due for _, read, due in raw)
    # The fix: the flight stack moves such breaks onto the sample instants.
    for t, read, due in _break_sample_reads(1.05, on_grid=True):
        assert read == due, f"sample at t = {t!r} s reads segment {read:g}, due {due}"


def test_a_stale_break_snap_hold_would_leave_the_sets(sampled):
    """Why breaks must be read on the grid (the flight stack's on_sample_grid): one 10 ms hold
    with the stale snap of a break read 1 ulp late (the law reads the end of segment j-1,
    -93.33/140 of the new segment's start snap, +-26.67 against +-40 m/s^4, |a| ~ 1, |j| ~ 5,
    crackle ~ 280, all inside the assumptions) from a point with every block on its
    sample-time boundary leaves the sets (audit: max c_k V_k 1.369, V/eta 1.20, residual 19
    times the drift box W); the same hold with the new snap read stays inside."""
    module, audit = sampled
    audit.boxes = [module.effect_box(audit, k) for k in range(3)]
    e = np.array([-0.002818, -0.002855, 0.000807, -0.002009, -0.001168, -0.021151, 0.003762,
                  -0.002615, -0.006059, -0.002542])  # fmt: skip
    for support, P in zip(audit.supports, audit.P_sample, strict=True):
        e[support] /= np.sqrt(e[support] @ P @ e[support])
    a = np.array([-0.999672, -0.999947, -0.999898])
    j = np.array([-4.907371, 4.996911, 4.990232])
    s = np.array([40.0, -40.0, 40.0])
    crackle = np.array([279.941492, 279.95716, -279.807108])
    end, within, residual = module.hold_report(audit, e, a, j, s, crackle, 0.40039, -0.000146,
                                               steps=100, law_snap=-s * 93.333 / 140)  # fmt: skip
    fresh = module.hold_report(audit, e, a, j, s, crackle, 0.40039, -0.000146, steps=100)
    assert max(fresh) <= 1.0  # the same hold with the new snap read: inside (a control)
    assert end > 1.0 or within > 1.0, (end, within, residual)  # the stale read: outside


@pytest.mark.slow
@pytest.mark.xfail(
    strict=True,
    reason="audit: the FlightComputer at 100 Hz, the same boundary start and reference as "
    "test_sampled_100_hz_flight_from_the_boundary but every snap break 1 ulp after its "
    "sample instant (what T * j against Drake's k * 0.01 gives, test above): every sample "
    "reads the stale snap, and the samples leave their set, max c_k V_k = 1.076 within "
    "0.3 s (max V/eta 0.945 on the 0.1 ms log; on-grid breaks: 1.000). The flight stack "
    "no longer flies such breaks (systems/reference.on_sample_grid moves them onto the "
    "samples); this flight builds its own Diagram with the raw breaks",
)
def test_sampled_100_hz_flight_with_breaks_one_ulp_late(sampled):
    module, audit = sampled
    rng = np.random.default_rng(3)
    a0 = rng.uniform(-1, 1, 3) * audit.box[0]
    j0 = rng.uniform(-1, 1, 3) * audit.box[1]
    trajectory = module.grid_reference(audit, 0.4, rng, a0, j0, late=True)
    start = module.boundary_start(audit, rng, trajectory, "eigen")
    dense, samples, clamps, clips = module.fly(audit, start, trajectory, 0.3)
    assert dense <= 1.0 and samples <= 1.0 + 1e-9, (dense, samples)
