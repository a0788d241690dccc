"""Array types of the results' annotations (jaxtyping: dtype and named axes, documentation only — not checked at
run time). The results hold JAX arrays, or NumPy arrays where they were assembled on the host; under ``jax.vmap``
every axis named here gains a leading batch axis.

Axis names: ``speeds`` (speeds of a Stribeck curve), ``cells`` (N grid cells), ``unknowns`` (2N+1 solver unknowns,
2N+3 with a spring drive), ``times`` (time points of a transient), ``params`` (fitted parameters),
``points`` (data points of a fit), ``iterations`` (optimiser iterations, with the start)."""

from __future__ import annotations

import jax
import numpy as np
from jaxtyping import Bool, Float, Int

#: a JAX or NumPy array
AnyArray = jax.Array | np.ndarray

__all__ = ["AnyArray", "Bool", "Float", "Int"]
