"""Friction and the reported observables (seed eqs. 8–12, spec §3).

Stresses are on the smooth surface (the seed's eq. 8), x-direction, with v the sliding speed of the flat:

* contact: τ̄_cont = −τ1 (A/A0) sgn(v)  (A/A0 from Persson theory at the local p_cont);
* fluid:   τ̄_fluid = −(φ_f + φ_fs) η v_rel/ū − ½ φ_fp ū ∂p̄_fluid/∂x, with v_rel = v (roughness on the still
  cylinder). For roughness on the sliding surface the factors are those of the rough surface's frame
  (Galilean transformation, spec §7.4), so the shear term acts with v_rel = v as well while the flux changes
  (φ_s sign). [D]

With a non-Newtonian or pressure-dependent lubricant (:mod:`ehl_jax.rheology`) the Couette part becomes
−[f(p) η0 ρ φ_f + η(|v|/ū, p) φ_fs] v/ū: φ_f as seed eq. 12, (ū/η0)⟨η(|v|/u)/u⟩ over the separations of P(u) above
u_c (ρ = :meth:`~ehl_jax.tabulate.CaseTables.viscosity_ratio_of`; spec §8.3 [D]), and φ_fs with the effective
viscosity at the mean shear rate [D]; the pressure-driven part does not depend on the viscosity.

μ = −sgn(v) ∫τ̄ dx / w, so μ > 0 opposes the motion; μ_contact = τ1 ∫A/A0 dx / w and μ_fluid = μ − μ_contact.
"""

from __future__ import annotations

import jax.numpy as jnp

from . import _config  # noqa: F401
from .rheology import is_newtonian, pressure_factor, viscosity


def pressure_gradient(p, grid):
    """∂p/∂x at the cell centres (Pa/m), from the face gradients (p = 0 on the outer faces)."""
    x, f = grid.x, grid.faces
    g_in = (p[1:] - p[:-1]) / (x[1:] - x[:-1])
    g_l = (p[0] - 0.0) / (x[0] - f[0])
    g_r = (0.0 - p[-1]) / (f[-1] - x[-1])
    g = jnp.concatenate([g_l[None], g_in, g_r[None]])
    return 0.5 * (g[1:] + g[:-1])


def observables(model, y, v, direction=None) -> dict:
    """Scalars and fields of a converged state at sliding speed v (m/s), SI units.

    ``direction``: the factor that replaces sgn(v) in the contact shear stress (default sgn(v); a spring drive
    passes its regularised v/(v² + v_c²)^½, :mod:`ehl_jax.solvers.transient._drive`). ``force_ratio`` is the
    friction force on the flat over the load, −∫τ̄ dx / w, signed with v (μ = sgn(v)·force_ratio)."""
    c, grid = model.ct.case, model.grid
    F = model.fields(y)
    fac = F["factors"]
    gap, dx = F["gap"], grid.dx
    dpdx = pressure_gradient(F["p_fluid"], grid)
    sgn = jnp.sign(v)
    dirn = sgn if direction is None else direction
    if is_newtonian(c):
        couette = (fac["phi_f"] + fac["phi_fs"]) * c.viscosity
    else:
        # seed eq. 12: φ_f averaged with η at the local Couette rate |v|/u over P(u); φ_fs with the effective η
        f_p = pressure_factor(c, F["p_fluid"])
        rho = model.ct.viscosity_ratio_of(F["lp"], v)
        couette = f_p * c.viscosity * rho * fac["phi_f"] + fac["phi_fs"] * viscosity(c, v / gap, F["p_fluid"])
    tau_f = -couette * v / gap - 0.5 * fac["phi_fp"] * gap * dpdx
    tau_c = -c.tau_contact * F["area"] * dirn
    tau = tau_f + tau_c
    w = c.load
    force = -jnp.sum(tau * dx) / w
    mu = jnp.where(sgn == 0, 0.0, sgn * force)  # v = 0: +0, not −0
    mu_c = c.tau_contact * jnp.sum(F["area"] * dx) / w
    a = jnp.sqrt(4.0 * c.load * c.radius / (jnp.pi * c.e_star))
    width = jnp.sum(F["area"] * dx)
    return dict(
        mu=mu,
        mu_contact=mu_c * jnp.abs(dirn),
        mu_fluid=mu - mu_c * jnp.abs(dirn),
        force_ratio=force,
        solid_load_ratio=jnp.sum(F["p_cont"] * dx) / w,
        contact_width=width,
        contact_area_ratio=width / (2.0 * a),
        min_gap=jnp.min(gap),
        central_gap=F["u0"],
        u0=F["u0"],
        x=grid.x,
        gap=gap,
        p_fluid=F["p_fluid"],
        p_cont=F["p_cont"],
        shear_stress=tau,
        contact_area=F["area"],
    )


SCALARS = ("mu", "mu_contact", "mu_fluid", "solid_load_ratio", "contact_width", "contact_area_ratio", "min_gap",
           "central_gap", "u0")
FIELDS = ("x", "gap", "p_fluid", "p_cont", "shear_stress", "contact_area")


def fluid_friction_bound(case, speed, x, dx, gap, p_fluid) -> float:
    """An upper bound of |μ_fluid| of a state from the model's own terms (a blow-up detector, not an estimate).

    The Couette stress η|v|(φ_f + φ_fs)/ū is taken as 10 η|v|/u_c (φ_f ≤ ū/u_c by its definition, spec §8.1; φ_fs
    of the same order), the pressure-driven stress ½ φ_fp ū |∂p/∂x| as ū |∂p/∂x| (φ_fp ≤ 1), both integrated over
    the domain and divided by the load. ``speed`` m/s; ``x`` cell centres and ``dx`` cell widths, m; ``gap`` the
    mean gap ū, m; ``p_fluid`` Pa (numpy arrays of the cells, e.g. a :class:`~ehl_jax.StribeckResult` speed's)."""
    import numpy as np

    x, dx = np.asarray(x, float), np.asarray(dx, float)
    couette = 10.0 * float(case.viscosity) * abs(float(speed)) * float(np.sum(dx)) / float(case.cutoff_gap)
    poiseuille = float(np.sum(np.abs(np.asarray(gap, float) * np.gradient(np.asarray(p_fluid, float), x)) * dx))
    return (couette + poiseuille) / float(case.load)
