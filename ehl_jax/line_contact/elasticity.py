"""Elastic gap of the line contact, seed eq. (4):

    ū(x) = u0 + x²/(2R) − (2/(πE*)) ∫ p0(x′) ln|(x − x′)/x′| dx′,

with p0 = p_cont + p_fluid piecewise constant on cells and collocation at the cell centres (spec §9.3). The panel
integral of the log kernel is exact: ∫_{cell j} ln|x − x′| dx′ = F(x − x_{j−½}) − F(x − x_{j+½}),
F(ξ) = ξ ln|ξ| − ξ. The ln|x′| part makes ū(0) = u0 exactly, so u0 is the central mean separation.
"""

from __future__ import annotations

import equinox as eqx
import jax
import jax.numpy as jnp

from .. import _config  # noqa: F401


def _F(xi):
    a = jnp.abs(xi)
    safe = jnp.where(a > 0, a, 1.0)
    return jnp.where(a > 0, xi * jnp.log(safe) - xi, 0.0)


def _kernel_parts(grid):
    """K_ij = ∫_{cell j} ln|X_i − X′| dX′ and k0_j = ∫_{cell j} ln|X′| dX′ (X = x/ℓ): M = K − 1 k0ᵀ."""
    X = grid.x / grid.ell
    Xf = grid.faces / grid.ell
    col = lambda X0: _F(X0 - Xf[:-1]) - _F(X0 - Xf[1:])  # noqa: E731
    return col(X[:, None]), col(jnp.zeros((1, 1)))[0]


def influence_matrix(grid):
    """M (N×N, dimensionless, in units of ℓ): ū_i = u0 + x_i²/(2R) − (2ℓ/(πE*)) Σ_j M_ij p0_j."""
    K, k0 = _kernel_parts(grid)
    return K - k0[None, :]


class ElasticOperators(eqx.Module):
    """The influence matrix M = K − 1 k0ᵀ with the transposed inverse of the plain log-kernel matrix K (for the
    "elastic" linear solver of :meth:`~ehl_jax.line_contact.model.Model.linear_solver`) and k0.

    M itself is nearly singular (cond ≈ 1e12 at 320 cells): a pressure whose displacement is uniform moves every
    point with the centre, and u0 is measured from the centre. K is not (cond ≈ 1e4 at 320 cells on ±16ℓ: the
    interval's logarithmic capacity, 8ℓ, is far from 1ℓ), so the solver inverts K and carries the rank-one part
    1 k0ᵀ with the u0 unknown. ``Kinv_1`` = K⁻¹1 and ``Kinv_dx`` = K⁻ᵀ(Δx/ℓ) are the two products of K⁻¹ that every
    factorisation needs, kept so that it does not recompute them (two N² passes each)."""

    M: jax.Array
    Kinv_t: jax.Array
    k0: jax.Array
    Kinv_1: jax.Array
    Kinv_dx: jax.Array


def elastic_operators(grid) -> ElasticOperators:
    K, k0 = _kernel_parts(grid)
    KT = jnp.linalg.inv(K).T
    return ElasticOperators(M=K - k0[None, :], Kinv_t=KT, k0=k0, Kinv_1=jnp.sum(KT, axis=0),
                            Kinv_dx=KT @ (grid.dx / grid.ell))


def unit_elastic_operators(num) -> ElasticOperators:
    """:func:`elastic_operators` of every grid of ``num`` (they depend on x/ℓ only; built once per march)."""
    from .grid import make_grid

    return elastic_operators(make_grid(jnp.asarray(1.0), num))


def unit_influence_matrix(num):
    """The influence matrix of every grid of ``num``: M is built from x/ℓ, which does not depend on ℓ."""
    from .grid import make_grid

    return influence_matrix(make_grid(jnp.asarray(1.0), num))


def elastic_gap(u0, p0, grid, M, case):
    """Right-hand side of eq. (4) at the cell centres, m."""
    return u0 + grid.x**2 / (2.0 * case.radius) - (2.0 * grid.ell / (jnp.pi * case.e_star)) * (M @ p0)
