"""Flying a fleet's Diagrams in lockstep, in this process or shared out over forked processes.

A fleet flies as groups of UAVs, one Diagram and Simulator each (:mod:`drake_codesign.sim`);
the UAVs do not interact, so the groups can fly anywhere. :func:`fly` advances them through
the same instants (one ``AdvanceTo`` per instant, the divergence checks between them) and
returns what the result needs of each group (:class:`FlownGroup`: its log and counters). With
``workers`` > 1 the groups are shared out in mission order over that many processes: this one
and ``workers - 1`` children forked from it (POSIX; the children inherit the built Diagrams,
fly their share as this process flies its own, and send their :class:`FlownGroup` s back
through a pipe). A share stops at the first instant where one of its UAVs is found diverged;
:func:`first_divergence` then finds the UAV that lockstep in one process would have reported
(the earliest such instant, the first UAV in mission order with a bad sample up to it), so the
outcome does not depend on ``workers``.
"""

from __future__ import annotations

import math
import os
import pickle
import signal
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np
from pydrake.systems.analysis import Simulator

from drake_codesign.systems.diagram import Fleet


@dataclass(frozen=True)
class FlownGroup:
    """One group's flight, as data (picklable, so a child process can send it back).

    Attributes:
        times: (n,) the log's sample times, s.
        logs: UAV name -> logged port -> values (port size, n) (:meth:`FleetLog.read`).
        saturation_events: UAV name -> controller samples with an input clipped.
        mixer_clamps: UAV name -> inner-loop samples with a rotor speed clamped (0: ideal).
    """

    times: np.ndarray
    logs: dict[str, dict[str, np.ndarray]]
    saturation_events: dict[str, int]
    mixer_clamps: dict[str, int]


@dataclass(frozen=True)
class FlownShare:
    """The groups one process flew, and the instant (s) at which it found a UAV diverged and
    stopped (NaN: it flew to the end)."""

    groups: list[FlownGroup]
    stopped_at: float


def _diverged_now(fleet: Fleet, context, max_tilt: float) -> bool:
    """Whether some UAV's state is non-finite or flipped (|roll| or |pitch| >= ``max_tilt``,
    rad) now: the check at every instant (reading the whole log there cost time quadratic in
    the duration; the log is checked, from its first sample, by :func:`first_divergence`)."""
    for uav in fleet.uavs.values():
        full = uav.HasOutputPort("state")
        state = uav.GetOutputPort("state" if full else "state8").Eval(
            uav.GetMyContextFromRoot(context)
        )
        tilt = state[3:5] if full else state[6:8]  # roll, pitch
        if not (np.all(np.isfinite(state)) and np.all(np.abs(tilt) < max_tilt)):
            return True
    return False


def _flown(fleet: Fleet, context) -> FlownGroup:
    times, logs = fleet.logs(context)
    saturations, clamps = {}, {}
    for name, uav in fleet.uavs.items():
        uav_context = uav.GetMyContextFromRoot(context)
        saturations[name] = int(uav.GetOutputPort("saturation_events").Eval(uav_context)[0])
        clamps[name] = (
            int(uav.GetOutputPort("clamp_events").Eval(uav_context)[0])
            if uav.HasOutputPort("clamp_events")
            else 0
        )
    return FlownGroup(times=np.array(times), logs=logs, saturation_events=saturations,
                      mixer_clamps=clamps)  # fmt: skip


def fly_share(
    groups: Sequence[tuple[Fleet, Simulator]], instants: Sequence[float], max_tilt: float,
    progress: Callable[[float], None] | None = None,
) -> FlownShare:  # fmt: skip
    """Initializes and advances every (fleet, simulator) pair through ``instants`` (s) in
    lockstep, checking for a diverged UAV at each (and stopping there); ``progress(t)`` after
    each instant passed. A UAV pitching through 90 degrees, where Drake's roll-pitch-yaw
    rates are singular (its "gimbal-lock" RuntimeError), stops the share there too."""
    for _, simulator in groups:
        simulator.Initialize()
    stopped_at = math.nan
    for t in instants:
        try:
            for _, simulator in groups:
                simulator.AdvanceTo(t)
        except RuntimeError as error:  # pitch through +-90 deg between two checks: a flip
            if "gimbal-lock" not in str(error):
                raise
            stopped_at = t
            break
        if any(_diverged_now(fleet, sim.get_context(), max_tilt) for fleet, sim in groups):
            stopped_at = t
            break
        if progress is not None:
            progress(t)
    return FlownShare([_flown(fleet, sim.get_context()) for fleet, sim in groups], stopped_at)


def fly(
    groups: Sequence[tuple[Fleet, Simulator]], instants: Sequence[float], max_tilt: float,
    workers: int = 1, progress: Callable[[float], None] | None = None,
) -> tuple[list[FlownGroup], float, float]:  # fmt: skip
    """Flies the groups (:func:`fly_share`) in ``workers`` processes, this one included.

    Returns:
        the groups' flights in the order of ``groups``, the earliest instant at which a share
        stopped at a diverged UAV (NaN: none did), s, and the CPU time of the children, s.

    Raises:
        ValueError: ``workers`` is not an integer >= 1. RuntimeError: a child failed (its
            error's type and message).
    """
    if not (isinstance(workers, int) and workers >= 1):
        raise ValueError(f"workers must be an integer >= 1, got {workers!r}")
    split = np.array_split(np.arange(len(groups)), min(workers, len(groups)))
    shares = [[int(i) for i in share] for share in split]
    children = [(_fork(groups, share, instants, max_tilt), share) for share in shares[1:]]
    cpu_before = os.times()
    flown, stops = {}, []
    try:
        own = fly_share([groups[i] for i in shares[0]], instants, max_tilt, progress)
    except BaseException:
        for (pid, reader), _ in children:  # no one will read them: stop them
            os.close(reader)
            os.kill(pid, signal.SIGKILL)
            os.waitpid(pid, 0)
        raise
    stops.append(own.stopped_at)
    flown.update(zip(shares[0], own.groups, strict=True))
    failures = []
    for (pid, reader), share in children:
        try:
            with os.fdopen(reader, "rb") as pipe:
                status, payload = pickle.load(pipe)
        except (EOFError, pickle.UnpicklingError) as error:  # it died before sending
            status, payload = "error", f"no result ({type(error).__name__})"
        os.waitpid(pid, 0)
        if status != "ok":
            failures.append(payload)
            continue
        stops.append(payload.stopped_at)
        flown.update(zip(share, payload.groups, strict=True))
    if failures:
        raise RuntimeError(f"a simulation worker failed: {failures[0]}")
    cpu_after = os.times()
    children_cpu = sum(cpu_after[2:4]) - sum(cpu_before[2:4])
    stopped = [t for t in stops if not math.isnan(t)]
    return [flown[i] for i in range(len(groups))], min(stopped, default=math.nan), children_cpu


def _fork(groups, share: list[int], instants, max_tilt: float) -> tuple[int, int]:
    """Forks a child that flies ``groups[share]`` and pickles ("ok", FlownShare) or ("error",
    message) into a pipe; returns (its pid, the pipe's read end)."""
    reader, writer = os.pipe()
    pid = os.fork()
    if pid == 0:  # the child: fly, send, leave without the parent's exit handlers
        code = 0
        try:
            os.close(reader)
            try:
                message = ("ok", fly_share([groups[i] for i in share], instants, max_tilt))
            except Exception as error:  # sent to the parent, which raises
                message = ("error", f"{type(error).__name__}: {error}")
            with os.fdopen(writer, "wb") as pipe:
                pickle.dump(message, pipe, protocol=pickle.HIGHEST_PROTOCOL)
        except BaseException:
            code = 1
        finally:
            os._exit(code)
    os.close(writer)
    return pid, reader
