"""Mean-field (effective-medium) flow and friction factors from P(u) (spec §7.2, §7.4, §8.1, §8.2), numpy.

All functions take a :class:`~ehl_jax.factors.separation.GapDistribution` (rows = nominal pressures) and are
vectorised over rows. Lengths are in the distribution's unit (m, or h_rms for the internal form); the factors
are dimensionless.

* φ_p = σ_eff/ū³, σ_eff the root of ∫P(u)(σ_eff − u³)/(σ_eff + u³) du = 0, i.e.
  A/A0 + ∫_nc P σ_eff/(σ_eff+u³) du = ½; σ_eff = 0 for A/A0 ≥ ½.        spec §7.2 [C form; R that PS1 used it]
* U_s = 2σ_eff ∫P u/(σ_eff+u³) du;  φ_s = (U_s − ū)/h_rms < 0 for roughness on the STATIONARY surface (the seed's
  case), in the convention of the seed's flux eq. (5) J = −ū³φ_p/(12η) ∂p/∂x + ½ū v0 + ½h_rms φ_s v0. The
  moving-roughness placement is −φ_s (Galilean transformation) and is applied by the caller.   spec §7.4 [D]
* φ_fp = U_s/ū;  φ_fs = 3ū ∫P u(u − U_s)/(u³ + σ_eff) du, the factors of the seed's eq. (11)
  τ̄_fluid = −(φ_f + φ_fs) η v0/ū − ½ φ_fp ū ∂p̄/∂x                          spec §8.2 [D]
* φ_f = ū ∫_{u_c}^∞ P(u)/u du, seed eq. (12) for a Newtonian fluid (fluid-filled area only; needs the cut-off
  u_c)                                                                      spec §8.1 [V definition]

At σ_eff = 0 the φ_fs integrand becomes 1/u, so φ_fs = 3 φ_f needs the same cut-off u_c; :func:`emt_factors`
returns it per cut-off (``phi_fs_c``). For σ_eff > 0 the integrand is bounded (≈ −u U_s/σ_eff as u → 0) and
the cut-off matters only when u_c ≳ σ_eff^{1/3}.
"""

from __future__ import annotations

import numpy as np

from .separation import GapDistribution


def bruggeman_conductivity(dist: GapDistribution, n_bisect: int = 90) -> np.ndarray:
    """σ_eff (unit³) of the 2-D symmetric Bruggeman equation with local conductivity u³ (spec §7.2), per row.

    Solved by bisection on ln σ (the left side is increasing in σ) and two Newton polishing steps.
    """
    m, u3 = dist.mass, dist.u_rep**3  # (R, N+1)
    A = dist.area
    R = m.shape[0]
    sigma = np.zeros(R)
    act = A < 0.5
    if not np.any(act):
        return sigma
    ma = m[act]
    u3a = u3[act]
    Aa = A[act]

    def g(x):
        s = np.exp(x)[:, None]
        return Aa + np.sum(ma * s / (s + u3a), axis=1) - 0.5

    lo = np.full(Aa.shape, -745.0 + 5.0)
    hi = np.full(Aa.shape, np.log(max(float(np.max(u3a[:, :-1])), 1.0)) + 5.0)
    for _ in range(n_bisect):
        mid = 0.5 * (lo + hi)
        pos = g(mid) > 0
        hi = np.where(pos, mid, hi)
        lo = np.where(pos, lo, mid)
    x = 0.5 * (lo + hi)
    for _ in range(2):
        s = np.exp(x)[:, None]
        dg = np.sum(ma * s * u3a / (s + u3a) ** 2, axis=1)
        step = np.where(dg > 0, g(x) / np.where(dg > 0, dg, 1.0), 0.0)
        x = np.clip(x - step, lo - 1.0, hi + 1.0)
    sigma[act] = np.exp(x)
    return sigma


def cell_inv_u(dist: GapDistribution):
    """∫_cell du/u per unit mass, exact for a density uniform in the cell; open top cell: 1/u_top. (R, N+1)."""
    e = dist.edges
    a, b = e[:-1], e[1:]
    with np.errstate(divide="ignore", invalid="ignore"):
        per = np.where(a > 0, np.log(b / np.where(a > 0, a, 1.0)) / (b - a), 0.0)
    out = np.empty(dist.u_rep.shape)
    out[:, :-1] = per[None, :]
    out[:, -1] = 1.0 / dist.u_rep[:, -1]
    return out


def friction_factor(dist: GapDistribution, cutoffs) -> np.ndarray:
    """φ_f = ū ∫_{u_c}^∞ P(u)/u du (spec §8.1) for every cut-off u_c (K,), rows × K."""
    return dist.u_bar[:, None] * dist.inverse_cumulative(cutoffs)


def _cumulative_above(dist: GapDistribution, weights_per_mass, cutoffs, log_cells: bool = False):
    """∫_{u_c}^∞ P(u) g(u) du with g given per cell as weight per unit mass (R, N+1).

    The cell containing u_c contributes the share of its mass above u_c: (b − u_c)/(b − a) for a density uniform in
    the cell, or ln(b/u_c)/ln(b/a) when ``log_cells`` (weights that carry the exact ∫du/u of the cell).
    """
    e = dist.edges
    body = dist.mass * weights_per_mass
    cum = np.cumsum(body[:, ::-1], axis=1)[:, ::-1]  # cum[:, k] = Σ cells ≥ k
    cum = np.concatenate([cum, np.zeros((cum.shape[0], 1))], axis=1)
    cutoffs = np.asarray(cutoffs, dtype=float)
    k = np.clip(np.searchsorted(e, cutoffs, side="right") - 1, 0, e.size - 2)
    a, b = e[k], e[k + 1]
    uc = np.maximum(cutoffs, a)
    if log_cells:
        with np.errstate(divide="ignore", invalid="ignore"):
            frac = np.where(a > 0, np.log(b / uc) / np.log(b / np.where(a > 0, a, 1.0)), (b - uc) / b)
    else:
        frac = (b - uc) / (b - a)
    return cum[:, k + 1] + body[:, k] * frac[None, :]


def emt_factors(dist: GapDistribution, cutoffs=None, fs_cutoff=None) -> dict:
    """All mean-field factors per row (spec §7.2, §7.4, §8.1, §8.2).

    Parameters
    ----------
    dist : gap distribution (rows = pressures).
    cutoffs : (K,) gap cut-offs u_c of φ_f and of ``phi_fs_c`` (same length unit as ``dist``); default none.
    fs_cutoff : lower limit of the ``phi_fs`` column (default 1e-5 h_rms); irrelevant wherever
        σ_eff^{1/3} ≫ fs_cutoff, and needed only where σ_eff → 0 (A/A0 → ½ and beyond), where φ_fs → 3φ_f.

    Returns
    -------
    dict with (R,) arrays sigma (σ_eff, unit³), U_s (unit), phi_p, phi_s (stationary-roughness sign, ≤ 0),
    phi_fp, phi_fs; and, when ``cutoffs`` is given, phi_f and phi_fs_c of shape (R, K).
    """
    u, m = dist.u_rep, dist.mass
    ub = dist.u_bar
    sigma = bruggeman_conductivity(dist)
    s = sigma[:, None]
    u3 = u**3
    den = s + u3
    with np.errstate(divide="ignore", invalid="ignore"):
        # u/(σ+u³); U_s = 2σ∫P u/(σ+u³) → 0 as σ → 0 (the contact percolates, Couette flow is blocked)
        Us = 2.0 * sigma * np.sum(m * u / den, axis=1)
    Us = np.where(sigma > 0, Us, 0.0)
    phi_p = sigma / ub**3
    phi_s = (Us - ub) / dist.unit
    phi_fp = Us / ub
    # φ_fs integrand u(u − U_s)/(u³+σ) = [u³/(u³+σ)]·(1/u) − U_s u/(u³+σ); the 1/u factor integrated exactly
    inv_u = cell_inv_u(dist)
    with np.errstate(divide="ignore", invalid="ignore"):
        frac3 = np.where(u3 > 0, u3 / den, 1.0)
        lin = np.where(sigma[:, None] > 0, u / den, 0.0)
    g_inv = frac3 * inv_u  # carries the exact ∫du/u of each cell
    g_lin = Us[:, None] * lin

    def fs(cuts):
        return (
            3.0
            * ub[:, None]
            * (_cumulative_above(dist, g_inv, cuts, log_cells=True) - _cumulative_above(dist, g_lin, cuts))
        )

    fs_cut = 1e-5 * dist.unit if fs_cutoff is None else float(fs_cutoff)
    phi_fs = fs([fs_cut])[:, 0]
    out = {"sigma": sigma, "U_s": Us, "phi_p": phi_p, "phi_s": phi_s, "phi_fp": phi_fp, "phi_fs": phi_fs}
    if cutoffs is not None:
        cutoffs = np.atleast_1d(np.asarray(cutoffs, dtype=float))
        out["phi_f"] = friction_factor(dist, cutoffs)
        out["phi_fs_c"] = fs(cutoffs)
    return out
