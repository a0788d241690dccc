"""Jit-compiled, differentiable interpolants of the contact law and the flow/friction factors.

The tables are functions of the *scale-invariant* contact pressure π = p_cont/(E* ξ) (ξ the rms slope) and of
s = ū/h_rms: at fixed spectral shape, multiplying C by λ² multiplies h_rms, ξ and p_cont(ū = s h_rms) by λ
(spec §4 "Scaling", §5.4), and leaves A/A0 = erf(√2 π) and the flow factors unchanged. Hence

    p_cont(ū) = E* ξ̂ h_rms π(ū/h_rms),   ξ̂ = ξ/h_rms,

which is exact, so gradients with respect to E* and h_rms need no table rebuild.

Interpolation: C¹ monotone (Fritsch–Carlson/PCHIP slopes) cubic Hermite on a uniform ln π grid (slopes precomputed
once), evaluated by :class:`_Hermite` directly on the uniform grid; ``interpax`` interpolates the φ_f columns across the
cut-off ratios and the viscosity ratio between the P(u) rows (once per model, not per node). Outside the table:

* large gaps (π below the table): the asymptote of spec §5.4, s = s_end + (ln π_end − ln π)/α, and the large-gap
  forms of spec §7.1/§9.3 for the factors, scaled to match the table end (continuous values);
* near complete contact (π above the table): s decays exponentially in ln π with the end slope (ū → 0, p → ∞).
"""

from __future__ import annotations

import equinox as eqx
import interpax
import jax
import jax.numpy as jnp
import numpy as np

from .. import _config  # noqa: F401

FACTOR_NAMES = ("phi_p", "phi_s", "phi_fp", "phi_fs")


def _uniform(x: np.ndarray) -> bool:
    d = np.diff(x)
    return bool(np.allclose(d, d[0], rtol=1e-9, atol=0))


class _Hermite(eqx.Module):
    """Cubic Hermite interpolant of one column on a uniform grid with precomputed monotone slopes."""

    x: jax.Array
    f: jax.Array
    fx: jax.Array

    @classmethod
    def build(cls, x, f):
        x = np.asarray(x, float)
        f = np.asarray(f, float)
        if f.shape != x.shape:
            raise ValueError("a Hermite column takes one value per grid point")
        if not _uniform(x):
            raise ValueError("table grid must be uniform in ln pi")
        from scipy.interpolate import (
            PchipInterpolator,  # at build time only (scipy.interpolate: 0.4 s to import)
        )

        fx = PchipInterpolator(x, f).derivative()(x)
        return cls(jnp.asarray(x), jnp.asarray(f), jnp.asarray(fx))

    def __call__(self, xq):
        """The interpolant at ``xq`` (any shape), clamped to the grid's ends (zero slope beyond them).

        Evaluated directly on the uniform grid (cell index by one division, the Hermite basis in t ∈ [0, 1]):
        about 20 operations per call, where ``interpax.interp1d`` traces all its derivative orders and
        extrapolation branches (~190 jaxpr equations per call: its 113 calls would be 58 % of the Stribeck
        march's program). A program's size is what a process pays to trace, compile and load it (tests/test_tables.py
        checks the two evaluations agree)."""
        x, f, fx = self.x, self.f, self.fx
        n = x.shape[0]
        h = (x[-1] - x[0]) / (n - 1)
        u = (jnp.clip(xq, x[0], x[-1]) - x[0]) / h
        i = jnp.clip(jnp.floor(u).astype(jnp.int32), 0, n - 2)
        t = u - i
        t2 = t * t
        t3 = t2 * t
        h00 = 2.0 * t3 - 3.0 * t2 + 1.0
        h10 = t3 - 2.0 * t2 + t
        h01 = 3.0 * t2 - 2.0 * t3
        h11 = t3 - t2
        return h00 * f[i] + h01 * f[i + 1] + h * (h10 * fx[i] + h11 * fx[i + 1])


def _f64(x) -> jax.Array:
    return jnp.asarray(float(x), dtype=jnp.float64)


class Tables(eqx.Module):
    """Contact law and factors of one spectral shape, as functions of ln π or of s = ū/h_rms.

    Build with :func:`ehl_jax.tables` (from a Case) or :meth:`from_arrays`. All methods are pure JAX.
    """

    log_pi: jax.Array  # (M,) uniform
    ln_s: _Hermite  # ln(ū/h) of ln π (decreasing)
    log_pi_of_s: _Hermite  # ln π as a function of −ln s (uniform grid)
    factors: dict  # name -> _Hermite of ln π
    phi_f_table: jax.Array  # (K, M) φ_f on (ln c, ln π)
    phi_fs_table: jax.Array  # (K, M) φ_fs on (ln c, ln π): beyond percolation it needs the gap cut-off too
    log_c: jax.Array  # (K,)
    # scalars of the shape are float64 arrays (data, not static), so one compiled solver serves every shape
    alpha: jax.Array
    beta_over_xi: jax.Array
    xi_hat: jax.Array
    end_slope_hi: jax.Array  # d ln s / d ln π at the high-pressure end (< 0)
    s_lo: jax.Array  # s at the low-pressure (large gap) end
    s_hi: jax.Array
    ends_lo: dict  # factor values at the large-gap end
    # P(u) on the coarse rows (units of h_rms): ln π of the rows (R,), cell edges (N+1,), ∫P/u du per cell and the
    # cell's representative gap (R, N+1); None for tables without them
    pu_log_pi: jax.Array | None = None
    pu_edges: jax.Array | None = None
    pu_weight: jax.Array | None = None
    pu_u: jax.Array | None = None
    kind: str = eqx.field(static=True, default="persson")

    # -- construction ---------------------------------------------------------------------------------------
    @classmethod
    def from_arrays(cls, t: dict, kind: str = "persson") -> "Tables":
        """From the dict of :func:`ehl_jax.tabulate.compute.compute_table` (resampled to a uniform grid)."""
        from scipy.interpolate import PchipInterpolator

        lp = np.asarray(t["log_pi"], float)
        lpu = np.linspace(lp[0], lp[-1], max(len(lp), 200))
        rs = lambda y: PchipInterpolator(lp, np.asarray(y, float), axis=-1)(lpu)  # noqa: E731
        s = np.exp(rs(np.log(t["s"])))
        cols = {k: rs(t[k]) for k in FACTOR_NAMES}
        phi_f = rs(np.asarray(t["phi_f"]).T)  # (K, M)
        K = phi_f.shape[0]
        phi_fs_c = rs(np.asarray(t["phi_fs_c"]).T) if "phi_fs_c" in t else np.tile(cols["phi_fs"], (K, 1))
        ln_s = np.log(s)
        # inverse: ln π as a function of u = -ln s on a uniform grid (ln s is strictly decreasing in ln π)
        u = -ln_s
        if np.any(np.diff(u) <= 0):
            raise ValueError("contact law s(pi) is not strictly decreasing")
        uu = np.linspace(u[0], u[-1], 2 * len(u))
        lp_of_u = PchipInterpolator(u, lpu)(uu)
        inv = _Hermite.build(uu, lp_of_u)
        slope_hi = float((ln_s[-1] - ln_s[-2]) / (lpu[-1] - lpu[-2]))
        return cls(
            log_pi=jnp.asarray(lpu),
            ln_s=_Hermite.build(lpu, ln_s),
            log_pi_of_s=inv,
            factors={k: _Hermite.build(lpu, v) for k, v in cols.items()},
            phi_f_table=jnp.asarray(phi_f),
            phi_fs_table=jnp.asarray(phi_fs_c),
            log_c=jnp.asarray(np.asarray(t["log_c"], float)),
            alpha=_f64(t["alpha"]),
            beta_over_xi=_f64(t["beta_over_xi"]),
            xi_hat=_f64(t["xi_hat"]),
            end_slope_hi=_f64(min(slope_hi, -1e-3)),
            s_lo=_f64(s[0]),
            s_hi=_f64(s[-1]),
            ends_lo={k: _f64(v[0]) for k, v in cols.items()},
            **({} if "pu_weight" not in t else dict(
                pu_log_pi=jnp.asarray(np.asarray(t["log_pi_ff"], float)),
                **_padded_pu(t["pu_edges"], t["pu_weight"], t["pu_u"]))),
            kind=kind,
        )

    # -- contact law ----------------------------------------------------------------------------------------
    def s_of_log_pi(self, lp):
        """s = ū/h_rms as a function of ln π (π = p_cont/(E*ξ)); smooth, strictly decreasing, > 0."""
        lo, hi = self.log_pi[0], self.log_pi[-1]
        inner = jnp.exp(self.ln_s(lp))
        big = self.s_lo + jnp.maximum(lo - lp, 0.0) / self.alpha  # spec §5.4 asymptote, continuous at the end
        # clamp inside the unselected branch: exp overflows far below the table, and inf·0 would poison gradients
        small = self.s_hi * jnp.exp(self.end_slope_hi * (jnp.maximum(lp, hi) - hi))
        return jnp.where(lp < lo, big, jnp.where(lp > hi, small, inner))

    def log_pi_of_s_fn(self, s):
        """Inverse of :meth:`s_of_log_pi`: ln π as a function of s = ū/h_rms (> 0)."""
        s = jnp.maximum(s, 1e-300)
        u = -jnp.log(s)
        x = self.log_pi_of_s.x
        inner = self.log_pi_of_s(u)
        big = self.log_pi[0] - self.alpha * jnp.maximum(s - self.s_lo, 0.0)
        small = self.log_pi[-1] + jnp.minimum(jnp.log(s) - jnp.log(self.s_hi), 0.0) / self.end_slope_hi
        return jnp.where(u < x[0], big, jnp.where(u > x[-1], small, inner))

    def area_of_log_pi(self, lp):
        """A/A0 = erf(√2 π) (spec §5.1 with w(q1) = √2/ξ)."""
        return jax.scipy.special.erf(jnp.sqrt(2.0) * jnp.exp(lp))

    # -- factors ----------------------------------------------------------------------------------------------
    def cutoff_columns(self, log_c) -> tuple[_Hermite, _Hermite]:
        """φ_f(ln π) and φ_fs(ln π) at one cut-off ratio ln(u_c/h_rms) (cubic in ln c; traced values allowed)."""
        lc = jnp.clip(log_c, self.log_c[0], self.log_c[-1])
        out = []
        for table in (self.phi_f_table, self.phi_fs_table):
            col = interpax.interp1d(lc, self.log_c, table, method="cubic")
            out.append(_Hermite(self.log_pi, col, _pchip_slopes_jax(self.log_pi, col)))
        return tuple(out)

    def factor(self, name: str, lp, cut_cols: tuple | None = None, s=None):
        """φ_p, φ_s (stationary-roughness sign), φ_fp, φ_fs or φ_f at ln π; the last two need ``cut_cols`` from
        :meth:`cutoff_columns`. ``s``: :meth:`s_of_log_pi` at ``lp`` where the caller has it (one evaluation
        serves every factor)."""
        lo = self.log_pi[0]
        s = self.s_of_log_pi(lp) if s is None else s
        r = self.s_lo / jnp.maximum(s, self.s_lo)  # h/ū relative to the large-gap end, ≤ 1 beyond it
        if name == "phi_f":
            inner = cut_cols[0](lp)
            big = 1.0 + (cut_cols[0].f[0] - 1.0) * r**2  # spec §8.1: 1 + O(h/ū)²
        elif name == "phi_fs":
            inner = cut_cols[1](lp)
            big = cut_cols[1].f[0] * r**2  # O(h/ū)²
        else:
            inner = self.factors[name](lp)
            end = self.ends_lo[name]
            big = {
                "phi_p": 1.0 - (1.0 - end) * r**2,  # Tripp-like: 1 − O(h/ū)²
                "phi_s": end * r,  # ∝ h/ū (Tripp's −1.5 h/ū with the variance-bounded P(u))
                "phi_fp": 1.0 - (1.0 - end) * r**2,  # 1 − 1.5(h/ū)²
            }[name]
        if name in ("phi_f", "phi_fs"):
            # beyond the high-pressure end ⟨1/u⟩ keeps its end value: φ_f = ū⟨1/u⟩ ∝ ū (spec §8.1; a held φ_f would
            # make the Couette stress η v φ_f/ū grow without bound as a closed contact's mean gap falls to 1e-100 m)
            inner = jnp.where(lp > self.log_pi[-1], inner * (s / self.s_hi), inner)
        return jnp.where(lp < lo, big, inner)


    def viscosity_ratio(self, lp, log_c, eta_ratio):
        """The factor by which a shear-rate-dependent viscosity changes φ_f (seed eq. 12, spec §8.3):

            ρ(ln π) = ∫_{u_c}^∞ P(u) [η_s(v/u)/η0] du/u  /  ∫_{u_c}^∞ P(u) du/u,

        so that φ_f(ū, v) = ρ φ_f(ū). ``eta_ratio``: η_s/η0 as a function of u/h_rms (vectorised, the speed inside
        it); ``log_c`` = ln(u_c/h_rms), clipped to the table's cut-offs. Evaluated by the cell quadrature of P(u)
        on the coarse rows, cubic in ln π between them; beyond the large-gap row (P(u) narrow around ū):
        ρ = η_s(v/ū)/η0 · (1 + (c₀ − 1)(s₀/s)²) with c₀ the row's ratio to η_s(v/ū₀)/η0 (→ the plane-Couette
        value as ū/h_rms grows); beyond the last row the last row's value. Needs the P(u) columns."""
        c = jnp.exp(jnp.clip(log_c, self.log_c[0], self.log_c[-1]))
        e = self.pu_edges
        a, b = e[:-1], e[1:]
        pos = a > 0.0
        la = jnp.log(jnp.where(pos, a, 1.0))
        lb = jnp.log(b)
        frac = jnp.where(pos, jnp.clip((lb - jnp.log(jnp.maximum(c, jnp.where(pos, a, 1.0)))) / (lb - la), 0.0, 1.0),
                         0.0)
        frac = jnp.concatenate([frac, jnp.ones(1)])  # the open top cell lies above any cut-off
        w = self.pu_weight * frac[None, :]
        i1 = jnp.sum(w, axis=1)
        ieta = jnp.sum(w * eta_ratio(self.pu_u), axis=1)
        rows = jnp.where(i1 > 0.0, ieta / jnp.where(i1 > 0.0, i1, 1.0), 1.0)
        x = self.pu_log_pi
        inner = interpax.interp1d(jnp.clip(lp, x[0], x[-1]), x, rows, method="cubic")
        s = self.s_of_log_pi(lp)
        s0 = self.s_of_log_pi(x[0])
        c0 = rows[0] / eta_ratio(s0)
        r = s0 / jnp.maximum(s, s0)
        big = eta_ratio(s) * (1.0 + (c0 - 1.0) * r**2)
        return jnp.where(lp < x[0], big, inner)


#: the P(u) columns are padded to a power of two ≥ PU_MIN cells: their length depends on the spectrum, and the
#: compiled solvers take their shapes from the tables, so one program serves every spectral shape of a bucket
PU_MIN = 512


def _padded_pu(edges, weight, u) -> dict:
    """The P(u) columns with zero-weight cells inserted just below the open top cell (edges rising geometrically
    above the last finite edge): every sum over cells, and so :meth:`Tables.viscosity_ratio`, is unchanged."""
    e, w, uu = (np.asarray(a, float) for a in (edges, weight, u))
    n = e.size  # N + 1 edges; N finite cells and the open top cell
    m = max(PU_MIN, 1 << (n - 1).bit_length())
    k = m - n
    if k:
        top = e[-1]
        e = np.concatenate([e, top * 1.01 ** np.arange(1, k + 1)])
        w = np.concatenate([w[:, :-1], np.zeros((w.shape[0], k)), w[:, -1:]], axis=1)
        uu = np.concatenate([uu[:, :-1], np.full((uu.shape[0], k), top), uu[:, -1:]], axis=1)
    return dict(pu_edges=jnp.asarray(e), pu_weight=jnp.asarray(w), pu_u=jnp.asarray(uu))


def _pchip_slopes_jax(x, f):
    """Fritsch–Carlson monotone slopes (uniform grid) in JAX, for columns that depend on a traced argument."""
    h = x[1] - x[0]
    d = (f[1:] - f[:-1]) / h
    same = d[:-1] * d[1:] > 0
    hm = jnp.where(same, 2.0 / (1.0 / jnp.where(same, d[:-1], 1.0) + 1.0 / jnp.where(same, d[1:], 1.0)), 0.0)
    inner = jnp.where(same, hm, 0.0)
    return jnp.concatenate([d[:1], inner, d[-1:]])
