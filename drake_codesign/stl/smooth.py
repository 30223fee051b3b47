"""Smooth (log-sum-exp) robustness with its analytic gradient and error bounds.

min and max of the exact semantics become soft minima/maxima with parameter C
(:func:`~drake_codesign.stl.smooth_atoms.soft_extreme`). For m terms,
max(x) < softmax_C(x) <= max(x) + log(m)/C and min(x) - log(m)/C <= softmin_C(x) < min(x).
The bounds are propagated up the tree: every node carries (over, under) with
exact - under <= smooth <= exact + over at every sample it is evaluated at;
negation swaps them, a soft max adds log(m)/C to ``over``, a soft min adds it to
``under``, and n-ary nodes take the worst child.

The formula is compiled once for a fixed number of samples into *blocks*: a
block computes several rows of values at samples 0..count-1, where count is how
far its parent reads (the root only at t = 0). All atoms are one table
(:class:`~drake_codesign.stl.smooth_atoms.AtomTable`); the ``always`` /
``eventually`` children of one and/or node that act directly on (negated)
atoms become a single block, so a typical planning spec is a handful of
vectorized steps. The gradient is a reverse sweep over the same blocks
(softmax weights times the adjoint, scattered back with ``np.bincount``).
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass

import numpy as np

from drake_codesign.stl.exact import BoxLike, check_horizon, check_inputs
from drake_codesign.stl.formula import (
    SIGNALS,
    Always,
    And,
    Atom,
    Compare,
    Distance,
    Eventually,
    Formula,
    Implies,
    In,
    Not,
    Or,
    Until,
)
from drake_codesign.stl.smooth_atoms import (
    AtomTable,
    shifted_soft_extreme,
    soft_error,
    soft_extreme,
)
from drake_codesign.stl.windows import window_offsets

#: Reverse step of a block: (adjoint of its values (size, count), adjoint of the atom table).
Backward = Callable[[np.ndarray, np.ndarray], None]


@dataclass(frozen=True)
class _Block:
    """Compiled rows of values at samples 0..count-1.

    ``forward(atom_values)`` maps the atom table (n_atoms, n) to values (size, count)
    and the block's reverse step; ``over``/``under`` bound its smoothing error.
    """

    size: int
    count: int
    over: float
    under: float
    forward: Callable[[np.ndarray], tuple[np.ndarray, Backward]]


class SmoothRobustness:
    """Smooth robustness of a formula on traces of a fixed length, with gradient.

    Args:
        phi: the formula.
        drone_names: the drones of ``states``, in order.
        regions: boxes named by ``in`` atoms (``mission.Box``).
        n_samples: samples per trace, n.
        sample_period: dt, s.
        smoothing: the log-sum-exp parameter C > 0, 1/m.

    Attributes:
        epsilon_over: smooth - exact <= epsilon_over (at t = 0, any trace).
        epsilon_under: exact - smooth <= epsilon_under.
        epsilon: max of the two, a bound on |smooth - exact|. A planner that needs
            the exact robustness >= r must ask smooth >= r + epsilon_over.
        columns_read: the columns of ``states`` (indices of ``SIGNALS``) the value
            depends on; the gradient is zero in the others. When they are positions
            only, ``states`` may be the positions alone, (n_drones, n, 3) (the same
            floats; the gradient then has that shape too).

    Raises:
        InputError: unknown names, or n samples shorter than the spec's horizon.
    """

    def __init__(
        self,
        phi: Formula,
        drone_names: Sequence[str],
        regions: Mapping[str, BoxLike],
        n_samples: int,
        sample_period: float,
        smoothing: float,
    ):
        if not smoothing > 0:
            raise ValueError(f"smoothing must be > 0, got {smoothing}")
        self._shape = (len(drone_names), int(n_samples), len(SIGNALS))
        check_inputs(phi, np.zeros(self._shape), drone_names, regions, sample_period)
        check_horizon(phi, n_samples, sample_period)
        compiler = _Compiler(
            AtomTable(drone_names, regions, int(n_samples), smoothing),
            int(n_samples),
            sample_period,
            smoothing,
        )
        self._root = compiler.block(phi, count=1)
        self._atoms = compiler.atoms.compile()
        self._n_atoms = compiler.atoms.n_atoms
        self.columns_read = compiler.atoms.columns_read
        self.epsilon_over = self._root.over
        self.epsilon_under = self._root.under
        self.epsilon = max(self.epsilon_over, self.epsilon_under)

    def _checked(self, states: np.ndarray) -> np.ndarray:
        states = np.asarray(states, dtype=float)
        positions = (*self._shape[:2], 3) if self.columns_read <= {0, 1, 2} else None
        if states.shape != self._shape and states.shape != positions:
            accepted = f"{self._shape}" + (f" or {positions}" if positions else "")
            raise ValueError(f"states must have shape {accepted}, got {states.shape}")
        return states

    def value(self, states: np.ndarray) -> float:
        """Smooth robustness at t = 0 of ``states`` (n_drones, n, 9), or their positions
        (n_drones, n, 3) for a spec of positions only."""
        atom_values, _ = self._atoms(self._checked(states))
        values, _ = self._root.forward(atom_values)
        return float(values[0, 0])

    def value_and_gradient(self, states: np.ndarray) -> tuple[float, np.ndarray]:
        """Smooth robustness at t = 0 and its gradient w.r.t. ``states``, of their shape
        ((n_drones, n, 9), or (n_drones, n, 3) for a spec of positions only)."""
        states = self._checked(states)
        atom_values, atoms_backward = self._atoms(states)
        values, backward = self._root.forward(atom_values)
        atom_adjoint = np.zeros_like(atom_values)
        backward(np.ones((1, 1)), atom_adjoint)
        gradient = np.zeros(states.shape)
        atoms_backward(atom_adjoint, gradient)
        return float(values[0, 0]), gradient


def _leaf(phi: Formula) -> tuple[Atom, float] | None:
    """(atom, +1) for an atom, (atom, -1) for its negation (and so on); else None."""
    if isinstance(phi, In | Distance | Compare):
        return phi, 1.0
    if isinstance(phi, Not):
        inner = _leaf(phi.phi)
        return None if inner is None else (inner[0], -inner[1])
    return None


def _window_sign(phi: Always | Eventually) -> float:
    """-1 for always (soft min), +1 for eventually (soft max)."""
    return -1.0 if isinstance(phi, Always) else 1.0


def _windowed_leaf(phi: Formula, dt: float) -> tuple[float, tuple[Atom, float, int, int]] | None:
    """(sign, (atom, polarity, lo, hi)) when ``phi`` is always/eventually of a leaf; else None."""
    if not isinstance(phi, Always | Eventually):
        return None
    leaf = _leaf(phi.phi)
    if leaf is None:
        return None
    return _window_sign(phi), (*leaf, *window_offsets(phi.a, phi.b, dt))


def _scatter_add(target: np.ndarray, flat_indices: np.ndarray, weights: np.ndarray) -> None:
    """target.ravel()[flat_indices] += weights, with repeated indices summed."""
    sums = np.bincount(flat_indices, weights)
    target.reshape(-1)[: sums.size] += sums


def _window_view(signal: np.ndarray, lo: int, width: int, count: int) -> np.ndarray:
    """View (rows, width, count) of ``signal`` (rows, n), C-contiguous: entry [r, j, t] is
    ``signal[r, lo + j + t]``; numpy reduces it over j as array operations over (r, t).

    Built with the ``ndarray`` constructor (numpy's ``sliding_window_view`` spends
    15 us on its arguments, more than a small window's arithmetic).

    Raises:
        ValueError: a window runs past the signal (lo + width - 1 + count > n).
    """
    rows, n = signal.shape
    if lo + width - 1 + count > n or not signal.flags.c_contiguous:
        raise ValueError(f"windows [t+{lo}, t+{lo + width - 1}], t < {count}, past {n} samples")
    item = signal.itemsize
    return np.ndarray((rows, width, count), signal.dtype, signal, lo * item, (n * item, item, item))


class _Compiler:
    """Turns a formula into :class:`_Block` closures for one trace length."""

    def __init__(self, atoms: AtomTable, n_samples: int, sample_period: float, smoothing: float):
        self.atoms = atoms
        self._n = n_samples
        self._dt = sample_period
        self._c = smoothing

    def block(self, phi: Formula, count: int) -> _Block:
        """Compiles ``phi`` at samples 0..count-1 (count <= n) into a one-row block."""
        leaf = _leaf(phi)
        if leaf is not None:
            return self._leaves([leaf], count)
        if isinstance(phi, Not):
            return self._negation(self.block(phi.phi, count))
        if isinstance(phi, And | Or | Implies):
            sign = -1.0 if isinstance(phi, And) else +1.0
            operands = (Not(phi.left), phi.right) if isinstance(phi, Implies) else phi.operands
            return self._n_ary(operands, sign, count)
        if isinstance(phi, Always | Eventually):
            lo, hi = window_offsets(phi.a, phi.b, self._dt)
            sign = -1.0 if isinstance(phi, Always) else +1.0
            leaf = _leaf(phi.phi)
            if leaf is not None:
                return self._leaf_windows([(*leaf, lo, hi)], sign, count)
            return self._window(self.block(phi.phi, min(count + hi, self._n)), lo, hi, sign, count)
        if isinstance(phi, Until):
            return self._until(phi, count)
        raise TypeError(f"not a formula node: {phi!r}")

    def _row_errors(self, atom: Atom, polarity: float, samples: int) -> tuple[int, float, float]:
        row = self.atoms.row(atom, samples)
        over, under = self.atoms.over[row], self.atoms.under[row]
        return (row, over, under) if polarity > 0 else (row, under, over)

    def _leaves(self, leaves: list[tuple[Atom, float]], count: int) -> _Block:
        """Rows polarity * atom(t) for t < count."""
        entries = [self._row_errors(atom, polarity, count) for atom, polarity in leaves]
        rows = np.array([row for row, _, _ in entries])[:, None]
        polarity = np.array([p for _, p in leaves])[:, None]
        samples = np.arange(count)[None, :]

        def forward(atom_values: np.ndarray) -> tuple[np.ndarray, Backward]:
            def backward(adjoint: np.ndarray, atom_adjoint: np.ndarray) -> None:
                np.add.at(atom_adjoint, (rows, samples), polarity * adjoint)

            return polarity * atom_values[rows, samples], backward

        return _Block(
            len(leaves), count, max(e[1] for e in entries), max(e[2] for e in entries), forward
        )

    def _leaf_windows(
        self, members: list[tuple[Atom, float, int, int]], sign: float, count: int
    ) -> _Block:
        """Rows soft-extreme over [t+lo, t+hi] of polarity * atom, one per (atom, polarity, lo, hi).

        Windows past the end of the trace are truncated (each sample counted once).
        """
        n, c = self._n, self._c
        width = max(min(hi, n - 1) - min(lo, n - 1) + 1 for _, _, lo, hi in members)
        flat = np.empty((len(members), count, width), dtype=int)
        valid = np.zeros(flat.shape, dtype=bool)
        polarity = np.empty((len(members), 1, 1))
        over, under = 0.0, 0.0
        for g, (atom, sense, lo, hi) in enumerate(members):
            lo, hi = min(lo, n - 1), min(hi, n - 1)
            row, row_over, row_under = self._row_errors(atom, sense, count + hi)
            raw = np.arange(count)[:, None] + np.arange(lo, lo + width)[None, :]
            valid[g] = (raw <= n - 1) & (raw <= np.arange(count)[:, None] + hi)
            valid[g, :, 0] = True
            # masked entries read the window's first sample (a sample that is computed)
            flat[g] = row * n + np.minimum(np.where(valid[g], raw, raw[:, :1]), n - 1)
            polarity[g] = sense
            soft = soft_error(int(valid[g].sum(axis=1).max()), c)
            row_over, row_under = (
                (row_over + soft, row_under) if sign > 0 else (row_over, row_under + soft)
            )
            over, under = max(over, row_over), max(under, row_under)
        padding = None if valid.all() else np.where(valid, 0.0, -sign * np.inf)
        flat_all = flat.ravel()
        offsets = {(min(lo, n - 1), min(hi, n - 1)) for _, _, lo, hi in members}
        if padding is None and len(offsets) == 1:
            # every window whole and alike: the terms come from the members' rows
            # scaled once, and their peaks from a strided view of those rows
            rows = flat[:, 0, 0] // n
            scale = polarity[:, :, 0] * (sign * c)  # (p x) (s C) = x (p s C): the same floats
            local = flat - (rows * n - np.arange(len(members)) * n)[:, None, None]
            lo = min(offsets)[0]

            def terms_and_peak(atom_values: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
                scaled = atom_values[rows] * scale
                windows = _window_view(scaled, lo, width, count)
                # take: the gather of fancy indexing, 40% faster at (4, 101, 21)
                return scaled.take(local), np.maximum.reduce(windows, axis=1)[:, :, None]

        else:
            terms_and_peak = None

        def forward(atom_values: np.ndarray) -> tuple[np.ndarray, Backward]:
            if terms_and_peak is not None:
                exponents, peak = terms_and_peak(atom_values)
                values, weights = shifted_soft_extreme(exponents, peak, c, sign, -1)
            else:
                terms = polarity * atom_values.take(flat)
                if padding is not None:
                    terms = terms + padding
                values, weights = soft_extreme(terms, c, sign)

            def backward(adjoint: np.ndarray, atom_adjoint: np.ndarray) -> None:
                _scatter_add(
                    atom_adjoint, flat_all, (adjoint[:, :, None] * weights * polarity).ravel()
                )

            return values, backward

        return _Block(len(members), count, over, under, forward)

    @staticmethod
    def _negation(child: _Block) -> _Block:
        def forward(atom_values: np.ndarray) -> tuple[np.ndarray, Backward]:
            values, child_backward = child.forward(atom_values)
            return -values, lambda adjoint, atom_adjoint: child_backward(-adjoint, atom_adjoint)

        return _Block(child.size, child.count, child.under, child.over, forward)

    def _n_ary(self, operands: Sequence[Formula], sign: float, count: int) -> _Block:
        """Soft max (sign=+1: or) / soft min (sign=-1: and) of the operands, per sample."""
        leaves, windows, blocks = [], {-1.0: [], 1.0: []}, []
        nested: dict[tuple[float, int, int, float], list] = {}
        for operand in operands:
            leaf = _leaf(operand)
            windowed = isinstance(operand, Always | Eventually)
            inner = _leaf(operand.phi) if windowed else None
            innermost = _windowed_leaf(operand.phi, self._dt) if windowed else None
            if leaf is not None:
                leaves.append(leaf)
            elif inner is not None:
                lo, hi = window_offsets(operand.a, operand.b, self._dt)
                windows[_window_sign(operand)].append((*inner, lo, hi))
            elif innermost is not None:
                # e.g. eventually[0,5] always[0,1] (uav_i in goal) for every UAV: one
                # block of rows, windowed twice, instead of a block per operand
                lo, hi = window_offsets(operand.a, operand.b, self._dt)
                key = (_window_sign(operand), lo, hi, innermost[0])
                nested.setdefault(key, []).append(innermost[1])
            else:
                blocks.append(self.block(operand, count))
        if leaves:
            blocks.append(self._leaves(leaves, count))
        blocks += [self._leaf_windows(m, s, count) for s, m in windows.items() if m]
        for (outer_sign, lo, hi, inner_sign), members in nested.items():
            child = self._leaf_windows(members, inner_sign, min(count + hi, self._n))
            blocks.append(self._window(child, lo, hi, outer_sign, count))
        ends = np.cumsum([b.size for b in blocks])
        parts = [slice(end - b.size, end) for b, end in zip(blocks, ends, strict=True)]
        c = self._c

        def forward(atom_values: np.ndarray) -> tuple[np.ndarray, Backward]:
            results = [b.forward(atom_values) for b in blocks]
            stacked = np.concatenate([r[0] for r in results])  # fresh: soft_extreme overwrites
            values, weights = soft_extreme(stacked, c, sign, axis=0)

            def backward(adjoint: np.ndarray, atom_adjoint: np.ndarray) -> None:
                weighted = adjoint * weights
                for (_, block_backward), part in zip(results, parts, strict=True):
                    block_backward(weighted[part], atom_adjoint)

            return values[None, :], backward

        soft = soft_error(len(operands), c)
        over = max(b.over for b in blocks) + (soft if sign > 0 else 0.0)
        under = max(b.under for b in blocks) + (soft if sign < 0 else 0.0)
        return _Block(1, count, over, under, forward)

    def _window_indices(self, count: int, lo: int, hi: int) -> tuple[np.ndarray, np.ndarray]:
        """Sample indices (count, w) of the windows [t+lo, t+hi], and which are real.

        Indices past the end read the last sample; those are masked out (False)
        except the first of each window, so a truncated window counts each
        sample once.
        """
        raw = np.arange(count)[:, None] + np.arange(lo, hi + 1)[None, :]
        valid = raw <= self._n - 1
        valid[:, 0] = True
        return np.minimum(raw, self._n - 1), valid

    def _window(self, child: _Block, lo: int, hi: int, sign: float, count: int) -> _Block:
        """Soft min (always) / max (eventually) over [t+lo, t+hi] of every row of ``child``."""
        lo, hi = min(lo, self._n - 1), min(hi, self._n - 1)
        indices, valid = self._window_indices(count, lo, hi)
        padding = None if valid.all() else np.where(valid, 0.0, -sign * np.inf)
        c, rows, child_count = self._c, child.size, child.count
        # flat indices into the child's (rows, child_count) values, row by row
        flat = (np.arange(rows)[:, None] * child_count + indices.ravel()[None, :]).ravel()

        def forward(atom_values: np.ndarray) -> tuple[np.ndarray, Backward]:
            child_values, child_backward = child.forward(atom_values)
            terms = child_values[:, indices]  # (rows, count, w), fresh
            if padding is not None:
                terms = terms + padding
            values, weights = soft_extreme(terms, c, sign)

            def backward(adjoint: np.ndarray, atom_adjoint: np.ndarray) -> None:
                weighted = (adjoint[:, :, None] * weights).ravel()
                child_adjoint = np.bincount(flat, weighted, minlength=rows * child_count)
                child_backward(child_adjoint.reshape(rows, child_count), atom_adjoint)

            return values, backward

        soft = soft_error(int(valid.sum(axis=1).max()), c)
        over = child.over + (soft if sign > 0 else 0.0)
        under = child.under + (soft if sign < 0 else 0.0)
        return _Block(rows, count, over, under, forward)

    def _until(self, phi: Until, count: int) -> _Block:
        """Soft max over t' of soft min(right(t'), left over [t, t']); cost count*w*(hi+2)."""
        lo, hi = window_offsets(phi.a, phi.b, self._dt)
        lo, hi = min(lo, self._n - 1), min(hi, self._n - 1)
        child_count = min(count + hi, self._n)
        left, right = self.block(phi.left, child_count), self.block(phi.right, child_count)
        ends, outer_valid = self._window_indices(count, lo, hi)  # t' (count, w)
        times = np.arange(count)[:, None, None]
        steps = np.arange(hi + 1)[None, None, :]
        inner_valid = times + steps <= ends[:, :, None]  # left(t+i) with t+i <= t'
        left_indices = np.broadcast_to(np.minimum(times + steps, self._n - 1), inner_valid.shape)
        left_padding = np.where(inner_valid, 0.0, np.inf)
        outer_padding = np.where(outer_valid, 0.0, -np.inf)
        ends_flat, left_flat, c = ends.ravel(), left_indices.ravel(), self._c

        def forward(atom_values: np.ndarray) -> tuple[np.ndarray, Backward]:
            left_values, left_backward = left.forward(atom_values)
            right_values, right_backward = right.forward(atom_values)
            inner_terms = np.concatenate(
                [right_values[0][ends][:, :, None], left_values[0][left_indices] + left_padding],
                axis=2,
            )
            inner, inner_weights = soft_extreme(inner_terms, c, -1.0)
            values, outer_weights = soft_extreme(inner + outer_padding, c, +1.0)

            def backward(adjoint: np.ndarray, atom_adjoint: np.ndarray) -> None:
                outer_adjoint = adjoint[0][:, None] * outer_weights  # (count, w)
                inner_adjoint = outer_adjoint[:, :, None] * inner_weights  # (count, w, hi+2)
                right_part = inner_adjoint[:, :, 0].ravel()
                left_part = inner_adjoint[:, :, 1:].ravel()
                right_backward(
                    np.bincount(ends_flat, right_part, minlength=child_count)[None, :], atom_adjoint
                )
                left_backward(
                    np.bincount(left_flat, left_part, minlength=child_count)[None, :], atom_adjoint
                )

            return values[None, :], backward

        inner_terms = int(inner_valid.sum(axis=2).max()) + 1
        over = max(left.over, right.over) + soft_error(int(outer_valid.sum(axis=1).max()), c)
        under = max(left.under, right.under) + soft_error(inner_terms, c)
        return _Block(1, count, over, under, forward)
