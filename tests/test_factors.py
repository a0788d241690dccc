"""Gap distribution P(u) (spec §6), mean-field flow/friction factors (§7.2, §7.4, §8) and the table (compute_table).

Reference values: spec §7.6 (and §8.1, §11), computed with the §6 P(u) as printed: they are checked on the table
built with ``GapGrid(variance="persson")``. The default (variance-bounded) P(u) is checked against Tripp's
large-gap results, an exact-Gaussian effective medium, and the printed form in the contact regime. Tolerances (each stated where used) are the rounding of the printed
value plus the quadrature error of *our* evaluation, which the convergence test below bounds by ~0.5 % for the
flow factors (§0 of the spec: "a few per cent for the flow factors").
"""

import math
import time

import numpy as np
import pytest
from scipy.interpolate import PchipInterpolator

from ehl_jax.contact import PerssonContact, SeparationGrid
from ehl_jax.factors import emt_factors, gap_distribution
from ehl_jax.factors.separation import GapGrid, gap_distribution_hat
from ehl_jax.roughness import SelfAffine
from ehl_jax.tabulate.compute import DEFAULT_CUTOFF_RATIOS, PI_PERCOLATION, TableGrid, compute_table

H1 = 1e-6
CUTS = np.unique(np.concatenate([DEFAULT_CUTOFF_RATIOS, [3e-4, 3.333333e-4, 1e-3]]))


def seed_spectrum(h=H1):
    return SelfAffine(h, 0.8, 1e4, 3e5, 3e9)


PRINTED = GapGrid(variance="persson")


@pytest.fixture(scope="module")
def table():
    t0 = time.perf_counter()
    T = compute_table(seed_spectrum(), 0.42, cutoff_ratios=CUTS)
    T["_seconds"] = time.perf_counter() - t0
    return T


@pytest.fixture(scope="module")
def table_printed():
    """The table of the §6 P(u) as printed (the form of the spec's reference numbers)."""
    return compute_table(seed_spectrum(), 0.42, cutoff_ratios=CUTS, grid=TableGrid(gap=PRINTED))


def at(T, key, s=None, log_pi=None):
    """Column ``key`` of the table at ū/h_rms = s (or at ln π), PCHIP in ln π (the table's own abscissa)."""
    if log_pi is None:
        log_pi = np.interp(-np.asarray(s, dtype=float), -T["s"], T["log_pi"])
    return PchipInterpolator(T["log_pi"], T[key], axis=0)(log_pi)


def phi_f_at(T, c, **kw):
    j = int(np.argmin(np.abs(np.exp(T["log_c"]) - c)))
    assert abs(np.exp(T["log_c"][j]) / c - 1) < 1e-5
    return at(T, "phi_f", **kw)[..., j]


# ---------------------------------------------------------------- table structure
def test_table_keys_shapes_finite(table):
    T = table
    M, K = T["log_pi"].size, T["log_c"].size
    for k in ("log_pi", "s", "area", "phi_p", "phi_s", "phi_fp", "phi_fs", "norm", "mean_ratio"):
        assert T[k].shape == (M,), k
    assert T["phi_f"].shape == (M, K) and T["phi_fs_c"].shape == (M, K)
    for k in ("alpha", "beta", "xi", "beta_over_xi", "xi_hat"):
        assert np.ndim(T[k]) == 0
    for k, v in T.items():
        assert np.all(np.isfinite(v)), k
    assert np.all(np.diff(T["log_pi"]) > 0)
    assert np.all(np.diff(T["s"]) < 0) and T["s"][-1] > 0
    pi = np.exp(T["log_pi"])
    assert pi[0] == pytest.approx(1e-14) and pi[-1] == pytest.approx(5.0)
    # covers p/E* ∈ [1e-12, 10] for this ξ = 2.79
    assert pi[0] * T["xi"] <= 1e-12 and pi[-1] * T["xi"] >= 10
    np.testing.assert_allclose(T["area"], np.vectorize(math.erf)(math.sqrt(2) * pi), rtol=1e-14)
    assert T["beta_over_xi"] == pytest.approx(T["beta"] / T["xi"], rel=1e-14)
    assert T["xi_hat"] == pytest.approx(T["xi"] / H1, rel=1e-14)
    assert T["alpha"] == pytest.approx(1.879, abs=1e-3) and T["beta"] == pytest.approx(0.186, abs=1e-3)


def test_table_runtime(table):
    # performance target ~4 s on the 2-core build machine (measured ≈ 0.7–1.2 s); generous bound against CI noise
    assert table["_seconds"] < 8.0


# ---------------------------------------------------------------- spec §7.6
# ū/h, p/E*, A/A0, φ_p, φ_s, φ_fp, φ_fs, φ_f(u_c = 1 nm); h_rms = 1 µm
REF_76 = [
    (7.69, 1.0e-7, 5.7e-8, 0.973, -0.231, 0.970, 0.032, 1.02),
    (5.24, 9.8e-6, 5.6e-6, 0.945, -0.346, 0.934, 0.075, 1.09),
    (4.02, 9.8e-5, 5.6e-5, 0.917, -0.429, 0.893, 0.126, 1.33),
    (2.78, 9.7e-4, 5.5e-4, 0.866, -0.536, 0.808, 0.238, 2.62),
    (2.17, 3.1e-3, 1.8e-3, 0.822, -0.583, 0.732, 0.333, 4.46),
    (1.56, 9.6e-3, 5.5e-3, 0.744, -0.592, 0.620, 0.452, 7.63),
    (0.96, 3.0e-2, 1.7e-2, 0.576, -0.519, 0.458, 0.583, 11.7),
    (0.41, 9.5e-2, 5.5e-2, 0.220, -0.311, 0.232, 0.776, 12.9),
    (0.07, 3.0e-1, 1.7e-1, 0.014, -0.063, 0.061, 1.49, 5.1),
]
COLS = ("phi_p", "phi_s", "phi_fp", "phi_fs")


def _half_unit(v, digits):
    """Half a unit of the last printed digit of v, relative."""
    return 0.5 * 10.0 ** (math.floor(math.log10(abs(v))) - digits + 1) / abs(v)


@pytest.mark.parametrize("row", REF_76, ids=[f"s={r[0]}" for r in REF_76])
def test_section_76(table_printed, row):
    T = table_printed
    s_ref, p_ref, A_ref, *phis = row
    # abscissa: rows 1–7 give ū/h to 3 digits → evaluate at s; rows 8–9 give s to 2/1 digits but p/E* to 2
    # digits (a better-determined abscissa, Δs ≈ 0.003) → evaluate at p/E*
    if s_ref >= 0.9:
        kw = {"s": s_ref}
    else:
        kw = {"log_pi": math.log(p_ref / T["xi"])}
        assert at(T, "s", **kw) == pytest.approx(s_ref, abs=0.005)
    # p/E* and A/A0 are printed to 2 digits; the reference's (s, p) pairs also carry ~0.4 % of ū quadrature
    # error (e.g. row 5: ū(3.1e-3) = 2.161 by §11's own law, printed 2.17): 2 % + rounding
    p = math.exp(float(at(T, "log_pi", **kw))) * T["xi"]
    assert p == pytest.approx(p_ref, rel=0.02 + _half_unit(p_ref, 2))
    assert float(at(T, "area", **kw)) == pytest.approx(A_ref, rel=0.02 + _half_unit(A_ref, 2))
    got = [float(at(T, c, **kw)) for c in COLS] + [float(phi_f_at(T, 1e-3, **kw))]
    for name, g, r in zip(COLS + ("phi_f",), got, phis):
        digits = 2 if (name == "phi_f" and abs(r) >= 10) or r in (0.014, 5.1, 1.02, 1.09, 1.33, 1.49) else 3
        # 1 % quadrature (ours ≤ 0.5 %, the reference's similar) + rounding; φ_f (u_c = 1 nm) at 2 %: it is
        # set by the small-u tail of P(u), the least converged part of either evaluation
        tol = (0.02 if name == "phi_f" else 0.01) + _half_unit(r, digits)
        if s_ref == 7.69 and name in ("phi_s", "phi_fs"):
            # Row 1 (p/E* = 1e-7) is under-resolved in the reference: its area drops from 1 within
            # δq/q0 ~ 1e-12 of q0, below the first magnification level of the reference grid (see
            # test_row1_reference_discretisation). Our converged value is 6–7 % larger in magnitude.
            tol = 0.08
        assert g == pytest.approx(r, rel=tol), (name, g, r)


def test_row1_reference_discretisation():
    """§7.6 row 1 reproduced by the reference's magnification grid.

    The reference used 800 levels 'log-spaced in q with quadratic stretching', i.e. ln ζ_i = ln ζ1 (i/800)²,
    whose first level is at ζ − 1 = ln(3e5)/800² ≈ 2e-5. At p/E* = 1e-7 the contact area falls from 1 to ~0.2
    before that level, so the spread of the Gaussian centres u1(ζ) over that drop is lost. Putting our first
    non-zero level at the same place (t_lo/t1 = 5.0e-7) reproduces every column of row 1 to ≤ 1.5 %, while rows
    2–9 are unaffected — so the 6 % difference in φ_s is a resolution effect of the reference, not of the formulas.
    """
    sp = seed_spectrum()
    pc = PerssonContact(sp, 0.42)
    lam1 = math.log(3e5) / 800**2
    t_lo = math.sqrt(pc.psd.moment_from_min(3, lam1) / pc.psd.cum_b(3)[-1])
    assert t_lo == pytest.approx(5.0e-7, rel=0.01)
    coarse = PerssonContact(sp, 0.42, SeparationGrid(t_lo_ratio=t_lo))
    d = gap_distribution_hat(coarse, np.array([1.0e-7, 9.8e-6]) / H1, PRINTED)
    f = emt_factors(d, cutoffs=[1e-3])
    r1, r2 = REF_76[0], REF_76[1]
    for k, col in enumerate(COLS):
        assert f[col][0] == pytest.approx(r1[3 + k], rel=0.015), col
        assert f[col][1] == pytest.approx(r2[3 + k], rel=0.01), col
    assert f["phi_f"][0, 0] == pytest.approx(r1[7], rel=0.01)


def test_phi_f_cutoff_sensitivity_81(table_printed, table):
    # §8.1: at ū/h = 0.4, φ_f = 12.9 (u_c = 1 nm) and 25 (u_c = 0.3 nm), h = 1 µm (2–3 digits; 2 % + rounding);
    # there the default table is the printed one (test_contact_regime_is_the_printed_form)
    for T in (table_printed, table):
        assert float(phi_f_at(T, 1e-3, s=0.4)) == pytest.approx(12.9, rel=0.025)
        assert float(phi_f_at(T, 3e-4, s=0.4)) == pytest.approx(25.0, rel=0.04)
    table = table_printed
    # §8.1: a fixed u_c = 1 nm breaks the ū/h scaling: at ū/h = 2.78, φ_f = 2.66 (h = 1 µm; the §7.6 table
    # prints 2.62 for the same point) against 3.57 (h = 3 µm, i.e. u_c/h_rms = 1/3000)
    assert float(phi_f_at(table, 1e-3, s=2.78)) == pytest.approx(2.64, rel=0.015)
    assert float(phi_f_at(table, 3.333333e-4, s=2.78)) == pytest.approx(3.57, rel=0.02)


def test_phi_f_decreases_with_cutoff(table):
    m = table["area"] < 0.999
    assert np.all(np.diff(table["phi_f"][m], axis=1) <= 1e-12)


# ---------------------------------------------------------------- limits
def _second_order(T, V, rel):
    """At the largest tabulated ū (s ≈ 15.7): the second-order coefficients of a gap distribution of variance V
    (h_rms² units): 1 − φ_p ≈ 1.5V/ū², φ_s ≈ −1.5V/(h_rms ū), 1 − φ_fp ≈ 1.5V/ū², φ_fs ≈ 1.5V/ū², φ_f − 1 ≈ V/ū²."""
    s = T["s"][0]
    assert s > 15
    assert 1 - T["phi_p"][0] == pytest.approx(1.5 * V / s**2, rel=rel)
    assert -T["phi_s"][0] * s == pytest.approx(1.5 * V, rel=rel)
    assert 1 - T["phi_fp"][0] == pytest.approx(1.5 * V / s**2, rel=rel)
    assert T["phi_fs"][0] == pytest.approx(1.5 * V / s**2, rel=rel)
    assert phi_f_at(T, 1e-3, log_pi=T["log_pi"][0]) - 1 == pytest.approx(V / s**2, rel=rel)
    assert T["phi_p"][0] > 0.99 and T["phi_fp"][0] > 0.99 and T["phi_fs"][0] < 0.01


def _variance(grid):
    """Var(u)/h_rms² of P(u) at p/E* = 1e-12 (without the open top cell, which holds < 1e-9 of the mass)."""
    d = gap_distribution(seed_spectrum(), np.array([1e-12]), gap_grid=grid)
    m, u = d.mass[0, :-1], d.u_rep[0, :-1]
    assert (m @ u) / H1 == pytest.approx(d.u_bar[0] / H1, rel=1e-9)  # the mean is ū in either form
    return (m @ u**2 - (m @ u) ** 2) / H1**2


def test_large_gap_limits(table):
    """ū ≫ h_rms: P(u) has the variance of the height distribution, h_rms² (to 0.1 %), and the factors the
    second-order coefficients of that variance (within 4 %: the next order is O(1/s²), 0.4 % at s = 15.7, plus the
    near-contact tail of P(u))."""
    assert _variance(None) == pytest.approx(1.0, rel=1e-3)
    _second_order(table, 1.0, rel=0.04)


def test_large_gap_limits_of_the_printed_form(table_printed):
    """The §6 P(u) as printed has V = h_rms²(1 + α⁻²) as p → 0: its Gaussians sit at u1 = d(Aū)/dA, which spread
    by u0 = h_rms/α over the drop of A(ζ) from 1 (they are exponentially distributed in ln A). The reason for the
    default's variance bound (:func:`ehl_jax.factors.separation.bound_variance`)."""
    V = 1.0 + table_printed["alpha"] ** -2
    assert _variance(PRINTED) == pytest.approx(V, rel=0.01)
    _second_order(table_printed, V, rel=0.06)


def test_tripp_large_gap(table):
    """Tripp (spec §7.1, isotropic) at ū/h ≥ 6: φ_p, φ_fp and φ_f(u_c = 1e-3 h) within 1.5 %, φ_s within 3 %
    (2.9 % at s = 6, 1 % at 8: the O(h³/ū³) term of the series), φ_fs within 8 % (its near-contact part decays
    slowly)."""
    from ehl_jax.factors import tripp

    T = table
    for s in (6.0, 7.0, 8.0, 10.0, 14.0):
        assert float(at(T, "phi_p", s=s)) == pytest.approx(float(tripp.pressure_flow_factor(s)), rel=0.015)
        assert float(at(T, "phi_fp", s=s)) == pytest.approx(float(tripp.friction_factor_fp(s)), rel=0.015)
        assert float(phi_f_at(T, 1e-3, s=s)) == pytest.approx(float(tripp.friction_factor_f(s)), rel=0.015)
        assert float(at(T, "phi_s", s=s)) == pytest.approx(float(tripp.shear_flow_factor(s)), rel=0.03)
        assert float(at(T, "phi_fs", s=s)) == pytest.approx(float(tripp.friction_factor_fs(s)), rel=0.08)


def _gaussian_emt(s):
    """φ_p, φ_s of the Bruggeman medium (spec §7.2, §7.4) of an exact Gaussian gap distribution N(s, 1)
    (h_rms units, truncated at u = 0), by adaptive quadrature: independent of the tables and of P(u)."""
    from scipy import integrate, optimize

    pdf = lambda u: math.exp(-0.5 * (u - s) ** 2) / math.sqrt(2 * math.pi)  # noqa: E731
    lo, hi = max(0.0, s - 12.0), s + 12.0

    def g(sig):
        return integrate.quad(lambda u: pdf(u) * (sig - u**3) / (sig + u**3), lo, hi, epsabs=1e-13)[0]

    sig = optimize.brentq(g, 1e-6 * s**3, 2 * s**3, xtol=1e-14)
    U_s = 2 * sig * integrate.quad(lambda u: pdf(u) * u / (sig + u**3), lo, hi, epsabs=1e-13)[0]
    return sig / s**3, U_s - s


def test_large_gap_factors_are_those_of_a_gaussian_medium(table):
    """From ū/h = 4 on, the default P(u) is, for the flow factors, a Gaussian of variance h_rms²: φ_p within 1 %
    (0.9 % at s = 4, 0.05 % at 10), φ_s within 1.5 % of the same effective medium on an exact Gaussian (the
    printed form: 25–29 % in φ_s)."""
    for s in (4.0, 6.0, 10.0):
        gp, gs = _gaussian_emt(s)
        assert float(at(table, "phi_p", s=s)) == pytest.approx(gp, rel=1e-2)
        assert float(at(table, "phi_s", s=s)) == pytest.approx(gs, rel=0.015)


def test_contact_regime_is_the_printed_form(table, table_printed):
    """The variance bound is inactive from contact up to ū ≈ 1.2 h_rms (H = 0.8): there the default table is the
    printed one; above, its columns stay continuous (no step between neighbouring rows larger than the printed
    form's own)."""
    sel = table["s"] <= 1.15
    assert np.count_nonzero(sel) > 50
    for k in ("phi_p", "phi_s", "phi_fp", "phi_fs", "phi_f"):
        np.testing.assert_allclose(table[k][sel], table_printed[k][sel], rtol=1e-9, atol=1e-14, err_msg=k)
        step = np.max(np.abs(np.diff(table[k], axis=0)))
        step_printed = np.max(np.abs(np.diff(table_printed[k], axis=0)))
        assert step <= 1.05 * step_printed, k


def test_percolation(table):
    T = table
    A, s = T["area"], T["s"]
    full = A >= 0.5
    assert np.any(full) and np.any(~full)
    assert np.all(T["phi_p"][full] == 0.0) and np.all(T["phi_fp"][full] == 0.0)
    np.testing.assert_array_equal(T["phi_s"][full], -s[full])
    # φ_p → 0 continuously as A/A0 → ½ (σ_eff ∝ (½ − A/A0)³)
    near = (A > 0.45) & (A < 0.5)
    assert np.all(T["phi_p"][near] < 1e-4) and np.all(T["phi_p"][near] >= 0)
    assert np.all(np.diff(T["phi_p"][A < 0.5]) <= 1e-15)  # decreasing in π
    # directly at the threshold pressure
    d = gap_distribution(
        seed_spectrum(), np.array([0.999, 1.0, 1.001]) * PI_PERCOLATION * seed_spectrum().rms_slope
    )
    f = emt_factors(d)
    # (at π_c itself erf(√2π_c) = ½ − O(1e-17), so σ_eff is a round-off 1e-25 ū³ there)
    assert f["phi_p"][0] < 1e-7 and f["phi_p"][1] < 1e-20 and f["phi_p"][2] == 0.0
    # φ_s = (U_s − ū)/h_rms with U_s = φ_fp ū everywhere
    np.testing.assert_allclose(T["phi_s"], s * (T["phi_fp"] - 1), rtol=1e-12, atol=1e-15)


def test_phi_fs_at_percolation_equals_3_phi_f(table):
    # at σ_eff = 0 the φ_fs integrand is 1/u: φ_fs = 3φ_f with the same cut-off (spec §8.2 formula)
    T = table
    full = (T["area"] >= 0.5) & (T["area"] < 0.99)
    np.testing.assert_allclose(T["phi_fs_c"][full], 3 * T["phi_f"][full], rtol=1e-6)
    np.testing.assert_allclose(T["phi_fs"][full], T["phi_fs_c"][full, 0], rtol=1e-12)


# ---------------------------------------------------------------- P(u) consistency (spec §6, §11)
def test_norm_and_mean(table):
    T = table
    np.testing.assert_allclose(T["norm"], 1.0, atol=1e-12)
    # spec §11: "1.000 for ū/h ≥ 3". Ours: ≤ 1.4e-4 above ū/h = 4, 1.0011 at ū/h = 3.0 (the mirror term of the
    # low-u1 Gaussians of the resolved A(ζ) drop; the reference's coarser first level has less of them)
    np.testing.assert_allclose(T["mean_ratio"][T["s"] >= 4], 1.0, atol=2e-4)
    np.testing.assert_allclose(T["mean_ratio"][T["s"] >= 3], 1.0, atol=1.5e-3)
    # spec §6: 1.02 at ū/h = 1.6, 1.07–1.4 for ū/h < 1 (the mirror term adds mass near u = 0)
    assert float(at(T, "mean_ratio", s=1.6)) == pytest.approx(1.02, abs=0.01)
    small = (T["s"] < 1) & (T["s"] >= 0.07)
    assert np.all(T["mean_ratio"][small] >= 1.06) and np.all(T["mean_ratio"][small] <= 1.5)


def test_gap_distribution_direct():
    sp = seed_spectrum()
    p = np.array([1e-12, 1e-6, 1e-4, 1e-3, 1e-2, 0.1, 0.3, 1.0])
    d = gap_distribution(sp, p)
    np.testing.assert_allclose(d.norm(), 1.0, atol=1e-12)
    ub = d.u_bar
    big = ub / H1 >= 3
    np.testing.assert_allclose(d.mean()[big] / ub[big], 1.0, atol=1e-3)
    assert np.all(d.mass >= 0) and np.all(np.isfinite(d.density()))
    np.testing.assert_allclose(d.area, np.vectorize(math.erf)(math.sqrt(2) * p / sp.rms_slope), rtol=1e-13)


# ---------------------------------------------------------------- scaling and convergence
def test_scaling_lambda2_c(table):
    """Tables of C and λ²C (λ = 3 and 0.01): same π grid, identical s and factor columns; β, ξ ∝ λ."""
    for lam in (3.0, 0.01):
        T2 = compute_table(seed_spectrum().scaled(lam), 0.42, cutoff_ratios=CUTS)
        np.testing.assert_array_equal(T2["log_pi"], table["log_pi"])
        np.testing.assert_allclose(T2["s"], table["s"], rtol=1e-12)
        for k in ("phi_p", "phi_s", "phi_fp", "phi_fs", "phi_f", "phi_fs_c", "norm"):
            np.testing.assert_allclose(T2[k], table[k], rtol=1e-6, atol=1e-10, err_msg=k)
        assert T2["alpha"] == pytest.approx(table["alpha"], rel=1e-12)
        assert T2["beta"] == pytest.approx(lam * table["beta"], rel=1e-12)
        assert T2["xi"] == pytest.approx(lam * table["xi"], rel=1e-12)
        assert T2["beta_over_xi"] == pytest.approx(table["beta_over_xi"], rel=1e-12)
        assert T2["xi_hat"] == pytest.approx(table["xi_hat"], rel=1e-12)


def test_factor_grid_convergence(table):
    """Default grids against 3× finer magnification levels and a 2× finer u grid at table rows spanning
    ū/h = 15.7 … percolation (direct, not interpolated): flow factors within 0.6 % (or 2e-4 absolute),
    φ_f(u_c = 1e-3 h) within 0.6 %. (φ_f at u_c = 1e-5 h converges only linearly in the level spacing because
    P(u → 0) is a comb of narrow Gaussians: 1.8 % at the default, see docs/factors_vs_patir_cheng.md.)"""
    T = table
    idx = np.array([0, 120, 240, 280, 300, 320, 340, 360])
    pc = PerssonContact(seed_spectrum(), 0.42, SeparationGrid(n_t=16, n_q=72, n_gauss=4))
    d = gap_distribution_hat(pc, np.exp(T["log_pi"][idx]) * pc.xi_hat, GapGrid(n_log=40, du=0.025))
    f = emt_factors(d, cutoffs=[1e-3], fs_cutoff=CUTS[0])
    for c in COLS:
        np.testing.assert_allclose(T[c][idx], f[c], rtol=6e-3, atol=2e-4, err_msg=c)
    j = int(np.argmin(np.abs(np.exp(T["log_c"]) - 1e-3)))
    np.testing.assert_allclose(T["phi_f"][idx, j], f["phi_f"][:, 0], rtol=6e-3)


def test_tabulated_shape_same_table(table):
    T2 = compute_table(seed_spectrum().tabulate(200), 0.42, cutoff_ratios=CUTS)
    for k in ("s", "phi_p", "phi_s", "phi_fp", "phi_fs", "phi_f"):
        np.testing.assert_allclose(T2[k], table[k], rtol=1e-8, atol=1e-12, err_msg=k)
