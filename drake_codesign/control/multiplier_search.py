"""The 1-D searches over S-procedure multipliers every synthesis shares.

:func:`golden_section_argmax` maximizes a concave function of one multiplier (the numpy
re-checks: the smallest eigenvalue of a Gram matrix is concave in it);
:func:`refined_multipliers` picks two more multipliers around the best of a grid (the
syntheses that search a common multiplier: one ellipsoid, the per-axis blocks).
"""

from __future__ import annotations

import math

import numpy as np

_GOLDEN = (np.sqrt(5.0) - 1.0) / 2.0


def refined_multipliers(grid, values) -> tuple[float, ...]:
    """Two more multipliers to try around the best of a grid search over the multiplier.

    Args:
        grid: the multipliers tried, increasing.  values: their objective values (smaller
            is better; inf or NaN where a multiplier gave nothing).
    Returns:
        The golden-section points of log(lam) between the best point's grid neighbours;
        () when no grid point gave a finite value.
    """
    best = int(np.argmin(values))
    if not np.isfinite(values[best]):
        return ()
    low = math.log(grid[max(best - 1, 0)])
    high = math.log(grid[min(best + 1, len(grid) - 1)])
    return tuple(
        math.exp(low + fraction * (high - low))
        for fraction in (0.5 - 0.5 * _GOLDEN, 0.5 + 0.5 * _GOLDEN)
    )


def golden_section_argmax(f, lower, upper, iterations: int):
    """The maximizer of a concave f on [lower, upper], by golden-section search.

    Elementwise: ``lower``, ``upper`` (arrays or floats) bracket independent problems and
    ``f`` maps an array of points to their values. Returns the final brackets' midpoints.
    """
    a, b = lower, upper
    for _ in range(iterations):
        c, d = b - _GOLDEN * (b - a), a + _GOLDEN * (b - a)
        keep_left = f(c) >= f(d)
        a, b = np.where(keep_left, a, c), np.where(keep_left, d, b)
    return (a + b) / 2.0
