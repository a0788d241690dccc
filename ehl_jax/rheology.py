"""Lubricant rheology: viscosity as a function of shear rate and pressure (seed eq. 12, spec §8.3).

η(γ̇, p) = f(p) · η_s(γ̇), SI units (γ̇ in 1/s, p in Pa, η in Pa·s), with ``Case.viscosity`` = η0 the low-shear
viscosity at ambient pressure and the model chosen by two static Case fields.

``Case.rheology`` — the shear dependence η_s(γ̇) (standard generalised-Newtonian forms, spec §8.3 [R]):

* ``"newtonian"`` (default): η_s = η0;
* ``"carreau-yasuda"``: η_s = η∞ + (η0 − η∞)[1 + (λγ̇)^a]^{(n−1)/a} (Carreau: a = 2);
* ``"cross"``: η_s = η∞ + (η0 − η∞)/(1 + (λγ̇)^{1−n}) (the Cross exponent m = 1 − n, so that η ∝ γ̇^{n−1} at
  high shear as for Carreau–Yasuda);
* ``"power-law"``: η_s = η0 (λγ̇)^{n−1} for γ̇ ≥ 1/λ and η0 below (the truncated power law: consistency
  K = η0 λ^{n−1} Pa·sⁿ, with a Newtonian plateau below γ̇ = 1/λ so that the squeeze film at rest has a finite
  viscosity; the pure power law has none);
* ``"eyring"``: η_s = (τ0/γ̇) asinh(η0γ̇/τ0), i.e. τ = τ0 asinh(η0γ̇/τ0) (→ η0 for γ̇ ≪ τ0/η0).

Fields: ``viscosity_inf`` η∞ (Pa·s), ``relaxation_time`` λ (s), ``flow_index`` n (–), ``yasuda_a`` a (–),
``eyring_stress`` τ0 (Pa).

``Case.piezoviscosity`` — the pressure factor f(p), p = the local fluid pressure (spec §8.3 [R]):

* ``"none"`` (default): f = 1;
* ``"barus"``: f = exp(αp), α = ``pressure_viscosity`` (1/Pa);
* ``"roelands"``: f = exp{(ln η0 + 9.67)[(1 + p/p_r)^z − 1]}, z = ``roelands_z``, p_r = ``roelands_p_ref`` (Pa),
  η0 in Pa·s; its pressure–viscosity coefficient at p = 0 is α* = z (ln η0 + 9.67)/p_r.

The pressure factor multiplies the viscosity at every shear rate (no time–pressure superposition of the shear
thinning, and the Eyring stress scales with f(p) as well) [D]; the soft contacts of the seed see pressures of MPa,
where f − 1 < 5 % for either law. How the model enters the line contact — the Poiseuille conductance with the
effective viscosity η(|v|/ū, p), the friction factor φ_f averaged over P(u) with the local Couette rate |v|/u —
is described in :mod:`ehl_jax.friction`, :meth:`ehl_jax.line_contact.model.Model.fluxes` and
docs/design_decisions.md.
"""

from __future__ import annotations

import jax.numpy as jnp

from . import _config  # noqa: F401

RHEOLOGIES = ("newtonian", "carreau-yasuda", "cross", "power-law", "eyring")
PIEZOVISCOSITIES = ("none", "barus", "roelands")
#: the Roelands constant of ln η (η in Pa·s): ln η → −9.67 at infinite temperature
ROELANDS_LN_ETA_INF = 9.67


def is_newtonian(case) -> bool:
    """True for a Newtonian, pressure-independent fluid (a static property of the case)."""
    return case.rheology == "newtonian" and case.piezoviscosity == "none"


def _pow(x, e):
    """x**e for x ≥ 0 with finite derivatives at x = 0 (x**e with e < 1 has an infinite slope there)."""
    pos = x > 0.0
    return jnp.where(pos, jnp.exp(e * jnp.log(jnp.where(pos, x, 1.0))), 0.0)


def shear_viscosity(case, rate):
    """η_s(γ̇), Pa·s, at the shear rate ``rate`` (1/s; its magnitude is used), ambient pressure."""
    g = jnp.abs(jnp.asarray(rate, dtype=jnp.float64))
    eta0 = case.viscosity
    kind = case.rheology
    if kind == "newtonian":
        return eta0 * jnp.ones_like(g)
    if kind == "eyring":
        x = eta0 * g / case.eyring_stress
        small = x < 1e-4
        xs = jnp.where(small, 1.0, x)
        return eta0 * jnp.where(small, 1.0 - x * x / 6.0, jnp.arcsinh(xs) / xs)
    lam_g = case.relaxation_time * g
    n = case.flow_index
    if kind == "power-law":
        return eta0 * _pow(jnp.maximum(lam_g, 1.0), n - 1.0)
    eta_inf = case.viscosity_inf
    if kind == "carreau-yasuda":
        a = case.yasuda_a
        return eta_inf + (eta0 - eta_inf) * _pow(1.0 + _pow(lam_g, a), (n - 1.0) / a)
    if kind == "cross":
        return eta_inf + (eta0 - eta_inf) / (1.0 + _pow(lam_g, 1.0 - n))
    raise ValueError(f"rheology = {kind!r}: one of {', '.join(RHEOLOGIES)}")


def pressure_factor(case, p):
    """f(p) = η(p)/η(0) at the fluid pressure ``p`` (Pa; negative values count as 0)."""
    p = jnp.maximum(jnp.asarray(p, dtype=jnp.float64), 0.0)
    kind = case.piezoviscosity
    if kind == "none":
        return jnp.ones_like(p)
    if kind == "barus":
        return jnp.exp(case.pressure_viscosity * p)
    if kind == "roelands":
        ln_eta = jnp.log(case.viscosity) + ROELANDS_LN_ETA_INF
        return jnp.exp(ln_eta * (_pow(1.0 + p / case.roelands_p_ref, case.roelands_z) - 1.0))
    raise ValueError(f"piezoviscosity = {kind!r}: one of {', '.join(PIEZOVISCOSITIES)}")


def viscosity(case, rate, p=0.0):
    """η(γ̇, p) = f(p) η_s(γ̇), Pa·s (rate in 1/s, p in Pa)."""
    return pressure_factor(case, p) * shear_viscosity(case, rate)


def shear_stress(case, rate, p=0.0):
    """Plane-Couette shear stress τ = η(γ̇, p) γ̇, Pa, at the shear rate ``rate`` (1/s, signed)."""
    return viscosity(case, rate, p) * rate


def roelands_alpha(case):
    """The Roelands law's pressure–viscosity coefficient at p = 0, α* = z (ln η0 + 9.67)/p_r, 1/Pa."""
    return case.roelands_z * (jnp.log(case.viscosity) + ROELANDS_LN_ETA_INF) / case.roelands_p_ref
