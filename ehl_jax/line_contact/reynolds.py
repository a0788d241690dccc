"""Averaged Reynolds equation in conservative finite-volume form (seed eqs. 5–7, spec §9.3).

Face flux (m²/s), x-direction:

    J = −((ū³φ_p + φ_floor h_rms³)/(12η)) ∂p_fluid/∂x + ½ v S,   S = ū + h_rms φ_s,

where φ_s carries the placement sign (spec §7.4): for roughness on the sliding surface the flux is ½v(2ū − U_s).
Face conductivities are harmonic means (robust near percolation); the Couette term is upwinded by the sign of v,
by a :class:`CouetteScheme` (``Numerics.couette``): :class:`Upwind2` ("upwind2", second-order linear upwind, default),
:class:`Upwind` ("upwind", first order: monotone at any Péclet number but its numerical diffusion costs ~4 % in film
thickness at 200 cells), or :class:`Central` ("central", the seed's scheme; second order, may oscillate where the
film is stiffly coupled to the pressure). Written with
v⁺ = max(v, 0) and v⁻ = min(v, 0), the residual and its Jacobian in the state are continuous through v = 0
(spec §16 item 4). Boundary faces carry p_fluid = 0 (ambient, fully flooded) and zero-gradient S.

Cavitation is the complementarity p_fluid ≥ 0, outflow residual ≥ 0, product zero, written as one smooth equation
per cell by a :class:`Complementarity` function with smoothing ε (``Numerics.complementarity``: :class:`CHKS`, "chks",
default, or :class:`FischerBurmeister`, "fb"; both solve p·R = ε²).

The schemes are small immutable objects (static fields of :class:`~ehl_jax.line_contact.grid.Numerics`); their
names are accepted as shorthands wherever a scheme is.
"""

from __future__ import annotations

from typing import ClassVar

import jax.numpy as jnp

from .. import _config  # noqa: F401
from ._choice import _Choice, _choose


class CouetteScheme(_Choice):
    """Face value of the Couette flux ½vS at the N−1 interior faces (``Numerics.couette``).

    ``half_bandwidth``: how many cells on each side a face value reaches, i.e. the half-bandwidth of the Reynolds
    rows' Jacobian in the mean gap (the structured Jacobian and linear solvers colour their columns by it)."""

    half_bandwidth: ClassVar[int] = 1

    def interior(self, S, gap, v, grid):
        """½ v S_face at the interior faces (m²/s), from the cell values S (m) and mean gaps ``gap`` (m)."""
        raise NotImplementedError


class Upwind2(CouetteScheme):
    """Second-order linear upwind (default): S extrapolated to the face from the two upstream cells (first order at
    the domain ends), kept from going negative by :func:`_positive_face`."""

    name: ClassVar[str] = "upwind2"
    half_bandwidth: ClassVar[int] = 2

    def interior(self, S, gap, v, grid):
        x, f = grid.x, grid.faces
        vp, vm = jnp.maximum(v, 0.0), jnp.minimum(v, 0.0)
        xf = f[1:-1]
        slope_l = jnp.concatenate([jnp.zeros(1), (S[1:-1] - S[:-2]) / (x[1:-1] - x[:-2])])  # for cells 0..N-2
        slope_r = jnp.concatenate([(S[2:] - S[1:-1]) / (x[2:] - x[1:-1]), jnp.zeros(1)])  # for cells 1..N-1
        S_up_l = _positive_face(S[:-1], (xf - x[:-1]) * slope_l, gap[:-1])
        S_up_r = _positive_face(S[1:], (xf - x[1:]) * slope_r, gap[1:])
        return 0.5 * (vp * S_up_l + vm * S_up_r)


class Upwind(CouetteScheme):
    """First-order upwind: monotone at any Péclet number, with numerical diffusion (~4 % in film thickness at 200
    cells)."""

    name: ClassVar[str] = "upwind"

    def interior(self, S, gap, v, grid):
        vp, vm = jnp.maximum(v, 0.0), jnp.minimum(v, 0.0)
        return 0.5 * (vp * S[:-1] + vm * S[1:])


class Central(CouetteScheme):
    """Central differences, the seed's scheme: second order, may oscillate where the film is stiffly coupled to
    the pressure."""

    name: ClassVar[str] = "central"

    def interior(self, S, gap, v, grid):
        return 0.25 * v * (S[:-1] + S[1:])


def as_couette(value) -> CouetteScheme:
    """A :class:`CouetteScheme` from itself or its name ("upwind2", "upwind", "central")."""
    return _choose(CouetteScheme, value, "Numerics.couette")


def face_fluxes(p, gap, S, K, v, grid, eta, couette: CouetteScheme | str = "upwind2"):
    """Fluxes through the N+1 faces (m²/s) and the Poiseuille face conductances K/(12η Δx) (m/(Pa s)), from the
    fluid pressure p (Pa), mean gap (m), Couette film S (m) and conductance K (m³) of the N cells, at sliding speed
    v (m/s) and viscosity eta (Pa s)."""
    x, f = grid.x, grid.faces
    Kf = 2.0 * K[1:] * K[:-1] / (K[1:] + K[:-1])
    dxc = x[1:] - x[:-1]
    G_in = Kf / (12.0 * eta * dxc)
    G_l = K[0] / (12.0 * eta * (x[0] - f[0]))
    G_r = K[-1] / (12.0 * eta * (f[-1] - x[-1]))
    S_in = as_couette(couette).interior(S, gap, v, grid)
    J_in = -G_in * (p[1:] - p[:-1]) + S_in
    J_l = -G_l * (p[0] - 0.0) + 0.5 * v * S[0]
    J_r = -G_r * (0.0 - p[-1]) + 0.5 * v * S[-1]
    J = jnp.concatenate([J_l[None], J_in, J_r[None]])
    G = jnp.concatenate([G_l[None], G_in, G_r[None]])
    return J, G


#: the upwind2 extrapolation is used as is while it lowers S by at most this fraction of the upwind cell's value
POSITIVE_FACE_Z0 = 0.5
#: width of the smoothing of S ≥ 0 at S ≈ 0 (percolated cells, where S is interpolation noise), relative to ū
POSITIVE_FACE_EPS = 1e-6


def _positive_face(Sc, d, gc):
    """Face value S_c + d of the second-order upwind extrapolation from a cell with S_c and mean gap ū_c, kept
    from going negative (S ≥ 0 is a transported film thickness). With Ŝ = ½(S_c + (S_c² + ε²)^½), ε = 1e-6 ū_c
    (a smooth positive part of S_c): unchanged while d ≥ −z0·Ŝ; below, (S_c − Ŝ) + Ŝ(1 − z0) exp(−(z − z0)/(1 − z0))
    with z = −d/Ŝ, which joins it C¹ and decays towards S_c − Ŝ ∈ [−ε/2, 0]. Without this, a steep drop of S into a
    percolated (S = 0) cell — the inlet edge of a full-contact zone — extrapolates to a negative face value:
    Couette flow drawn *out of* a closed cell, whose Reynolds row then flips between cavitated and flooded as the
    slope changes sign (the Newton stalls of the IFAS presets, seed Figs. 10–12). C¹ in (S_c, d, ū_c)."""
    z0 = POSITIVE_FACE_Z0
    eps = POSITIVE_FACE_EPS * gc + 1e-60  # the absolute 1e-60 m only keeps every derivative finite
    r = jnp.sqrt(Sc * Sc + eps * eps)
    pos = Sc > 0.0
    Sp = jnp.where(pos, 0.5 * (Sc + r), 0.5 * eps * eps / jnp.where(pos, 1.0, r - Sc))  # no cancellation
    lim = d < -z0 * Sp
    live = lim & (-d < 50.0 * Sp)  # beyond z = 50 the decaying term is < e^-99 Sp: use z = 50 (finite gradients)
    z = jnp.where(live, -d / jnp.where(live, Sp, 1.0), jnp.where(lim, 50.0, z0))
    return jnp.where(lim, (Sc - Sp) + Sp * (1.0 - z0) * jnp.exp(-(z - z0) / (1.0 - z0)), Sc + d)


def net_outflow(J):
    """Net volume outflow of each cell per unit length, m²/s."""
    return J[1:] - J[:-1]


class Complementarity(_Choice):
    """A smoothed NCP function φ(a, b; ε) of the cavitation condition (``Numerics.complementarity``): zero iff
    a ≥ 0, b ≥ 0 and a·b = ε²."""

    def __call__(self, a, b, eps):
        raise NotImplementedError


class CHKS(Complementarity):
    """The smoothed minimum (default), :func:`chks`."""

    name: ClassVar[str] = "chks"

    def __call__(self, a, b, eps):
        return chks(a, b, eps)


class FischerBurmeister(Complementarity):
    """The smoothed Fischer–Burmeister function, :func:`fischer_burmeister`."""

    name: ClassVar[str] = "fb"

    def __call__(self, a, b, eps):
        return fischer_burmeister(a, b, eps)


def as_complementarity(value) -> Complementarity:
    """A :class:`Complementarity` from itself or its name ("chks", "fb")."""
    return _choose(Complementarity, value, "Numerics.complementarity")


def fischer_burmeister(a, b, eps):
    """Smoothed FB function: zero iff a ≥ 0, b ≥ 0, a·b = ε² (→ complementarity as ε → 0)."""
    return a + b - jnp.sqrt(a * a + b * b + 2.0 * eps * eps)


def chks(a, b, eps):
    """Smoothed minimum (Chen–Harker–Kanzow–Smale), 2·min_ε(a, b) = a + b − ((a − b)² + 4ε²)^½: zero iff a ≥ 0,
    b ≥ 0, a·b = ε² — the same smoothed complementarity, hence the same solution, as :func:`fischer_burmeister`
    with the same ε. Newton behaves better with it where the cavitation front is degenerate (p and its outflow
    residual both → 0 at the Reynolds/Swift–Stieber front): FB's gradient there turns with the angle of (a, b), and
    Newton converged linearly, the front advancing about one cell per iteration; the smoothed min keeps the
    branch of the smaller argument. Default Stribeck curve: 112 Newton iterations instead of 137, states equal to
    the Newton tolerance (μ within 2e-7 relative)."""
    return a + b - jnp.sqrt((a - b) ** 2 + 4.0 * eps * eps)

