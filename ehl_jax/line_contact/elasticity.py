"""Elastic gap of the line contact, seed eq. (4):

    ū(x) = u0 + x²/(2R) − (2/(πE*)) ∫ p0(x′) ln|(x − x′)/x′| dx′,

with p0 = p_cont + p_fluid piecewise constant on cells and collocation at the cell centres (spec §9.3). The panel
integral of the log kernel is exact: ∫_{cell j} ln|x − x′| dx′ = F(x − x_{j−½}) − F(x − x_{j+½}),
F(ξ) = ξ ln|ξ| − ξ. The ln|x′| part makes ū(0) = u0 exactly, so u0 is the central mean separation.
"""

from __future__ import annotations

import jax.numpy as jnp

from .. import _config  # noqa: F401


def _F(xi):
    a = jnp.abs(xi)
    safe = jnp.where(a > 0, a, 1.0)
    return jnp.where(a > 0, xi * jnp.log(safe) - xi, 0.0)


def influence_matrix(grid):
    """M (N×N, dimensionless, in units of ℓ): ū_i = u0 + x_i²/(2R) − (2ℓ/(πE*)) Σ_j M_ij p0_j."""
    X = grid.x / grid.ell
    Xf = grid.faces / grid.ell
    col = lambda X0: _F(X0 - Xf[:-1]) - _F(X0 - Xf[1:])  # noqa: E731
    return col(X[:, None]) - col(jnp.zeros((1, 1)))


def unit_influence_matrix(num):
    """The influence matrix of every grid of ``num``: M is built from x/ℓ, which does not depend on ℓ."""
    from .grid import make_grid

    return influence_matrix(make_grid(jnp.asarray(1.0), num))


def elastic_gap(u0, p0, grid, M, case):
    """Right-hand side of eq. (4) at the cell centres, m."""
    return u0 + grid.x**2 / (2.0 * case.radius) - (2.0 * grid.ell / (jnp.pi * case.e_star)) * (M @ p0)
