"""The paper's figures from a run, with matplotlib (headless, Agg backend).

- ``workspace.png``: the workspace in 3D, regions as boxes, planned paths red and
  flown paths blue (paper Fig. 3);
- ``positions.png``: planned vs flown x, y, z over time per UAV (Fig. 4);
- ``tracking_errors.png``: position, velocity and attitude errors (inf-norm per
  group) over time, on the dense log (every control period), with the
  certificate's delta bounds (Fig. 5);
- ``robustness.png``: the specification's robustness rho(phi, t) over time on the
  planned and the flown traces.
"""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.figure import Figure  # noqa: E402
from mpl_toolkits.mplot3d.art3d import Poly3DCollection  # noqa: E402

from drake_codesign.outputs import write_atomically  # noqa: E402
from drake_codesign.sim import plan_trajectories  # noqa: E402
from drake_codesign.stl import robustness_signal  # noqa: E402
from drake_codesign.viz.colors import FLOWN, PLANNED, region_colors  # noqa: E402

AXES = ("x", "y", "z")


def planned_states(plan, drone_names, times: np.ndarray) -> np.ndarray:
    """Planned [p, v, a] (n_drones, n, 9) at ``times`` from a PlanResult or a mapping."""
    trajectories = plan_trajectories(plan)
    states = np.zeros((len(drone_names), len(times), 9))
    for i, name in enumerate(drone_names):
        trajectory = trajectories[name]
        for order in range(3):
            derivative = trajectory if order == 0 else trajectory.derivative(order)
            states[i, :, 3 * order : 3 * order + 3] = derivative.vector_values(times).T
    return states


def _box_faces(lower: np.ndarray, upper: np.ndarray) -> list[np.ndarray]:
    """The six faces (4 corners each) of an axis-aligned box."""
    corners = np.array([[x, y, z] for x in (0, 1) for y in (0, 1) for z in (0, 1)], dtype=float)
    corners = lower + corners * (upper - lower)
    faces = [[0, 1, 3, 2], [4, 5, 7, 6], [0, 1, 5, 4], [2, 3, 7, 6], [0, 2, 6, 4], [1, 3, 7, 5]]
    return [corners[face] for face in faces]


def workspace_figure(mission, plan, sim) -> Figure:
    """Fig. 3: regions, planned (red) and flown (blue) paths, starts as dots."""
    figure = plt.figure(figsize=(7, 6))
    axes = figure.add_subplot(projection="3d")
    for name, color in region_colors(mission.regions).items():
        box = mission.regions[name]
        axes.add_collection3d(
            Poly3DCollection(_box_faces(box.lower, box.upper), facecolor=(*color, 0.2),
                             edgecolor=(*color, 0.6), linewidth=0.5)
        )  # fmt: skip
        axes.text(*box.upper, name, color=color, fontsize=8)
    trace = sim.trace
    planned = planned_states(plan, trace.drone_names, np.linspace(0, trace.t[-1], 400))
    for i, name in enumerate(trace.drone_names):
        axes.plot(*planned[i, :, 0:3].T, color=PLANNED, linewidth=1.2,
                  label="planned" if i == 0 else None)  # fmt: skip
        axes.plot(*trace.states[i, :, 0:3].T, color=FLOWN, linewidth=1.0, linestyle="--",
                  label="flown" if i == 0 else None)  # fmt: skip
        axes.scatter(*trace.states[i, 0, 0:3], color="k", s=10)
        axes.text(*trace.states[i, 0, 0:3], f" {name}", fontsize=7)
    workspace = mission.workspace
    axes.set(xlim=(workspace.lower[0], workspace.upper[0]), ylim=(workspace.lower[1],
             workspace.upper[1]), zlim=(min(0.0, workspace.lower[2]), workspace.upper[2]),
             xlabel="x (m)", ylabel="y (m)", zlabel="z (m)")  # fmt: skip
    axes.set_title(f"{mission.name}: planned (red) and flown (blue)")
    axes.legend(loc="upper left")
    return figure


def positions_figure(plan, sim) -> Figure:
    """Fig. 4: planned vs flown position per UAV (rows) and axis (columns) over time."""
    trace = sim.trace
    planned = planned_states(plan, trace.drone_names, trace.t)
    n = len(trace.drone_names)
    figure, axes = plt.subplots(n, 3, figsize=(10, 1.8 * n + 0.8), sharex=True, squeeze=False)
    for i, name in enumerate(trace.drone_names):
        for j, axis in enumerate(AXES):
            axes[i, j].plot(trace.t, planned[i, :, j], color=PLANNED, label="planned")
            axes[i, j].plot(trace.t, trace.states[i, :, j], color=FLOWN, linestyle="--",
                            label="flown")  # fmt: skip
            axes[i, j].set_ylabel(f"{name} {axis} (m)")
    for j in range(3):
        axes[-1, j].set_xlabel("t (s)")
    axes[0, 0].legend(fontsize=8)
    figure.tight_layout()
    return figure


def tracking_error_figure(sim, bounds) -> Figure:
    """Fig. 5: inf-norm error of every UAV per group, with the group's delta bound.

    Args:
        sim: SimulationResult (its dense log: the samples the chain checks).
        bounds: a Certificate (per-group delta_position/velocity/attitude) or one float
            delta for every group.
    """
    if hasattr(bounds, "delta_position"):
        deltas = (bounds.delta_position, bounds.delta_velocity, bounds.delta_attitude)
    else:
        deltas = (float(bounds),) * 3
    flat = getattr(bounds, "mode", None) == "flat"  # e7, e8: thrust-direction ratios
    attitude = "roll, pitch ratio (-)" if flat else "roll, pitch (rad)"
    groups = (("position (m)", slice(0, 3)), ("velocity (m/s)", slice(3, 6)),
              (attitude, slice(6, 8)))  # fmt: skip
    figure, axes = plt.subplots(3, 1, figsize=(9, 7.5), sharex=True)
    t = sim.dense_trace.t
    for (label, columns), delta, ax in zip(groups, deltas, axes, strict=True):
        for name, error in sim.dense_tracking_error.items():
            worst = np.abs(error[:, columns]).max(axis=1)
            ax.plot(t, worst, linewidth=1.0, label=name)
        ax.axhline(delta, color="k", linestyle="--", linewidth=1.0, label=f"delta = {delta:.3g}")
        ax.set_ylim(bottom=0.0)
        ax.set_ylabel(f"|error| {label}")
    axes[0].legend(fontsize=7, ncol=4)
    axes[0].set_title("tracking error (inf-norm per group) and the certified bounds")
    axes[-1].set_xlabel("t (s)")
    figure.tight_layout()
    return figure


def robustness_figure(mission, plan, sim) -> Figure:
    """rho(phi, t) on the planned and the flown traces (windows truncated at the end)."""
    trace = sim.trace
    planned = planned_states(plan, trace.drone_names, trace.t)
    figure, ax = plt.subplots(figsize=(8, 3.5))
    for states, color, label, style in ((planned, PLANNED, "planned", "-"),
                                        (trace.states, FLOWN, "flown", "--")):  # fmt: skip
        signal = robustness_signal(
            mission.spec, states, trace.drone_names, mission.regions, trace.sample_period
        )
        ax.plot(trace.t, signal, color=color, linestyle=style, label=f"{label}: rho(0) = "
                f"{signal[0]:.3f}")  # fmt: skip
    if getattr(plan, "margin", None):
        ax.axhline(plan.margin, color="k", linestyle=":", label=f"margin {plan.margin:.3f}")
    ax.axhline(0.0, color="grey", linewidth=0.8)
    ax.set(xlabel="t (s)", ylabel="robustness (m)", title=f"{mission.name}: rho(spec, t)")
    ax.legend(fontsize=8)
    figure.tight_layout()
    return figure


def save_figure(figure: Figure, path: Path) -> Path:
    """Saves ``figure`` as PNG atomically and closes it."""
    try:
        return write_atomically(
            path, lambda temporary: figure.savefig(temporary, format="png", dpi=120)
        )
    finally:
        plt.close(figure)


def save_figures(out_dir, mission, plan, sim, bounds) -> list[Path]:
    """Writes the four figures into ``out_dir``; ``bounds`` as :func:`tracking_error_figure`."""
    out_dir = Path(out_dir)
    return [
        save_figure(workspace_figure(mission, plan, sim), out_dir / "workspace.png"),
        save_figure(positions_figure(plan, sim), out_dir / "positions.png"),
        save_figure(tracking_error_figure(sim, bounds), out_dir / "tracking_errors.png"),
        save_figure(robustness_figure(mission, plan, sim), out_dir / "robustness.png"),
    ]
