"""Running a campaign on Dask: :func:`run` (the Python API) and the cluster it uses.

The client submits every task of the :class:`~drake_codesign.campaign.graph.CampaignGraph`
at once (syntheses first, then plans, then flights, each depending on what it
needs) and takes the flights' rows as they finish (``as_completed``), so
results.csv grows while the campaign runs. A task that raises, or whose worker
dies, becomes a row with its error; the others go on.

Without a client, :func:`run` starts a ``distributed.LocalCluster`` on loopback
with one single-threaded worker process per core (``workers``), or connects to a
running scheduler (``scheduler``, e.g. ``tcp://10.0.0.5:8786``; start it with
``dask scheduler`` and workers with ``dask worker ADDRESS --nthreads 1``; every
worker needs drake-codesign installed). Worker processes get OMP, MKL and
OpenBLAS limited to one thread.
"""

from __future__ import annotations

import logging
import sys
from collections.abc import Callable, Iterator
from pathlib import Path

from drake_codesign.campaign.folder import CampaignFolder
from drake_codesign.campaign.graph import CampaignGraph, FlightJob, build_graph
from drake_codesign.campaign.results import FlightRow, ResultsTable, ordered
from drake_codesign.campaign.spec import CampaignSpec, load_campaign
from drake_codesign.campaign.tasks import (
    CertificateOutcome,
    describe_error,
    empty_row,
    flight_task,
    plan_task,
    synthesize_task,
    warm_up,
)
from drake_codesign.cluster import check_cluster_options, dask_client
from drake_codesign.errors import InputError

log = logging.getLogger(__name__)

#: Seconds to wait for a scheduler given by address.
CONNECT_TIMEOUT_S = 10


def campaign_client(client=None, workers: int | None = None, scheduler: str | None = None):
    """:func:`drake_codesign.cluster.dask_client`, waiting :data:`CONNECT_TIMEOUT_S` for a
    scheduler: ``client`` itself, one connected to ``scheduler``, or a new LocalCluster of
    ``workers`` single-threaded worker processes (default: one per core)."""
    return dask_client(client, workers, scheduler, timeout=CONNECT_TIMEOUT_S)


def _progress_bar(total: int, name: str, enabled: bool):
    from tqdm import tqdm

    return tqdm(
        total=total, desc=name, unit="flight", file=sys.stderr, disable=not enabled,
        dynamic_ncols=True,
    )  # fmt: skip


def execute(
    client,
    graph: CampaignGraph,
    flights: list[FlightJob],
    certificates: dict[str, CertificateOutcome] | None = None,
    on_certificate: Callable[[str, CertificateOutcome], None] | None = None,
) -> Iterator[FlightRow]:
    """Submits the tasks ``flights`` need and yields their rows as they finish.

    Args:
        client: a ``distributed.Client``.
        graph: the campaign's tasks.
        flights: the flights to fly (a subset of ``graph.flights``).
        certificates: synthesis id -> a certificate already made (cache); those
            syntheses are not submitted.
        on_certificate: called as on_certificate(synthesis id, outcome) when a synthesis
            finishes (to cache it).
    """
    certificates = dict(certificates or {})
    _warm_up_workers(client)
    plans = {f.plan: graph.plans[f.plan] for f in flights}
    synthesis_futures = {}
    for plan in plans.values():
        sid = plan.synthesis
        if sid is None or sid in certificates or sid in synthesis_futures:
            continue
        job = graph.syntheses[sid]
        synthesis_futures[sid] = client.submit(
            synthesize_task, job.name, job.settings, key=f"campaign-synthesize-{sid}", priority=20
        )
    plan_futures = {}
    for plan in plans.values():
        if plan.synthesis is None:
            certificate = plan.certificate
        else:
            certificate = certificates.get(plan.synthesis, synthesis_futures.get(plan.synthesis))
        plan_futures[plan.id] = client.submit(
            plan_task, plan.mission, certificate, key=f"campaign-plan-{plan.id}", priority=10
        )
    pending = {}
    law = flight_law(graph, flights, max(len(client.scheduler_info()["workers"]), 1))
    for flight in flights:
        future = client.submit(
            flight_task, plan_futures[flight.plan], flight.wind, flight.seed, graph.model, law,
            key=f"campaign-flight-{flight.id}",
        )  # fmt: skip
        pending[future.key] = (future, flight)
    synthesis_keys = {future.key: sid for sid, future in synthesis_futures.items()}
    from distributed import as_completed

    completed = as_completed([*synthesis_futures.values(), *(f for f, _ in pending.values())])
    del plan_futures  # the scheduler keeps each plan while flights need it
    try:
        for future in completed:
            if future.key in synthesis_keys:
                sid = synthesis_keys[future.key]
                if on_certificate is not None and future.status == "finished":
                    on_certificate(sid, future.result())
                synthesis_futures.pop(sid)
                continue
            _, flight = pending.pop(future.key)
            yield _row(future, flight, graph)
    finally:
        for future, _ in pending.values():
            future.cancel()
        for future in synthesis_futures.values():
            future.cancel()


def flight_law(graph: CampaignGraph, flights: list[FlightJob], workers: int) -> str:
    """How the campaign's flights sample their flight computers' law (``sim.LAWS``).

    The compiled law (the same floats, :mod:`drake_codesign.systems.compiled_law`) costs each
    worker process numba's fixed cost once, so it is chosen when a worker's share of the
    campaign's UAV-steps (UAVs x horizon / the default inner period, per flight) reaches
    :data:`~drake_codesign.sim.COMPILED_LAW_MIN_STEPS`, the threshold ``law="auto"`` uses for
    one flight; otherwise each flight decides (``"auto"``).

    Args:
        graph: the campaign's tasks.  flights: the flights to fly.  workers: worker
            processes the flights are shared by (>= 1).
    """
    from drake_codesign.sim import COMPILED_LAW_MIN_STEPS, uav_steps
    from drake_codesign.systems.parameters import ControlTiming

    timing = ControlTiming()
    missions = [graph.plans[f.plan].mission for f in flights]
    steps = sum(uav_steps(len(m.drones), m.horizon, timing) for m in missions)
    return "compiled" if steps / workers >= COMPILED_LAW_MIN_STEPS else "auto"


def _warm_up_workers(client) -> None:
    """Every worker imports Drake and the package before its first task.

    Raises:
        InputError: a worker cannot import drake-codesign (a cluster without it).
    """
    try:
        warmed = client.run(warm_up)
    except Exception as error:
        raise InputError(
            "--scheduler", "", f"a worker cannot run drake-codesign: {describe_error(error)}"
        ) from None
    if not warmed:
        log.warning("the Dask cluster has no workers yet: the flights wait for one")


def _row(future, flight: FlightJob, graph: CampaignGraph) -> FlightRow:
    """The flight's row, or an error row when its task (or its worker) failed."""
    try:
        return future.result()
    except Exception as error:  # e.g. KilledWorker: the worker died flying it
        plan = graph.plans[flight.plan]
        name = graph.syntheses[plan.synthesis].name if plan.synthesis else plan.certificate_name
        return empty_row(
            plan.mission, name, flight.wind, flight.seed,
            f"task: {describe_error(error)}",
        )  # fmt: skip


def run(
    spec: CampaignSpec | str | Path,
    client=None,
    *,
    out: str | Path | None = None,
    resume: bool = False,
    workers: int | None = None,
    scheduler: str | None = None,
    progress: bool = True,
) -> ResultsTable:
    """Runs a campaign and returns its results table (every flight, in campaign order).

    Args:
        spec: a :class:`CampaignSpec` or the path of a campaign file.
        client: a ``distributed.Client`` to run on (e.g. a notebook's); None: a local
            cluster (``workers``) or the scheduler at ``scheduler``.
        out: output folder (results.csv, summary.json, figures, campaign.json,
            certificates/); None: nothing is written.
        resume: continue the campaign in ``out``: flights already in its results.csv are
            not flown again (their rows are kept as they are).
        workers: worker processes of the local cluster (default: one per core).
        scheduler: address of a running Dask scheduler.
        progress: a progress bar on stderr (flights done / total, failures).

    Raises:
        InputError: a bad spec, output folder or cluster option (nothing is flown).
    """
    if not isinstance(spec, CampaignSpec):
        spec = load_campaign(spec)
    if resume and out is None:
        raise InputError("--resume", "", "needs the output folder of the campaign to continue")
    if client is None:  # before the folder is made: bad options write nothing
        check_cluster_options(workers, scheduler)
    graph = build_graph(spec)
    folder = CampaignFolder.open(out, spec, resume) if out is not None else None
    done = {row.key: row for row in folder.rows} if folder else {}
    todo = [f for f in graph.flights if f.key not in done]
    rows = list(done.values())
    cached = {}
    if folder is not None:
        for sid, job in graph.syntheses.items():
            certificate = folder.cached_certificate(job.name)
            if certificate is not None:
                cached[sid] = CertificateOutcome(job.name, certificate)

    def save(sid: str, outcome: CertificateOutcome) -> None:
        if folder is not None and outcome.certificate is not None:
            folder.save_certificate(
                outcome.name, outcome.certificate, graph.syntheses[sid].settings
            )

    if todo:
        log.info(
            "campaign %s: %d flights to fly (%d already done), %d plans, %d syntheses",
            spec.name, len(todo), len(done), len({f.plan for f in todo}),
            len({graph.plans[f.plan].synthesis for f in todo} - {None} - set(cached)),
        )  # fmt: skip
        writer = folder.writer() if folder is not None else None
        bar = _progress_bar(len(todo), spec.name, progress)
        errors = chain_fails = 0
        try:
            with campaign_client(client, workers, scheduler) as dask_client:
                for row in execute(dask_client, graph, todo, cached, save):
                    if writer is not None:
                        writer.write(row)
                    rows.append(row)
                    errors += row.failed
                    chain_fails += not (row.failed or row.chain_holds)
                    bar.set_postfix(errors=errors, chain_fails=chain_fails, refresh=False)
                    bar.update(1)
        finally:
            bar.close()
            if writer is not None:
                writer.close()
    table = ordered(rows, [f.key for f in graph.flights])
    if folder is not None:
        finish(folder, table, spec)
    return table


def finish(folder: CampaignFolder, table: ResultsTable, spec: CampaignSpec) -> None:
    """Writes summary.json and the figures of a finished campaign."""
    from drake_codesign.campaign.figures import save_campaign_figures
    from drake_codesign.campaign.summary import summarize

    folder.write_summary(summarize(table, spec.name, swept=bool(spec.sweep)))
    save_campaign_figures(folder.path, table, swept=bool(spec.sweep))
