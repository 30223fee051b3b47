"""The numpy re-check of the vertex conditions of a one-ellipsoid certificate (no solver).

For V = e' P e, level 1, feedback u_fb = K e and one vertex (A, B, d) of the
:class:`~drake_codesign.control.synthesis.uncertain_model.UncertainLinearModel`, the SOS
condition ``-dV/dt + s (V - 1)`` in Sigma[e] with a constant multiplier s = -lam is, in the monomial
basis [e; 1] (its Gram matrix, unique for a quadratic; the S-procedure is lossless)::

    M(lam) = [[-(Acl' P + P Acl) - lam P, -P d],
              [-d' P,                      lam]]  >= 0,     Acl = A + B K, lam >= 0.

The input bounds |K_k e| <= c_k on {V <= 1} are ``K_k P^-1 K_k' <= c_k^2`` and the
attitude bound |e_i| <= alpha is ``(P^-1)_ii <= alpha^2``.

The solver never sees these matrices: :mod:`drake_codesign.control.synthesis.ellipsoid`
states the conditions as polynomials through the SOS engine
(tests/test_control_ellipsoid_engine.py checks that their Gram matrices are these).
:func:`check_conditions` re-checks a candidate (P, K) with numpy alone: for every vertex it
finds the best multiplier by a 1-D search (min-eigenvalue is concave in lam), so a solver's
multipliers are never trusted.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from drake_codesign.control.multiplier_search import golden_section_argmax
from drake_codesign.control.synthesis.uncertain_model import UncertainLinearModel


def vertex_matrices(
    P: np.ndarray, K: np.ndarray, lam: np.ndarray, model: UncertainLinearModel
) -> np.ndarray:
    """The Gram matrices M of every vertex: shape (n_models * n_disturbances, 9, 9).

    Args:
        P: (8, 8) symmetric.  K: (3, 8) feedback gain.
        lam: (n_models * n_disturbances,) multipliers, model-major order.
    """
    closed = model.A + model.B @ K  # (n_models, 8, 8)
    lyapunov = -(np.swapaxes(closed, 1, 2) @ P + P @ closed)
    n_models, n_dist = closed.shape[0], model.disturbances.shape[0]
    lam = np.asarray(lam, float).reshape(n_models, n_dist)
    pushed = model.disturbances @ P  # (n_dist, 8): d' P
    matrices = np.zeros((n_models, n_dist, 9, 9))
    matrices[:, :, :8, :8] = lyapunov[:, None] - lam[..., None, None] * P
    matrices[:, :, :8, 8] = -pushed[None]
    matrices[:, :, 8, :8] = -pushed[None]
    matrices[:, :, 8, 8] = lam
    return matrices.reshape(n_models * n_dist, 9, 9)


@dataclass(frozen=True)
class ConditionCheck:
    """Worst margins of a candidate certificate (positive: the condition holds).

    Attributes:
        invariance: min over vertices of the best min-eigenvalue of M(lam).
        multipliers: (n_vertices,) the best lam found per vertex.
        inputs: (3,) c_k - sqrt(K_k P^-1 K_k') (feedback limits minus the reach on the set).
        angles: alpha - sqrt((P^-1)_ii) for e7, e8: shape (2,).
    """

    invariance: float
    multipliers: np.ndarray
    inputs: np.ndarray
    angles: np.ndarray

    @property
    def holds(self) -> bool:
        """All conditions hold (with no tolerance)."""
        return bool(self.invariance >= 0 and np.all(self.inputs >= 0) and np.all(self.angles >= 0))


def best_multipliers(
    P: np.ndarray, K: np.ndarray, model: UncertainLinearModel, iterations: int = 80
) -> tuple[np.ndarray, np.ndarray]:
    """Per vertex, the lam >= 0 maximizing min-eig M(lam), and that min-eigenvalue.

    Returns: (lam (n_vertices,), min_eig (n_vertices,)).
    """
    n_vertices = model.n_vertices
    # Upper end: lam P <= -(Acl'P + P Acl) is needed for the top-left block.
    L = np.linalg.cholesky(P)
    L_inv = np.linalg.inv(L)
    top = vertex_matrices(P, K, np.zeros(n_vertices), model)[:, :8, :8]
    scaled = L_inv @ top @ L_inv.T
    upper = np.maximum(np.linalg.eigvalsh(scaled)[:, 0], 0.0) + 1e-12
    lower = np.zeros(n_vertices)

    def min_eig(lam):
        return np.linalg.eigvalsh(vertex_matrices(P, K, lam, model))[:, 0]

    lam = golden_section_argmax(min_eig, lower, upper, iterations)
    return lam, min_eig(lam)


def check_conditions(P: np.ndarray, K: np.ndarray, model: UncertainLinearModel) -> ConditionCheck:
    """Re-checks every condition of a candidate (P, K) with numpy (no solver)."""
    lam, values = best_multipliers(P, K, model)
    P_inv = np.linalg.inv(P)
    reach = np.sqrt(np.maximum(np.einsum("ki,ij,kj->k", K, P_inv, K), 0.0))
    angles = model.angle_limit - np.sqrt(np.diag(P_inv)[6:8])
    return ConditionCheck(float(values.min()), lam, model.feedback_limits - reach, angles)
