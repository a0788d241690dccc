"""Tables: contact law and flow/friction factors as jit-compiled, differentiable interpolants (spec §5.5, §9.3).

``tables(case)`` builds (or loads from the disk cache) the table of the case's spectral shape and returns a
:class:`CaseTables`, whose methods are functions of the mean gap ū in metres.
"""

from __future__ import annotations

import time

import equinox as eqx
import jax
import jax.numpy as jnp

from .. import _config  # noqa: F401
from ..rheology import shear_viscosity
from . import cache
from .interp import Tables

__all__ = ["tables", "table_for", "CaseTables", "Tables"]

LOG_PI_FLOOR = -600.0
_MEMO: dict[str, Tables] = {}
LAST_BUILD_SECONDS: dict[str, float] = {}


def _table_key(case) -> str:
    spec = case.shape_spectrum()
    return cache.key_for(spec.shape_key(), float(case.gamma))


def table_for(case, rebuild: bool = False, use_cache: bool = True) -> Tables:
    """The :class:`Tables` of the case's spectral shape and γ (memoised in-process and cached on disk).

    Depends only on the *shape* of C(q) (H, q0, qr, q1 or the tabulated shape) and γ, never on h_rms, E*, the
    load or the fluid.
    """
    key = _table_key(case)
    if not rebuild and key in _MEMO:
        return _MEMO[key]
    tab = None if (rebuild or not use_cache) else cache.load_tables(key)
    if tab is None:
        arrays = None if (rebuild or not use_cache) else cache.load(key)
        if arrays is None:
            # the build only: scipy and the contact mechanics take ~0.4 s to import
            from .compute import compute_table

            t0 = time.perf_counter()
            arrays = compute_table(case.shape_spectrum(), float(case.gamma))
            LAST_BUILD_SECONDS[key] = time.perf_counter() - t0
            if use_cache:
                cache.save(key, arrays)
        tab = Tables.from_arrays(arrays)
        if use_cache:
            cache.save_tables(key, tab)
    _MEMO[key] = tab
    return tab


def tables(case, rebuild: bool = False) -> "CaseTables":
    """Interpolants of the case as functions of the mean gap in metres.

    Returns a :class:`CaseTables` with ``p_cont`` (Pa), ``contact_area_ratio``, ``phi_p``, ``phi_s``, ``phi_f``,
    ``phi_fs``, ``phi_fp`` (dimensionless), each ``f(gap_m)``; all pass through ``jax.jit``, ``jax.grad`` and
    ``jax.vmap``, and h_rms and E* enter by the exact scaling law (differentiable).
    """
    return CaseTables(table_for(case, rebuild=rebuild), case)


class CaseTables(eqx.Module):
    """The tables of one spectral shape bound to a case's amplitude (h_rms), modulus, cut-off and models.

    Solver-level methods take ``lp = ln π`` (π = p_cont/(E*ξ)); user-level methods take the mean gap ū in m.
    """

    tab: Tables
    case: object

    # -- scales -----------------------------------------------------------------------------------------------
    @property
    def pressure_scale(self):
        """E* ξ = E* ξ̂ h_rms, Pa: p_cont = E*ξ π."""
        return self.case.e_star * self.tab.xi_hat * self.case.h_rms

    @property
    def shear_sign(self) -> float:
        """+1: roughness on the still cylinder (φ_s < 0); −1: roughness on the sliding surface (spec §7.4)."""
        return 1.0 if self.case.placement == "stationary" else -1.0

    # -- solver level (functions of ln π) -----------------------------------------------------------------------
    def gap_of(self, lp):
        """Mean gap ū(ln π), m."""
        return self.case.h_rms * self.tab.s_of_log_pi(lp)

    def p_cont_of(self, lp):
        """Contact pressure, Pa. (ln π is floored at −600: below that p_cont is 0 for every purpose, and the floor
        keeps the arithmetic away from subnormal numbers, which are ~100× slower on CPUs.)"""
        return self.pressure_scale * jnp.exp(jnp.maximum(lp, LOG_PI_FLOOR))

    def area_of(self, lp):
        return self.tab.area_of_log_pi(jnp.maximum(lp, LOG_PI_FLOOR))

    def factors_of(self, lp, s=None, friction: bool = True) -> dict:
        """φ_p, φ_s (placement sign applied), and with ``friction`` φ_f, φ_fs, φ_fp, at ln π (``s``: ū/h_rms at
        ln π, if known already). The Reynolds rows need the flow factors only: without the friction factors (and
        their cut-off columns) the solvers' programs are smaller to trace and compile."""
        s = self.tab.s_of_log_pi(lp) if s is None else s
        if self.case.flow_model == "patir-cheng":
            f = self._patir_cheng(s)
            return f if friction else {k: f[k] for k in ("phi_p", "phi_s")}
        names = ("phi_p", "phi_s", "phi_fp", "phi_fs", "phi_f") if friction else ("phi_p", "phi_s")
        cols = self.tab.cutoff_columns(jnp.log(self.case.cutoff_gap / self.case.h_rms)) if friction else None
        f = {k: self.tab.factor(k, lp, cols, s) for k in names}
        f["phi_s"] = self.shear_sign * f["phi_s"]
        return f

    def viscosity_ratio_of(self, lp, v):
        """φ_f(ū, v)/φ_f(ū): the shear-rate average of the viscosity over the gaps of P(u) at sliding speed v (m/s),
        ⟨η_s(|v|/u)/u⟩/(η0⟨1/u⟩) above the cut-off u_c (seed eq. 12, spec §8.3); 1 for a Newtonian fluid. With the
        Patir–Cheng factors (no P(u)) the effective-viscosity value η_s(|v|/ū)/η0."""
        c = self.case
        if c.rheology == "newtonian":
            return jnp.ones_like(lp)
        h = c.h_rms

        def eta_ratio(u_hat):
            return shear_viscosity(c, v / (h * u_hat)) / c.viscosity

        if c.flow_model == "patir-cheng" or self.tab.pu_weight is None:
            return eta_ratio(self.tab.s_of_log_pi(lp))
        return self.tab.viscosity_ratio(lp, jnp.log(c.cutoff_gap / h), eta_ratio)

    def _patir_cheng(self, s) -> dict:
        from ..factors import patir_cheng as pc

        return {
            "phi_p": pc.pressure_flow_factor(s),
            "phi_s": -self.shear_sign * pc.shear_flow_factor_magnitude(s),
            "phi_fp": pc.friction_factor_fp(s),
            "phi_fs": pc.friction_factor_fs(s),
            "phi_f": pc.friction_factor_f(s),
        }

    # -- user level (functions of the mean gap in metres) ---------------------------------------------------------
    def log_pi(self, gap):
        return self.tab.log_pi_of_s_fn(jnp.asarray(gap) / self.case.h_rms)

    def p_cont(self, gap):
        """Asperity contact pressure p_cont(ū), Pa (monotone decreasing, → ∞ as ū → 0)."""
        return self.p_cont_of(self.log_pi(gap))

    def contact_area_ratio(self, gap):
        """Relative real contact area A/A0 at mean gap ū (m)."""
        return self.area_of(self.log_pi(gap))

    def factors(self, gap) -> dict:
        """All five factors at mean gap ū (m), one evaluation: φ_p, φ_s, φ_f, φ_fs, φ_fp."""
        gap = jnp.asarray(gap)
        s = gap / self.case.h_rms if self.case.flow_model == "patir-cheng" else None  # Persson: s of ln π
        return self.factors_of(self.log_pi(gap), s)

    def _f(self, name, gap):
        return self.factors(gap)[name]

    def phi_p(self, gap):
        """Pressure flow factor φ_p(ū)."""
        return self._f("phi_p", gap)

    def phi_s(self, gap):
        """Shear flow factor φ_s(ū), sign by placement (negative for roughness on the still cylinder)."""
        return self._f("phi_s", gap)

    def phi_f(self, gap):
        """Friction factor φ_f(ū) = ū⟨1/u⟩ with the gap cut-off ``cutoff_gap``."""
        return self._f("phi_f", gap)

    def phi_fs(self, gap):
        """Shear-stress factor φ_fs(ū)."""
        return self._f("phi_fs", gap)

    def phi_fp(self, gap):
        """Pressure-gradient stress factor φ_fp(ū)."""
        return self._f("phi_fp", gap)

    def alpha_beta(self) -> tuple[float, float]:
        """α and β of the large-gap law p_cont ≈ βE* exp(−αū/h_rms) (spec §5.4) for this h_rms."""
        beta = self.tab.beta_over_xi * self.tab.xi_hat * float(self.case.h_rms)
        return self.tab.alpha, beta


del jax
