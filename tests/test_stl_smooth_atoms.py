"""The batched atom table of the smooth robustness against a plain, atom-by-atom reference."""

from __future__ import annotations

import numpy as np
import pytest
from test_stl_exact import REGIONS

from drake_codesign import stl
from drake_codesign.stl.smooth_atoms import AtomTable, _signed_sum, soft_extreme

DRONES = tuple(f"uav{i + 1}" for i in range(6))


def _reference(atoms, states, adjoint, c):
    """Atom values (n_atoms, n) and the gradient (n_drones, n, 9) of sum(adjoint * V),
    one atom at a time, the drones' sums in the order of the atoms."""
    index = {name: i for i, name in enumerate(DRONES)}
    values = np.empty(adjoint.shape)
    gradient = np.zeros(states.shape)
    for row, atom in enumerate(atoms):
        if isinstance(atom, stl.In):
            box, p = REGIONS[atom.region], states[index[atom.drone], :, :3].T  # (3, n)
            lower, upper = (np.asarray(v, dtype=float)[:, None] for v in (box.lower, box.upper))
            terms = np.concatenate([p - lower, upper - p])
            values[row], weights = soft_extreme(terms, c, -1.0, axis=0)
            weights = weights * adjoint[row]
            gradient[index[atom.drone], :, :3] += (weights[:3] - weights[3:]).T
        elif isinstance(atom, stl.Distance):
            a, b = index[atom.a], index[atom.b]
            gap = (states[a, :, :3] - states[b, :, :3]).T
            norm, weights = soft_extreme(np.concatenate([gap, -gap]), c, +1.0, axis=0)
            sign = 1.0 if atom.op in (">=", ">") else -1.0
            values[row] = sign * (norm - atom.c)
            weights = weights * adjoint[row]
            d_gap = ((weights[:3] - weights[3:]) * sign).T
            gradient[a, :, :3] += d_gap
            gradient[b, :, :3] += -d_gap
        else:
            column = stl.formula.SIGNALS.index(atom.signal)
            sign = 1.0 if atom.op in (">=", ">") else -1.0
            values[row] = sign * (states[index[atom.drone], :, column] - atom.c)
            gradient[index[atom.drone], :, column] += sign * adjoint[row]
    return values, gradient


def _atoms(rng):
    drones = list(DRONES)
    atoms = []
    for i, a in enumerate(drones):
        for b in drones[i + 1 :]:
            op = ">=" if rng.random() < 0.7 else "<="
            atoms.append(stl.Distance(a, b, op, float(rng.uniform(0.1, 1.0))))
        atoms.append(stl.In(a, "goal"))
        atoms.append(stl.In(a, "wall"))
        atoms.append(stl.Compare(a, "vz", ">=", float(rng.normal())))
    return [atoms[i] for i in rng.permutation(len(atoms))]


@pytest.mark.parametrize("seed", range(4))
def test_the_atom_table_matches_the_atom_by_atom_reference(seed):
    rng = np.random.default_rng(seed)
    n, c = 37, float(rng.choice([5.0, 50.0, 400.0]))
    atoms = _atoms(rng)
    table = AtomTable(DRONES, REGIONS, n, c)
    rows = [table.row(atom, n) for atom in atoms]
    forward = table.compile()
    for _ in range(5):
        states = rng.normal(scale=2.0, size=(len(DRONES), n, 9))
        adjoint = rng.normal(size=(len(atoms), n)) * np.exp(rng.normal(scale=3.0))
        values, backward = forward(states)
        gradient = np.zeros(states.shape)
        backward(adjoint[np.argsort(rows)], gradient)
        expected_values, expected_gradient = _reference(atoms, states, adjoint, c)
        np.testing.assert_allclose(values[rows], expected_values, rtol=1e-12, atol=1e-12)
        scale = np.abs(expected_gradient).max()
        np.testing.assert_allclose(gradient, expected_gradient, rtol=0, atol=1e-12 * scale)


def test_the_signed_sum_is_einsums_contraction_bit_for_bit():
    rng = np.random.default_rng(7)
    for n_drones, k in ((2, 1), (4, 6), (16, 120), (5, 9)):
        select = rng.choice([-1.0, 0.0, 0.0, 1.0], size=(n_drones, k))
        select[rng.integers(n_drones)] = 0.0  # a drone in no column
        values = rng.normal(size=(3, k, 11)) * np.exp(rng.normal(scale=8.0, size=(3, k, 11)))
        expected = np.einsum("dk,skn->sdn", select, values)
        np.testing.assert_array_equal(_signed_sum(select)(values), expected)
