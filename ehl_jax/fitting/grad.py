"""``value_and_grad(fn, case, params)``: the gradient of ``fn(case)`` with respect to the named numeric fields only.

``jax.grad`` over a whole Case would also trace the shape fields (hurst, q0, qr, q1, gamma), which enter only
through the (non-differentiated) table build; naming the fields keeps the others concrete. Naming a shape field
raises :class:`~ehl_jax.ParameterError` (were it traced while the tables are passed in explicitly, its gradient
would silently be zero).

``mode="reverse"`` (default) is one ``jax.value_and_grad``, with the solvers told that no ``jax.jvp`` follows
(:mod:`ehl_jax.solvers._reverse`): :func:`ehl_jax.stribeck` then differentiates by its own adjoint on exported
programs (the first gradient in a fresh process costs about the forward curve, later ones 1.2–1.6× it); a plain
``jax.grad`` takes the general implicit JVP of every root. ``mode="forward"`` is ``jax.jvp`` with one tangent per
named field, batched (``jax.vmap``) in one run (better than reverse mode for a vector-valued ``fn`` and few
fields; ``fn`` may then return an array, and each derivative has its shape). ``jit=True`` compiles it.
"""

from __future__ import annotations

import dataclasses
import functools
from collections.abc import Callable, Sequence

import jax
import jax.numpy as jnp

from ..case import FIELDS, SHAPE_FIELDS
from ..errors import ParameterError

#: shape fields that are nonetheless differentiable (the friction factor's gap cut-off enters the interpolants)
_DIFFERENTIABLE_SHAPE = ("cutoff_gap",)


def _check(params: Sequence[str]):
    if isinstance(params, str):
        raise ParameterError("params", params, "", "a sequence of field names, e.g. ('tau_contact', 'h_rms')")
    if not params:
        raise ParameterError("params", params, "", "at least one numeric Case field")
    for k in params:
        if k in SHAPE_FIELDS and k not in _DIFFERENTIABLE_SHAPE:
            raise ParameterError(
                k, "<differentiated>", FIELDS[k][0], "a field other than hurst, q0, qr, q1, gamma",
                f"{k} is not differentiable: it enters only through the table build (numpy), which is not "
                "differentiated; scan its values "
                "with a table rebuild each, or differentiate with respect to other fields")
        if k not in FIELDS:
            raise ParameterError("params", k, "", f"numeric Case fields: {', '.join(FIELDS)}")
    if len(set(params)) != len(params):
        raise ParameterError("params", tuple(params), "", "each name once")


def _differentiate(f, vals, params, mode):
    if mode == "reverse":
        from ..solvers._reverse import reverse_only

        with reverse_only():
            return jax.value_and_grad(f)(vals)
    # forward: one run carrying all tangents (jax.vmap over jax.jvp; the primal is not batched, so Python-level
    # stepping on concrete primals, as in ehl_jax.transient, still works)
    eye = jnp.eye(len(params), dtype=jnp.float64)
    tangents = {k: eye[j] for j, k in enumerate(params)}
    value, d = jax.vmap(lambda t: jax.jvp(f, (vals,), (t,)), out_axes=(None, 0))(tangents)
    return value, {k: d[j] for j, k in enumerate(params)}


#: numeric fields that are not shape fields (traced arguments of a compiled gradient)
_NUMERIC = tuple(k for k in FIELDS if k not in SHAPE_FIELDS or k in _DIFFERENTIABLE_SHAPE)


@functools.lru_cache(maxsize=32)
def _compiled(fn, params, mode, template_key, template):
    """jax.jit of the derivative of ``fn``: the numeric non-shape fields are traced arguments; the shape and
    static fields are those of ``template`` (part of the cache key, so equal for every case that hits it)."""

    def run(v_params, v_rest):
        return _differentiate(lambda v: fn(template.replace(**v, **v_rest)), v_params, params, mode)

    return jax.jit(run)


def value_and_grad(fn: Callable, case, params: Sequence[str], mode: str = "reverse", jit: bool = False):
    """(fn(case), {name: ∂fn/∂name}) for the named fields (implicit differentiation inside every Newton solve).

    ``mode``: "reverse" (``jax.value_and_grad``; ``fn`` must return a scalar) or "forward" (``jax.jvp`` with one
    tangent per field, batched in one run; ``fn`` may return an array). ``jit=True`` compiles the whole derivative with ``jax.jit`` (for functions
    of :func:`ehl_jax.steady` / :func:`ehl_jax.stribeck`, not :func:`ehl_jax.transient`): the first call compiles,
    later calls with the same ``fn`` object, ``params``, ``mode``, shape fields (hurst, q0, qr, q1, gamma, the
    tabulated spectrum) and static fields reuse it for any values of the other fields (about 1.7× a forward
    Stribeck run; its first call traces and compiles for ~30 s in every fresh process, since the compiled
    convergence check is a host callback, which JAX keeps out of the persistent cache: for reverse mode outside a
    compiled caller the default, the curve's own adjoint, is faster from the first call on). As with ``jax.jit``,
    arrays that ``fn`` closes over are baked in at the first call."""
    _check(params)
    params = tuple(params)
    if mode not in ("reverse", "forward"):
        raise ParameterError("mode", mode, "", "'reverse' or 'forward'")
    vals = {k: jnp.asarray(getattr(case, k), dtype=jnp.float64) for k in params}
    if jit:
        case = dataclasses.replace(case, name="")  # the name is static: keep it out of the cache key
        rest = {k: jnp.asarray(getattr(case, k), dtype=jnp.float64) for k in _NUMERIC if k not in params}
        shape = tuple((k, float(getattr(case, k))) for k in SHAPE_FIELDS if k not in _DIFFERENTIABLE_SHAPE)
        key = (shape, jax.tree_util.tree_structure(case))
        with _one_blas_thread(vals):
            return _compiled(fn, params, mode, key, _Template(case))(vals, rest)
    with _one_blas_thread(vals):
        return _differentiate(lambda v: fn(case.replace(**v)), vals, params, mode)


def _one_blas_thread(vals):
    """One OpenBLAS thread while differentiating or fitting (the per-speed factorisations are small; on a busy
    2-core CPU threads only spin), unless ``vals`` holds tracers (then the caller decides)."""
    import contextlib

    if any(isinstance(x, jax.core.Tracer) for x in jax.tree_util.tree_leaves(vals)):
        return contextlib.nullcontext()
    from ..solvers._blas import single_thread_blas

    return single_thread_blas()


class _Template:
    """A case carried through the cache by identity of its key only (the key holds what must match)."""

    def __init__(self, case):
        self.case = case

    def __hash__(self):
        return 0

    def __eq__(self, other):
        return isinstance(other, _Template)

    def replace(self, **changes):
        return self.case.replace(**changes)


def grad(fn: Callable, case, params: Sequence[str], mode: str = "reverse", jit: bool = False) -> dict:
    """{name: ∂fn/∂name} for the named fields (``mode`` and ``jit`` as in :func:`value_and_grad`)."""
    return value_and_grad(fn, case, params, mode, jit)[1]
