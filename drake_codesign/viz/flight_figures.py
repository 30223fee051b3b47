"""How the flight went against its bounds: tracking errors, inputs, rotor speeds, separation.

Every panel draws its bound as a black line (``gid`` ``"bound"`` or ``"limit"``, so tests
can find it) and states in its title whether the logged values stayed inside.
"""

from __future__ import annotations

from itertools import combinations

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.figure import Figure  # noqa: E402
from matplotlib.lines import Line2D  # noqa: E402
from matplotlib.ticker import FuncFormatter  # noqa: E402

from drake_codesign.control.modes import MODES  # noqa: E402
from drake_codesign.systems.parameters import QuadrotorParameters  # noqa: E402
from drake_codesign.viz.colors import drone_colors  # noqa: E402
from drake_codesign.viz.requirements import separation_windows  # noqa: E402
from drake_codesign.viz.sampling import planned_states  # noqa: E402

LIMIT_TOLERANCE = 1e-9
"""Relative distance to a limit below which a logged command counts as at the limit."""
ROTOR_TOLERANCE = 1e-3
"""Fraction of w_max within which a logged rotor speed counts as at a limit: the mixer's
priority clamp bisects its torque scale, so a clamped rotor lands near, not on, its limit."""
SATURATION_MARK = {"marker": "x", "color": "red", "linestyle": "", "markersize": 5}


def run_title(mission, sim, certificate=None, certificate_name: str | None = None) -> str:
    """'<mission>: certificate <name> (<mode>), wind <bound> m/s^2 (seed s)', the parts known."""
    parts = [mission.name if mission is not None else "flight"]
    if certificate is not None and hasattr(certificate, "mode"):
        parts.append(f"certificate {certificate_name or '(unnamed)'} ({certificate.mode} mode)")
    wind = getattr(sim, "wind", None)
    if wind is not None:
        parts.append(f"wind {wind.bound:g} m/s^2 (seed {wind.seed})" if wind.bound else "no wind")
    return parts[0] + ": " + ", ".join(parts[1:]) if len(parts) > 1 else parts[0]


def error_groups(bounds) -> list[tuple[str, str, str, slice, float]]:
    """(group, what it measures, unit, error columns, bound) for position, velocity, attitude.

    Args:
        bounds: a Certificate (its per-group deltas and mode: paper mode's attitude error is
            roll and pitch themselves, improved mode's against the reference attitude, flat
            mode's thrust-direction ratios, no unit) or one float delta for every group.
    """
    if hasattr(bounds, "delta_position"):
        deltas = (bounds.delta_position, bounds.delta_velocity, bounds.delta_attitude)
    else:
        deltas = (float(bounds),) * 3
    mode = MODES.get(getattr(bounds, "mode", None))
    if mode is None:
        attitude = ("roll, pitch, in the certificate's coordinates", "rad")
    else:
        attitude = (mode.attitude_description, "-" if mode.attitude_is_ratio else "rad")
    return [
        ("position", "p - p_ref", "m", slice(0, 3), deltas[0]),
        ("velocity", "v - v_ref", "m/s", slice(3, 6), deltas[1]),
        ("attitude", attitude[0], attitude[1], slice(6, 8), deltas[2]),
    ]


def tracking_error_figure(sim, bounds, mission=None, certificate_name: str | None = None) -> Figure:
    """Inf-norm tracking error per group and UAV on the dense log, each against its bound.

    Args:
        sim: SimulationResult (its dense log: the samples the chain checks).
        bounds: as :func:`error_groups`.
        mission, certificate_name: for the title.
    """
    groups = error_groups(bounds)
    names = tuple(sim.dense_tracking_error)
    colors = drone_colors(names)
    continuous = sim.position_error_bound()
    eta = getattr(bounds, "eta", None)
    with_v = eta is not None and bool(sim.dense_lyapunov)
    figure, axes = plt.subplots(
        4 if with_v else 3, 1, figsize=(13, 11 if with_v else 8.5), sharex=True
    )
    t = sim.dense_trace.t
    if with_v:
        _lyapunov_panel(axes[3], t, sim.dense_lyapunov, eta, colors)
    for (group, what, unit, columns, delta), ax in zip(groups, axes[:3], strict=True):
        maxima = [0.0]
        for name, error in sim.dense_tracking_error.items():
            worst = np.abs(error[:, columns]).max(axis=1)
            maxima.append(float(worst.max()))
            label = f"{name}: max {worst.max():.3g}"
            if group == "position":
                label += f", between samples <= {continuous[name]:.3g}"
            ax.plot(t, worst, linewidth=1.0, color=colors[name], label=label)
        ax.axhline(
            delta,
            color="k",
            linestyle="--",
            linewidth=1.2,
            gid="bound",
            label=f"certified bound {delta:.3g} {unit}",
        )
        worst_overall = float(np.max(maxima))  # NaN stays NaN (Python's max would drop it)
        ax.set_ylim(0.0, 1.15 * float(np.nanmax([delta, worst_overall])))
        ax.set_ylabel(f"|{group} error| ({unit})")
        worst_text = f"max {worst_overall:.3g} {unit}"
        if group == "position":  # the chain checks the continuous-time bound
            worst_overall = float(np.max([worst_overall, *continuous.values()]))
            worst_text += f" (between samples <= {worst_overall:.3g} {unit})"
        verdict = _verdict(worst_overall, delta, "within its bound", "EXCEEDS its bound")
        ax.set_title(
            f"{group} ({what}): {worst_text} vs bound {delta:.3g} {unit}: {verdict}",
            fontsize=10,
        )
        ax.legend(fontsize=8, loc="upper left", bbox_to_anchor=(1.01, 1.0), borderaxespad=0.0)
        ax.grid(alpha=0.3)
    axes[-1].set_xlabel("t (s)")
    figure.suptitle(
        f"tracking error (inf-norm per group, every {sim.dense_trace.sample_period:g}"
        f" s)\n{run_title(mission, sim, bounds, certificate_name)}"
    )
    figure.tight_layout()
    return figure


def _verdict(worst: float, bound: float, within: str, beyond: str) -> str:
    """A panel title's verdict: ``within`` when ``worst`` <= ``bound``, ``beyond`` when
    above it, and "not measured (NaN)" when ``worst`` is NaN (the chain fails it too)."""
    if np.isnan(worst):
        return "not measured (NaN)"
    return within if worst <= bound else beyond


def _lyapunov_panel(ax, t: np.ndarray, lyapunov: dict[str, np.ndarray], eta: float, colors):
    """V(z(t)) / eta per UAV against 1, the certified set's boundary (the chain's V link).

    Args:
        t: (m,) dense log times, s; lyapunov: drone -> (m,) V on that log; eta: the level.
    """
    maxima = [0.0]
    for name, values in lyapunov.items():
        ratio = np.asarray(values) / eta
        maxima.append(float(ratio.max()))
        ax.plot(t, ratio, linewidth=1.0, color=colors[name], label=f"{name}: max {ratio.max():.3g}")
    worst = float(np.max(maxima))  # NaN stays NaN (Python's max would drop it)
    ax.axhline(1.0, color="k", linestyle="--", linewidth=1.2, gid="bound", label="V = eta")
    ax.set_ylim(0.0, 1.15 * float(np.nanmax([1.0, worst])))
    ax.set_ylabel("V / eta (-)")
    verdict = _verdict(worst, 1.0, "inside the certified set", "LEAVES the certified set")
    ax.set_title(f"V / eta: max {worst:.3g} vs 1 (at the samples): {verdict}", fontsize=10)
    ax.legend(fontsize=8, loc="upper left", bbox_to_anchor=(1.01, 1.0), borderaxespad=0.0)
    ax.grid(alpha=0.3)


def at_limit(
    values: np.ndarray, lower: float, upper: float, tolerance: float = LIMIT_TOLERANCE
) -> np.ndarray:
    """Mask of ``values`` within ``tolerance`` (relative to the larger limit, at least
    absolute) of ``lower`` or ``upper``."""
    scale = tolerance * max(1.0, abs(lower), abs(upper))
    return (values <= lower + scale) | (values >= upper - scale)


def inputs_figure(sim, certificate, mission=None, certificate_name: str | None = None) -> Figure:
    """Thrust f_t (N) and u_x, u_y (N m) commands per UAV against the certificate's input
    bounds; logged samples at a bound (a clipped command) marked with red crosses.

    The commands are logged at the mission's sample period; the saturation counter in the
    title counts every controller sample.
    """
    trace = sim.trace
    names = trace.drone_names
    colors = drone_colors(names)
    lower = np.asarray(certificate.assumptions.input_lower, dtype=float)
    upper = np.asarray(certificate.assumptions.input_upper, dtype=float)
    figure, axes = plt.subplots(3, 1, figsize=(10, 8), sharex=True)
    inputs = (("thrust f_t", "N"), ("u_x", "N m"), ("u_y", "N m"))
    for k, ((label, unit), ax) in enumerate(zip(inputs, axes, strict=True)):
        marked = 0
        for name in names:
            command = sim.commands[name][:, k]
            ax.plot(trace.t, command, color=colors[name], linewidth=1.0, label=name)
            hit = at_limit(command, lower[k], upper[k])
            marked += int(hit.sum())
            ax.plot(trace.t[hit], command[hit], **SATURATION_MARK)
        for limit in (lower[k], upper[k]):
            ax.axhline(limit, color="k", linestyle="--", linewidth=1.2, gid="limit")
        ax.set_ylabel(f"{label} ({unit})")
        ax.set_title(
            f"{label}: bounds [{lower[k]:.3g}, {upper[k]:.3g}] {unit}; "
            f"{marked} logged samples at a bound",
            fontsize=10,
        )
        ax.grid(alpha=0.3)
    handles = [Line2D([], [], color=colors[n], label=n) for n in names]
    handles += [
        Line2D([], [], color="k", linestyle="--", label="certificate's bound"),
        Line2D([], [], label="at a bound (clipped)", **SATURATION_MARK),
    ]
    figure.legend(handles=handles, fontsize=8, ncol=min(len(handles), 8), loc="lower center")
    axes[-1].set_xlabel("t (s)")
    counted = ", ".join(f"{n} {sim.saturation_events[n]}" for n in names)
    figure.suptitle(
        f"controller commands (logged every {trace.sample_period:g} s); "
        f"clipped controller samples: {counted}\n"
        f"{run_title(mission, sim, certificate, certificate_name)}"
    )
    figure.tight_layout(rect=(0, 0.04, 1, 1))
    return figure


def rotor_speeds(trace, name: str) -> np.ndarray | None:
    """(n, 4) rotor speeds w1..w4 (rad/s) of UAV ``name`` in ``trace``, None if not logged."""
    columns = [f"{name}.w{r}" for r in range(1, 5)]
    if not all(c in trace.extra for c in columns):
        return None
    return np.column_stack([trace.extra[c] for c in columns])


def rotors_figure(
    sim,
    mission=None,
    parameters: QuadrotorParameters | None = None,
    certificate=None,
    certificate_name: str | None = None,
) -> Figure | None:
    """Rotor speeds w1..w4 per UAV on the dense log against the mixer's limits [0, w_max]
    (``parameters``: the simulated UAV's; default :class:`QuadrotorParameters`); samples with
    a rotor at a limit (a mixer clamp) marked with red crosses. None without rotor speeds
    (the ideal model)."""
    parameters = parameters or QuadrotorParameters()
    trace = sim.dense_trace
    names = trace.drone_names
    speeds = {name: rotor_speeds(trace, name) for name in names}
    if any(s is None for s in speeds.values()):
        return None
    w_max = parameters.max_rotor_speed
    figure, axes = plt.subplots(
        len(names), 1, figsize=(10, 2.2 * len(names) + 1.2), sharex=True, squeeze=False
    )
    shades = ("0.15", "0.4", (0.12, 0.47, 0.71), (1.0, 0.5, 0.05))
    for ax, name in zip(axes[:, 0], names, strict=True):
        w = speeds[name]
        for r in range(4):
            ax.plot(trace.t, w[:, r], color=shades[r], linewidth=0.9, label=f"w{r + 1}")
        hit = at_limit(w, 0.0, w_max, ROTOR_TOLERANCE)
        rows, rotors = np.nonzero(hit)
        ax.plot(
            trace.t[rows],
            w[rows, rotors],
            **SATURATION_MARK,
            label=f"within {ROTOR_TOLERANCE:.1%} of a limit",
        )
        ax.axhline(0.0, color="k", linestyle="--", linewidth=1.2, gid="limit")
        ax.axhline(
            w_max,
            color="k",
            linestyle="--",
            linewidth=1.2,
            gid="limit",
            label=f"limits 0, {w_max:.0f} rad/s",
        )
        ax.axhline(
            parameters.hover_rotor_speed, color="0.5", linestyle=":", linewidth=1.0, label="hover"
        )
        ax.set_ylim(-0.05 * w_max, 1.08 * w_max)
        ax.set_ylabel(f"{name} (rad/s)")
        clamps = sim.mixer_clamps.get(name, 0)
        ax.set_title(
            f"{name}: {int(hit.any(axis=1).sum())} logged samples with a rotor at a "
            f"limit; mixer clamps counted: {clamps}",
            fontsize=10,
        )
        ax.grid(alpha=0.3)
    handles, labels = axes[0, 0].get_legend_handles_labels()
    figure.legend(handles, labels, fontsize=8, ncol=len(labels), loc="lower center")
    axes[-1, 0].set_xlabel("t (s)")
    figure.suptitle(
        f"rotor speeds (every {trace.sample_period:g} s) against the mixer's limits"
        f"\n{run_title(mission, sim, certificate, certificate_name)}"
    )
    figure.tight_layout(rect=(0, 0.035, 1, 1))
    return figure


def pairwise_distances(states: np.ndarray) -> dict[tuple[int, int], np.ndarray]:
    """(i, j) -> ||p_i - p_j||_inf (n,) for every pair i < j of states (n_drones, n, >= 3)."""
    return {
        (i, j): np.abs(states[i, :, 0:3] - states[j, :, 0:3]).max(axis=1)
        for i, j in combinations(range(states.shape[0]), 2)
    }


def _two_and_five(value: float, _position) -> str:
    """Minor log-axis tick label: only at 2 and 5 times a power of ten (no overlaps)."""
    mantissa = value / 10.0 ** np.floor(np.log10(value))
    return f"{value:g}" if np.isclose(mantissa, 2.0) or np.isclose(mantissa, 5.0) else ""


def separation_figure(mission, plan, sim) -> Figure | None:
    """Pairwise inf-norm distance (flown solid on the dense log, planned dashed) against the
    thresholds of the spec's ``dist`` atoms, drawn over their time windows. None for one UAV
    and no ``dist`` atom."""
    trace = sim.dense_trace
    names = trace.drone_names
    windows = separation_windows(mission.spec)
    if len(names) < 2:
        return None
    flown = pairwise_distances(trace.states)
    planned = pairwise_distances(planned_states(plan, names, trace.t))
    figure, ax = plt.subplots(figsize=(11.5, 5))
    cycle = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    closest = min(flown, key=lambda pair: flown[pair].min())
    for k, (i, j) in enumerate(flown):
        color = cycle[k % len(cycle)]
        label = f"{names[i]}-{names[j]}: min {flown[(i, j)].min():.3g} m"
        ax.plot(trace.t, flown[(i, j)], color=color, linewidth=1.0, label=label)
        ax.plot(trace.t, planned[(i, j)], color=color, linewidth=1.0, linestyle="--")
    thresholds = set()
    for window in windows:
        atom, end = window.atom, min(window.end, float(trace.t[-1]))
        style = "-." if window.negated else "-"
        ax.hlines(
            atom.c,
            window.start,
            max(end, window.start + trace.sample_period),
            color="k",
            linewidth=1.5,
            linestyle=style,
            gid="bound",
        )
        thresholds.add((atom.c, atom.op, window.negated))
    for c, op, negated in sorted(thresholds):
        wanted = {">=": ">=", ">": ">=", "<=": "<=", "<": "<="}[op]
        if negated:
            wanted = "<" if wanted == ">=" else ">"
        ax.plot([], [], color="k", linewidth=1.5, label=f"spec: dist {wanted} {c:g} m")
    ax.plot([], [], color="0.3", linestyle="--", label="planned (dashed)")
    if min(float(d.min()) for d in flown.values()) > 0:
        ax.set_yscale("log")
        ax.yaxis.set_major_formatter(FuncFormatter(lambda value, _: f"{value:g}"))
        ax.yaxis.set_minor_formatter(FuncFormatter(_two_and_five))
        ax.tick_params(axis="y", which="minor", labelsize=7)
    ax.set(xlabel="t (s)", ylabel="||p_i - p_j||_inf (m)")
    ax.grid(alpha=0.3, which="both")
    ax.legend(fontsize=8, loc="upper left", bbox_to_anchor=(1.01, 1.0), borderaxespad=0.0)
    threshold_text = (
        ", ".join(f"{c:g} m" for c, _, _ in sorted(thresholds)) if thresholds else "none"
    )
    ax.set_title(
        f"{mission.name}: pairwise separation (inf-norm); spec thresholds: "
        f"{threshold_text}; closest flown pair {names[closest[0]]}-{names[closest[1]]}"
        f" at {flown[closest].min():.3g} m",
        fontsize=10,
    )
    figure.tight_layout()
    return figure
