"""BLAS threads: the per-step LU is small, so a transient runs with one OpenBLAS thread."""

from __future__ import annotations

import contextlib
import ctypes
import glob
import os

from .. import _config  # noqa: F401


# -- BLAS threads ---------------------------------------------------------------------------------------------------
def _openblas_setters():
    """``(get, set)`` of the thread count of every loaded OpenBLAS (scipy's bundled one does jax's LU on CPU)."""
    out = []
    try:
        import scipy

        libs = glob.glob(os.path.join(os.path.dirname(scipy.__file__), os.pardir, "scipy.libs", "*openblas*.so*"))
    except Exception:  # noqa: BLE001
        libs = []
    for path in libs:
        try:
            lib = ctypes.CDLL(path)
        except OSError:
            continue
        for pre in ("scipy_openblas_", "openblas_", "scipy_openblas64_"):
            g, s = getattr(lib, pre + "get_num_threads", None), getattr(lib, pre + "set_num_threads", None)
            if g is not None and s is not None:
                g.restype = ctypes.c_int
                s.argtypes = [ctypes.c_int]
                out.append((g, s))
                break
    return out


@contextlib.contextmanager
def single_thread_blas():
    """Run with one OpenBLAS thread (restored afterwards) unless ``OPENBLAS_NUM_THREADS`` is set.

    The per-step LU is small; with the default multi-threaded OpenBLAS on a busy CPU its threads spin and a small
    LU takes a hundred times longer. No-op where OpenBLAS is not found."""
    if "OPENBLAS_NUM_THREADS" in os.environ:
        yield
        return
    setters = _openblas_setters()
    old = []
    for g, s in setters:
        try:
            old.append(g())
            s(1)
        except Exception:  # noqa: BLE001
            old.append(None)
    try:
        yield
    finally:
        for (g, s), n in zip(setters, old):
            if n is not None:
                s(n)
