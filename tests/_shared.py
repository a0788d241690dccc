"""Helpers for the test modules: solver calls shaped so that the tests of a module share compiled programs.

The steady march is one jitted program per (padded number of speeds, Numerics): ``ej.stribeck`` pads the speeds
to a power of two >= 8 before its jitted march, so 6 and 7 speeds share a program but 10 (16) and 36 (64) compile
the whole march again (40-150 s on a 2-core CPU). :func:`stribeck_padded` pads the speeds to one length ``n``
before the call in the same way (repeating
the last speed; those extra points converge in zero Newton iterations and cannot change the earlier ones, the march
being sequential) and cuts the result back, so every call of a module with the same ``n`` uses one program.
"""

from __future__ import annotations

import dataclasses

import numpy as np

import ehl_jax as ej

#: fields of StribeckResult indexed by speed (first axis); ``numerics`` is not
_PER_SPEED = ("speed", "mu", "mu_contact", "mu_fluid", "solid_load_ratio", "contact_width", "contact_area_ratio",
              "min_gap", "central_gap", "u0", "x", "gap", "p_fluid", "p_cont", "shear_stress", "contact_area",
              "iterations", "residuals", "states", "ell")


def stribeck_padded(case, speeds, n: int, **kw):
    """``ej.stribeck(case, speeds, **kw)`` solved as a path of exactly ``n`` speeds (the given ones, then the last
    one repeated) and cut back to the given speeds."""
    s = np.atleast_1d(np.asarray(speeds, dtype=float))
    assert 0 < s.size <= n, (s.size, n)
    r = ej.stribeck(case, np.concatenate([s, np.repeat(s[-1:], n - s.size)]), **kw)
    cut = {k: getattr(r, k)[: s.size] for k in _PER_SPEED if getattr(r, k) is not None}
    return dataclasses.replace(r, **cut)
