"""Transient solver (issue 4): kinematics, time grid, squeeze film, mass balance, quasi-steady limit, time
convergence, seed findings, gradients, bad input, CLI.

Every solve uses the same coarse grid (NUM, 80 cells) so that the whole file shares one compile of each jitted
piece; runs are short windows of the seed's cases.
"""

from __future__ import annotations

import math

import jax
import jax.numpy as jnp
import numpy as np
import pytest

import ehl_jax as ej
from ehl_jax import cli, io
from ehl_jax.errors import ParameterError
from ehl_jax.kinematics import (
    AccelDecel,
    Constant,
    MultiRamp,
    Piecewise,
    Sinus,
    as_kinematics,
    parse_kinematics,
)
from ehl_jax.reference.squeeze import squeeze_film_cylinder
from ehl_jax.solvers import transient as tr
from ehl_jax.solvers.transient import _driver, _grid, _scheme, refine_grid, time_grid, transient

NUM = ej.Numerics(n_cells=80)
DEFAULT = ej.Case.preset("default")
SEED3 = ej.Case.preset("seed-3um")


@pytest.fixture(scope="module")
def sinus_run():
    """Fig. 9 (h_rms = 1 µm), the first 0.7 s: start-up from the rough-Hertz state and the first reversal."""
    return transient(DEFAULT, Sinus(1.0, 1.0), 0.7, numerics=NUM, error_check=False)


# -- kinematics ------------------------------------------------------------------------------------------------------
def test_kinematics_profiles_and_breakpoints():
    t = jnp.array([0.0, 0.25, 0.5, 0.75])
    np.testing.assert_allclose(Sinus(2.0, 1.0)(t), [0.0, 2.0, 0.0, -2.0], atol=1e-12)
    np.testing.assert_allclose(Sinus(1.0, 1.0).breakpoints(1.0), [0.0, 0.5, 1.0])

    # multi-ramp with the t2 = t1 jump and the second ramp at t3 (spec §10.3)
    k = MultiRamp(v_max=1.0, t0=0.1, t1=2.1, t2=2.1, t3=12.1)
    v = np.asarray(k(jnp.array([0.05, 0.1, 1.0, 2.1, 2.1 + 1e-9, 5.0, 12.1, 12.15, 12.2, 20.0])))
    np.testing.assert_allclose(v, [0.5, 1.0, 1.0, 1.0, 0.0, 0.0, 0.0, 0.5, 1.0, 1.0], atol=1e-6)
    np.testing.assert_allclose(k.breakpoints(20.0), [0.0, 0.1, 2.1, 12.1, 12.2])
    np.testing.assert_allclose(k.jumps(20.0), [2.1])
    k2 = MultiRamp(v_max=1.0, t0=0.1, t1=1.0, t2=1.5, t3=3.0)  # linear ramp down on [t1, t2]
    np.testing.assert_allclose(k2(jnp.array([1.25, 2.0])), [0.5, 0.0], atol=1e-12)
    assert k2.jumps(5.0).size == 0

    a = AccelDecel(0.5, 1.0)
    np.testing.assert_allclose(a(jnp.array([1.0, 2.0, 3.0, 4.0, 5.0])), [0.5, 1.0, 0.5, 0.0, 0.0], atol=1e-12)
    np.testing.assert_allclose(a.breakpoints(10.0), [0.0, 2.0, 4.0])

    p = Piecewise([0.0, 1.0, 1.0, 2.0], [0.0, 1.0, -1.0, 1.0])
    np.testing.assert_allclose(p(jnp.array([0.5, 1.0, 1.0 + 1e-9, 1.5, 3.0])), [0.5, 1.0, -1.0, 0.0, 1.0], atol=1e-6)
    np.testing.assert_allclose(p.breakpoints(3.0), [0.0, 1.0, 1.5, 2.0])
    np.testing.assert_allclose(p.jumps(3.0), [1.0])
    np.testing.assert_allclose(Constant(0.3)(jnp.array([0.0, 1.0])), [0.0, 0.3])

    # JAX-traceable: gradient with respect to a kinematics parameter
    assert float(jax.grad(lambda A: Sinus(A, 1.0)(0.125))(1.0)) == pytest.approx(math.sin(math.pi / 4))
    f = as_kinematics(lambda s: 0.1 * s)  # any user callable
    np.testing.assert_allclose(f(jnp.array([1.0, 2.0])), [0.1, 0.2])

    assert parse_kinematics("sinus:amplitude=1,frequency=2") == Sinus(1.0, 2.0)
    assert parse_kinematics("multiramp:v_max=1,t0=0.002,t1=2.002,t2=2.002,t3=12.002") == MultiRamp(
        1.0, 0.002, 2.002, 2.002, 12.002)
    assert parse_kinematics("acceldecel:acceleration=0.1,v_max=1") == AccelDecel(0.1, 1.0)
    np.testing.assert_allclose(parse_kinematics("piecewise:times=0;1,speeds=0;2")(jnp.array(0.5)), 1.0)


def test_bad_input_names_the_parameter():
    with pytest.raises(ParameterError, match="t_end"):
        transient(DEFAULT, Sinus(1.0, 1.0), -1.0, numerics=NUM)
    with pytest.raises(ParameterError, match="t_end"):
        transient(DEFAULT, Sinus(1.0, 1.0), float("nan"), numerics=NUM)
    with pytest.raises(ParameterError, match="kinematics"):
        transient(DEFAULT, "wobble:amplitude=1", 1.0, numerics=NUM)
    with pytest.raises(ParameterError, match="kinematics"):
        transient(DEFAULT, object(), 1.0, numerics=NUM)
    with pytest.raises(ParameterError, match="kinematics sinus.amp"):
        parse_kinematics("sinus:amp=1")
    with pytest.raises(ParameterError, match="frequency"):
        Sinus(1.0, -2.0)
    with pytest.raises(ParameterError, match="t3"):
        MultiRamp(1.0, 0.1, 2.0, 2.0, 1.0)
    with pytest.raises(ParameterError, match="method"):
        transient(DEFAULT, Sinus(1.0, 1.0), 1.0, method="rk4", numerics=NUM)
    with pytest.raises(ParameterError, match="theta"):
        transient(DEFAULT, Sinus(1.0, 1.0), 1.0, theta=0.2, numerics=NUM)
    with pytest.raises(ParameterError, match="snapshots"):
        transient(DEFAULT, Sinus(1.0, 1.0), 1.0, snapshots=[2.0], numerics=NUM)
    with pytest.raises(ParameterError, match="dt_scale"):
        transient(DEFAULT, Sinus(1.0, 1.0), 1.0, dt_scale=0.0, numerics=NUM)


def test_time_grid_is_finer_near_reversal_and_has_the_breakpoints():
    kin = Sinus(1.0, 1.0)
    t = time_grid(DEFAULT, kin, 1.0)
    dt = np.diff(t)
    mid = 0.5 * (t[1:] + t[:-1])
    assert t[0] == 0.0 and t[-1] == 1.0 and np.all(dt > 0)
    assert np.any(np.isclose(t, 0.5, rtol=0, atol=1e-14))  # the zero crossing is a node
    near0 = dt[np.abs(mid - 0.5) < 1e-3].max()
    at_peak = dt[np.abs(mid - 0.25) < 0.05].min()
    assert near0 < 0.1 * at_peak
    assert np.max(dt[1:] / dt[:-1]) <= tr.GROWTH * 1.001  # smooth growth
    finer = time_grid(DEFAULT, kin, 1.0, dt_scale=0.5)
    assert 1.6 < finer.size / t.size < 2.4
    ramp = MultiRamp(1.0, 0.002, 0.5, 0.5, 0.8)
    tg = time_grid(DEFAULT, ramp, 1.0)
    for b in (0.002, 0.5, 0.8, 0.802):
        assert np.any(np.isclose(tg, b, rtol=0, atol=1e-12)), b
    assert np.sum((tg > 0.8) & (tg < 0.802)) >= 10  # the 2 ms ramp is resolved
    np.testing.assert_allclose(refine_grid(np.array([0.0, 1.0, 3.0])), [0.0, 0.5, 1.0, 2.0, 3.0])


# -- squeeze film and mass balance ---------------------------------------------------------------------------------------
RIGID = ej.Case(radius=0.01, load=100.0, youngs_modulus=1e12, poisson_ratio=0.0, viscosity=0.1, tau_contact=0.0,
                h_rms=1e-9)


@pytest.fixture(scope="module")
def squeeze_run():
    """v = 0, a smooth nearly rigid cylinder on a 2 µm film under constant load (no fluid pressure at t = 0)."""
    h_init = 2e-6
    ell = math.sqrt(2 * RIGID.radius * 0.5e-6)  # the squeeze-film pressure zone at the end (±16 ℓ = ±8.4 at start)
    return h_init, transient(RIGID, Constant(0.0), 0.02, initial=h_init, numerics=NUM, length_scale=ell)


def test_pure_squeeze_follows_closed_form(squeeze_run):
    h_init, r = squeeze_run
    t = r.t[1:]
    h = np.asarray(r.central_gap)[1:]
    ref = squeeze_film_cylinder(t, h_init, RIGID.load, RIGID.radius, RIGID.viscosity)
    assert ref[-1] < 0.3 * h_init  # the film thins substantially
    err = np.max(np.abs(h / ref - 1))
    # spatial discretisation error of the squeeze load on 80 cells (1.3 %; 0.37 % on 160 cells; the time error
    # is < 0.2 %); the finite domain costs < 0.2 %
    assert err < 2e-2, err
    np.testing.assert_allclose(np.asarray(r.min_gap)[1:], h, rtol=1e-3)  # rigid: min gap = central gap
    assert np.all(np.isfinite(np.asarray(r.mu)))


def test_mass_is_conserved_without_cavitation(squeeze_run):
    """Σ ū dx changes only by the boundary fluxes: squeeze approach has p > 0 everywhere (no cavitation)."""
    _, r = squeeze_run
    V, B, th, dt = np.asarray(r.volume), np.asarray(r.boundary_outflow), r.theta, np.diff(r.t)
    assert np.all(np.isfinite(th[1:]))
    dV = np.diff(V)
    flux = -dt * (th[1:] * B[1:] + (1 - th[1:]) * B[:-1])
    assert np.max(np.abs(dV)) > 0
    defect = np.abs(dV - flux) / np.max(np.abs(dV))
    # round-off level set by the Newton tolerance (1e-9) and the Fischer–Burmeister smoothing p·R = ε² in the
    # nearly pressure-free far field; largest in the first steps from the pressure-free initial film (measured
    # 5.7e-7 with full Newton steps, 2.1e-6 with chord steps, which stop just under the tolerance)
    assert defect.max() < 5e-6, defect.max()
    assert np.median(defect) < 1e-7


def test_mass_balance_with_cavitation(sinus_run):
    """Sliding: cell by cell, dx Δū + Δt[θ out + (1−θ) out_prev] vanishes in pressurised cells and is ≥ 0 (fluid
    only created, never destroyed) where the film cavitates (p_fluid = 0, spec §2.3: not mass-conserving)."""
    r = sinus_run
    case, ell, num = ej.Case.preset("default").replace(name=""), _grid._f64(r.ell), r.numerics
    tab = ej.tables(case).tab
    model = _scheme._model(case, tab, ell, num)
    dx = np.asarray(model.grid.dx)
    point = lambda k: _scheme._point(case, tab, ell, r.states[k], jnp.asarray(r.speed[k]), num)
    worst_p, worst_neg, checked, cavitating = 0.0, 0.0, 0, 0
    k0 = int(np.argmax(r.t > 0.01))  # once the film carries pressure (before it, fluxes are at the ε level)
    for k in np.unique(np.linspace(k0, r.t.size - 1, 40).astype(int)):
        (_, g0, o0, _), (_, g1, o1, f1) = point(k - 1), point(k)
        th, dt = r.theta[k], r.t[k] - r.t[k - 1]
        g0, g1, o0, o1 = (np.asarray(a) for a in (g0, g1, o0, o1))
        d = dx * (g1 - g0) + dt * (th * o1 + (1 - th) * o0)
        scale = np.max(np.abs(dt * o1)) + 1e-300
        p = np.asarray(f1["p_fluid"])
        pressurised = p > 1e-3 * p.max()
        if p.max() <= 0 or not pressurised.any():
            continue
        checked += 1
        cavitating += int(np.any(d > 1e-6 * scale))
        worst_p = max(worst_p, np.max(np.abs(d[pressurised])) / scale)
        worst_neg = max(worst_neg, -np.min(d) / scale)
    assert checked >= 20
    assert worst_p < 1e-6, worst_p
    # "≥ 0" holds to the Newton tolerance on the Jacobi-scaled rows (|R/Q| ≤ 1e-9, Q ≫ the fluxes in thick films)
    assert worst_neg < 1e-4, worst_neg
    assert cavitating > 0  # the outlet cavitates: that is where fluid is created


# -- accuracy ----------------------------------------------------------------------------------------------------------
def test_quasi_steady_slow_ramp_follows_stribeck():
    a = 1e-5
    speeds = np.geomspace(1e-3, 0.1, 7)
    t_end = 0.1 / a
    r = transient(DEFAULT, AccelDecel(a, 0.1), t_end, numerics=NUM, snapshots=speeds / a, error_check=False)
    s = ej.stribeck(DEFAULT, speeds, numerics=NUM)
    idx = [int(np.argmin(np.abs(r.t - v / a))) for v in speeds]
    np.testing.assert_allclose(r.speed[idx], speeds, rtol=1e-9)
    mu_t, mu_s = np.asarray(r.mu)[idx], np.asarray(s.mu)
    assert mu_s[0] > 2 * mu_s[-1]  # the mixed regime is crossed
    np.testing.assert_allclose(mu_t, mu_s, rtol=1e-2)
    # the steady solver uses the grid of each speed, the transient one fixed grid: ~1 % in the film
    np.testing.assert_allclose(np.asarray(r.min_gap)[idx], np.asarray(s.min_gap), rtol=2e-2)


def test_halving_the_steps_changes_mu_by_under_one_percent():
    kin = Sinus(1.0, 1.0)
    r1 = transient(DEFAULT, kin, 0.1, numerics=NUM)
    r2 = transient(DEFAULT, kin, 0.1, numerics=NUM, time_grid=refine_grid(r1.time_grid), error_check=False)
    mu1, mu2 = np.asarray(r1.mu), np.asarray(r2.mu)[::2]
    np.testing.assert_allclose(r2.t[::2], r1.t)
    change = np.max(np.abs(mu1 - mu2)) / np.max(np.abs(mu1))
    assert change < 1e-2, change
    assert np.max(np.abs(mu1)) > 0.3  # the start-up friction spike is in the window
    est = r1.error_estimate
    assert est is not None and 0 <= est["mu_rel"] < 2e-2 and est["window"][0] < est["window"][1]


def test_reversal_mirrors_the_solution():
    a = transient(DEFAULT, Sinus(1.0, 1.0), 0.03, numerics=NUM, error_check=False)
    b = transient(DEFAULT, Sinus(-1.0, 1.0), 0.03, numerics=NUM, error_check=False)
    np.testing.assert_allclose(b.t, a.t)
    np.testing.assert_allclose(np.asarray(b.mu), np.asarray(a.mu), rtol=1e-6, atol=1e-9)
    np.testing.assert_allclose(np.asarray(b.states)[-1, :80], np.asarray(a.states)[-1, 79::-1], atol=1e-6)


# -- seed findings (spec §10.2) -------------------------------------------------------------------------------------------
def test_fig9_friction_peak_after_reversal_and_lagging_min_gap(sinus_run):
    """Fig. 9 (h_rms = 1 µm): the minimum separation keeps falling after v = 0 (its minimum lags the reversal),
    and a friction peak appears just after the reversal, higher than the friction at the same |v| just before it
    (for the smoother surface the seed finds "only a small peak after the sign change")."""
    r = sinus_run
    t, v, mu, g = r.t, r.speed, np.asarray(r.mu), np.asarray(r.min_gap)
    win = (t > 0.4) & (t < 0.7)
    t_min_gap = t[win][np.argmin(g[win])]
    assert 0.5 < t_min_gap < 0.6, t_min_gap
    after = np.flatnonzero((t > 0.5) & (t < 0.56))
    peaks = [k for k in after if mu[k] > mu[k - 1] and mu[k] > mu[k + 1]]
    assert peaks, "no friction peak after the reversal"
    k = max(peaks, key=lambda j: mu[j])
    dec = (t > 0.4) & (t < 0.5)  # decelerating branch before the reversal, at the same |v|
    mu_before = np.interp(abs(v[k]), np.abs(v[dec])[::-1], mu[dec][::-1])
    assert mu[k] > 1.5 * mu_before, (mu[k], mu_before)
    # the film at full speed is ~12-16 µm (seed: ≈ 12 µm)
    assert 8e-6 < g[(t > 0.2) & (t < 0.3)].max() < 25e-6


def _ramp(case, t0):
    """One ramp 0 → 1 m/s in t0 from the rough-Hertz state (the seed's second ramp at t3 starts from the state
    left by 10 s at rest, which is the rough-Hertz state again: see the fig7 presets)."""
    return transient(case, Piecewise([0.0, t0], [0.0, 1.0]), t0 + 0.05, numerics=NUM, error_check=False)


def test_fig7_fast_ramp_gives_much_larger_friction_spike():
    fast, slow = _ramp(DEFAULT, 0.002), _ramp(DEFAULT, 0.05)
    mf, ms = np.asarray(fast.mu).max(), np.asarray(slow.mu).max()
    assert mf > 2.0 * ms, (mf, ms)
    boundary = float(np.asarray(fast.mu_contact)[1])  # the solid-contact (boundary) friction at the start
    assert mf > 5 * boundary
    # the spike is fluid shear of nanometre films (η v/u), not solid friction
    k = int(np.argmax(np.asarray(fast.mu)))
    assert float(fast.mu_fluid[k]) > 0.8 * mf


def test_fig8_smoother_surface_gives_higher_narrower_ramp_peak():
    smooth, rough = _ramp(DEFAULT, 0.1), _ramp(SEED3, 0.1)

    def peak_and_width(r):
        t, mu = r.t, np.asarray(r.mu)
        top = mu.max()
        base = mu[-1]
        above = t[mu > base + 0.5 * (top - base)]
        return top, above.max() - above.min()

    (p1, w1), (p3, w3) = peak_and_width(smooth), peak_and_width(rough)
    assert p1 > p3, (p1, p3)
    assert w1 < w3, (w1, w3)


@pytest.mark.slow  # the "moving" placement is a static field of the case: a second compile (~1 min)
def test_roughness_placements_give_different_friction(sinus_run):
    """Spec §7.4: roughness on the sliding surface ("moving", the IFAS rig) flips the sign of φ_s, so the Couette
    flux is ½v(2ū − U_s) instead of ½vU_s (U_s < ū): the valleys carry extra fluid. μ(t) differs during the start-up
    through the mixed regime; in full film the same entrained flux then needs a *thinner* mean gap (by about
    2|φ_s|h_rms/ū, a few per cent at ū ≈ 7 µm, h_rms = 1 µm)."""
    r = sinus_run
    grid = r.t[r.t <= 0.06]
    m = transient(DEFAULT.replace(placement="moving"), Sinus(1.0, 1.0), grid[-1], numerics=NUM, time_grid=grid,
                  error_check=False)
    mu_s, mu_m = np.asarray(r.mu)[: grid.size], np.asarray(m.mu)
    g_s, g_m = np.asarray(r.min_gap)[: grid.size], np.asarray(m.min_gap)
    assert abs(mu_m[0] - mu_s[0]) < 1e-9  # the same dry start (v = 0: no Couette flux)
    diff = np.max(np.abs(mu_m - mu_s)) / np.max(mu_s)
    assert diff > 0.03, diff  # measured 0.109 (80 cells; at t = 15 ms: 0.543 vs 0.473)
    assert float(r.solid_load_ratio[grid.size - 1]) < 1e-3  # full film at the end of the window
    thinner = (g_s[-1] - g_m[-1]) / g_s[-1]
    assert 0.003 < thinner < 0.05, thinner  # measured 0.016 (7.88 vs 7.76 µm)


@pytest.mark.slow
def test_fig9_spatial_convergence_default_grid_vs_twice_the_cells():
    """Fig. 9 (h_rms = 1 µm, two periods): μ(t) on the default grid (``ej.Numerics()``) and on twice the cells,
    on the same time nodes and the same length scale, differ by < 1 % of max|μ| (max norm)."""
    from ehl_jax import transient_presets as tp

    p = tp.get("fig9-sinus-1um")
    base = ej.Numerics()
    r1 = transient(p.load_case(), p.kinematics, p.t_end, numerics=base, error_check=False)
    r2 = transient(p.load_case(), p.kinematics, p.t_end, numerics=base.refined(2), time_grid=r1.time_grid,
                   length_scale=r1.ell, error_check=False)
    mu1, mu2 = np.asarray(r1.mu), np.asarray(r2.mu)
    change = np.max(np.abs(mu1 - mu2)) / np.max(np.abs(mu2))
    assert change < 1e-2, change  # measured 0.26 % (320 vs 640 cells), 0.43 % (256 vs 512); at the start-up spike


# -- seed Figs. 10-12: accelerate-decelerate on the IFAS presets (percolated contact centre) ---------------------------
_IFAS_RUNS: dict = {}


def _ifas(case_name, a):
    """0 → 1 m/s → 0 at ±a from the rough-Hertz state on the coarse grid (cached across the tests)."""
    key = (case_name, a)
    if key not in _IFAS_RUNS:
        _IFAS_RUNS[key] = transient(ej.Case.preset(case_name), AccelDecel(a, 1.0), 2.0 / a, numerics=NUM,
                                    error_check=False)
    return _IFAS_RUNS[key]


QS = 1e-4  # quasi-steady acceleration (m/s²): the slow-limit reference on the same fixed transient grid


def _branches(r):
    """(v, μ, μ_contact, min gap) on the accelerating and on the decelerating branch, both in increasing v."""
    v, mu, mc, g = (np.asarray(a, dtype=float) for a in (r.speed, r.mu, r.mu_contact, r.min_gap))
    k = int(np.argmax(v))
    up = tuple(a[1 : k + 1] for a in (v, mu, mc, g))
    dn = tuple(a[k:][::-1] for a in (v, mu, mc, g))
    return up, dn


def _at(branch, v, which=1):
    return float(np.interp(v, branch[0], branch[which]))


def _v_off(r):
    """End of the boundary plateau on acceleration: the first speed with μ below half its value at 1 mm/s."""
    (v, mu, _, _), _ = _branches(r)
    return float(v[np.argmax(mu < 0.5 * np.interp(1e-3, v, mu))])


def test_upwind2_face_values_stay_positive():
    """The second-order upwind face value of S (a transported film thickness, ≥ 0) is the plain linear
    extrapolation S_c + d while d ≥ −S_c/2, C¹-joined below to a decay that never goes under −ε/2 (ε = 1e-6 ū):
    no Couette flow is drawn out of a closed (percolated, S = 0) cell."""
    from ehl_jax.line_contact.reynolds import _positive_face

    g = jnp.asarray(1e-6)
    sc = jnp.asarray([1e-6, 1e-7, 1e-12, 0.0, -1e-13])
    for d in (0.3, -0.2, -0.49, -0.6, -2.0, -1e3):
        dd = d * jnp.maximum(jnp.abs(sc), 1e-12)
        f = _positive_face(sc, dd, g)
        assert np.all(np.asarray(f) >= -0.5e-12 - 1e-13 * (np.asarray(sc) < 0)), (d, f)
        if d >= -0.49:
            np.testing.assert_allclose(np.asarray(f)[:2], np.asarray(sc + dd)[:2], rtol=1e-12)
        for grad in jax.grad(lambda a, b: jnp.sum(_positive_face(a, b, g)), argnums=(0, 1))(sc, dd):
            assert np.all(np.isfinite(np.asarray(grad)))
    # C¹ at the switch d = −S_c/2
    lo, hi = (jax.grad(_positive_face, argnums=1)(1.0, -0.5 + e, 1.0) for e in (-1e-7, 1e-7))
    assert abs(float(lo) - float(hi)) < 1e-5


@pytest.mark.slow  # its own compiled march (~1 min); the slow Fig. 10–11 tests below run this preset in depth
def test_ifas_accelerate_decelerate_converges():
    """Seed Fig. 10, a = 0.5 m/s² (IFAS, R = 2.5 mm, printed spectrum): the percolated contact (ū ~ 1e-60 m at the
    centre) is invaded by the squeezed-in fluid and the run goes through — it used to stop with ConvergenceError at
    v ≈ 0.18 m/s (negative upwind2 face flux at the inlet edge of the closed zone; fixed step repairs too coarse).
    Boundary plateau μ ≈ τ1·2a/w ≈ 20 first, full film at 1 m/s, fluid trapped at rest at the end."""
    r = _ifas("ifas-R2.5mm-sf10", 0.5)
    h = float(ej.Case.preset("ifas-R2.5mm-sf10").h_rms)
    mu, g = np.asarray(r.mu), np.asarray(r.min_gap)
    assert np.all(np.isfinite(mu)) and np.all(np.isfinite(g))
    assert r.t[-1] == pytest.approx(4.0)
    up, dn = _branches(r)
    assert 15 < _at(up, 1e-3) < 25
    assert float(g[0]) < 1e-3 * h and float(np.max(g)) > 2 * h and float(g[-1]) > 0.05 * h
    assert _at(dn, 0.01) < 0.2 * _at(up, 0.01)  # squeeze-out: lower friction on deceleration


@pytest.mark.slow
def test_fig10_11_squeeze_in_extends_the_boundary_plateau():
    """Seed Figs. 10–11: from the rough-Hertz start every run follows the (quasi-)steady curve at first; squeeze-in
    then extends the boundary plateau to higher speed — more for larger acceleration, and (relative to the steady
    curve) more for R = 2.5 cm than for R = 2.5 mm — with a matching plateau of the minimum gap (full contact)."""
    ext = {}
    for case_name in ("ifas-R2.5mm-sf10", "ifas-R2.5cm-sf10"):
        h = float(ej.Case.preset(case_name).h_rms)
        offs = [_v_off(_ifas(case_name, a)) for a in (QS, 0.1, 0.5)]
        assert offs[0] < offs[1] < offs[2], (case_name, offs)
        ext[case_name] = offs[2] / offs[0]
        for a in (QS, 0.5):
            r = _ifas(case_name, a)
            up, _ = _branches(r)
            start = _at(up, 1e-3)
            assert abs(_at(_branches(_ifas(case_name, QS))[0], 1e-3) - start) < 0.05 * start  # same start
            plateau = up[0] < 0.5 * _v_off(r)
            assert np.all(up[3][plateau] < 1e-3 * h)  # the min-gap plateau: full contact while μ is on its plateau
    # measured on 80 cells (a = 1e-4 / 0.1 / 0.5): R = 2.5 mm 0.041 / 0.094 / 0.134 m/s (x 3.3), R = 2.5 cm
    # 0.0075 / 0.048 / 0.092 m/s (x 12); on 320 cells R = 2.5 mm 0.0063 / - / 0.085 (x 13), 2.5 cm 0.0032 / - / 0.089
    # (x 27): the quasi-steady plateau end moves down with the grid (the front invades cell by cell)
    assert ext["ifas-R2.5cm-sf10"] > ext["ifas-R2.5mm-sf10"] > 2.0, ext


@pytest.mark.slow
def test_fig10_11_squeeze_out_gives_a_min_gap_plateau_and_lower_friction():
    """Seed Figs. 10–11 on deceleration: the fluid squeezed in is squeezed out slowly — a plateau of the minimum
    gap (almost flat between 30 and 10 mm/s) far above the quasi-steady run, lower friction than on acceleration and
    than the quasi-steady run, fluid still trapped at rest at the end; the effect is stronger for R = 2.5 cm."""
    low = {}
    for case_name in ("ifas-R2.5mm-sf10", "ifas-R2.5cm-sf10"):
        h = float(ej.Case.preset(case_name).h_rms)
        up, dn = _branches(_ifas(case_name, 0.5))
        _, qs_dn = _branches(_ifas(case_name, QS))
        g10, g30 = _at(dn, 0.01, 3), _at(dn, 0.03, 3)
        assert 0.5 < g10 / g30 <= 1.05, (g10, g30)  # plateau of min gap
        assert g10 > 3 * _at(qs_dn, 0.01, 3), (g10, _at(qs_dn, 0.01, 3))
        assert _at(dn, 0.01) < 0.2 * _at(up, 0.01)
        assert _at(dn, 0.01) < 0.5 * _at(qs_dn, 0.01)
        r = _ifas(case_name, 0.5)
        assert float(r.min_gap[0]) < 1e-3 * h and float(r.min_gap[-1]) > 0.05 * h  # trapped fluid at rest
        low[case_name] = _at(dn, 0.01) / _at(up, 0.01)
    assert low["ifas-R2.5cm-sf10"] < low["ifas-R2.5mm-sf10"], low


@pytest.mark.slow
def test_fig12_boundary_stress_scales_the_plateau_only():
    """Seed Fig. 12 (σ_f = 1 vs 10 MPa). What this model gives with the printed IFAS spectrum: σ_f enters only the
    contact shear stress, so the film history is the same and μ(1 MPa) = μ_fluid + μ_contact(10 MPa)/10 at every
    state — the plateau is ten times lower, the squeeze-in/out hysteresis unchanged. The seed's *peak* replacing the
    plateau is NOT reproduced: the contact centre is percolated (A/A0 → 1, ū ~ 1e-60 m), so there are no
    nanometre films to shear while the plateau lasts; a 5–70 % bump at the plateau end seen on 80 cells disappears
    on 160 cells (it is the fluid front crossing single cells)."""
    r10 = _ifas("ifas-R2.5mm-sf10", 0.5)
    c1 = ej.Case.preset("ifas-R2.5mm-sf1").replace(name="")
    tab = ej.tables(c1).tab
    ell = _grid._f64(r10.ell)
    for k in np.unique(np.linspace(0, r10.t.size - 1, 9).astype(int)):
        sc = _scheme._point(c1, tab, ell, r10.states[k], jnp.asarray(r10.speed[k]), NUM)[0]
        expect = float(r10.mu_fluid[k]) + 0.1 * float(r10.mu_contact[k])
        assert float(sc["mu"]) == pytest.approx(expect, rel=1e-9, abs=1e-12)
    (v, mu, mc, _), _ = _branches(r10)
    plateau10 = np.interp(1e-3, v, mu)
    plateau1 = np.interp(1e-3, v, (mu - mc) + 0.1 * mc)
    assert plateau1 == pytest.approx(0.1 * plateau10, rel=0.01)
    assert plateau10 > 15  # τ1·(contact width)/w with A/A0 ≈ 1 over ≈ 2a: the printed q0 makes the centre percolated


# -- initial states, chaining --------------------------------------------------------------------------------------------
def test_steady_state_stays_steady_and_runs_chain(sinus_run):
    v = 0.05
    s = ej.steady(DEFAULT, v, numerics=NUM)
    r = transient(DEFAULT, Piecewise([0.0], [v]), 0.05, initial=s, numerics=NUM, error_check=False)
    np.testing.assert_allclose(np.asarray(r.mu), float(s.mu), rtol=5e-3)
    np.testing.assert_allclose(np.asarray(r.min_gap), float(s.min_gap), rtol=5e-3)
    # chaining: the next run starts exactly where the last one ended
    c = transient(DEFAULT, Sinus(1.0, 1.0, phase=2 * math.pi * 0.7), 0.02, initial=sinus_run, numerics=NUM,
                  error_check=False)
    np.testing.assert_allclose(np.asarray(c.states[0]), np.asarray(sinus_run.final.state))
    assert c.speed[0] == pytest.approx(sinus_run.speed[-1])
    assert float(c.mu[1]) == pytest.approx(float(sinus_run.mu[-1]), rel=0.05)


def test_result_contents(sinus_run):
    r = sinus_run
    n = r.t.size
    for k in ("speed", "mu", "mu_contact", "mu_fluid", "solid_load_ratio", "contact_area_ratio", "min_gap",
              "central_gap", "u0"):
        a = np.asarray(getattr(r, k))
        assert a.shape == (n,) and np.all(np.isfinite(a)), k
    np.testing.assert_allclose(np.asarray(r.mu_contact) + np.asarray(r.mu_fluid), np.asarray(r.mu), atol=1e-12)
    assert r.iterations[0] == 0 and np.all(r.iterations[1:] >= 0) and r.newton_iterations > 0
    np.testing.assert_array_equal(r.time_grid, r.t)
    assert np.all(r.residual[1:] <= NUM.tol)
    assert float(r.solid_load_ratio[0]) == pytest.approx(1.0, abs=1e-3)  # rough-Hertz start: all load on contact


# -- gradients -------------------------------------------------------------------------------------------------------
def test_gradient_of_mean_friction_matches_finite_differences():
    kin = Sinus(1.0, 1.0)
    r0 = transient(DEFAULT, kin, 0.02, numerics=NUM, error_check=False)
    grid, ell = r0.time_grid, r0.ell

    def mean_mu(case):
        r = transient(case, kin, 0.02, numerics=NUM, time_grid=grid, length_scale=ell, error_check=False)
        return jnp.mean(r.mu)

    names = ("tau_contact", "viscosity", "h_rms")
    val, g = ej.value_and_grad(mean_mu, DEFAULT, names)
    assert float(val) == pytest.approx(float(np.mean(np.asarray(r0.mu))), rel=1e-10)
    for k in names:
        x = float(getattr(DEFAULT, k))
        hi = float(mean_mu(DEFAULT.replace(**{k: x * (1 + 1e-4)})))
        lo = float(mean_mu(DEFAULT.replace(**{k: x * (1 - 1e-4)})))
        fd = (hi - lo) / (2e-4 * x)
        assert float(g[k]) == pytest.approx(fd, rel=1e-4), (k, float(g[k]), fd)


# -- command line ----------------------------------------------------------------------------------------------------
def test_cli_transient_writes_csv_fields_case_and_figure(tmp_path, capsys):
    out = tmp_path / "run"
    code = cli.main(["-q", "transient", "default", "--out", str(out), "--kinematics",
                     "sinus:amplitude=0.2,frequency=50", "--t-end", "0.02", "--cells", "80"])
    assert code == 0, capsys.readouterr().err
    header = (out / "transient.csv").read_text().splitlines()[0]
    assert header == "time_s,speed_m_s,mu,mu_contact,mu_fluid,solid_load_ratio,contact_area_ratio,min_gap_m"
    _, data = io.read_csv(out / "transient.csv")
    assert data.shape[0] > 5 and np.all(np.isfinite(data))
    with np.load(out / "fields.npz") as f:
        assert f["gap"].shape == (f["snapshot_t"].size, 80) and f["x"].shape == (80,)
    assert (out / "transient.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    # one full period of a sinus: also the stroke-angle figure (the seed's rig plots)
    assert (out / "transient_angle.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert (out / "case.json").is_file()


def test_cli_transient_without_t_end_runs_to_the_natural_end(tmp_path, capsys):
    """Without ``--t-end`` a sinus runs two periods, an accelerate–decelerate run until it is back at rest
    (2 v_max/a), a multi-ramp to the end of its second ramp (t3 + t0), and the message says so; a constant speed
    has no natural end and the error says what to give (no "None" in any message). The sinus run writes a CSV
    without negative zeros."""
    resolve = cli.resolve_transient
    for spec, t_end, words in (("sinus:amplitude=0.2,frequency=100", 0.02, "two periods"),
                               ("acceldecel:acceleration=1,v_max=0.5", 1.0, "back at rest"),
                               ("multiramp:v_max=1,t0=0.1,t1=2.1,t2=2.1,t3=12.1", 12.2, "second ramp")):
        _, _, te, _, note = resolve("default", spec, None)
        assert te == pytest.approx(t_end, rel=1e-12) and words in note, (spec, te, note)
    assert resolve("default", "sinus:amplitude=1", 0.5)[2:] == (0.5, None, None)
    _, kin, te, preset, note = resolve("fig9-sinus-1um", "sinus:amplitude=1,frequency=4", None)
    assert te == pytest.approx(0.5) and "two periods" in note  # a preset with other kinematics: their natural end
    assert cli.main(["transient", "default", "--out", str(tmp_path / "c"), "--kinematics", "constant:speed=0.1"]) == 2
    err = capsys.readouterr().err
    assert "--t-end" in err and "None" not in err and "no natural end" in err

    out = tmp_path / "run"
    assert cli.main(["transient", "default", "--out", str(out), "--kinematics", "sinus:amplitude=0.2,frequency=100",
                     "--cells", "80"]) == 0
    err = capsys.readouterr().err
    assert "t_end = 0.02 s: two periods" in err and "None" not in err
    text = (out / "transient.csv").read_text()
    assert "-0," not in text and not any(cell == "-0" for ln in text.splitlines() for cell in ln.split(","))
    _, data = io.read_csv(out / "transient.csv")
    assert data[-1, 0] == pytest.approx(0.02, rel=1e-9)


def test_cli_transient_bad_input(tmp_path, capsys):
    assert cli.main(["transient", "default", "--out", str(tmp_path), "--kinematics", "wobble:x=1",
                     "--t-end", "1"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "kinematics" in err[0]
    assert cli.main(["transient", "default", "--out", str(tmp_path), "--kinematics", "sinus:amplitude=1",
                     "--t-end", "-1"]) == 2
    assert "t-end" in capsys.readouterr().err
    assert cli.main(["transient", "default", "--out", str(tmp_path)]) == 2
    assert "--kinematics" in capsys.readouterr().err


# -- methods, failure path ----------------------------------------------------------------------------------------
def test_euler_and_bdf2_agree_with_crank_nicolson():
    kin = Sinus(1.0, 1.0)
    cn = transient(DEFAULT, kin, 0.04, numerics=NUM, error_check=False)
    ref = np.asarray(cn.mu)
    scale = np.max(np.abs(ref))
    for method, tol in (("bdf2", 0.02), ("euler", 0.1)):
        r = transient(DEFAULT, kin, 0.04, numerics=NUM, method=method, time_grid=cn.time_grid, error_check=False)
        assert np.max(np.abs(np.asarray(r.mu) - ref)) / scale < tol, method
        if method == "bdf2":
            assert np.any(np.isnan(r.theta[2:]))  # BDF2 steps (θ is NaN) after the Euler start-up step
    th = transient(DEFAULT, kin, 0.01, numerics=NUM, theta=0.6, error_check=False).theta
    assert set(np.unique(th[1:])) <= {0.6, 1.0} and np.any(th == 0.6)


def test_graph_engine_matches_python_engine():
    """Seed Fig. 9 (h_rms = 1 µm) from the rough-Hertz start through the first speed maximum: both engines take
    their own steps; each estimates its time error at a few 0.1 % of max μ, and they agree to within that."""
    T = 0.3
    py = transient(DEFAULT, Sinus(1.0, 1.0), T, numerics=NUM, engine="python")
    gr = transient(DEFAULT, Sinus(1.0, 1.0), T, numerics=NUM, engine="graph")
    assert py.time_error < 5e-3 and gr.time_error < 5e-3, (py.time_error, gr.time_error)
    scale = float(np.max(np.abs(np.asarray(py.mu))))
    assert float(np.trapezoid(np.asarray(gr.mu), gr.t)) == pytest.approx(float(np.trapezoid(np.asarray(py.mu), py.t)), rel=1e-3)
    assert float(np.max(gr.mu)) == pytest.approx(scale, rel=5e-3)  # the start-up spike
    assert abs(float(gr.mu[-1]) - float(py.mu[-1])) < 5e-3 * scale
    assert float(np.min(gr.min_gap)) == pytest.approx(float(np.min(py.min_gap)), rel=1e-2)
    assert gr.t[0] == 0.0 and gr.t[-1] == T and np.all(np.diff(gr.t) > 0)
    assert np.all(np.asarray(gr.residual[1:]) <= NUM.tol) and gr.iterations[0] == 0
    assert gr.n_points == gr.t.size and 0.5 < gr.steps / py.steps < 2.0


def test_a_run_the_compiled_march_cannot_finish_goes_to_the_python_engine(monkeypatch):
    """With the engine left to choose, a compiled march that stops (status step_failed, also after its BDF2
    fallback) hands the run to the Python engine (its own step control and repairs): the answer is the Python
    engine's; if that fails too, the error reports both. The march's failure is simulated (its status)."""
    import types

    from ehl_jax.errors import ConvergenceError
    from ehl_jax.solvers.transient import _graph

    def fails(*a, **k):
        err = ConvergenceError("transient step did not converge at t = 0.1 s (simulated)", time=0.1, speed=0.5)
        return types.SimpleNamespace(result=ej.RESULTS.step_failed, failure=err, message=str(err))

    monkeypatch.setattr(_graph, "transient_graph", fails)
    T = 0.05
    auto = transient(DEFAULT, Sinus(1.0, 1.0), T, numerics=NUM, error_check=False)
    py = transient(DEFAULT, Sinus(1.0, 1.0), T, numerics=NUM, error_check=False, engine="python")
    np.testing.assert_array_equal(np.asarray(auto.mu), np.asarray(py.mu))
    with pytest.raises(ConvergenceError, match="simulated"):  # asked for by name: no second engine
        transient(DEFAULT, Sinus(1.0, 1.0), T, numerics=NUM, engine="graph")
    def python_fails(self, *a, **k):
        raise ConvergenceError("transient step did not converge at t = 0.2 s (simulated too)", time=0.2)

    monkeypatch.setattr(_driver._Runner, "march", python_fails)
    with pytest.raises(ConvergenceError) as e:
        transient(DEFAULT, Sinus(1.0, 1.0), T, numerics=NUM, error_check=False)
    assert "[the compiled march]" in str(e.value) and "[the Python engine, tried next]" in str(e.value)
    assert e.value.info["time"] == 0.1 and "python_engine" in e.value.info
    # throw=False on the Python engine: the accepted steps (none here) and the status, not the error
    part = transient(DEFAULT, Sinus(1.0, 1.0), T, numerics=NUM, error_check=False, engine="python", throw=False)
    assert part.result == ej.RESULTS.step_failed and "simulated too" in part.message
    assert part.t.tolist() == [0.0] and np.all(np.isfinite(np.asarray(part.mu)))


@pytest.mark.slow  # the Python engine's repair path (the default engine's: test_transient_graph.py)
def test_failed_step_is_repaired_or_reported(monkeypatch):
    """A step whose Newton solve fails is re-solved with sub-steps; if those fail, ConvergenceError names the time,
    the speed and the residuals (never NaN output). Newton failure is simulated above a speed."""
    real = _scheme._chunk

    def failing(limit):
        def chunk(case, tab, ell, carry, xs, num):
            c_out, (ys, st, res, sc, gs, os_) = real(case, tab, ell, carry, xs, num)
            bad = (xs["v"] > limit) & (xs["active"] > 0.5)
            first = jnp.argmax(bad)
            if bool(jnp.any(bad)):
                st = st.at[first:, 0].set(0.0)
                c_out = tuple(jnp.asarray(a) for a in _carry_before(carry, ys, gs, os_, int(first)))
            return c_out, (ys, st, res, sc, gs, os_)
        return chunk

    def _carry_before(carry, ys, gs, os_, k):
        return _driver._Runner.carry_at(carry, (ys, None, None, None, gs, os_), k)

    monkeypatch.setattr(_driver, "_chunk_fn", lambda tree: failing(0.05))
    with pytest.raises(ej.ConvergenceError) as e:
        transient(DEFAULT, Sinus(1.0, 1.0), 0.02, numerics=NUM, error_check=False, adapt=False, engine="python")
    msg = str(e.value)
    assert "t = " in msg and "v = " in msg and "sub-steps" in msg
    assert e.value.info["speed"] > 0.05 and 0 < e.value.info["time"] < 0.02 and len(e.value.info["residuals"]) == 3

    # a failure that sub-steps cure: only steps longer than 0.2 ms "fail"
    def failing_long(case, tab, ell, carry, xs, num):
        c_out, (ys, st, res, sc, gs, os_) = real(case, tab, ell, carry, xs, num)
        bad = (xs["dt_eff"] > 2e-4) & (xs["active"] > 0.5) & (xs["v"] > 0.05)
        if bool(jnp.any(bad)):
            first = int(jnp.argmax(bad))
            st = st.at[first:, 0].set(0.0)
            c_out = tuple(jnp.asarray(a) for a in _carry_before(carry, ys, gs, os_, first))
        return c_out, (ys, st, res, sc, gs, os_)

    monkeypatch.setattr(_driver, "_chunk_fn", lambda tree: failing_long)
    r = transient(DEFAULT, Sinus(1.0, 1.0), 0.02, numerics=NUM, error_check=False, adapt=False, engine="python")
    assert r.repaired_steps > 0 and np.all(np.isfinite(np.asarray(r.mu)))
    assert np.all(np.diff(r.time_grid) > 0) and np.any(r.substeps > 1)
