"""A campaign's figures, from its rows (matplotlib, headless).

- ``error_bounds.png``: per error group (position, velocity, attitude), the
  distribution of error/bound over the flights of each wind, one colour per
  mission (box and points; <= 1 is inside the certified bound);
- ``chain_hold_rate.png``: the fraction of flights whose chain held, per mission
  and wind (labelled held/flights);
- ``codesign.png`` (campaigns with a sweep): certified slack and delta_position
  against the sweep points: the co-design trade-off between the limits the
  planner may use and the margin the controller needs. Hollow markers: a point
  where some flight did not hold the chain.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from drake_codesign.campaign.folder import FIGURES
from drake_codesign.campaign.results import ResultsTable
from drake_codesign.campaign.summary import RATIOS, ratio, sweep_points
from drake_codesign.viz.figures import save_figure

_COLORS = ("tab:blue", "tab:orange", "tab:green", "tab:red", "tab:purple", "tab:brown")
_UNITS = {"position": "continuous-time bound", "velocity": "", "attitude": ""}


def _missions(table: ResultsTable) -> list[str]:
    return list(dict.fromkeys(r.mission for r in table))


def _winds(table: ResultsTable) -> list[float]:
    return sorted({r.wind for r in table})


def error_bound_figure(table: ResultsTable):
    """Error/bound ratios per wind and mission, one panel per error group."""
    import matplotlib.pyplot as plt

    missions, winds = _missions(table), _winds(table)
    figure, panels = plt.subplots(1, len(RATIOS), figsize=(4.2 * len(RATIOS), 4), squeeze=False)
    width = 0.8 / max(len(missions), 1)
    rng = np.random.default_rng(0)  # jitter only
    for axes, group in zip(panels[0], RATIOS, strict=True):
        for m, mission in enumerate(missions):
            color = _COLORS[m % len(_COLORS)]
            for w, wind in enumerate(winds):
                values = [
                    ratio(r, group)
                    for r in table.where(mission=mission, wind=wind)
                    if not r.failed and math.isfinite(ratio(r, group))
                ]
                if not values:
                    continue
                x = w + (m - (len(missions) - 1) / 2) * width
                axes.boxplot(
                    values, positions=[x], widths=width * 0.8, showfliers=False,
                    medianprops={"color": color}, boxprops={"color": color},
                    whiskerprops={"color": color}, capprops={"color": color},
                )  # fmt: skip
                jitter = rng.uniform(-width * 0.3, width * 0.3, len(values))
                axes.plot(x + jitter, values, ".", color=color, alpha=0.6,
                          label=mission if w == 0 else None)  # fmt: skip
        axes.axhline(1.0, color="k", linestyle="--", linewidth=1, label="bound")
        axes.set_xticks(range(len(winds)), [f"{w:g}" for w in winds])
        axes.set_xlim(-0.6, len(winds) - 0.4)
        axes.set_ylim(bottom=0.0)
        axes.set_xlabel("wind bound per axis (m/s$^2$)")
        axes.set_ylabel(f"{group} error / certified bound")
        axes.set_title(f"{group}" + (f" ({_UNITS[group]})" if _UNITS[group] else ""))
    panels[0][0].legend(loc="best", fontsize=8)
    figure.suptitle("tracking error against the certificate's bounds, per flight")
    figure.tight_layout()
    return figure


def chain_rate_figure(table: ResultsTable):
    """Chain-hold rate per mission and wind (bars labelled held/flights)."""
    import matplotlib.pyplot as plt

    missions, winds = _missions(table), _winds(table)
    figure, axes = plt.subplots(figsize=(max(5.0, 1.2 * len(winds) * len(missions) + 2), 4))
    width = 0.8 / max(len(missions), 1)
    for m, mission in enumerate(missions):
        for w, wind in enumerate(winds):
            rows = table.where(mission=mission, wind=wind)
            if not len(rows):
                continue
            held = int(np.sum(rows.column("chain_holds")))
            x = w + (m - (len(missions) - 1) / 2) * width
            axes.bar(x, held / len(rows), width * 0.9, color=_COLORS[m % len(_COLORS)],
                     label=mission if w == 0 else None)  # fmt: skip
            axes.text(x, held / len(rows) + 0.02, f"{held}/{len(rows)}", ha="center", fontsize=8)
    axes.set_xticks(range(len(winds)), [f"{w:g}" for w in winds])
    axes.set_ylim(0, 1.15)
    axes.set_xlabel("wind bound per axis (m/s$^2$)")
    axes.set_ylabel("flights whose chain held")
    axes.set_title("guarantee chain per mission and wind")
    axes.legend(loc="lower left", fontsize=8)
    figure.tight_layout()
    return figure


def _label(point: dict) -> str:
    return f"{point['velocity']:g}/{point['acceleration']:g}/{point['jerk']:g}"


def _varying(points: list[dict]) -> list[str]:
    return [k for k in ("velocity", "acceleration", "jerk") if len({p[k] for p in points}) > 1]


def codesign_figure(table: ResultsTable):
    """Certified slack and delta_position against the sweep points, one line per mission.

    The x axis is the one limit the sweep varies when it varies one (for every mission
    the same), else the points' labels v/a/j in the order of the file.
    """
    import matplotlib.pyplot as plt

    points = sweep_points(table)
    missions = _missions(table)
    per_mission = {m: [p for p in points if p["mission"] == m] for m in missions}
    varying = {tuple(_varying(mine)) for mine in per_mission.values()}
    key = next(iter(varying))[0] if len(varying) == 1 and len(next(iter(varying))) == 1 else None
    ticks = list(dict.fromkeys(_label(p) for p in points))
    figure, (top, bottom) = plt.subplots(2, 1, figsize=(7, 6), sharex=True)
    for m, mission in enumerate(missions):
        mine = per_mission[mission]
        xs = [p[key] for p in mine] if key else [ticks.index(_label(p)) for p in mine]
        color = _COLORS[m % len(_COLORS)]
        for axes, column in ((top, "certified_slack"), (bottom, "delta_position")):
            ys = [np.nan if p[column] is None else p[column] for p in mine]
            axes.plot(xs, ys, "-", color=color, label=mission)
            for x, y, p in zip(xs, ys, mine, strict=True):
                held = p["chain_holds"] == p["flights"]
                axes.plot(x, y, "o", color=color, markerfacecolor=color if held else "none")
    top.axhline(0.0, color="k", linestyle="--", linewidth=1)
    top.set_ylabel("certified slack (m)\nplanned continuous - required margin")
    bottom.set_ylabel("certificate delta_position (m)")
    if key:
        unit = {"velocity": "m/s", "acceleration": "m/s$^2$", "jerk": "m/s$^3$"}[key]
        bottom.set_xlabel(f"{key} limit per axis ({unit})")
    else:
        bottom.set_xlabel("limits velocity/acceleration/jerk")
        bottom.set_xticks(range(len(ticks)), ticks, rotation=30)
    top.legend(loc="best", fontsize=8)
    top.set_title("co-design trade-off over the sweep (hollow: a chain failed)")
    figure.tight_layout()
    return figure


def save_campaign_figures(folder: Path, table: ResultsTable, swept: bool) -> list[Path]:
    """Writes the figures into ``folder`` (atomically); ``codesign.png`` only for a sweep."""
    folder = Path(folder)
    error_bounds, chain_rate, codesign = FIGURES
    written = [
        save_figure(error_bound_figure(table), folder / error_bounds),
        save_figure(chain_rate_figure(table), folder / chain_rate),
    ]
    if swept:
        written.append(save_figure(codesign_figure(table), folder / codesign))
    return written
