"""One BLAS thread around computations whose matrices are too small for a second to pay.

numpy and scipy wheels each bundle their own OpenBLAS, each with a pool of one thread per
core. Handing a small product or solve to the pool costs more than it saves: the caller
waits for a pool thread to wake, and the pool's thread then spins before it sleeps (on a
busy machine milliseconds per call). Two places hit this (docs/RESEARCH.md, "BLAS
threads"): scipy's L-BFGS-B in verify (its tiny ``dtrtrs`` solves go to the pool) and the
planner's dense-sample products. Both run inside :func:`one_blas_thread`.
"""

from __future__ import annotations

from threadpoolctl import threadpool_limits


def one_blas_thread() -> threadpool_limits:
    """Context manager: every BLAS library threadpoolctl sees (numpy's and scipy's
    OpenBLAS) runs on one thread while it is entered, process-wide (another thread's BLAS
    calls too); each caller restores on exit the limits it found, so callers in several
    threads at once can leave the process at one thread (a matter of speed: every output
    compared was the same bit for bit on one thread and on two).
    Entering scans the loaded libraries (25 ms with Drake loaded on a busy machine): use
    it around a whole computation, not around each call."""
    return threadpool_limits(limits=1, user_api="blas")
