"""BLAS threads: the per-step LU is small, so a transient runs with one OpenBLAS thread."""

from __future__ import annotations

import contextlib
import os

from .. import _config  # noqa: F401


# -- BLAS threads ---------------------------------------------------------------------------------------------------
@contextlib.contextmanager
def single_thread_blas():
    """Run with one BLAS thread (restored afterwards) unless ``OPENBLAS_NUM_THREADS`` is set.

    The per-step LU is small; with the default multi-threaded OpenBLAS on a busy CPU its threads spin and a small
    LU takes a hundred times longer. jax's CPU LU calls the LAPACK of scipy's bundled OpenBLAS, which threadpoolctl
    limits once scipy.linalg has loaded it."""
    if "OPENBLAS_NUM_THREADS" in os.environ:
        yield
        return
    import scipy.linalg  # noqa: F401 - loads the OpenBLAS that jax's CPU LU calls, so threadpoolctl finds it
    from threadpoolctl import threadpool_limits

    with threadpool_limits(limits=1, user_api="blas"):
        yield
