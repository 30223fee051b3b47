"""Collision-free routes between points of the workspace, around the regions to avoid.

The planner's tours (:mod:`.initial_guess`) fly from target to target; a straight
flight through a region the spec says to avoid starts the optimizer in a local
optimum it rarely leaves (every start converges into the same obstacle corner).
Here a route between two points is a shortest path in a grid graph of the free
workspace (26-neighbour grid, every cell centre outside every keep-out box grown
by a clearance), shortened by line-of-sight ("string pulling" against the grown
boxes), so its legs are straight where nothing is in the way.

Several routes of distinct homotopy classes: after the shortest route, each box
it passes is extended from the side the route used to the workspace wall, which
closes that passage; the shortest route of the modified map goes around another
way. Routes that differ little from one found before are dropped.

Keep-out boxes are :class:`KeepOut` (axis-aligned, m); the grid has at most
:data:`MAX_CELLS` cells, a flat axis (zero extent) has one.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from scipy.sparse import csr_matrix
from scipy.sparse.csgraph import dijkstra

#: Most cells of the grid graph (its spacing adapts to the workspace).
MAX_CELLS = 24_000

#: Clearances tried, largest first, as multiples of the grid spacing (0: touching allowed).
CLEARANCE_STEPS = (2.0, 1.0, 0.0)

#: Two routes closer than this (m, largest distance at matched arc lengths) are the same.
DISTINCT_ROUTE_DISTANCE = 0.25


@dataclass(frozen=True)
class KeepOut:
    """An axis-aligned box a UAV should stay out of: corners ``lower``, ``upper`` (3,), m."""

    lower: np.ndarray
    upper: np.ndarray

    def grown(self, clearance: float) -> KeepOut:
        """The box grown by ``clearance`` (m) on every side."""
        return KeepOut(self.lower - clearance, self.upper + clearance)

    def contains(self, points: np.ndarray) -> np.ndarray:
        """True where ``points`` (..., 3) lie strictly inside the box."""
        return np.all((points > self.lower) & (points < self.upper), axis=-1)

    def outside_distance(self, points: np.ndarray) -> np.ndarray:
        """Per point (..., 3): how far outside (>0) or inside (<0) the box, inf-norm, m."""
        offsets = np.concatenate([self.lower - points, points - self.upper], axis=-1)
        return offsets.max(axis=-1)


def segment_hits(a: np.ndarray, b: np.ndarray, box: KeepOut) -> bool:
    """The segment from ``a`` to ``b`` (3,) meets the open interior of ``box`` (slab test)."""
    d = b - a
    lo, hi = 0.0, 1.0
    for axis in range(3):
        if abs(d[axis]) < 1e-12:
            if not (box.lower[axis] < a[axis] < box.upper[axis]):
                return False
            continue
        t1 = (box.lower[axis] - a[axis]) / d[axis]
        t2 = (box.upper[axis] - a[axis]) / d[axis]
        lo, hi = max(lo, min(t1, t2)), min(hi, max(t1, t2))
        if lo >= hi:
            return False
    return True


def segments_hit(a: np.ndarray, ends: np.ndarray, box: KeepOut) -> np.ndarray:
    """Per end (m, 3): the segment from ``a`` (3,) to it meets the interior of ``box``."""
    d = ends - a
    lo, hi = np.zeros(len(ends)), np.ones(len(ends))
    for axis in range(3):
        flat = np.abs(d[:, axis]) < 1e-12
        inside = (box.lower[axis] < a[axis]) & (a[axis] < box.upper[axis])
        with np.errstate(divide="ignore", invalid="ignore"):
            t1 = (box.lower[axis] - a[axis]) / d[:, axis]
            t2 = (box.upper[axis] - a[axis]) / d[:, axis]
        near, far = np.minimum(t1, t2), np.maximum(t1, t2)
        lo = np.where(flat, np.where(inside, lo, np.inf), np.maximum(lo, near))
        hi = np.where(flat, hi, np.minimum(hi, far))
    return lo < hi


def polyline_hits(points: np.ndarray, boxes: Sequence[KeepOut]) -> bool:
    """Some leg of the polyline ``points`` (n, 3) meets the interior of some box."""
    return any(
        segment_hits(points[i], points[i + 1], box) for i in range(len(points) - 1) for box in boxes
    )


def _grid_spacing(extent: np.ndarray, live: np.ndarray) -> float:
    """The cell size (m) giving about MAX_CELLS cells over the ``live`` axes of ``extent``.

    An axis thinner than the cell gets two grid points whatever the spacing, so it is left
    out of the volume (else a 1 um thin workspace made the other axes' cells 1e3 times too
    small: billions of cells); with no such axis this is (volume / MAX_CELLS)^(1/dims).
    """
    wide = live.copy()
    while wide.any():
        dims = int(np.count_nonzero(wide))
        spacing = (float(np.prod(extent[wide])) / MAX_CELLS) ** (1.0 / dims)
        thin = wide & (extent < spacing)
        if not thin.any():
            return spacing
        wide &= ~thin
    return 1.0


class RouteMap:
    """Grid graph of a workspace for shortest routes around keep-out boxes.

    Args:
        lower, upper: (3,) workspace corners, m (an axis may have zero extent).
    """

    def __init__(self, lower: np.ndarray, upper: np.ndarray):
        self.lower = np.asarray(lower, dtype=float)
        self.upper = np.asarray(upper, dtype=float)
        extent = self.upper - self.lower
        live = extent > 1e-9
        self.spacing = _grid_spacing(extent, live)
        self.shape = tuple(
            int(max(1, math.ceil(e / self.spacing))) + 1 if ok else 1
            for e, ok in zip(extent, live, strict=True)
        )
        axes = [
            np.linspace(lo, hi, n) if n > 1 else np.array([(lo + hi) / 2])
            for lo, hi, n in zip(self.lower, self.upper, self.shape, strict=True)
        ]
        self.centres = np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1).reshape(-1, 3)
        self._axes = axes
        self._edges = self._grid_edges()
        self._graphs: dict[tuple, tuple[np.ndarray, object]] = {}
        self._routes: dict[tuple, list[Route]] = {}

    def _grid_edges(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Every pair of neighbouring cells (26-neighbourhood) once, as (n, 13) tables in
        compressed-row order: ``neighbour[c, k]`` (> c) and ``length[c, k]`` (m) of cell
        ``c``'s k-th pair, valid where ``valid[c, k]``.

        The 13 offsets are sorted by their step in the cells' index, so a row's
        neighbours come in increasing order: the rows of a free-cell graph are the
        valid, free entries as they lie (a canonical CSR matrix, the one
        ``coo_matrix(...).tocsr()`` builds from the same pairs, without the sort).
        """
        n = len(self.centres)
        index = np.arange(n).reshape(self.shape)
        strides = np.array(index.strides) // index.itemsize
        offsets = [np.array(step) - 1 for step in np.ndindex(3, 3, 3)]
        offsets = [o for o in offsets if tuple(o) > (0, 0, 0)]  # each undirected pair once
        offsets.sort(key=lambda o: int(o @ strides))
        neighbour = np.zeros(self.shape + (len(offsets),), dtype=np.int32)
        length = np.zeros(self.shape + (len(offsets),))
        valid = np.zeros(self.shape + (len(offsets),), dtype=bool)
        for k, offset in enumerate(offsets):
            src = tuple(
                slice(max(0, -o), size - max(0, o))
                for o, size in zip(offset, self.shape, strict=True)
            )
            dst = tuple(
                slice(max(0, o), size - max(0, -o))
                for o, size in zip(offset, self.shape, strict=True)
            )
            # a cell's coordinate on an axis is that axis' grid value, so the squared
            # differences are per axis (1-D) and a length is sqrt((x^2 + y^2) + z^2) of
            # three of them: the floats of the norm of the cells' differences
            x2, y2, z2 = (
                np.square(axis[a] - axis[b])
                for axis, a, b in zip(self._axes, src, dst, strict=True)
            )
            squares = (x2[:, None] + y2[None, :])[:, :, None] + z2[None, None, :]
            neighbour[src + (k,)] = index[dst]
            length[src + (k,)] = np.sqrt(squares)
            valid[src + (k,)] = True
        return tuple(a.reshape(n, len(offsets)) for a in (neighbour, length, valid))

    def _graph(self, boxes: Sequence[KeepOut]):
        """The free cells' graph (cached per box set): (free mask, sparse matrix)."""
        key = tuple((tuple(b.lower), tuple(b.upper)) for b in boxes)
        if key not in self._graphs:
            free = np.ones(len(self.centres), dtype=bool)
            for box in boxes:
                free &= ~box.contains(self.centres)
            neighbour, length, valid = self._edges
            keep = valid & free[:, None] & free[neighbour]
            n = len(self.centres)
            indptr = np.zeros(n + 1, dtype=np.int32)
            np.cumsum(np.count_nonzero(keep, axis=1), out=indptr[1:])
            matrix = csr_matrix((length[keep], neighbour[keep], indptr), shape=(n, n))
            self._graphs[key] = (free, matrix)
        return self._graphs[key]

    def _nearest_free(self, point: np.ndarray, free: np.ndarray) -> int | None:
        candidates = np.flatnonzero(free)
        if candidates.size == 0:
            return None
        gaps = np.abs(self.centres[candidates] - point)
        # the largest of three columns: a max over rows of three is numpy's slowest reduction
        distance = np.maximum(np.maximum(gaps[:, 0], gaps[:, 1]), gaps[:, 2])
        return int(candidates[np.argmin(distance)])

    def shortest(self, a: np.ndarray, b: np.ndarray, boxes: Sequence[KeepOut]) -> np.ndarray | None:
        """Shortest grid route (n, 3) from ``a`` to ``b`` around ``boxes``, shortened; None
        when the boxes separate them."""
        free, graph = self._graph(boxes)
        start, goal = self._nearest_free(a, free), self._nearest_free(b, free)
        if start is None or goal is None:
            return None
        distances, predecessors = dijkstra(
            graph, directed=False, indices=start, return_predecessors=True
        )
        if not np.isfinite(distances[goal]):
            return None
        chain = [goal]
        while chain[-1] != start:
            chain.append(int(predecessors[chain[-1]]))
        cells = self.centres[chain[::-1]]
        return shortcut(np.vstack([a, cells, b]), boxes)


def shortcut(points: np.ndarray, boxes: Sequence[KeepOut]) -> np.ndarray:
    """String pulling: from each kept vertex, jump to the farthest one in line of sight.

    A box containing either end of a segment does not block it (an end inside a grown
    box, such as an aim point near an obstacle, may leave it straight).
    """
    inside = np.array([box.contains(points) for box in boxes]).reshape(len(boxes), len(points))
    kept = [0]
    while kept[-1] < len(points) - 1:
        i = kept[-1]
        ends = points[i + 1 :]
        blocked = np.zeros(len(ends), dtype=bool)
        for b, box in enumerate(boxes):
            if inside[b, i]:
                continue
            blocked |= segments_hit(points[i], ends, box) & ~inside[b, i + 1 :]
        visible = np.flatnonzero(~blocked)
        kept.append(i + 1 + (int(visible[-1]) if visible.size else 0))
    return points[kept]


def resample(route: np.ndarray, count: int) -> np.ndarray:
    """``count`` points (count, 3) at equal arc lengths (Euclidean) along ``route``."""
    lengths = np.linalg.norm(np.diff(route, axis=0), axis=1)
    s = np.concatenate([[0.0], np.cumsum(lengths)])
    if s[-1] <= 0:
        return np.repeat(route[:1], count, axis=0)
    targets = np.linspace(0.0, s[-1], count)
    return np.stack([np.interp(targets, s, route[:, a]) for a in range(3)], axis=1)


def _passed_side(route: np.ndarray, box: KeepOut, spacing: float) -> tuple[int, int]:
    """(axis, +1/-1): the face of ``box`` the route goes past: the face the mean of its
    points near the box (within a grid spacing of its closest approach) is outside of."""
    dense = resample(route, 400)
    gaps = box.outside_distance(dense)
    near = dense[gaps <= gaps.min() + spacing].mean(axis=0)
    offsets = np.concatenate([box.lower - near, near - box.upper])
    face = int(np.argmax(offsets))
    return face % 3, (-1 if face < 3 else 1)


def _closed_passage(
    box: KeepOut, axis: int, side: int, lower: np.ndarray, upper: np.ndarray
) -> KeepOut:
    """``box`` extended from its ``side`` face on ``axis`` past the workspace wall."""
    lo, hi = box.lower.copy(), box.upper.copy()
    if side > 0:
        hi[axis] = upper[axis] + 1.0
    else:
        lo[axis] = lower[axis] - 1.0
    return KeepOut(lo, hi)


@dataclass(frozen=True)
class Route:
    """A route: ``points`` (n, 3) from start to end, m, and the ``clearance`` it keeps, m."""

    points: np.ndarray
    clearance: float


def routes(
    route_map: RouteMap,
    a: np.ndarray,
    b: np.ndarray,
    boxes: Sequence[KeepOut],
    count: int,
) -> list[Route]:
    """Up to ``count`` routes from ``a`` to ``b`` (3,) around ``boxes``, shortest first.

    The straight segment when it meets no box; otherwise shortest grid routes with the
    largest clearance of :data:`CLEARANCE_STEPS` that connects, and alternatives of
    other homotopy classes (see the module docstring). Empty when every clearance
    leaves ``a`` and ``b`` separated (e.g. an avoid region spanning the workspace).
    Cached on ``route_map`` per ends and boxes; the way back (``b`` to ``a``, the same
    boxes) is the way there reversed, without a new search (map0 with 4 UAVs: the
    starts 53 -> 40 ms, the same starts bit for bit; the stlpy set's starts the same
    but narrow passage's routed tours, planned to the same robustness to 1e-5 m).
    """
    a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    box_key = tuple((tuple(x.lower), tuple(x.upper)) for x in boxes)
    key, back = (tuple(a), tuple(b), count, box_key), (tuple(b), tuple(a), count, box_key)
    if key not in route_map._routes:
        if back in route_map._routes:  # the way back: the same routes, reversed
            found = [Route(r.points[::-1], r.clearance) for r in route_map._routes[back]]
        else:
            found = _routes(route_map, a, b, boxes, count)
        route_map._routes[key] = found
    return route_map._routes[key]


def _routes(
    route_map: RouteMap, a: np.ndarray, b: np.ndarray, boxes: Sequence[KeepOut], count: int
) -> list[Route]:
    relevant = [box for box in boxes if not (box.contains(a) or box.contains(b))]
    straight = np.vstack([a, b])
    if not polyline_hits(straight, relevant):
        return [Route(straight, clearance=0.0)]
    for step in CLEARANCE_STEPS:
        clearance = step * route_map.spacing
        grown = [box.grown(clearance) for box in relevant]
        first = route_map.shortest(a, b, grown)
        if first is None:
            continue
        found = [Route(first, clearance)]
        for index in _touched(first, grown, route_map.spacing):
            if len(found) >= count:
                break
            axis, side = _passed_side(first, grown[index], route_map.spacing)
            closed = _closed_passage(grown[index], axis, side, route_map.lower, route_map.upper)
            if closed.contains(a) or closed.contains(b):
                continue
            other = route_map.shortest(a, b, [*grown[:index], closed, *grown[index + 1 :]])
            if other is not None and _distinct(other, [r.points for r in found]):
                found.append(Route(other, clearance))
        return found
    return []


def _touched(route: np.ndarray, boxes: Sequence[KeepOut], spacing: float) -> list[int]:
    """Indices of the boxes the route passes within two grid spacings of, nearest first."""
    dense = resample(route, 200)
    gaps = [float(box.outside_distance(dense).min()) for box in boxes]
    order = np.argsort(gaps)
    return [int(i) for i in order if gaps[i] <= 2.0 * spacing + 1e-9]


def _distinct(route: np.ndarray, others: Sequence[np.ndarray]) -> bool:
    dense = resample(route, 50)
    return all(np.abs(dense - resample(o, 50)).max() > DISTINCT_ROUTE_DISTANCE for o in others)
