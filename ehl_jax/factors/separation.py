"""Probability distribution of interfacial separations P(u) at a nominal pressure (spec §6), numpy/scipy.

P(u) = [A(ζ1)/A0] δ(u) + ∫_1^{ζ1} dζ [−A′(ζ)/A0] (2πh²(ζ))^{−1/2} {e^{−(u−u1)²/2h²} + e^{−(u+u1)²/2h²}}

* A(ζ)/A0 = erf(w(ζq0) p/E*)  (spec §5.1), h²(ζ) = 2π∫_{ζq0}^{q1} qC dq (unresolved roughness);
* ū(ζ): the §5.3 separation of the spectrum restricted to q ≥ ζq0 at the pressure p(ζ) = p A0/A(ζ);
* u1(ζ) = d(Aū)/dA (Gaussian centre; gives ⟨u⟩_P = ū by construction when the mirror term is negligible);
* by default the Gaussians are narrowed where the variance would exceed h_rms² (:func:`bound_variance`, [D]):
  far from contact P(u) then has the variance of the height distribution, and the flow and friction factors meet
  Tripp's second-order results (the §6 form as printed has variance h_rms²(1 + α⁻²) there).
  ``GapGrid(variance="persson")`` keeps spec §6 as printed.

Discretisation [D]: the magnification levels are the nodes ζ_j of :func:`ehl_jax.contact.persson.level_nodes`
(n_t per decade of t = (∫q³C)^½ near q0, where the area of low pressures drops, and n_q per decade of q). Between
levels j and j+1 a Gaussian of weight ΔA_j = A_j − A_{j+1} sits at u1_j = (A_jū_j − A_{j+1}ū_{j+1})/ΔA_j
(the discrete d(Aū)/dA, so Σ ΔA_j u1_j = ū exactly) with h_j² the mean of h² at the two levels. P is stored as the
exact Gaussian mass of each cell of a u grid (log-spaced from ``u_floor`` h_rms, then linear), so ∫P du = 1 to
round-off whatever the cell size; integrals ∫P f du use the cell masses at a representative point of each cell.
Where A′(ζ) → 0 (ζ → 1 at low p) the discrete d(Aū)/dA grows without bound: those Gaussians (u1 > ū + u_far,
total mass ≲ 1e-4) are kept in one open top cell whose mass and mean are exact, so ∫P du = 1 and ⟨u⟩ are exact.

Lengths are in m in the public API; internally in units of h_rms ("hat" units), which makes every result a
function of the spectral shape and of π = p/(E*ξ) only (C → λ²C scaling, spec §4).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from scipy import special

from ..contact.persson import SQRT_PI, PerssonContact, SeparationGrid, _contact


@dataclass(frozen=True)
class GapGrid:
    """u grid (units of h_rms): cells [0, u_floor], log-spaced (n_log per decade) up to where their width reaches
    ``du``, then linear with step ``du`` up to max_j(u1_j + n_sigma h_j) over the Gaussians with u1_j ≤ ū + u_far;
    the remaining probability is one open top cell [e_N, ∞) (mass and conditional mean exact)."""

    u_floor: float = 1e-7
    n_log: float = 20.0
    du: float = 0.05
    n_sigma: float = 9.0
    u_far: float = 12.0
    #: "bounded" (default): the Gaussians are narrowed where the variance of P(u) would exceed h_rms² (see
    #: :func:`bound_variance`); "persson": spec §6 as printed
    variance: str = "bounded"

    def edges(self, u_max: float) -> np.ndarray:
        r = 10.0 ** (1.0 / self.n_log)
        u_sw = self.du / (r - 1.0)
        n = math.ceil(math.log10(u_sw / self.u_floor) * self.n_log)
        log_part = self.u_floor * r ** np.arange(n + 1)
        top = log_part[-1]
        n_lin = max(math.ceil((u_max - top) / self.du), 1)
        lin = top + self.du * np.arange(1, n_lin + 1)
        return np.concatenate([[0.0], log_part, lin])


@dataclass
class GapDistribution:
    """P(u) for a set of nominal pressures (rows), on a common u grid.

    Attributes: area (R,): contact weight A/A0 of the δ(u) term; u_bar (R,): ū(p); edges (N+1,): edges of the N
    finite cells, the last one also starts the open top cell [e_N, ∞); u_rep (R, N+1): representative point of each
    cell (midpoint; geometric mean for log cells; for the top cell, the row's exact conditional mean there);
    mass (R, N+1): non-contact probability in each cell;
    unit: metres per length unit (h_rms in m for the public form, 1.0 for the internal form in units of h_rms).
    """

    area: np.ndarray
    u_bar: np.ndarray
    edges: np.ndarray
    u_rep: np.ndarray
    mass: np.ndarray
    unit: float = 1.0
    levels: list = field(default_factory=list, repr=False)

    def norm(self) -> np.ndarray:
        """∫P du including the contact δ (should be 1)."""
        return self.area + self.mass.sum(axis=1)

    def mean(self) -> np.ndarray:
        """⟨u⟩_P (same unit as u_bar), from the cell masses at their representative points."""
        return np.sum(self.mass * self.u_rep, axis=1)

    def density(self) -> np.ndarray:
        """Cell-mean P(u) of the non-contact part, (R, N) for the N finite cells, 1/unit."""
        return self.mass[:, :-1] / np.diff(self.edges)[None, :]

    def inverse_cumulative(self, cutoffs) -> np.ndarray:
        """∫_{u_c}^∞ P(u)/u du for each cut-off u_c (K,) and row, (R, K); exact for piecewise-constant density."""
        cutoffs = np.asarray(cutoffs, dtype=float)
        e = self.edges
        a, b = e[:-1], e[1:]
        with np.errstate(divide="ignore", invalid="ignore"):
            per = np.where(a > 0, np.log(b / a) / (b - a), np.inf)  # ∫ du/u per unit mass
        top = self.mass[:, -1] / self.u_rep[:, -1]  # the open top cell (mass < 1e-9)
        body = self.mass[:, :-1] * np.where(np.isfinite(per), per, 0.0)[None, :]
        cum = np.concatenate(
            [np.cumsum(body[:, ::-1], axis=1)[:, ::-1], np.zeros((body.shape[0], 1))], axis=1
        )
        cum += top[:, None]  # cum[:, k] = ∫_{e_k}^∞
        k = np.clip(np.searchsorted(e, cutoffs, side="right") - 1, 1, e.size - 2)
        ak, bk = e[k], e[k + 1]
        dens = self.mass[:, k] / (bk - ak)
        return cum[:, k + 1] + dens * np.log(bk / np.maximum(cutoffs, ak))


# ------------------------------------------------------------------------------------------------------------
class LevelGeometry:
    """Pressure-independent quadrature geometry for ū(ζ_j) at every magnification level j (hat units).

    For level j the §5.3 integral over q ≥ q_j uses t′² = t²(q) − t²(q_j) on the panels [q_i, q_{i+1}], i ≥ j,
    with Gauss points in t′ (smooth, no q0-type singularity at the new lower cut-off).  Entries are stored
    flat, ordered by j, so the levels ≥ j0 are a contiguous tail.
    """

    def __init__(self, contact: PerssonContact):
        P = contact.panels
        psd = contact.psd
        n_g = contact.grid.n_gauss
        L = P.lam.size - 1  # number of panels; levels 0..L
        xg, wg = np.polynomial.legendre.leggauss(n_g)
        jj, ii = np.triu_indices(L)  # panel i ≥ level j (j < L)
        order = np.lexsort((ii, jj))
        jj, ii = jj[order], ii[order]
        ta = np.sqrt(np.maximum(P.m[ii] - P.m[jj], 0.0))
        tb = np.sqrt(np.maximum(P.m[ii + 1] - P.m[jj], 0.0))
        tg = 0.5 * (ta + tb)[:, None] + 0.5 * (tb - ta)[:, None] * xg
        mg = P.m[jj][:, None] + tg * tg
        lam_g = psd.lam_of_m3(mg)
        w = 0.5 * (tb - ta)[:, None] * wg / psd.q_of(lam_g)
        self.level = np.repeat(jj, n_g)
        self.tprime = tg.ravel()
        self.weight = 2.0 * w.ravel()
        self.offset = np.searchsorted(self.level, np.arange(L + 1))
        self.n_levels = L + 1
        self.t = P.t
        self.h2 = 2.0 * math.pi * P.tail_m1  # h²(ζ_j) / h_rms²


def _levels(contact: PerssonContact, geom: LevelGeometry, c_hat: float, tiny: float = 1e-18):
    """Gaussian weights, centres and widths for one pressure (ĉ = p̂/√π); hat units."""
    t = geom.t
    with np.errstate(divide="ignore"):
        x = c_hat / t  # x[0] = inf at q0
    erfc = special.erfc(x)
    erf = special.erf(x)
    # first level kept: the last one still in full contact to `tiny` (erfc is non-decreasing in j)
    j0 = min(max(int(np.searchsorted(erfc, tiny)) - 1, 0), geom.n_levels - 2)
    A = erf[j0:]
    big = x[j0:] > 0.5
    dA = np.where(big[:-1], erfc[j0 + 1 :] - erfc[j0:-1], A[:-1] - A[1:])
    dA = np.maximum(dA, 0.0)
    # ū_j at p_j = p/A_j for the levels j0..L−1 (ū_L = 0: no roughness left above q1)
    sl = slice(geom.offset[j0], None)
    lev = geom.level[sl]
    cj = c_hat / A[lev - j0]
    F = contact.F(cj / geom.tprime[sl])
    ub = np.bincount(lev - j0, weights=geom.weight[sl] * F, minlength=A.size)
    ub[-1] = 0.0
    with np.errstate(divide="ignore", invalid="ignore"):
        u1 = ub[:-1] + A[1:] * (ub[:-1] - ub[1:]) / dA
    u1 = np.where(dA > 0, np.abs(u1), ub[:-1])
    h2 = 0.5 * (geom.h2[j0:-1] + geom.h2[j0 + 1 :])
    return {
        "j0": j0,
        "dA": dA,
        "u1": u1,
        "h": np.sqrt(np.maximum(h2, 1e-300)),
        "u_bar_levels": ub,
        "A_levels": A,
        "area": float(A[-1]),
        "u_bar": float(ub[0]),
    }


def bound_variance(lv: dict, u_far: float) -> dict:
    """Narrow the Gaussians of one pressure by the factor σ ∈ (0, 1] that keeps Var(u) ≤ h_rms² (hat units: ≤ 1)
    [D].

    Why: far from contact the separation distribution is the surface-height distribution, variance h_rms². The
    mixture of spec §6 there has widths Σw h_j² ≈ h_rms² (near ζ = 1 nothing is resolved yet) *plus* the spread of
    the centres u1 = d(Aū)/dA, ≈ u0² = (h_rms/α)² (ū(ζ) ≈ ū + u0 ln A(ζ) with A uniform in [0, 1]): its variance
    tends to h_rms²(1 + α⁻²), and the large-gap flow factors miss Tripp's second-order results (φ_s ≈ −1.925 h/ū
    instead of −1.5 h/ū for α = 1.88). The unresolved roughness (the widths) and the spread of the centres share
    the one height variance: with V_c = Σw (u1_j − c)² over the Gaussians within ū + u_far (c = ū/(1 − A/A0) the
    non-contact mean; the far ones carry < 1e-4 of the mass and would dominate a raw variance), V_A = ū²A/(1 − A)
    from the contact δ and V_w = Σw h_j², σ² = min(1, (1 − V_c − V_A)/V_w). The centres — hence ⟨u⟩ = ū, the
    contact area and the near-contact tail of P(u) that φ_f depends on — are unchanged. σ ≈ (1 − α⁻²)^½ ≈ 0.85
    for ū ≳ 2 h_rms (H = 0.8), σ = 1 (spec §6 unchanged) from contact up to ū ≈ 1.2 h_rms, continuous between."""
    w, u1, h = lv["dA"], lv["u1"], lv["h"]
    W = float(np.sum(w))
    if W <= 0.0:
        return lv
    c = float(np.sum(w * u1)) / W
    near = u1 <= lv["u_bar"] + u_far
    A = lv["area"]
    V_w = float(np.sum(w * h * h))
    V_c = float(np.sum((w * (u1 - c) ** 2)[near]))
    V_A = lv["u_bar"] ** 2 * A / (1.0 - A) if A < 1.0 else 0.0
    s2 = (1.0 - V_c - V_A) / V_w if V_w > 0.0 else 1.0
    sigma = math.sqrt(min(max(s2, 1e-4), 1.0))
    return dict(lv, h=h * sigma, width_factor=sigma)


def _cell_masses(edges, w, mu, h):
    """Σ_j w_j × (mass of N(mu_j, h_j) + N(−mu_j, h_j)) in every cell [e_k, e_{k+1}], and the mass and mean of the
    open top cell [e_last, ∞).  Returns (cells (N,), top_mass, top_mean)."""
    za = (edges[None, :] - mu[:, None]) / h[:, None]
    T = special.ndtr(-np.abs(za))  # tail probability, no cancellation on either side
    Ta, Tb = T[:, :-1], T[:, 1:]
    a_pos = za[:, :-1] >= 0
    b_neg = za[:, 1:] <= 0
    m1 = np.where(a_pos, Ta - Tb, np.where(b_neg, Tb - Ta, 1.0 - Ta - Tb))
    zb = (edges[None, :] + mu[:, None]) / h[:, None]  # mirror term, always z ≥ 0
    T2 = special.ndtr(-zb)
    m2 = T2[:, :-1] - T2[:, 1:]
    cells = w @ (m1 + m2)
    # top cell: E[u; u > e] = μ Q(z) + h φ(z) for each Gaussian (mirror: −μ Q(z2) + h φ(z2))
    z1, z2 = za[:, -1], zb[:, -1]
    Q1 = np.where(z1 >= 0, T[:, -1], 1.0 - T[:, -1])
    Q2 = T2[:, -1]
    pdf = lambda z: np.exp(-0.5 * z * z) / math.sqrt(2.0 * math.pi)
    top_mass = float(w @ (Q1 + Q2))
    top_first = float(w @ (mu * Q1 + h * pdf(z1) - mu * Q2 + h * pdf(z2)))
    top_mean = top_first / top_mass if top_mass > 0 else float(edges[-1])
    return cells, top_mass, max(top_mean, float(edges[-1]))


def gap_distribution_hat(
    contact: PerssonContact,
    p_hat,
    gap_grid: GapGrid | None = None,
    geom: LevelGeometry | None = None,
    keep_levels: bool = False,
) -> GapDistribution:
    """P(u) in units of h_rms at p̂ = (p/E*)/h_rms (array of rows)."""
    gap_grid = gap_grid or GapGrid()
    geom = geom or LevelGeometry(contact)
    p_hat = np.atleast_1d(np.asarray(p_hat, dtype=float))
    if gap_grid.variance not in ("bounded", "persson"):
        raise ValueError(f"GapGrid.variance = {gap_grid.variance!r}: 'bounded' or 'persson'")
    levs = [_levels(contact, geom, float(ph) / SQRT_PI) for ph in p_hat]
    if gap_grid.variance == "bounded":
        levs = [bound_variance(lv, gap_grid.u_far) for lv in levs]

    def reach(lv, ub):
        # u1 = d(Aū)/dA grows without bound where A′ → 0 (ζ → 1 at low p, ζ just above the A ≈ 1 levels at high
        # p); such Gaussians carry little mass (< 1e-4 in practice) and go to the open top cell beyond
        # ū + u_far, whose mass and mean are kept exactly.
        r = lv["u1"] + gap_grid.n_sigma * lv["h"]
        r = r[lv["u1"] <= ub + gap_grid.u_far]
        return float(np.max(r)) if r.size else 1.0

    u_bar = contact.s_of_phat(p_hat)  # the §5.3 ū(p) itself (equals the level-j0 value to ~1e-15)
    reaches = [reach(lv, ub) for lv, ub in zip(levs, u_bar)]
    edges = gap_grid.edges(max(max(reaches), 1.0))
    N = edges.size - 1
    a, b = edges[:-1], edges[1:]
    r = 10.0 ** (1.0 / gap_grid.n_log)
    is_log = (b / np.where(a > 0, a, 1.0) > 1.0 + 0.5 * (r - 1.0)) & (a > 0)
    u_cell = np.where(a == 0, 0.5 * b, np.where(is_log, np.sqrt(a * b), 0.5 * (a + b)))
    u_rep = np.tile(np.append(u_cell, edges[-1]), (p_hat.size, 1))
    mass = np.zeros((p_hat.size, N + 1))
    for r_i, lv in enumerate(levs):
        n_e = min(int(np.searchsorted(edges, reaches[r_i])) + 2, edges.size)  # cells this row reaches
        cells, top_m, top_u = _cell_masses(edges[:n_e], lv["dA"], lv["u1"], lv["h"])
        mass[r_i, : n_e - 1] = cells
        mass[r_i, N] = top_m
        u_rep[r_i, N] = top_u
    area = np.array([lv["area"] for lv in levs])
    return GapDistribution(
        area=area,
        u_bar=u_bar,
        edges=edges,
        u_rep=u_rep,
        mass=mass,
        unit=1.0,
        levels=levs if keep_levels else [],
    )


def gap_distribution(
    spectrum,
    p_over_e,
    gamma: float = 0.42,
    grid: SeparationGrid | None = None,
    gap_grid: GapGrid | None = None,
) -> GapDistribution:
    """P(u) at nominal pressures p/E* (array), spec §6; lengths (edges, u_rep, u_bar) in m.

    ``mass[r, k]`` is the non-contact probability in cell k of row r, ``area`` the contact δ weight A/A0.
    """
    contact = _contact(spectrum, gamma, grid)
    h = contact.h_rms
    d = gap_distribution_hat(contact, np.asarray(p_over_e, dtype=float) / h, gap_grid)
    return GapDistribution(
        area=d.area, u_bar=d.u_bar * h, edges=d.edges * h, u_rep=d.u_rep * h, mass=d.mass, unit=h
    )
