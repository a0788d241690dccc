"""Interpolants: exact scaling laws, differentiability, monotonicity, cache (issue 2)."""

import time

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import ehl_jax as ej
from ehl_jax.tabulate import cache, table_for
from ehl_jax.tabulate.compute import compute_table

CASE = ej.Case.preset("default")


@pytest.fixture(scope="module")
def ct():
    return ej.tables(CASE)


def test_reference_numbers_through_the_interpolant(ct):
    # spec §11: ū/h_rms at p/E* = 1e-8 … 1e-1 (h = 1 µm); the inverse interpolant must reproduce them (1e-3: the
    # quadrature tolerance of the reference) and A/A0 = erf(√2 π)
    p_over_e = np.array([1e-8, 1e-6, 1e-4, 1e-2, 1e-1])
    s_ref = np.array([8.911, 6.460, 4.003, 1.538, 0.385])
    p = np.asarray(ct.p_cont(s_ref * CASE.h_rms)) / CASE.e_star
    # dp/p = α ds at large gaps: a 1e-3 error in s is ~0.5 % in p at s ≈ 4 … 9
    np.testing.assert_allclose(p, p_over_e, rtol=2e-2)
    a_ref = np.array([5.72e-9, 5.72e-7, 5.72e-5, 5.72e-3, 5.72e-2])
    np.testing.assert_allclose(np.asarray(ct.contact_area_ratio(s_ref * CASE.h_rms)), a_ref, rtol=2.5e-2)
    alpha, beta = ct.alpha_beta()
    assert alpha == pytest.approx(1.879, abs=2e-3) and beta == pytest.approx(0.186, abs=2e-3)


def test_exact_scaling_against_an_independent_build():
    """p_cont for λ²C equals λ·p_cont(ū/λ) for C, and the factors are functions of ū/h (spec §4, §5.4): the
    package applies the law; here a table built from the scaled spectrum checks it independently."""
    lam = 3.0
    c3 = CASE.replace(h_rms=lam * CASE.h_rms)
    ct3 = ej.tables(c3)  # uses the shape table of CASE and the scaling law
    t_ind = compute_table(CASE.spectrum().scaled(lam), 0.42)  # built from λ²C directly
    tab_ind = ej.CaseTables(ej.tabulate.Tables.from_arrays(t_ind), c3)
    gaps = np.array([0.2, 0.5, 1.0, 2.0, 4.0, 8.0]) * c3.h_rms
    np.testing.assert_allclose(np.asarray(ct3.p_cont(gaps)), np.asarray(tab_ind.p_cont(gaps)), rtol=1e-8)
    for k in ("phi_p", "phi_s", "phi_fp"):
        np.testing.assert_allclose(np.asarray(getattr(ct3, k)(gaps)), np.asarray(getattr(tab_ind, k)(gaps)),
                                   rtol=1e-8, atol=1e-12)
    # the law itself: p(ū; λh) = λ p(ū/λ; h)
    ct1 = ej.tables(CASE)
    np.testing.assert_allclose(np.asarray(ct3.p_cont(gaps)), lam * np.asarray(ct1.p_cont(gaps / lam)), rtol=1e-12)


def test_hermite_columns_agree_with_interpax(ct):
    """The tables' own uniform-grid Hermite evaluation against interpax's generic cubic Hermite (same knots, same
    slopes): values and slopes at random points, the knots and beyond both ends (clamped, zero slope)."""
    import interpax

    tab = ct.tab
    rng = np.random.default_rng(3)
    for col in (tab.ln_s, tab.log_pi_of_s, *tab.factors.values()):
        x = np.asarray(col.x)
        xq = np.concatenate([rng.uniform(x[0], x[-1], 400), x, [x[0] - 3.0, x[-1] + 5.0]])
        ref = interpax.interp1d(jnp.clip(xq, x[0], x[-1]), col.x, col.f, method="cubic", fx=col.fx,
                                even_spacing=True)
        scale = float(np.max(np.abs(np.asarray(col.f))))
        np.testing.assert_allclose(np.asarray(col(jnp.asarray(xq))), np.asarray(ref), rtol=1e-12,
                                   atol=1e-13 * scale)
        inner = jnp.asarray(xq[:400])
        slope = jax.vmap(jax.grad(col))(inner)
        ref_slope = interpax.interp1d(inner, col.x, col.f, method="cubic", fx=col.fx, derivative=1,
                                      even_spacing=True)
        np.testing.assert_allclose(np.asarray(slope), np.asarray(ref_slope), rtol=1e-9,
                                   atol=1e-11 * scale / (x[1] - x[0]))
        outside = jnp.asarray([x[0] - 3.0, x[-1] + 5.0])
        np.testing.assert_array_equal(np.asarray(jax.vmap(jax.grad(col))(outside)), 0.0)


def test_limits_of_the_interpolants(ct):
    h = CASE.h_rms
    far = np.array([30.0, 100.0, 1000.0]) * h  # beyond the table: asymptotes
    phi_p = np.asarray(ct.phi_p(far))
    assert np.all(np.abs(phi_p - 1) < 3 * (h / far) ** 2)
    assert np.all(np.abs(np.asarray(ct.phi_s(far))) < 2.5 * h / far)
    assert np.all(np.asarray(ct.phi_s(far)) < 0)  # stationary roughness
    assert np.all(np.abs(np.asarray(ct.phi_f(far)) - 1) < 3 * (h / far) ** 2)
    assert np.all(np.abs(np.asarray(ct.phi_fs(far))) < 3 * (h / far) ** 2)
    assert np.all(np.abs(np.asarray(ct.phi_fp(far)) - 1) < 3 * (h / far) ** 2)
    # placement flips the sign of φ_s
    ctm = ej.tables(CASE.replace(placement="moving"))
    g = np.array([1.0, 3.0]) * h
    np.testing.assert_allclose(np.asarray(ctm.phi_s(g)), -np.asarray(ct.phi_s(g)))
    # percolation: φ_p = 0 once A/A0 ≥ ½
    g_hi = np.geomspace(1e-4, 0.05, 20) * h
    A = np.asarray(ct.contact_area_ratio(g_hi))
    assert np.all(np.asarray(ct.phi_p(g_hi))[A > 0.52] < 1e-6)  # the cubic's overshoot at the kink is ~1e-8


def test_friction_factors_of_a_closed_contact_stay_below_the_cutoff_bound():
    """φ_f = ū∫_{u_c}^∞ P(u)/u du ≤ ū/u_c by its definition (spec §8.1), at every gap: also far below the
    table's high-pressure end, where a closed contact's mean gap falls to 1e-100 m and less. The Couette stress
    η v φ_f/ū is then bounded by η v/u_c."""
    case = CASE.replace(h_rms=9e-9, youngs_modulus=57e6, hurst=0.8, q0=311.0, qr=311.0, q1=5.9e7)  # a stiff law
    t = ej.tables(case)
    s_hi = float(t.tab.s_hi)
    s = np.concatenate([np.geomspace(1e-2, s_hi, 30), s_hi * np.geomspace(1.0, 1e-150, 30)])
    g = s * case.h_rms
    for k in ("phi_f", "phi_fs"):
        f = np.asarray(getattr(t, k)(g))
        assert np.all(np.isfinite(f)) and np.all(f >= 0.0), k
    bound = g / case.cutoff_gap
    assert np.all(np.asarray(t.phi_f(g)) <= bound * (1 + 1e-9))
    # beyond the end ⟨1/u⟩ = φ_f/ū keeps its end value
    deep = s < s_hi * 1e-3
    ratio = np.asarray(t.phi_f(g))[deep] / g[deep]
    np.testing.assert_allclose(ratio, ratio[0], rtol=1e-9)


def test_grad_through_interpolants_matches_finite_differences(ct):
    def f(gap, h, E):
        c = CASE.replace(h_rms=h, youngs_modulus=E)
        t = ej.CaseTables(ct.tab, c)
        return jnp.log(t.p_cont(gap)) + t.phi_p(gap) + t.phi_f(gap) + t.phi_s(gap) + t.contact_area_ratio(gap) * 10
    x = (1.3e-6, 1.1e-6, 3.2e6)
    g = jax.grad(f, argnums=(0, 1, 2))(*x)
    for i in range(3):
        eps = x[i] * 1e-6
        xp = list(x); xm = list(x)
        xp[i] += eps; xm[i] -= eps
        fd = (f(*xp) - f(*xm)) / (2 * eps)
        assert float(g[i]) == pytest.approx(float(fd), rel=1e-5, abs=1e-6 / x[i])
    # vmap and jit pass through
    gaps = jnp.linspace(0.1e-6, 9e-6, 7)
    v = jax.vmap(lambda u: f(u, 1e-6, 4e6 * 0.75))(gaps)
    j = jax.jit(jax.vmap(lambda u: f(u, 1e-6, 4e6 * 0.75)))(gaps)
    np.testing.assert_allclose(v, j, rtol=1e-13)


@settings(max_examples=40, deadline=None)
@given(h=st.floats(1e-8, 1e-4), E=st.floats(1e5, 1e11), lo=st.floats(1e-3, 30.0))
def test_property_monotone_contact_law_bounded_area_finite_factors(h, E, lo):
    c = CASE.replace(h_rms=h, youngs_modulus=E)
    t = ej.CaseTables(table_for(CASE), c)
    gaps = np.geomspace(lo, lo * 50, 60) * h
    p = np.asarray(t.p_cont(gaps))
    live = p[1:] > 1e-200 * c.e_star  # below that p_cont is floored (no subnormal arithmetic)
    assert np.all(np.diff(p) <= 0) and np.all(np.diff(p)[live] < 0)
    A = np.asarray(t.contact_area_ratio(gaps))
    assert np.all((A >= 0) & (A <= 1))
    for k in ("phi_p", "phi_s", "phi_f", "phi_fs", "phi_fp"):
        assert np.all(np.isfinite(np.asarray(getattr(t, k)(gaps))))
    # p_cont → ∞ as ū → 0
    assert float(t.p_cont(1e-4 * h)) > float(t.p_cont(1e-2 * h)) > c.e_star * 1e-3


@settings(max_examples=4, deadline=None)
@given(H=st.floats(0.3, 1.0), ratio=st.floats(1.0, 50.0))
def test_property_other_shapes(H, ratio):
    c = CASE.replace(hurst=H, qr=1e4 * ratio)
    t = ej.tables(c)
    gaps = np.geomspace(0.05, 20, 50) * c.h_rms
    assert np.all(np.diff(np.asarray(t.p_cont(gaps))) < 0)
    assert np.all(np.isfinite(np.asarray(t.phi_f(gaps))))


def test_cache_roundtrip_is_fast():
    c = CASE.replace(hurst=0.7)
    t0 = time.perf_counter()
    built = table_for(c, rebuild=True)
    build = time.perf_counter() - t0
    ej.tabulate._MEMO.clear()
    t0 = time.perf_counter()
    tab = table_for(c)
    load = time.perf_counter() - t0
    key = ej.tabulate._table_key(c)
    assert cache.load(key) is not None
    assert load < build  # timings themselves live in benchmarks/tables.py
    assert np.isfinite(float(ej.CaseTables(tab, c).p_cont(1e-6)))
    # the interpolants come back from their own cache file, leaf for leaf, with the same structure
    assert cache.load_tables(key) is not None
    assert jax.tree_util.tree_structure(tab) == jax.tree_util.tree_structure(built)
    for a, b in zip(jax.tree_util.tree_leaves(tab), jax.tree_util.tree_leaves(built)):
        np.testing.assert_array_equal(np.asarray(a), np.asarray(b))
    # a damaged file is not trusted: the interpolants are rebuilt from the table
    (cache.cache_dir() / f"interp-{key}.pkl").write_bytes(b"not a pickle")
    assert cache.load_tables(key) is None
    ej.tabulate._MEMO.clear()
    again = table_for(c)
    for a, b in zip(jax.tree_util.tree_leaves(again), jax.tree_util.tree_leaves(built)):
        np.testing.assert_array_equal(np.asarray(a), np.asarray(b))
    assert cache.load_tables(key) is not None


def test_patir_cheng_model_is_selectable():
    t = ej.tables(CASE.replace(flow_model="patir-cheng"))
    H = 4.0
    assert float(t.phi_p(H * CASE.h_rms)) == pytest.approx(1 - 0.9 * np.exp(-0.56 * H), rel=1e-12)
    assert float(t.phi_s(H * CASE.h_rms)) < 0


def test_tables_of_different_spectra_have_one_shape_and_the_padding_changes_nothing():
    """The P(u) columns are padded (zero-weight cells below the open top cell) to a power of two, so the tables of
    two spectral shapes are pytrees of equal shapes (one compiled solver serves both); the shear-rate average of
    φ_f over the padded columns equals the one over the stored columns, values and derivative."""
    import equinox as eqx
    import jax
    import jax.numpy as jnp

    from ehl_jax.tabulate import _table_key, cache, table_for

    eta = lambda u: 1.0 / (1.0 + 0.3 / u)  # noqa: E731  (a shear-thinning η_s/η0 as a function of u/h_rms)
    lp = jnp.linspace(-12.0, 2.0, 57)
    shapes = []
    for hurst in (0.8, 0.6):
        case = ej.Case.preset("default").replace(hurst=hurst)
        tab = table_for(case)
        shapes.append(jax.tree_util.tree_map(jnp.shape, tab))
        raw = cache.load(_table_key(case))
        stored = [jnp.asarray(np.asarray(raw[k], float)) for k in ("pu_edges", "pu_weight", "pu_u")]
        assert stored[0].size < tab.pu_edges.size  # padded
        tab0 = eqx.tree_at(lambda t: (t.pu_edges, t.pu_weight, t.pu_u), tab, tuple(stored))

        def ratio(t, c):
            return jax.vmap(lambda x: t.viscosity_ratio(x, c, eta))(lp)

        c = float(tab.log_c[0] + 0.4 * (tab.log_c[-1] - tab.log_c[0]))  # a cut-off inside the table's range
        np.testing.assert_allclose(ratio(tab, c), ratio(tab0, c), rtol=1e-13)
        d, d0 = (jax.grad(lambda x, t=t: ratio(t, x).sum())(c) for t in (tab, tab0))
        assert float(d) == pytest.approx(float(d0), rel=1e-12) and float(d0) != 0.0
    assert shapes[0] == shapes[1]
