# %% [markdown]
# # Campaigns: many flights on Dask
#
# One `run` is one flight in one wind. A campaign flies a mission many times, as
# Dask tasks, to show what the certificate's bound means in practice: here a
# **wind sweep** (the Fly-by-Logic reach-avoid under three wind bounds, two
# random winds each) and a **limits sweep** (the co-design question: which jerk
# limit gives the planner the most certified slack once the controller is
# synthesized for it). The notebook brings its own Dask client; `drake-codesign
# campaign FILE` does the same from the command line (docs/DESIGN.md, "Campaigns").

# %%
import os
import shutil
from pathlib import Path

from distributed import Client, LocalCluster

from drake_codesign import campaign
from drake_codesign.campaign.figures import chain_rate_figure, codesign_figure, error_bound_figure
from drake_codesign.campaign.spec import parse_campaign
from drake_codesign.viz.figures import save_figure, show_pngs

OUT = Path(os.environ.get("NOTEBOOK_OUT", "out/notebooks/campaigns"))
OUT.mkdir(parents=True, exist_ok=True)


# One single-threaded worker process per core, as `drake-codesign campaign` starts. Run as
# a plain script (not in Jupyter), this file is the main module, which worker processes
# would import again: the workers are then threads of this process instead.
as_script = "__file__" in globals()
cluster = LocalCluster(
    n_workers=1 if as_script else 2,
    threads_per_worker=2 if as_script else 1,
    processes=not as_script,
    dashboard_address=None,
)
client = Client(cluster)
print(len(client.scheduler_info()["workers"]), "workers")

# %% [markdown]
# ## A wind sweep
#
# `controller: auto` flies each wind with the shipped certificate `run` picks for
# it (the tightest one that covers the mission and the wind: a calm one at 0, a
# windy one above): one plan per certificate, one task per flight.

# %%
wind_sweep = parse_campaign(
    """
    name: wind-sweep
    missions: [fbl-reach-avoid]
    controller: auto
    wind: [0.0, 0.25, 0.5]
    seeds: 2
    """,
    "wind-sweep",
)
shutil.rmtree(OUT / "wind-sweep", ignore_errors=True)  # re-runnable: a fresh folder
winds = campaign.run(wind_sweep, client, out=OUT / "wind-sweep", progress=False)
for row in winds:
    print(
        f"wind {row.wind:<5g} seed {row.seed}  {row.certificate:<22} error "
        f"{row.position_error_continuous:.4f} m of {row.delta_position:.4f} m  "
        f"chain {'held' if row.chain_holds else 'FAILED: ' + (row.failed_links or row.error)}"
    )

# %%
save_figure(error_bound_figure(winds), OUT / "campaign-wind-error-bounds.png")
save_figure(chain_rate_figure(winds), OUT / "campaign-wind-chain-rate.png")
show_pngs([OUT / "campaign-wind-error-bounds.png", OUT / "campaign-wind-chain-rate.png"])

# %% [markdown]
# The bound is a worst case over every wind the certificate allows: random winds
# use a part of it, more with a stronger wind (and a wind certificate's bound is
# wider than the calm one's, so the ratio is not the whole story: see the
# absolute errors above).

# %% [markdown]
# ## A limits sweep: the co-design trade-off
#
# `controller: synthesize` makes one certificate per sweep point (cached by its
# settings in `certificates/`): a smaller jerk limit lets the controller certify a
# tighter tube (smaller delta_position, so a smaller margin), but restricts the
# planner. The certified slack is the plan's continuous-time robustness minus the
# margin the certificate requires.

# %%
limits_sweep = parse_campaign(
    """
    name: jerk-sweep
    missions: [fbl-reach-avoid]
    controller: synthesize
    wind: 0.3
    seeds: 1
    sweep: [{jerk: 2.5}, {jerk: 5.0}, {jerk: 8.0}]
    """,
    "jerk-sweep",
)
shutil.rmtree(OUT / "jerk-sweep", ignore_errors=True)
limits = campaign.run(limits_sweep, client, out=OUT / "jerk-sweep", progress=False)
for row in limits:
    print(
        f"jerk {row.jerk:<4g} delta_position {row.delta_position:.4f} m, margin "
        f"{row.required_margin:.4f}, planned continuous {row.planned_robustness_continuous:.4f}"
        f" -> slack {row.certified_slack:.4f} m"
    )

# %%
save_figure(codesign_figure(limits), OUT / "campaign-jerk-codesign.png")
show_pngs([OUT / "campaign-jerk-codesign.png"])
import json  # noqa: E402

summary = json.loads((OUT / "jerk-sweep" / "summary.json").read_text())
print("best sweep point:", summary["best_sweep_point"]["fbl-reach-avoid"])

# %% [markdown]
# A sweep point whose plan cannot reach the margin (negative slack) would fail the
# chain's margin link, as it must (the last line below lists those points' failed
# links). With today's certificates every point reaches it: the slack grows with the
# jerk the planner may use up to jerk 5 (jerk 8 plans no better), while the
# certified tube hardly widens.

# %%
print(f"wind sweep: {sum(r.chain_holds for r in winds)} of {len(winds)} flights held")
print(f"wind sweep chain holds: {all(r.chain_holds for r in winds)}")
certified = [r for r in limits if r.certified_slack >= 0]
failed = [r for r in limits if r.certified_slack < 0]
print(f"jerk sweep, points with certified slack >= 0: chain holds: "
      f"{all(r.chain_holds for r in certified)}")  # fmt: skip
print("jerk sweep, points without: failed links", sorted({r.failed_links for r in failed}))
client.close()
cluster.close()
