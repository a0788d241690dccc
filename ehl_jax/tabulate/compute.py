"""Roughness-averaged micro-mechanics tables, one per spectral shape (spec §5–§8), numpy/scipy.

The tables are functions of the scale-invariant pressure π = p/(E*ξ), ξ the rms slope:

* A/A0 = erf(√2 π) exactly (spec §5.1);
* at fixed π, ū/h_rms and every flow/friction factor depend on the shape of C only: C → λ²C multiplies h_rms, ξ
  and p (at fixed ū/h_rms) by λ (spec §4 scaling). A case with a given h_rms and E* maps π ↔ p/E* = π ξ.

Only :func:`compute_table` is public. Its cost is dominated by the gap distributions of §6 (one per row of the
coarse flow-factor grid); see ``benchmarks/factors_table.py`` and the tests for the convergence of the grids.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from scipy import special
from scipy.interpolate import PchipInterpolator

from ..contact.persson import PerssonContact, SeparationGrid
from ..factors.emt import cell_inv_u, emt_factors
from ..factors.separation import GapGrid, LevelGeometry, gap_distribution_hat

#: π at the EMT percolation threshold A/A0 = ½:  erf(√2 π_c) = ½
PI_PERCOLATION = float(special.erfinv(0.5) / math.sqrt(2.0))

DEFAULT_LOG_PI_RANGE = (math.log(1e-14), math.log(5.0))
DEFAULT_CUTOFF_RATIOS = np.geomspace(1e-5, 0.3, 25)


@dataclass(frozen=True)
class TableGrid:
    """Resolution of a table build (defaults chosen by the convergence study reported in docs/ and tests/).

    separation : quadrature/magnification nodes of §5.3/§6 (n_t per decade of t near q0, n_q per decade of q,
        Gauss points per panel, smallest node t_lo/t1).
    gap : u grid of P(u) (units of h_rms).
    pi_switch : below this π (A/A0 < 1.1e-3, ū ≳ 2.2 h_rms for H = 0.8) the factors are smooth functions of ln π
        and are evaluated on ``n_smooth`` rows uniform in ln π, then PCHIP-interpolated; at and above it P(u) is
        evaluated on the table rows themselves (every ``stride``-th, with stride chosen so that the rows are at
        least ``min_step`` apart in ln π) — that is where the factors vary fast and φ_fs, φ_f grow like
        −ln(½ − A/A0) towards percolation.
    log_pi_range : (ln π_min, ln π_max) of the table.
    """

    separation: SeparationGrid = field(default_factory=SeparationGrid)
    gap: GapGrid = field(default_factory=GapGrid)
    pi_switch: float = 1e-3
    n_smooth: int = 48
    min_step: float = 0.08
    log_pi_range: tuple = DEFAULT_LOG_PI_RANGE


def _ff_rows(grid: TableGrid, log_pi: np.ndarray) -> np.ndarray:
    """ln π of the rows on which P(u) is evaluated (see :class:`TableGrid`)."""
    lo, _ = grid.log_pi_range
    lsw = math.log(grid.pi_switch)
    smooth = np.linspace(lo, lsw, grid.n_smooth)
    fine = log_pi[log_pi > lsw]
    if fine.size > 1:
        stride = max(1, math.floor(grid.min_step / (fine[1] - fine[0])))
        fine = np.unique(np.concatenate([fine[::stride], fine[-1:]]))
    rows = np.concatenate([smooth, fine, [math.log(PI_PERCOLATION)]])
    rows = np.sort(rows)
    keep = np.concatenate([[True], np.diff(rows) > 1e-9])
    return rows[keep]


def _pchip(x, y, xq):
    return PchipInterpolator(x, y, axis=0, extrapolate=True)(xq)


def compute_table(
    spectrum, gamma: float = 0.42, n_pressure: int = 401, cutoff_ratios=None, grid: TableGrid | None = None
) -> dict:
    """Tabulate ū(p), A/A0 and the mean-field flow and friction factors for one spectrum shape.

    Parameters
    ----------
    spectrum : :class:`~ehl_jax.roughness.SelfAffine` or :class:`~ehl_jax.roughness.Tabulated`; only its shape
        matters for every column except the scalars 'alpha', 'beta', 'xi', 'xi_hat'.
    gamma : Yang–Persson parameter γ (spec §5.2).
    n_pressure : M, number of rows (uniform in ln π over ``grid.log_pi_range``, default π ∈ [1e-14, 5], which
        covers p/E* ∈ [1e-12, 10] for any rms slope ξ ∈ [0.01, 2]; outside, it covers p/E* ∈ [1e-14 ξ, 5ξ]).
    cutoff_ratios : (K,) cut-offs c = u_c/h_rms of φ_f (spec §8.1); default 25 log points from 1e-5 to 0.3.
    grid : :class:`TableGrid` (resolution); the default meets the accuracy quoted in the tests.

    Returns
    -------
    dict of numpy float64 arrays (π = p/(E*ξ), s = ū/h_rms):

    * 'log_pi' (M,) ln π, increasing;  's' (M,) ū/h_rms, strictly decreasing;  'area' (M,) A/A0 = erf(√2π);
    * 'phi_p', 'phi_s' (stationary-roughness sign, ≤ 0), 'phi_fp', 'phi_fs' (M,)  (spec §7.2, §7.4, §8.2);
      for A/A0 ≥ ½: φ_p = 0, φ_fp = 0, φ_s = −s exactly; 'phi_fs' uses the lower limit c_min h_rms
      (c_min = min(cutoff_ratios)), which only matters where σ_eff^{1/3} ≲ c_min h_rms, i.e. at and beyond
      percolation, where φ_fs → 3φ_f(c_min);
    * 'log_c' (K,) ln(u_c/h_rms);  'phi_f' (M, K) φ_f = ū∫_{u_c}^∞ P/u du;  'phi_fs_c' (M, K) φ_fs with the same
      cut-offs (for use together with φ_f at a finite u_c);
    * scalars 'alpha', 'beta' (p/E* ≈ β e^{−α s} for this spectrum), 'xi' (rms slope), 'beta_over_xi',
      'xi_hat' = ξ/h_rms (1/m), 'h_rms' (m), 'gamma', 'pi_percolation';
    * diagnostics 'norm' (∫P du) and 'mean_ratio' (⟨u⟩_P/ū) (M,), and 'log_pi_ff' (R,) the coarse rows on which
      P(u) and the factors were evaluated (the factor columns are PCHIP-interpolated in ln π from them);
    * P(u) on those rows, in units of h_rms: 'pu_edges' (N+1,) the cell edges (the last one opens the top cell
      [e_N, ∞)), 'pu_weight' (R, N+1) the ∫P/u du of each cell and 'pu_u' (R, N+1) its representative gap — the
      quadrature of ⟨η(v/u)/u⟩ (seed eq. 12) for a shear-rate-dependent viscosity.
    """
    grid = grid or TableGrid()
    cut = DEFAULT_CUTOFF_RATIOS if cutoff_ratios is None else np.sort(np.asarray(cutoff_ratios, dtype=float))
    contact = PerssonContact(spectrum, gamma, grid.separation)
    xi_hat = contact.xi_hat
    lo, hi = grid.log_pi_range
    log_pi = np.linspace(lo, hi, int(n_pressure))
    pi = np.exp(log_pi)
    s = contact.s_of_phat(pi * xi_hat)  # p̂ = (p/E*)/h_rms = π ξ̂
    area = special.erf(math.sqrt(2.0) * pi)

    # --- gap distributions and factors on the coarse rows
    lpf = _ff_rows(grid, log_pi)
    geom = LevelGeometry(contact)
    dist = gap_distribution_hat(contact, np.exp(lpf) * xi_hat, grid.gap, geom)
    ff = emt_factors(dist, cutoffs=cut, fs_cutoff=float(cut[0]))
    norm_ff = dist.norm()
    mean_ff = dist.mean() / dist.u_bar

    below = pi < PI_PERCOLATION  # A/A0 < ½ (φ_p > 0)
    bf = dist.area <= 0.5  # includes the threshold row itself (φ_p = φ_fp = 0 there)
    phi_p = np.where(below, _pchip(lpf[bf], ff["phi_p"][bf], log_pi), 0.0)
    phi_fp = np.where(below, _pchip(lpf[bf], ff["phi_fp"][bf], log_pi), 0.0)
    phi_p = np.clip(phi_p, 0.0, None)
    phi_fp = np.clip(phi_fp, 0.0, None)
    phi_s = s * (phi_fp - 1.0)  # (U_s − ū)/h_rms with U_s = φ_fp ū (identity of §7.4/§8.2)
    phi_fs = _pchip(lpf, ff["phi_fs"], log_pi)
    # φ_f and φ_fs_c vary over decades near full contact: interpolate their logarithm (they are > 0)
    phi_f = np.exp(_pchip(lpf, np.log(np.maximum(ff["phi_f"], 1e-300)), log_pi))
    phi_fs_c = _pchip(lpf, ff["phi_fs_c"], log_pi)
    # P(u) itself on the coarse rows, for the shear-rate average of a non-Newtonian φ_f (seed eq. 12, spec §8.3):
    # the ∫P/u du of every cell (the same cell weights as φ_f's) and its representative gap
    e = dist.edges
    pu_weight = dist.mass * cell_inv_u(dist)
    ast = contact.asymptote()
    out = {
        "log_pi": log_pi,
        "s": s,
        "area": area,
        "phi_p": phi_p,
        "phi_s": phi_s,
        "phi_fp": phi_fp,
        "phi_fs": phi_fs,
        "log_c": np.log(cut),
        "phi_f": phi_f,
        "phi_fs_c": phi_fs_c,
        "alpha": float(ast.alpha),
        "beta": float(ast.beta),
        "xi": float(contact.xi),
        "beta_over_xi": float(ast.beta / contact.xi),
        "xi_hat": float(xi_hat),
        "h_rms": float(contact.h_rms),
        "gamma": float(gamma),
        "pi_percolation": PI_PERCOLATION,
        "norm": _pchip(lpf, norm_ff, log_pi),
        "mean_ratio": _pchip(lpf, mean_ff, log_pi),
        "log_pi_ff": lpf,
        "pu_edges": e,
        "pu_weight": pu_weight,
        "pu_u": dist.u_rep,
    }
    return out
