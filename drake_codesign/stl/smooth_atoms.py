"""Soft extremes and the batched atoms of the smooth robustness.

All atoms of a formula are evaluated together, one array expression per atom
kind, at the samples the formula reads: a table V of shape (n_atoms, n). Their
reverse step turns the adjoint of V back into the gradient with respect to the
states.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping, Sequence

import numpy as np

from drake_codesign.stl.formula import SIGNALS, Atom, Compare, Distance, In

#: Shifted exponents are clipped here (see :func:`soft_extreme`).
_LOWEST_EXPONENT = -700.0

#: The reductions behind ``ndarray.max`` and ``ndarray.sum`` (the same floats).
_MAXIMUM, _SUM = np.maximum.reduce, np.add.reduce


def soft_extreme(
    terms: np.ndarray, smoothing: float, sign: float | np.ndarray, axis: int = -1
) -> tuple[np.ndarray, np.ndarray]:
    """Soft max (sign=+1) or soft min (sign=-1) of ``terms`` along ``axis``.

    softmax_C(x) = log(sum exp(C x)) / C, computed shifted by the exact extreme so
    it never overflows; softmin_C(x) = -softmax_C(-x). Works in place: ``terms``
    is overwritten with the weights (fresh temporaries would cost more than the
    arithmetic, in page faults).

    Args:
        terms: float array, any shape, *overwritten*; entries equal to -sign*inf
            are ignored (weight below 1e-300), but every slice along ``axis`` needs
            a finite entry.
        smoothing: C > 0, 1/(unit of the terms).
        sign: +1 or -1, or an array of them broadcastable against ``terms`` (a
            sign per slice along ``axis``).

    Returns:
        values (terms' shape without ``axis``) and weights (the ``terms`` array) =
        d value / d terms (they sum to 1 along ``axis``).
    """
    np.multiply(terms, sign * smoothing, out=terms)
    # the ufuncs' own reductions: what ndarray.max / .sum call, without their
    # Python wrappers (a microsecond each, at six soft extremes per evaluation)
    return shifted_soft_extreme(
        terms, _MAXIMUM(terms, axis=axis, keepdims=True), smoothing, sign, axis
    )


def shifted_soft_extreme(
    exponents: np.ndarray,
    peak: np.ndarray,
    smoothing: float,
    sign: float | np.ndarray,
    axis: int,
) -> tuple[np.ndarray, np.ndarray]:
    """:func:`soft_extreme` from the exponents ``sign * smoothing * terms`` and their
    maximum ``peak`` along ``axis`` (kept, size 1), computed by the caller; the same floats.

    ``exponents`` is overwritten with the weights.
    """
    np.subtract(exponents, peak, out=exponents)
    # exp(-700) ~ 1e-304 is still a normal float; lower exponents make exp and sum
    # 20x slower (subnormals) and change the result by less than 1e-300
    np.maximum(exponents, _LOWEST_EXPONENT, out=exponents)
    np.exp(exponents, out=exponents)
    total = _SUM(exponents, axis=axis, keepdims=True)
    values = np.log(total)
    values += peak
    values *= sign / smoothing
    np.divide(exponents, total, out=exponents)
    return values.squeeze(axis), exponents


def soft_error(n_terms: int, smoothing: float) -> float:
    """Largest gap between a soft extreme of ``n_terms`` terms and the exact one: log(m)/C."""
    return math.log(n_terms) / smoothing


#: Reverse step of the atom table: (adjoint of V (n_atoms, n), gradient (n_drones, n, 9)).
AtomBackward = Callable[[np.ndarray, np.ndarray], None]


def _signed_sum(select: np.ndarray) -> Callable[[np.ndarray], np.ndarray]:
    """``values -> einsum("dk,skn->sdn", select, values)`` for a ``select`` (n_drones, k)
    of 0 and +-1 entries, bit for bit, without the dense contraction.

    numpy's ``einsum`` adds the k terms of each output in order of k (as it runs this
    contraction; ``tests/test_stl_smooth_atoms.py`` checks the floats against it); the
    zero terms leave the sum as it is, so the nonzero ones, added in the same order,
    give the same floats.
    Drone d's nonzero columns are gathered slot by slot (slot l: its l-th column),
    padded with weight 0 where a drone has fewer; values (3, k, n) -> (3, n_drones, n).
    """
    n_drones = select.shape[0]
    columns = [np.flatnonzero(select[d]) for d in range(n_drones)]
    slots = max([len(c) for c in columns] + [1])
    index = np.zeros((n_drones, slots), dtype=int)
    weight = np.zeros((n_drones, slots))
    for d, c in enumerate(columns):
        index[d, : len(c)] = c
        weight[d, : len(c)] = select[d, c]
    weight = weight.T[:, None, :, None]  # (slots, 1, n_drones, 1)

    def summed(values: np.ndarray) -> np.ndarray:
        total = weight[0] * values.take(index[:, 0], axis=1)
        for slot in range(1, slots):
            total += weight[slot] * values.take(index[:, slot], axis=1)
        return total

    return summed


class AtomTable:
    """The distinct atoms of a formula, evaluated as one table V (n_atoms, n).

    Rows are handed out by :meth:`row` (equal atoms share a row), which also
    records how many leading samples are read: only those are computed, the rest
    of V is NaN (a spec with a short horizon on a long trace stays cheap).
    ``over`` and ``under`` give each row's smoothing error (smooth - exact <=
    over[row], exact - smooth <= under[row]).
    """

    def __init__(
        self,
        drone_names: Sequence[str],
        regions: Mapping[str, object],
        n_samples: int,
        smoothing: float,
    ):
        self._index = {name: i for i, name in enumerate(drone_names)}
        self._regions = regions
        self._n_drones = len(drone_names)
        self._n = n_samples
        self._c = smoothing
        self._rows: dict[Atom, int] = {}
        self._samples_read = 1
        self.over: list[float] = []
        self.under: list[float] = []

    @property
    def n_atoms(self) -> int:
        return len(self._rows)

    @property
    def columns_read(self) -> frozenset[int]:
        """The state columns (indices of ``SIGNALS``) the atoms so far read."""
        columns: set[int] = set()
        for atom in self._rows:
            columns |= {SIGNALS.index(atom.signal)} if isinstance(atom, Compare) else {0, 1, 2}
        return frozenset(columns)

    def row(self, atom: Atom, samples: int) -> int:
        """The row of ``atom`` in V (added on first use), read at samples 0..samples-1."""
        self._samples_read = max(self._samples_read, min(samples, self._n))
        if atom not in self._rows:
            self._rows[atom] = len(self._rows)
            error = soft_error(6, self._c)
            if isinstance(atom, In):
                over, under = 0.0, error
            elif isinstance(atom, Distance):
                over, under = (error, 0.0) if atom.op in (">=", ">") else (0.0, error)
            else:
                over, under = 0.0, 0.0
            self.over.append(over)
            self.under.append(under)
        return self._rows[atom]

    def _selection(self, drones: list[int], rows: list[int], weights: list[float]) -> np.ndarray:
        """Matrix (n_drones, len(rows)) with weights[k] at (drones[k], k)."""
        matrix = np.zeros((self._n_drones, len(rows)))
        matrix[drones, np.arange(len(rows))] = weights
        return matrix

    def compile(self) -> Callable[[np.ndarray], tuple[np.ndarray, AtomBackward]]:
        """Freezes the table; returns forward(states) -> (V, backward)."""
        boxes = [(a, r) for a, r in self._rows.items() if isinstance(a, In)]
        gaps = [(a, r) for a, r in self._rows.items() if isinstance(a, Distance)]
        compares = [(a, r) for a, r in self._rows.items() if isinstance(a, Compare)]
        n, n_atoms, c, m = self._n, self.n_atoms, self._c, self._samples_read

        box_rows = np.array([r for _, r in boxes], dtype=int)
        box_drones = np.array([self._index[a.drone] for a, _ in boxes], dtype=int)
        lower = (
            np.array([self._regions[a.region].lower for a, _ in boxes]).reshape(-1, 3).T[:, :, None]
        )
        upper = (
            np.array([self._regions[a.region].upper for a, _ in boxes]).reshape(-1, 3).T[:, :, None]
        )
        box_sum = _signed_sum(self._selection(box_drones, list(box_rows), [1.0] * len(boxes)))

        gap_rows = np.array([r for _, r in gaps], dtype=int)
        gap_a = [self._index[a.a] for a, _ in gaps]
        gap_b = [self._index[a.b] for a, _ in gaps]
        gap_sign = np.array([1.0 if a.op in (">=", ">") else -1.0 for a, _ in gaps])[:, None]
        gap_c = np.array([a.c for a, _ in gaps])[:, None]
        gap_sum = _signed_sum(
            self._selection(gap_a, list(gap_rows), list(gap_sign[:, 0]))
            - self._selection(gap_b, list(gap_rows), list(gap_sign[:, 0]))
        )
        gap_incidence = (
            self._selection(gap_a, list(gap_rows), [1.0] * len(gaps))
            - self._selection(gap_b, list(gap_rows), [1.0] * len(gaps))
        ).T

        compare_rows = np.array([r for _, r in compares], dtype=int)
        compare_drones = np.array([self._index[a.drone] for a, _ in compares], dtype=int)[:, None]
        compare_columns = np.array([SIGNALS.index(a.signal) for a, _ in compares], dtype=int)[
            :, None
        ]
        compare_sign = np.array([1.0 if a.op in (">=", ">") else -1.0 for a, _ in compares])[
            :, None
        ]
        compare_c = np.array([a.c for a, _ in compares])[:, None]
        samples = np.arange(m)[None, :]

        # boxes (soft min) and gaps (soft max) share one buffer of terms (6, k, m), k =
        # boxes + gaps: soft extremes reduce over its first axis, which numpy does fast
        # (term after term, as over each kind's own buffer: the same floats); its
        # weights are reused for the gradient
        n_boxes, n_terms = len(boxes), len(boxes) + len(gaps)
        soft_rows = np.concatenate([box_rows, gap_rows])
        soft_sign = np.array([-1.0] * n_boxes + [1.0] * len(gaps))[None, :, None]

        def forward(states: np.ndarray) -> tuple[np.ndarray, AtomBackward]:
            table = np.empty((n_atoms, n))
            table[:, m:] = np.nan  # never read
            if n_terms:
                terms = np.empty((6, n_terms, m))
                # (3, n_drones, m), shared by both kinds
                positions = np.ascontiguousarray(states[:, :m, :3].transpose(2, 0, 1))
            if boxes:
                box_positions = positions[:, box_drones]  # (3, k, m)
                np.subtract(box_positions, lower, out=terms[:3, :n_boxes])
                np.subtract(upper, box_positions, out=terms[3:, :n_boxes])
                np.multiply(terms[:, :n_boxes], -c, out=terms[:, :n_boxes])
            if gaps:
                # p_a - p_b of every pair as one product with the (k, n_drones) matrix of
                # +1 at a, -1 at b: two nonzero terms, so the same floats as the difference
                np.matmul(gap_incidence, positions, out=terms[:3, n_boxes:])
                np.negative(terms[:3, n_boxes:], out=terms[3:, n_boxes:])
                np.multiply(terms[:, n_boxes:], c, out=terms[:, n_boxes:])
            if n_terms:
                # the exponents sign * C * term, by kind (a scalar each: faster than a
                # product with the signs of all rows)
                peak = np.maximum.reduce(terms, axis=0, keepdims=True)
                extremes, weights = shifted_soft_extreme(terms, peak, c, soft_sign, 0)
                table[box_rows, :m] = extremes[:n_boxes]
                table[gap_rows, :m] = gap_sign * (extremes[n_boxes:] - gap_c)
            if compares:
                values = states[compare_drones, samples, compare_columns]
                table[compare_rows, :m] = compare_sign * (values - compare_c)

            def backward(adjoint: np.ndarray, gradient: np.ndarray) -> None:
                # runs at most once per forward: it overwrites the weights
                if n_terms:
                    np.multiply(weights, adjoint.take(soft_rows, axis=0)[:, :m], out=weights)
                    d_positions = np.subtract(weights[:3], weights[3:], out=weights[:3])
                if boxes:
                    box_part = d_positions[:, :n_boxes]
                    gradient[:, :m, :3] += box_sum(box_part).transpose(1, 2, 0)
                if gaps:
                    gap_part = d_positions[:, n_boxes:]
                    gradient[:, :m, :3] += gap_sum(gap_part).transpose(1, 2, 0)
                if compares:
                    np.add.at(
                        gradient,
                        (compare_drones, samples, compare_columns),
                        compare_sign * adjoint[compare_rows, :m],
                    )

            return table, backward

        return forward
