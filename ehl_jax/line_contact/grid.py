"""Non-uniform cell grid in x, symmetric about the cylinder axis (flow in either direction).

Cells are finest in the contact and stretched towards the ends by x = L sinh(κξ)/sinh(κ), ξ uniform in [−1, 1].
The length scale ℓ combines the Hertz half-width a and the hydrodynamic length √(2R h_hd) of a rigid cylinder at
the current speed (spec §16 item 7), so the same pattern serves soft contacts (pressure zone ≈ 2a) and stiff,
lightly loaded ones (pressure zone set by √(2R h)).
"""

from __future__ import annotations

import equinox as eqx
import jax
import jax.numpy as jnp

from .. import _config  # noqa: F401
from .linear_solvers import LinearSolver, as_linear_solver
from .reynolds import Complementarity, CouetteScheme, as_complementarity, as_couette


class Numerics(eqx.Module):
    """Discretisation and solver options (static: each distinct value compiles its own programs).

    n_cells: number of cells; domain: half-width of the domain in units of ℓ; stretch: κ of the sinh mapping
    (0 < κ; larger = finer centre); couette: the :class:`~ehl_jax.line_contact.reynolds.CouetteScheme` of the
    Couette flux — ``Upwind2()`` ("upwind2", second-order upwind, default), ``Upwind()`` ("upwind", first order) or
    ``Central()`` ("central", the seed's central differences); phi_floor: conductance floor, K = ū³φ_p + φ_floor h_rms³
    (a leak through a gap of φ_floor^⅓ h_rms), so that percolated (A/A0 ≥ ½) regions, where ū³φ_p = 0, stay well
    posed (spec §16 item 2); volume_floor: the smallest film, in units of h_rms, against which a Reynolds row
    measures its cell's volume balance (the row scale Q of :meth:`~ehl_jax.line_contact.model.Model.residual`
    uses ū + volume_floor·h_rms; see :mod:`ehl_jax.line_contact.model`); complementarity: the
    :class:`~ehl_jax.line_contact.reynolds.Complementarity` (smoothed NCP function) of the cavitation condition — ``CHKS()`` ("chks", smoothed minimum, default) or
    ``FischerBurmeister()`` ("fb") — both solve p·R = ε², so they have the same solution; chks needs fewer Newton
    iterations where the cavitation front moves (see :mod:`ehl_jax.line_contact.reynolds`); fb_eps: the smoothing ε
    of either; tol: max-norm tolerance on every scaled residual; max_iter: Newton iterations; max_dlog: largest
    change of ln p_cont per Newton step; linear_solver: the
    :class:`~ehl_jax.line_contact.linear_solvers.LinearSolver` of Newton's systems — ``ElasticLU()`` ("elastic":
    eliminate the pressure through the gap rows with the inverse log-kernel matrix, then an (N+1)² LU; default),
    ``SchurLU()`` ("schur": eliminate the fluid pressure through the tridiagonal ∂R/∂P block, then an (N+1)² LU) or
    ``DenseLU()`` ("dense": LU of the whole (2N+1)² Jacobian) — see
    :meth:`ehl_jax.line_contact.model.Model.linear_solver`.

    The three scheme fields take the objects or their names; they hold the objects (``str()`` of one gives its
    name).
    """

    n_cells: int = eqx.field(static=True, default=320)
    domain: float = eqx.field(static=True, default=16.0)
    stretch: float = eqx.field(static=True, default=4.5)
    couette: CouetteScheme = eqx.field(static=True, default="upwind2", converter=as_couette)
    phi_floor: float = eqx.field(static=True, default=1e-6)
    fb_eps: float = eqx.field(static=True, default=1e-9)
    tol: float = eqx.field(static=True, default=1e-9)
    max_iter: int = eqx.field(static=True, default=100)
    max_dlog: float = eqx.field(static=True, default=2.0)
    linear_solver: LinearSolver = eqx.field(static=True, default="elastic", converter=as_linear_solver)
    complementarity: Complementarity = eqx.field(static=True, default="chks", converter=as_complementarity)
    volume_floor: float = eqx.field(static=True, default=1e-6)

    def __check_init__(self):
        from ..errors import ParameterError

        if int(self.n_cells) < 8:
            raise ParameterError("Numerics.n_cells", self.n_cells, "cells", "an integer >= 8")
        for name in ("domain", "stretch", "fb_eps", "tol", "max_dlog"):
            if not float(getattr(self, name)) > 0:
                raise ParameterError(f"Numerics.{name}", getattr(self, name), "", "> 0")
        for name in ("phi_floor", "volume_floor"):
            if not float(getattr(self, name)) >= 0:
                raise ParameterError(f"Numerics.{name}", getattr(self, name), "", ">= 0")

    def refined(self, factor: int = 2) -> "Numerics":
        import dataclasses

        return dataclasses.replace(self, n_cells=self.n_cells * factor)


class Grid(eqx.Module):
    """Cell faces and centres (m), widths (m), and the length scale ℓ (m)."""

    faces: jnp.ndarray
    x: jnp.ndarray
    dx: jnp.ndarray
    ell: jnp.ndarray


@jax.jit
def length_scale(case, speed):
    """ℓ = (a² + 2R h_hd)^½ with h_hd = 2.45 η|v|R/w (Martin's rigid film at mean speed |v|/2), m. (One small
    program: called eagerly, each operation would compile one of its own.)"""
    a2 = 4.0 * case.load * case.radius / (jnp.pi * case.e_star)
    h_hd = 2.45 * case.viscosity * jnp.abs(speed) * case.radius / case.load
    return jnp.sqrt(a2 + 2.0 * case.radius * h_hd)


def make_grid(ell, num: Numerics) -> Grid:
    xi = jnp.linspace(-1.0, 1.0, num.n_cells + 1)
    faces = ell * num.domain * jnp.sinh(num.stretch * xi) / jnp.sinh(num.stretch)
    x = 0.5 * (faces[1:] + faces[:-1])
    return Grid(faces=faces, x=x, dx=jnp.diff(faces), ell=ell)
