"""Steady solver (issue 3): limits against closed forms / independent references, conservation, grid
convergence, the seed's §3.1 findings and implicit-diff gradients vs finite differences.

Speed convention: the cylinder is still and the flat slides at v, so the entrainment (mean) speed of the
lubrication literature is u_m = v/2; the references in ehl_jax.reference take v and convert (E' = 2E*).
"""

import dataclasses

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from _shared import stribeck_padded

import ehl_jax as ej
from ehl_jax.line_contact.model import Model
from ehl_jax.line_contact.reynolds import face_fluxes
from ehl_jax.reference import hertz, rigid, soft_ehl
from ehl_jax.tabulate import CaseTables, Tables, table_for
from ehl_jax.tabulate.compute import compute_table

NUM = ej.Numerics()  # the default grid
#: every default-suite Stribeck curve of this module is solved as a path of N_PATH speeds (padded: see _shared),
#: so they share one compiled march on the default grid
N_PATH = 36
DEFAULT = ej.Case.preset("default")
SMOOTH_TAU0 = dict(tau_contact=0.0)


def _model(case, result, i, num=NUM):
    return Model.build(CaseTables(table_for(case), dataclasses.replace(case, name="")), float(result.speed[i]), num)


# -- limits ---------------------------------------------------------------------------------------------------
def test_dry_limit_is_hertz():
    """v → 0, small roughness: Hertz line contact (half-width and peak within 2 %)."""
    case = DEFAULT.replace(h_rms=0.02e-6)
    r = stribeck_padded(case, [1e-11], N_PATH)
    x, p = np.asarray(r.x[0]), np.asarray(r.p_cont[0] + r.p_fluid[0])
    dx = np.diff(np.asarray(_model(case, r, 0).grid.faces))
    a, pH = hertz.hertz_half_width(case.radius, case.load, case.e_star), hertz.hertz_peak_pressure(
        case.radius, case.load, case.e_star)
    assert np.sum(p * dx) == pytest.approx(case.load, rel=1e-10)
    assert p.max() == pytest.approx(pH, rel=0.02)
    a_eff = np.sqrt(4 * np.sum(x**2 * p * dx) / np.sum(p * dx))  # Hertz: ∫x²p/∫p = a²/4
    assert a_eff == pytest.approx(a, rel=0.02)
    # the fluid share vanishes with v (a hydrodynamic spike at the inlet edge x ≈ −a, 320 cells: 2.4e-4 of the load at
    # 1e-9 m/s, 5e-6 at 1e-11 m/s)
    assert float(r.solid_load_ratio[0]) == pytest.approx(1.0, abs=1e-4)


RIGID = ej.Case(radius=0.01, load=100.0, youngs_modulus=1e12, poisson_ratio=0.0, viscosity=0.1, tau_contact=0.0,
                h_rms=1e-9)


def test_rigid_smooth_limit_is_martin():
    """Very stiff, negligible roughness: Martin's rigid-isoviscous line contact with the Reynolds (Swift–Stieber)
    outlet — the complementarity cavitation must give it, not half-Sommerfeld (22 % less load)."""
    v = 1.0  # flat speed; u_m = v/2
    r = stribeck_padded(RIGID, np.geomspace(1e-3, v, 6), N_PATH)
    h0 = float(r.min_gap[-1])
    x_in = float(_model(RIGID, r, -1).grid.faces[0])
    h_fin = rigid.rigid_min_film(RIGID.radius, RIGID.load, RIGID.viscosity, v, bc="reynolds", x_in=x_in)
    h_inf = rigid.rigid_min_film(RIGID.radius, RIGID.load, RIGID.viscosity, v, bc="reynolds")
    h_hs = rigid.rigid_min_film(RIGID.radius, RIGID.load, RIGID.viscosity, v, bc="half-sommerfeld", x_in=x_in)
    assert h0 == pytest.approx(h_fin, rel=5e-3)  # same (finite) inlet: discretisation error only
    assert h0 == pytest.approx(h_inf, rel=2e-2)  # fully flooded idealisation
    assert abs(h0 / h_hs - 1) > 0.1  # clearly not half-Sommerfeld
    # load capacity at the converged film: Reynolds-BC reference load equals the imposed load
    w_ref = rigid.rigid_load(h0, RIGID.radius, RIGID.viscosity, v, bc="reynolds", x_in=x_in)
    assert w_ref == pytest.approx(RIGID.load, rel=5e-3)


@pytest.mark.slow
def test_soft_smooth_full_film_isoviscous_elastic():
    """Soft, smooth, full film: film thickness against the independent smooth soft-EHL solution of
    ehl_jax.reference.soft_ehl (and Hamrock's IE minimum-film formula), and its speed and load exponents."""
    # h_rms = 0.1 µm: the films compared (2–4 µm) are 20–40 h_rms, where the flow factors differ from 1 by
    # < 0.5 % (φ_p ≈ 1 − 1.9 (h/ū)²); the contact law of much smoother surfaces is too stiff for the low-speed
    # continuation (see the closing note)
    case = DEFAULT.replace(h_rms=0.1e-6, **SMOOTH_TAU0)
    speeds = np.array([4e-2, 6e-2, 9e-2, 1.35e-1])
    path = np.geomspace(1e-7, 3e-2, 20)
    r = ej.stribeck(case, np.concatenate([path, speeds]))
    hmin, hc = np.asarray(r.min_gap)[-4:], np.asarray(r.central_gap)[-4:]
    ref = [soft_ehl.film_thickness_reference(case.radius, case.load, case.e_star, case.viscosity, v) for v in speeds]
    ref_c = np.array([f["h_c"] for f in ref])
    ref_m = np.array([f["h_min"] for f in ref])
    np.testing.assert_allclose(hc, ref_c, rtol=0.02)
    np.testing.assert_allclose(hmin, ref_m, rtol=0.02)
    # speed exponent (IE regime: 0.6, slowly approached): the same local exponent as the reference
    k = np.polyfit(np.log(speeds), np.log(hmin), 1)[0]
    k_ref = np.polyfit(np.log(speeds), np.log(ref_m), 1)[0]
    assert k == pytest.approx(k_ref, abs=0.02) and 0.55 < k < 0.7
    # Hamrock's IE formula (3.01, verified to 0.2 % against the reference's asymptote) at the smallest speed
    h_ie = soft_ehl.hamrock_ie_min_film(case.radius, case.load, case.e_star, case.viscosity, speeds[0])
    assert hmin[0] == pytest.approx(h_ie, rel=0.1)  # the IE asymptote is approached slowly (±10 %)
    # load exponent: W^-0.2 at fixed speed
    r2 = ej.stribeck(case.replace(load=200.0), np.concatenate([path, speeds[:1]]))
    kw = np.log(float(r2.min_gap[-1]) / hmin[0]) / np.log(2.0)
    ref2 = soft_ehl.film_thickness_reference(case.radius, 200.0, case.e_star, case.viscosity, speeds[0])["h_min"]
    assert kw == pytest.approx(np.log(ref2 / ref_m[0]) / np.log(2.0), abs=0.02)


# -- conservation --------------------------------------------------------------------------------------------
def test_load_balance_and_flux_continuity():
    speeds = np.geomspace(1e-4, 3.0, 10)
    r = stribeck_padded(DEFAULT, speeds, N_PATH)
    for i in (6, 9):  # hydrodynamic films
        m = _model(DEFAULT, r, i)
        F = m.fields(jnp.asarray(r.states[i]))
        p0 = F["p_cont"] + F["p_fluid"]
        assert float(jnp.sum(p0 * m.grid.dx)) == pytest.approx(DEFAULT.load, rel=1e-11)
        J, _ = face_fluxes(F["p_fluid"], F["gap"], F["S"], F["K"], speeds[i], m.grid, DEFAULT.viscosity,
                           NUM.couette)
        J = np.asarray(J)
        couette = speeds[i] * float(r.central_gap[i]) / 2
        pf = np.asarray(F["p_fluid"]) / float(m.p_ref)
        # pressurised cells: zero net outflow, up to the FB smoothing (P·R = ε²) and the round-off of face fluxes
        # whose Poiseuille and Couette parts are each up to ~1e3× the net Couette flux (measured: 5e-9)
        wet = pf > 1e-3
        net = np.diff(J)[wet]
        assert np.max(np.abs(net)) < 1e-7 * couette
        # cavitated cells only lose fluid (complementarity orientation)
        assert np.all(np.diff(J)[~wet] > -1e-8 * couette)


# -- grid convergence ----------------------------------------------------------------------------------------
@pytest.mark.slow
@pytest.mark.parametrize("preset", ["default", "seed-3um"])
def test_grid_convergence_default_to_twice_the_nodes(preset):
    """Measured (60 speeds 1e-7…10 m/s, 320 → 640 cells): default μ 0.35 %, min gap 0.18 %, solid load 0.39 %
    (mixed regime, 0.01 m/s); seed-3um ≤ 0.22 %. At 256 → 512 cells it was 0.59 / 0.41 / 0.69 % (second order:
    512 → 1024 gives 0.13 %)."""
    case = ej.Case.preset(preset)
    speeds = np.geomspace(1e-7, 10, 30)
    a = ej.stribeck(case, speeds)
    b = ej.stribeck(case, speeds, numerics=NUM.refined(2))
    for key in ("mu", "min_gap", "solid_load_ratio"):
        x, y = np.asarray(getattr(a, key)), np.asarray(getattr(b, key))
        relevant = np.abs(x) > 1e-3 * np.abs(x).max()
        change = np.abs(y / x - 1)[relevant]
        print(preset, key, f"max relative change {NUM.n_cells} → {2 * NUM.n_cells} cells: {100 * change.max():.3f} %")
        assert np.max(change) < 5e-3, key


# -- the seed's §3.1 -----------------------------------------------------------------------------------------
def _unit_phi_f_tables(case):
    t = compute_table(case.spectrum(), case.gamma)
    t = dict(t, phi_f=np.ones_like(t["phi_f"]))
    return Tables.from_arrays(t)


def test_seed_stribeck_findings():
    speeds = np.geomspace(1e-7, 10, N_PATH)
    r1 = ej.stribeck(ej.Case.preset("default"), speeds)
    c3 = ej.Case.preset("seed-3um")
    r3 = ej.stribeck(c3, speeds)
    mu3, sl1, sl3 = (np.asarray(a) for a in (r3.mu, r1.solid_load_ratio, r3.solid_load_ratio))
    plateau = mu3[0]

    def peaks(mu):  # interior local maxima above the boundary plateau by > 5 %
        i = np.flatnonzero((mu[1:-1] > mu[:-2]) & (mu[1:-1] > mu[2:])) + 1
        return i[mu[i] > 1.05 * mu[0]]

    p3 = peaks(mu3)
    assert p3.size == 1 and mu3[p3[0]] > 1.5 * plateau and 1e-3 < speeds[p3[0]] < 1.0  # the mixed-regime peak
    # it is driven by φ_f: with φ_f ≡ 1 there is no such peak (μ rises monotonically into full film)
    rf = ej.stribeck(c3, speeds, tables=_unit_phi_f_tables(c3))
    assert peaks(np.asarray(rf.mu)).size == 0
    # first contact (solid load > 1 %) about a decade higher in speed for 3 µm than for 1 µm
    def onset(sl):  # speed where the solid load ratio falls through 1 % (sl decreases with speed)
        return np.exp(np.interp(np.log(0.01), np.log(np.maximum(sl[::-1], 1e-300)), np.log(speeds[::-1])))

    ratio = onset(sl3) / onset(sl1)
    assert 4 < ratio < 25


# -- gradients -----------------------------------------------------------------------------------------------
@pytest.mark.slow
def test_gradients_match_central_finite_differences():
    speeds = jnp.asarray(np.geomspace(1e-3, 0.3, 6))
    base = DEFAULT
    names = ("tau_contact", "viscosity", "h_rms")

    def total_mu(vals):
        c = base.replace(**{k: v for k, v in zip(names, vals)})
        return jnp.sum(ej.stribeck(c, speeds).mu)

    x0 = jnp.asarray([base.tau_contact, base.viscosity, base.h_rms])
    g = jax.grad(total_mu)(x0)
    for i in range(3):
        eps = float(x0[i]) * 1e-5
        fd = (total_mu(x0.at[i].add(eps)) - total_mu(x0.at[i].add(-eps))) / (2 * eps)
        assert float(g[i]) == pytest.approx(float(fd), rel=1e-4), names[i]


# -- every seed preset over 1e-7 … 10 m/s --------------------------------------------------------------------
@pytest.mark.slow
@pytest.mark.parametrize("preset", ["seed-3um", "fzj", "steel-silica", "ifas-R2.5mm-sf10", "ifas-R2.5cm-sf1",
                                    "steel-silica-3000", "ifas-rig-31N", "ifas-rig-31N-fixed"])
def test_every_preset_converges_from_boundary_to_full_film(preset):
    """No hand tuning: the default numerics converge at every speed (or the call raises ConvergenceError), every
    residual block is within tolerance, and the pressure has vanished at both ends of the domain (fully flooded, the
    domain wide enough also for the stiff steel-on-silica contact whose pressure zone is set by √(2R·h)). The IFAS
    presets (printed spectrum: percolated, closed contact centre) need the pseudo-transient repair: the fluid
    invades the closed zone within about 1 % in speed (R = 2.5 mm near 3.5e-3 m/s), too fast for continuation."""
    case = ej.Case.preset(preset)
    speeds = np.geomspace(1e-7, 10, 25)
    r = ej.stribeck(case, speeds)
    assert np.all(np.asarray(r.residuals) <= NUM.tol)
    for key in ("mu", "min_gap", "solid_load_ratio", "central_gap"):
        assert np.all(np.isfinite(np.asarray(getattr(r, key)))), key
    p = np.asarray(r.p_fluid) + np.asarray(r.p_cont)
    edge = np.maximum(p[:, :3].max(axis=1), p[:, -3:].max(axis=1))
    assert np.all(edge <= 1e-3 * p.max(axis=1))
    sl = np.asarray(r.solid_load_ratio)
    assert sl[0] > 0.99 and sl[-1] < 0.01 * sl[0] + 1e-3  # boundary lubrication → full film


@pytest.mark.slow
def test_coarse_start_only_moves_where_newton_starts():
    """The march starts from the first speed solved on a quarter of the cells and interpolated
    (steady._coarse_start): the full-grid solve from there reaches the same root as from the rough-Hertz guess, in
    fewer iterations (measured at the default 320 cells: 2 against 15; at 160 cells 4 against 8). Slow: it checks
    an internal of the march (one compile of its own); the march's results are checked by every Stribeck test."""
    from ehl_jax.friction import observables
    from ehl_jax.solvers.steady import _coarse_start, solve_state

    num = NUM
    case = DEFAULT.replace(name="")
    tab = table_for(case)
    v = 1e-7
    y_c, ell = _coarse_start(case, tab, jnp.asarray(v), num)
    model = Model.build(CaseTables(tab, case), v, num)
    assert float(ell) == pytest.approx(float(model.grid.ell), rel=1e-14)

    @jax.jit
    def solve(y):
        y, st = solve_state(model, v, y)
        return observables(model, y, v), st

    (o1, s1), (o2, s2) = solve(y_c), solve(model.dry_guess())
    assert bool(s1.converged) and bool(s2.converged)
    assert int(s1.iterations) <= 3 < int(s2.iterations)
    for key in ("mu", "min_gap", "solid_load_ratio", "central_gap"):
        assert float(o1[key]) == pytest.approx(float(o2[key]), rel=1e-7), key
