"""Reverse mode of a chunk of steps: the discrete adjoint (implicit function theorem step by step; Newton is never
differentiated or re-run)."""

from __future__ import annotations

from functools import partial

import jax
import jax.numpy as jnp
import numpy as np

from ... import _config  # noqa: F401
from ...line_contact.elasticity import unit_elastic_operators
from ...line_contact.model import Transient
from ..newton import root_cotangents
from ._scheme import _chunk, _model, _point_values, _step_linear_solver, _step_residual


# -- reverse mode: the discrete adjoint of a chunk ------------------------------------------------------------------
@partial(jax.custom_vjp, nondiff_argnums=(5,))
def _chunk_diff(case, tab, ell, carry, xs, num):
    """:func:`_chunk` with a hand-written reverse mode (the discrete adjoint): for each step, backwards,
    λ = J⁻ᵀ ȳ with the Newton steps' structured (Schur) factorisation of J = ∂F/∂y at the converged state, and the cotangents of the case and of
    the previous carry are −(∂F/∂·)ᵀλ (implicit function theorem). Newton is never differentiated or re-run, so
    the backward pass costs about one forward step per step and stores only the states (O(steps × N))."""
    return _chunk(case, tab, ell, carry, xs, num)


def _chunk_diff_fwd(case, tab, ell, carry, xs, num):
    out = _chunk(case, tab, ell, carry, xs, num)
    _, (ys, st, _, _, gs, os_) = out
    return out, (case, tab, ell, carry, xs, ys, st, gs, os_)


def _chunk_diff_bwd(num, resid, cot):
    case, tab, ell, carry, xs, ys, st, gs, os_ = resid
    c_carry, (c_ys, _, _, c_sc, c_gs, c_os) = cot
    zero = lambda a: jnp.zeros_like(a)
    c_carry = tuple(jnp.zeros_like(a) if type(c) is jax.custom_derivatives.SymbolicZero else c
                    for a, c in zip(carry[:5], c_carry[:5]))
    case_bar, carry_bar = _chunk_adjoint(case, tab, ell, carry[:5], xs, ys, st, gs, os_, c_carry, c_ys, c_sc, c_gs,
                                         c_os, num)
    f0 = np.zeros(np.shape(carry[5]), dtype=jax.dtypes.float0)
    return (case_bar, jax.tree_util.tree_map(zero, tab), zero(ell), (*carry_bar, f0),
            jax.tree_util.tree_map(zero, xs))


_chunk_diff.defvjp(_chunk_diff_fwd, _chunk_diff_bwd)


@partial(jax.jit, static_argnames=("num",))
def _chunk_adjoint(case, tab, ell, carry, xs, ys, st, gs, os_, c_carry, c_ys, c_sc, c_gs, c_os, num):
    y0, g0, gp0, o0, _ = carry
    y_in = jnp.concatenate([y0[None], ys[:-1]])
    g_in = jnp.concatenate([g0[None], gs[:-1]])
    gp_in = jnp.concatenate([gp0[None], g0[None], gs[:-2]])
    o_in = jnp.concatenate([o0[None], os_[:-1]])
    ran = jnp.cumprod((st[:, 0] > 0.5) & (xs["active"] > 0.5)) > 0
    del y_in
    case_zero = jax.tree_util.tree_map(jnp.zeros_like, case)
    # the kernel inverse once, outside the loop: XLA does not hoist it out of the conditional step below
    ops = unit_elastic_operators(num) if num.linear_solver.kernel_inverse else None

    def tr_of(x, g, gp, o):
        return Transient(gap_prev=x["c1"] * g + x["c2"] * gp, out_prev=o, dt=x["dt_eff"], theta=x["theta"])

    def run(state, inp):
        (cy, cg, cgp, co, cyp), cbar_case = state
        y1, g, gp, o, x, cy_o, csc, cg_o, co_o = inp
        v = x["v"]

        def post(cs, y):
            m = _model(cs, tab, ell, num, ops)
            sc, g1, o1 = _point_values(m, y, v)
            return sc, g1, o1

        _, vjp_post = jax.vjp(post, case, y1)
        case_p, y_p = vjp_post((csc, cg + cg_o, co + co_o))
        ybar = cy + cy_o + y_p
        model = _model(case, tab, ell, num, ops)
        tr = tr_of(x, g, gp, o)
        factor, solve = _step_linear_solver(model, y1, v, tr)

        def F(p):  # the step's residual at y1 as a function of the case and the previous steps' data
            cs, g_, gp_, o_ = p
            return _step_residual(_model(cs, tab, ell, num, ops), y1, v, tr_of(x, g_, gp_, o_))

        case_F, gb, gpb, ob = root_cotangents(factor(y1), solve, ybar, F, (case, g, gp, o))
        cbar_case = jax.tree_util.tree_map(lambda a, b, c: a + b + c, cbar_case, case_p, case_F)
        return ((cyp, cgp + gb, gpb, ob, jnp.zeros_like(cyp)), cbar_case)

    def skip(state, inp):
        (cy, cg, cgp, co, cyp), cbar_case = state
        _, _, _, _, _, cy_o, _, cg_o, co_o = inp
        return ((cy + cy_o, cg + cg_o, cgp, co + co_o, cyp), cbar_case)

    def body(state, inp):
        return jax.lax.cond(inp[0], run, skip, state, inp[1:]), None

    inps = (ran, ys, g_in, gp_in, o_in, xs, c_ys, c_sc, c_gs, c_os)
    (cbar, case_bar), _ = jax.lax.scan(body, (tuple(c_carry), case_zero), inps, reverse=True)
    return case_bar, cbar
