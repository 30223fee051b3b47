"""Exact (min/max) robustness of a formula on a sampled trace, vectorized over samples.

Every node is evaluated at all n samples at once: atoms are array expressions,
``always``/``eventually`` are sliding minima/maxima in O(n) (van Herk /
Gil-Werman), ``until`` costs O(n log w). Windows that run past the end of the
trace are truncated to it (:mod:`drake_codesign.stl.windows`).

``states`` is always shaped (n_drones, n, 9), columns :data:`SIGNALS`
(x y z in m, vx vy vz in m/s, ax ay az in m/s^2), drones in ``drone_names`` order.
"""

from __future__ import annotations

import functools
from collections.abc import Mapping, Sequence
from typing import Protocol

import numpy as np

from drake_codesign.errors import InputError
from drake_codesign.stl.formula import (
    SIGNALS,
    Always,
    And,
    Compare,
    Distance,
    Eventually,
    Formula,
    Implies,
    In,
    Not,
    Or,
    Until,
    atoms,
    horizon,
    validate,
)
from drake_codesign.stl.windows import (
    CHUNK_ELEMENTS,
    SAMPLE_TOLERANCE,
    sliding_extreme,
    until_signal,
    window_offsets,
)


class BoxLike(Protocol):
    """An axis-aligned box (``mission.Box``): corners ``lower``, ``upper``, shape (3,), m."""

    lower: np.ndarray
    upper: np.ndarray


def used_signals(phi: Formula) -> set[tuple[str, str]]:
    """The (drone, signal) pairs whose samples the robustness of ``phi`` reads."""
    used: set[tuple[str, str]] = set()
    for atom in atoms(phi):
        if isinstance(atom, Compare):
            used.add((atom.drone, atom.signal))
        else:
            drones = (atom.a, atom.b) if isinstance(atom, Distance) else (atom.drone,)
            used.update((drone, axis) for drone in drones for axis in SIGNALS[:3])
    return used


@functools.lru_cache(maxsize=128)
def _names(
    phi: Formula,
) -> tuple[frozenset[str], frozenset[str], bool, tuple[tuple[str, str], ...]]:
    """(drones named, regions named, has dist(D, D), sorted signals read) of ``phi``."""
    drones, regions, self_distance = set(), set(), False
    for atom in atoms(phi):
        if isinstance(atom, Distance):
            drones.update((atom.a, atom.b))
            self_distance |= atom.a == atom.b
        else:
            drones.add(atom.drone)
        if isinstance(atom, In):
            regions.add(atom.region)
    return frozenset(drones), frozenset(regions), self_distance, tuple(sorted(used_signals(phi)))


@functools.lru_cache(maxsize=128)
def _intervals(phi: Formula) -> frozenset[tuple[float, float]]:
    """The [a, b] intervals (s) of the temporal operators of ``phi``."""
    found, pending = set(), [phi]
    while pending:
        node = pending.pop()
        if isinstance(node, Always | Eventually | Until):
            found.add((node.a, node.b))
        pending.extend(node.children())
    return frozenset(found)


def check_windows(phi: Formula, sample_period: float, source: str = "trace") -> None:
    """Raises InputError (naming ``source``) when an interval of ``phi`` holds no sample
    at ``sample_period`` (s), e.g. [0.01, 0.02] at 0.05 s."""
    for a, b in sorted(_intervals(phi)):
        window_offsets(a, b, sample_period, source)


def check_inputs(
    phi: Formula,
    states: np.ndarray,
    drone_names: Sequence[str],
    regions: Mapping[str, BoxLike],
    sample_period: float,
    source: str = "trace",
) -> None:
    """Validates names, shapes and that every sample the formula reads is finite.

    Raises:
        InputError: unknown drone/region, or a read column missing (NaN) or not finite.
        ValueError: ``states`` not shaped (len(drone_names), n >= 1, 9), or dt <= 0.
    """
    if states.ndim != 3 or states.shape[0] != len(drone_names) or states.shape[2] != len(SIGNALS):
        raise ValueError(f"states must be (n_drones={len(drone_names)}, n, 9), got {states.shape}")
    if states.shape[1] < 1:
        raise ValueError("states has no samples")
    if not sample_period > 0:
        raise ValueError(f"sample_period must be > 0, got {sample_period}")
    check_windows(phi, sample_period, source)  # raises for a window between samples
    drones, regions_named, self_distance, reads = _names(phi)
    if self_distance or not drones <= set(drone_names) or not regions_named <= set(regions):
        validate(phi, drone_names, regions)  # raises, naming the first bad atom
    index = {name: i for i, name in enumerate(drone_names)}
    rows = [index[drone] for drone, _ in reads]
    columns = [SIGNALS.index(signal) for _, signal in reads]
    finite = np.isfinite(states[rows, :, columns]).all(axis=1)
    if not finite.all():
        drone, signal = reads[int(np.argmin(finite))]
        raise InputError(source, f"{drone}.{signal}", "column is missing or not finite")


def check_horizon(
    phi: Formula, n_samples: int, sample_period: float, source: str = "trace"
) -> None:
    """Raises InputError when n samples at ``sample_period`` (s) do not cover horizon(phi)."""
    duration = (n_samples - 1) * sample_period
    needed = horizon(phi)
    if duration < needed - SAMPLE_TOLERANCE * sample_period:
        raise InputError(
            source,
            "",
            f"trace lasts {duration:g} s ({n_samples} samples of {sample_period:g} s), "
            f"shorter than the spec's horizon {needed:g} s",
        )


def box_robustness(positions: np.ndarray, lower: np.ndarray, upper: np.ndarray) -> np.ndarray:
    """Robustness of ``p in box``: min over axes of min(p - lower, upper - p), m.

    Args:
        positions: shape (3, n) (axis first: numpy reduces a short *last* axis slowly), m.
        lower, upper: the box corners, shape (3,), m.

    Returns:
        shape (n,): positive inside, minus the inf-norm distance to the box outside.
    """
    lower, upper = np.asarray(lower)[:, None], np.asarray(upper)[:, None]
    return np.minimum(positions - lower, upper - positions).min(axis=0)


def robustness_signal(
    phi: Formula,
    states: np.ndarray,
    drone_names: Sequence[str],
    regions: Mapping[str, BoxLike],
    sample_period: float,
    *,
    source: str = "trace",
) -> np.ndarray:
    """Exact robustness of ``phi`` at every sample of the trace.

    Args:
        phi: the formula.
        states: shape (n_drones, n, 9), see the module docstring.
        drone_names: names of the drones in ``states`` order.
        regions: the boxes named by ``in`` atoms.
        sample_period: dt between samples, s.
        source: the trace's name in error messages (e.g. its file path).

    Returns:
        shape (n,): rho(phi, t_k), with windows truncated at the end of the trace.

    Raises:
        InputError: unknown names, or a column the formula reads is missing/not finite.
    """
    states = np.asarray(states, dtype=float)
    check_inputs(phi, states, drone_names, regions, sample_period, source)
    return _Evaluator(states, drone_names, regions, sample_period).signal(phi)


class _Evaluator:
    """Exact robustness signals of the nodes of one trace.

    :meth:`signals` evaluates sibling nodes of the same kind together (all box
    atoms in one array expression, all ``always[a,b]`` with the same window in
    one sliding minimum, ...), which keeps wide specs fast.
    """

    def __init__(
        self,
        states: np.ndarray,
        drone_names: Sequence[str],
        regions: Mapping[str, BoxLike],
        sample_period: float,
    ):
        self._columns = np.ascontiguousarray(np.moveaxis(states, 2, 1))  # (n_drones, 9, n)
        self._index = {name: i for i, name in enumerate(drone_names)}
        self._regions = regions
        self._dt = sample_period

    def signal(self, node: Formula) -> np.ndarray:
        """rho(node) at every sample, shape (n,)."""
        if isinstance(node, And):
            return self.signals(node.operands).min(axis=0)
        if isinstance(node, Or):
            return self.signals(node.operands).max(axis=0)
        if isinstance(node, Not):
            return -self.signal(node.phi)
        if isinstance(node, Implies):
            return np.maximum(-self.signal(node.left), self.signal(node.right))
        if isinstance(node, Until):
            lo, hi = window_offsets(node.a, node.b, self._dt)
            return until_signal(self.signal(node.left), self.signal(node.right), lo, hi)
        return self.signals((node,))[0]

    def signals(self, nodes: Sequence[Formula]) -> np.ndarray:
        """rho of each node, shape (len(nodes), n), rows in no particular order.

        Callers only reduce over the rows (min/max), so nodes are regrouped by kind.
        """
        groups: dict[object, list[Formula]] = {}
        for node in nodes:
            if isinstance(node, Always | Eventually):
                key = (type(node), window_offsets(node.a, node.b, self._dt))
            elif isinstance(node, In | Distance | Compare | Not):
                key = type(node)
            else:
                key = id(node)  # evaluated alone
            groups.setdefault(key, []).append(node)
        # a few rows at a time, so that long traces keep the working arrays in cache
        step = max(1, CHUNK_ELEMENTS // self._columns.shape[2])
        rows = [
            self._group(members[i : i + step])
            for members in groups.values()
            for i in range(0, len(members), step)
        ]
        return rows[0] if len(rows) == 1 else np.concatenate(rows)

    def _group(self, members: list[Formula]) -> np.ndarray:
        first = members[0]
        if isinstance(first, In):
            boxes = [self._regions[node.region] for node in members]
            positions = self._columns[[self._index[node.drone] for node in members], :3]
            lower = np.array([box.lower for box in boxes])[:, :, None]
            upper = np.array([box.upper for box in boxes])[:, :, None]
            return np.minimum(positions - lower, upper - positions).min(axis=1)
        if isinstance(first, Distance):
            a = self._columns[[self._index[node.a] for node in members], :3]
            b = self._columns[[self._index[node.b] for node in members], :3]
            separation = np.abs(a - b).max(axis=1)
            return self._compared(separation, members)
        if isinstance(first, Compare):
            drones = [self._index[node.drone] for node in members]
            signals = [SIGNALS.index(node.signal) for node in members]
            return self._compared(self._columns[drones, signals], members)
        if isinstance(first, Not):
            return -self.signals([node.phi for node in members])
        if isinstance(first, Always | Eventually):
            lo, hi = window_offsets(first.a, first.b, self._dt)
            reduce = np.minimum if isinstance(first, Always) else np.maximum
            return sliding_extreme(self.signals([node.phi for node in members]), lo, hi, reduce)
        return self.signal(first)[None, :]

    @staticmethod
    def _compared(values: np.ndarray, atoms: list[Distance] | list[Compare]) -> np.ndarray:
        """values - c for '>=' / '>' atoms, c - values for '<=' / '<', rows (m, n)."""
        sign = np.array([1.0 if atom.op in (">=", ">") else -1.0 for atom in atoms])[:, None]
        threshold = np.array([atom.c for atom in atoms])[:, None]
        return sign * (values - threshold)


def robustness(
    phi: Formula,
    states: np.ndarray,
    drone_names: Sequence[str],
    regions: Mapping[str, BoxLike],
    sample_period: float,
    *,
    source: str = "trace",
) -> float:
    """Exact robustness of ``phi`` at t = 0 (see :func:`robustness_signal`).

    Raises:
        InputError: as :func:`robustness_signal`, and when the trace is shorter than
            horizon(phi).
    """
    check_horizon(phi, np.shape(states)[1], sample_period, source)
    signal = robustness_signal(phi, states, drone_names, regions, sample_period, source=source)
    return float(signal[0])
