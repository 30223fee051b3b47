"""The sample-time set of a sampled-data certificate (``notes.sampled``).

A sampled-data flat-rate certificate (:func:`drake_codesign.control.synthesis.rate_certificate.
certificate_from_sampled`) stores V = max_k V_k with V_k = e' P_k e / c_k and eta = 1: {V <= 1}
is the in-between set (every time). Its proof is an induction over the sample instants whose
hypothesis is the sample-time set {V_k <= 1 / c_k for every block k} (c_k =
``notes.sampled.levels``, in the order of V's parts): a flight is covered only when the errors
the law sampled are in it at every sample instant, the first included. This module evaluates
the per-block ratio c_k * V_k(e) = e' P_k e, whose maximum over k must be <= 1 there.
"""

from __future__ import annotations

import math

import numpy as np

from drake_codesign.control.certificate import Certificate
from drake_codesign.control.polynomial import MaxOfPolynomials
from drake_codesign.errors import InputError


def sample_levels(certificate: Certificate, source: str = "certificate") -> np.ndarray | None:
    """The levels c_k (k,) of a sampled-data certificate, in the order of V's parts; None
    for a certificate without ``notes.sampled``.

    Raises:
        InputError: ``notes.sampled.levels`` is not a mapping of one positive finite number
            per part of a max-of-polynomials V.
    """
    sampled = certificate.notes.get("sampled") if isinstance(certificate.notes, dict) else None
    if sampled is None:
        return None
    levels = sampled.get("levels") if isinstance(sampled, dict) else None
    if not isinstance(certificate.V, MaxOfPolynomials) or not isinstance(levels, dict):
        raise InputError(
            source, "notes.sampled.levels",
            "a sampled-data certificate needs V = max of parts and one level per part",
        )  # fmt: skip
    values = list(levels.values())
    if len(values) != len(certificate.V.parts) or not all(
        isinstance(c, (int, float)) and not isinstance(c, bool) and math.isfinite(c) and c > 0
        for c in values
    ):
        raise InputError(
            source, "notes.sampled.levels",
            f"expected {len(certificate.V.parts)} positive finite levels (one per part of V), "
            f"got {levels!r}",
        )  # fmt: skip
    return np.asarray(values, dtype=float)


def sample_time_ratio(certificate: Certificate, variables: np.ndarray) -> np.ndarray | None:
    """max_k c_k * V_k(z) at each row of ``variables`` (n, n_vars): shape (n,), no unit (<= 1:
    in the sample-time set); None for a certificate without ``notes.sampled``."""
    levels = sample_levels(certificate)
    if levels is None:
        return None
    parts = np.stack([np.asarray(p(variables), dtype=float) for p in certificate.V.parts])
    return np.max(parts * levels.reshape((-1,) + (1,) * (parts.ndim - 1)), axis=0)
