"""Robustness (issue 13): a user's own contact converges — smooth surfaces, stiff contacts, v = 0, either sign of
the speed, a rigid squeeze after sliding — and a property-based sample of random realistic cases.

Each check compares with something independent: the roughness-independence of a full film (Λ ≫ 1), the Hertz
solution at rest, mirror symmetry in the sign of v, the rigid squeeze-film closed form, load balance and p_fluid ≥ 0.
"""

import math

import numpy as np
import pytest
from hypothesis import HealthCheck, Phase, assume, given, settings
from hypothesis import strategies as st

import ehl_jax as ej
from ehl_jax.friction import fluid_friction_bound
from ehl_jax.line_contact.grid import make_grid
from ehl_jax.reference import hertz
from ehl_jax.solvers.steady import difficulty, full_film_speed

DEFAULT = ej.Case.preset("default")
GLASS = DEFAULT.replace(h_rms=1e-9, name="glass-1nm")


# -- the named cases ----------------------------------------------------------------------------------------------
@pytest.fixture(scope="module")
def glass_curve():
    """The seed's soft cylinder on 1 nm glass, the speeds of a lab Stribeck curve with v = 0 in front."""
    return ej.stribeck(GLASS, np.concatenate([[0.0], np.geomspace(1e-6, 10.0, 15)]))


def test_smooth_soft_cylinder_converges_at_1_and_0p01_m_per_s():
    """1 nm roughness: a full film (ū/h_rms ≈ 10³–10⁴) hardly depends on the roughness, so h_min and μ equal those
    of a 30 nm surface (which the continuation from the dry state always reached) up to the 30 nm surface's own
    flow-factor correction, φ_p − 1 ≈ −1.9 (h_rms/ū)²: 0.15 % in the film at 0.01 m/s (ū/h_rms ≈ 28), 4e-6 at
    1 m/s."""
    for v, rel in ((1.0, 1e-4), (0.01, 3e-3)):
        s = ej.steady(GLASS, v)
        ref = ej.stribeck(DEFAULT.replace(h_rms=30e-9), np.geomspace(1e-3, v, 8) if v > 1e-3 else [v])[-1]
        assert float(s.min_gap) == pytest.approx(float(ref.min_gap), rel=rel), v
        assert float(s.mu) == pytest.approx(float(ref.mu), rel=rel), v
        assert float(s.solid_load_ratio) < 1e-6
    assert float(ej.steady(GLASS, 1.0).min_gap) == pytest.approx(15.92e-6, rel=2e-3)  # the 30 nm value


def test_steady_at_rest_is_the_dry_hertz_contact():
    """v = 0: all load on the asperities, no friction force from the fluid, Hertz pressure (smooth 20 nm)."""
    case = DEFAULT.replace(h_rms=20e-9)
    s = ej.steady(case, 0.0)
    assert float(s.solid_load_ratio) == pytest.approx(1.0, abs=1e-5)  # the NCP smoothing p·R = ε² leaves ~1e-7
    assert np.all(np.asarray(s.p_fluid) <= 1e-6 * case.hertz_pressure)
    p = np.asarray(s.p_cont)
    assert p.max() == pytest.approx(hertz.hertz_peak_pressure(case.radius, case.load, case.e_star), rel=0.02)
    assert float(s.mu) == 0.0 and math.copysign(1.0, float(s.mu)) == 1.0  # no "-0"
    assert float(s.mu_contact) == 0.0


@pytest.mark.slow
def test_glass_curve_from_rest_to_full_film(glass_curve):
    r = glass_curve
    assert float(r.solid_load_ratio[0]) == pytest.approx(1.0, abs=1e-5)  # v = 0: dry
    assert float(r.solid_load_ratio[-1]) < 1e-6  # 10 m/s: full film
    for name in ("mu", "min_gap", "solid_load_ratio", "gap", "p_fluid", "p_cont"):
        assert np.all(np.isfinite(np.asarray(getattr(r, name)))), name
    _check_balance(GLASS, r, ej.Numerics())
    # full film: the film grows with speed, with an exponent between the soft (isoviscous-elastic, 0.6) and the
    # rigid (Martin, 1) limits; between 1 and 10 m/s the film (16–106 µm) approaches the rigid one
    hm = np.asarray(r.min_gap)
    assert 0.6 < math.log(hm[-1] / hm[-3]) / math.log(r.speed[-1] / r.speed[-3]) <= 1.0


def test_either_sign_of_the_speed_is_a_mirror_image():
    """The line contact is symmetric: v → −v mirrors the fields in x and keeps μ, h_min and the loads."""
    case = DEFAULT.replace(h_rms=0.3e-6)
    for v in (2e-3,):  # the mixed regime: contact and film both carry load
        a, b = ej.steady(case, v), ej.steady(case, -v)
        for k in ("mu", "min_gap", "solid_load_ratio", "central_gap"):
            assert float(getattr(b, k)) == pytest.approx(float(getattr(a, k)), rel=1e-6), (v, k)
        np.testing.assert_allclose(np.asarray(b.gap), np.asarray(a.gap)[::-1], rtol=1e-6)


def test_full_film_speed_inverts_the_film_estimate():
    from ehl_jax.solvers.steady import LAMBDA_TOP, film_estimate

    for case in (DEFAULT, GLASS, DEFAULT.replace(youngs_modulus=210e9, poisson_ratio=0.3, h_rms=3e-9)):
        v = full_film_speed(case)
        assert float(film_estimate(case, v)) == pytest.approx((1 + LAMBDA_TOP) * case.h_rms, rel=1e-9)


def test_difficulty_names_the_regime_and_the_stiff_contact_law():
    regime, why = difficulty(GLASS, 1e-5)  # film estimate ≈ 7 nm = 7 h_rms: full film
    assert regime == "full film"
    assert "h_rms/D" in why and "very stiff" in why and "n_cells" in why
    assert difficulty(GLASS, 0.0)[0] == "dry start"
    assert difficulty(DEFAULT, 10.0)[0] == "full film"
    assert difficulty(DEFAULT, 1e-7)[0] == "boundary"
    few = DEFAULT.replace(load=0.01, h_rms=5e-6)
    assert "few asperities" in difficulty(few, 1e-3)[1]


def test_a_contact_of_a_few_asperities_converges_with_a_warning():
    few = DEFAULT.replace(load=0.01, h_rms=5e-6)
    with pytest.warns(ej.ValidityWarning, match="few"):
        r = ej.stribeck(few, [1e-4, 1e-2, 1.0])
    assert np.all(np.isfinite(np.asarray(r.mu)))


def test_speeds_above_100_m_per_s_converge_and_say_the_film_is_not_thin():
    """300 m/s on the soft default cylinder converges (all load on the fluid) to a film of 0.7 R: the answer comes
    with a ValidityWarning that names h/R and the speed, since the thin-film model needs h << R (THIN_FILM); an
    ordinary film (1 m/s, h ~ 16 um = 0.004 R) gives no such warning."""
    import warnings

    from ehl_jax.solvers.steady import THIN_FILM

    with pytest.warns(ej.ValidityWarning, match="not thin.*v = 300 m/s"):
        s = ej.steady(DEFAULT, 300.0)
    assert float(s.solid_load_ratio) < 1e-9 and np.isfinite(float(s.mu)) and float(s.min_gap) > 0
    assert float(s.central_gap) > THIN_FILM * DEFAULT.radius
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        ok = ej.steady(DEFAULT, 1.0)
    assert float(ok.central_gap) < THIN_FILM * DEFAULT.radius
    assert not [w for w in caught if "not thin" in str(w.message)]


def test_rigid_squeeze_after_sliding_follows_the_closed_form():
    """A nearly rigid smooth cylinder slides at 2 m/s, then stops: under constant load the film h0(t) obeys
    d(h0^−½)/dt = w/(6√2 π η R^{3/2}) (ehl_jax.reference.squeeze). The transient's grid must carry the sliding
    film's pressure zone (√(2Rh) ≈ 0.4 mm, not the Hertz half-width 0.4 µm). The steady film comes from the
    default grid and the transient runs on 80 cells (the transient modules' grid): a steady state of any grid
    starts a run (measured: slope 0.987 of the closed form on 80 cells, 0.999 on 320)."""
    from ehl_jax.reference.squeeze import squeeze_time_constant_cylinder

    c = ej.Case(radius=5e-3, load=80.0, viscosity=0.05, youngs_modulus=3e12, poisson_ratio=0.3, h_rms=1e-9)
    s = ej.steady(c, 2.0)
    assert float(s.central_gap) == pytest.approx(15.2e-6, rel=0.01)
    r = ej.transient(c, ej.Constant(0.0), 1e-3, initial=s, progress=False, error_check=False,
                     numerics=ej.Numerics(n_cells=80))
    assert r.ell >= 0.5 * math.sqrt(2 * c.radius * float(s.central_gap))
    assert float(r.central_gap[0]) == pytest.approx(float(s.central_gap), rel=1e-3)  # the film carried over
    h = np.asarray(r.central_gap)
    assert h[-1] < 0.5 * h[0]  # the film thins substantially
    slope = np.polyfit(r.t[5:], h[5:] ** -0.5, 1)[0]
    tau = squeeze_time_constant_cylinder(c.load, c.radius, c.viscosity)
    assert slope * tau == pytest.approx(1.0, rel=0.03)


@pytest.mark.slow
def test_smooth_soft_cylinder_transient_from_rest_reaches_the_steady_film():
    """1 nm glass under the default cylinder, sinus 0.5 m/s at 1 Hz from the dry start, default grid: the film
    front invades the closed contact within the first ~30 ms (if Crank–Nicolson cannot repair a step there, the
    run goes on with BDF2, the L-stable fallback, and says so). At the speed maximum (t = 1/4 period, dv/dt = 0)
    the film is quasi-steady: μ and h_min equal the steady solution at 0.5 m/s; no load is left on the asperities."""
    import warnings

    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        r = ej.transient(GLASS, ej.Sinus(amplitude=0.5, frequency=1.0), 0.25, progress=False, error_check=False)
    switched = [w for w in caught if issubclass(w.category, ej.ConvergenceWarning)]
    assert bool(switched) == bool(np.isfinite(r.fallback_time))
    if switched:  # BDF2 (θ NaN) or its implicit-Euler restarts (θ = 1) from the fallback time on
        th = r.theta[r.t > r.fallback_time]
        assert 0 <= r.fallback_time < 0.25 and np.all(np.isnan(th) | (th == 1.0))
    for name in ("mu", "mu_contact", "min_gap", "solid_load_ratio", "central_gap"):
        assert np.all(np.isfinite(np.asarray(getattr(r, name)))), name
    s = ej.steady(GLASS, 0.5)
    assert float(r.solid_load_ratio[-1]) < 1e-6
    assert float(r.mu[-1]) == pytest.approx(float(s.mu), rel=5e-3)
    assert float(r.min_gap[-1]) == pytest.approx(float(s.min_gap), rel=5e-3)


def _closed_zone(h_rms, volume_floor):
    """The dry state of the default cylinder on an h_rms surface (80 cells), its model and the closed cells."""
    import jax.numpy as jnp

    from ehl_jax.line_contact.grid import length_scale
    from ehl_jax.solvers.transient._graph import _dry_state
    from ehl_jax.solvers.transient._scheme import _model
    from ehl_jax.tabulate import table_for

    case = DEFAULT.replace(h_rms=h_rms)
    tab = table_for(case)
    num = ej.Numerics(n_cells=80, volume_floor=volume_floor)
    ell = jnp.asarray(float(length_scale(case, 0.5)))
    y, ok = _dry_state(case, tab, ell, num)
    assert bool(ok)
    model = _model(case, tab, ell, num)
    gap = np.asarray(model.fields(y, friction=False)["gap"])
    return model, y, gap < 1e-3 * h_rms


@pytest.mark.parametrize("volume_floor, computable", [(1e-6, True), (0.0, False)])
def test_reynolds_rows_of_a_closed_soft_contact_are_computable_to_the_tolerance(volume_floor, computable):
    """Inside the closed zone of a 3 nm surface ū falls to 1e-40 m, and every term of a Reynolds row is of that
    size. Measured against a film of ``volume_floor``·h_rms (the default 1e-6), a closed cell's row is computable:
    noise of 1e-13 relative in ln π, far below any accuracy the state has, changes it by < tol/2. Without the
    floor the row is a ratio of round-off-sized numbers and the same noise moves it by more than 100 tol — the
    stalls of the film front invading a closed nm-smooth contact (issue 13)."""
    import jax
    import jax.numpy as jnp

    from ehl_jax.line_contact.model import Transient

    model, y, closed = _closed_zone(3e-9, volume_floor)
    n = model.n
    assert closed.sum() >= 10 and float(np.min(np.asarray(model.ct.gap_of(y[:n])))) < 1e-30
    tr = Transient(gap_prev=model.ct.gap_of(y[:n]), out_prev=jnp.zeros(n), dt=jnp.asarray(1e-6),
                   theta=jnp.asarray(1.0))
    y = y.at[n : 2 * n].set(0.3)  # fluid trapped in the closed zone at 0.3 p_ref
    r0 = np.asarray(model.residual(y, 0.05, tr)[n : 2 * n])
    change = 0.0
    for k in range(4):
        noise = 1.0 + 1e-13 * jax.random.normal(jax.random.PRNGKey(k), (n,))
        r = np.asarray(model.residual(y.at[:n].multiply(noise), 0.05, tr)[n : 2 * n])
        change = max(change, float(np.max(np.abs(r - r0)[closed])))
    tol = model.num.tol
    assert (change < 0.5 * tol) if computable else (change > 100 * tol), change


def test_the_volume_floor_leaves_a_film_unchanged():
    """Where ū ≫ volume_floor·h_rms the floor changes a row by ≤ δh/ū relative (and the solution only at the ε²
    level of the NCP smoothing): steady films with and without it agree to 1e-9."""
    for v in (0.01, 1.0):
        a = ej.steady(DEFAULT, v, numerics=ej.Numerics(n_cells=80))
        b = ej.steady(DEFAULT, v, numerics=ej.Numerics(n_cells=80, volume_floor=0.0))
        for k in ("mu", "min_gap", "solid_load_ratio"):
            assert float(getattr(a, k)) == pytest.approx(float(getattr(b, k)), rel=1e-9, abs=1e-15), (v, k)


# -- a property-based sample ----------------------------------------------------------------------------------------
COARSE = ej.Numerics(n_cells=80)  # the transient, sweep and CLI modules' grid: one compiled march serves them all
SHAPES = [dict(hurst=0.8, q0=1e4, qr=3e5, q1=3e9), dict(hurst=0.8, q0=311.0, qr=311.0, q1=5.9e7)]
SPEEDS = np.concatenate([[0.0], np.geomspace(1e-6, 10.0, 15)])


def _check_balance(case, r, num):
    for i in range(len(r.speed)):
        dx = np.asarray(make_grid(float(r.ell[i]), num).dx)
        p = np.asarray(r.p_cont[i]) + np.asarray(r.p_fluid[i])
        assert float(np.sum(p * dx)) == pytest.approx(float(case.load), rel=1e-6), r.speed[i]
        p_ref = 2 * float(case.load) / (math.pi * float(r.ell[i]))
        assert float(np.min(np.asarray(r.p_fluid[i]))) >= -1e-6 * p_ref, r.speed[i]
        g = make_grid(float(r.ell[i]), num)  # μ_fluid below the model's own bound (φ_f ≤ ū/u_c)
        bound = fluid_friction_bound(case, r.speed[i], g.x, g.dx, r.gap[i], r.p_fluid[i])
        assert abs(float(r.mu_fluid[i])) <= bound, r.speed[i]


# no shrinking: each example is a Stribeck curve (seconds), and a failing example is reported as drawn
@settings(max_examples=3, deadline=None, suppress_health_check=[HealthCheck.too_slow], derandomize=True,
          phases=(Phase.explicit, Phase.reuse, Phase.generate))
@given(
    radius=st.floats(1e-3, 50e-3), load=st.floats(10.0, 3000.0), hard=st.booleans(),
    log_e=st.floats(0.0, 2.0), eta=st.floats(1e-3, 1.0), log_h=st.floats(math.log10(3e-9), math.log10(5e-6)),
    shape=st.sampled_from([0, 1]),
)
def test_random_realistic_cases_converge(radius, load, hard, log_e, eta, log_h, shape):
    E = (1e9 * 210.0 ** (log_e / 2.0)) if hard else 1e6 * 10.0**log_e
    case = ej.Case(radius=radius, load=load, youngs_modulus=E, poisson_ratio=0.3 if hard else 0.5, viscosity=eta,
                   tau_contact=1e6, h_rms=10.0**log_h, **SHAPES[shape])
    # known limit (docs/design_decisions.md, "Reaching a steady state"): some cases below h_rms/D = 1e-4
    # (D = 4w/(π²E*); found: 5.8 nm on a 1 MPa cylinder of R = 47 mm under 1.9 kN/m, D = 0.56 mm) fail in the
    # mixed regime between the fold of the film branch and the contact branch
    D = 4.0 * load / (math.pi**2 * float(case.e_star))
    assume(case.h_rms >= 1e-4 * D)
    import warnings

    with warnings.catch_warnings():
        warnings.simplefilter("ignore", ej.ValidityWarning)
        r = ej.stribeck(case, SPEEDS, numerics=COARSE)
    for name in ("mu", "mu_contact", "mu_fluid", "solid_load_ratio", "min_gap", "gap", "p_fluid", "p_cont"):
        assert np.all(np.isfinite(np.asarray(getattr(r, name)))), name
    _check_balance(case, r, COARSE)
    assert float(r.solid_load_ratio[0]) == pytest.approx(1.0, abs=1e-6)


#: a stiff contact law (IFAS shape, 9 nm on 57 MPa under 39 N/m): the contact closes completely at rest
IFAS_9NM = ej.Case(radius=14.2e-3, load=39.3, youngs_modulus=57.3e6, poisson_ratio=0.5, viscosity=1.5e-3,
                   tau_contact=0.47e6, h_rms=9.15e-9, hurst=0.8, q0=311.0, qr=311.0, q1=5.9e7, name="ifas-9nm")


def test_friction_of_a_closed_stiff_contact_is_the_contact_friction_at_creeping_speed():
    """A stiff contact law closes the contact at rest (mean gap 1e-127 m): at 1e-6 m/s the friction is the contact
    part τ1 A/w, and the fluid part stays below the Couette bound η|v|/u_c over the domain (φ_f ≤ ū/u_c)."""
    case = IFAS_9NM
    r = ej.stribeck(case, [0.0, 1e-6, 1e-5], numerics=COARSE)
    assert float(r.min_gap[1]) < 1e-100  # closed
    L = float(np.sum(np.asarray(make_grid(float(r.ell[1]), COARSE).dx)))
    bound = case.viscosity * 1e-6 * L / (case.cutoff_gap * case.load)
    assert 0.0 <= float(r.mu_fluid[1]) <= bound
    assert float(r.mu[1]) == pytest.approx(float(r.mu_contact[1]), rel=1e-4)
    _check_balance(case, r, COARSE)


def test_stiff_closed_contact_transient_from_rest_runs_with_bounded_friction():
    """The same closed stiff contact started from rest (sinus 0.5 m/s, 1 Hz, a quarter period): the film invades
    the closed contact and the run finishes in well under max_steps (an unbounded fluid friction in a closed cell
    drives the μ-change control to steps of 1e-9 s); μ stays finite and below τ1 A/w + the Couette bound at
    every step, and at the speed maximum the contact has lifted off (a full film carries the load)."""
    case = IFAS_9NM
    r = ej.transient(case, ej.Sinus(amplitude=0.5, frequency=1.0), 0.25, numerics=COARSE, progress=False,
                     error_check=False, max_steps=5000)
    mu = np.asarray(r.mu)
    assert np.all(np.isfinite(mu))
    a = math.sqrt(4 * case.load * case.radius / (math.pi * float(case.e_star)))
    L = 2 * COARSE.domain * float(r.ell)  # the domain (an upper bound of the wetted length)
    bound = case.tau_contact * 2 * a * 10 / case.load + case.viscosity * 0.5 * L / (case.cutoff_gap * case.load)
    assert np.max(np.abs(mu)) < bound
    assert float(r.solid_load_ratio[-1]) < 1e-3


@pytest.mark.slow
def test_gradient_of_a_smooth_contact_matches_central_differences():
    """1 nm glass: the plain march up from the dry state fails, so the gradient goes through the repaired curve
    (solved on the primal values, each speed re-solved from its root for the implicit tangents)."""
    speeds = [1e-4, 1e-2]

    def f(c):
        return ej.stribeck(c, speeds, numerics=COARSE).mu.sum()

    g = ej.grad(f, GLASS, ["viscosity"])["viscosity"]
    eps = 1e-5
    fd = (float(f(GLASS.replace(viscosity=GLASS.viscosity * (1 + eps))))
          - float(f(GLASS.replace(viscosity=GLASS.viscosity * (1 - eps))))) / (2 * eps * GLASS.viscosity)
    assert float(g) == pytest.approx(fd, rel=1e-5)


def test_the_thick_film_warning_names_the_first_time_of_a_transient():
    """The transient's check (the same helper, on its time series): the first time point above THIN_FILM·R is
    named with its speed and the count; nothing is said for a thin film. (A run at 300 m/s on 80 cells, 1e-4 s
    from the steady film, warns like this: measured, not run here for its compile.)"""
    import warnings

    from ehl_jax.solvers.steady import THIN_FILM, _warn_thick_film

    R = float(DEFAULT.radius)
    t = np.linspace(0.0, 1.0, 5)
    v = np.array([0.0, 10.0, 100.0, 300.0, 300.0])
    gaps = np.array([1e-9, 1e-5, 0.5 * THIN_FILM * R, 2 * THIN_FILM * R, 3 * THIN_FILM * R])
    with pytest.warns(ej.ValidityWarning, match=r"not thin.*at t = 0\.75 s \(v = 300 m/s\) \(2 of 5 time points"):
        _warn_thick_film(DEFAULT, v, gaps, at="t", times=t)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        _warn_thick_film(DEFAULT, v, np.minimum(gaps, 0.5 * THIN_FILM * R), at="t", times=t)
