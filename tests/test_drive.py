"""Rig compliance (``Case.drive = "spring"``): the flat pulled through a spring k with a moving mass m.

Independent checks: the limit k → ∞ (the prescribed kinematics), the energy balance of the spring–mass–friction
system (work of the drive = kinetic + spring energy + friction dissipation), the expected breakloose of a soft
drive (later and higher than with prescribed kinematics), stick-slip at a constant drive speed, finite-difference
gradients with respect to k and m, and the recovery of k from synthetic ramp data by ``ej.fit``.
"""

from __future__ import annotations

import numpy as np
import pytest

import ehl_jax as ej

NUM = ej.Numerics(n_cells=80)  # the transient modules' grid: the prescribed runs share their compiled program
KIN = ej.AccelDecel(acceleration=0.1, v_max=0.05)
T_END = 1.0


@pytest.fixture(scope="module")
def base():
    case = ej.Case.preset("default")
    return case, ej.tables(case)


@pytest.fixture(scope="module")
def prescribed(base):
    case, tab = base
    return ej.transient(case, KIN, T_END, numerics=NUM, tables=tab)


def _trap(t, f):
    return float(np.sum(0.5 * (f[1:] + f[:-1]) * np.diff(t)))


def energy_balance(r, case):
    """(work of the drive, friction dissipation, Δ kinetic, Δ spring energy), J/m, from a run's time series."""
    t, w = r.t, float(case.load)
    k, m = float(case.drive_stiffness), float(case.drive_mass)
    sig, vd = np.asarray(r.mu_drive), np.asarray(r.speed)
    v, mu = np.asarray(r.sliding_speed), np.asarray(r.mu)
    work = _trap(t, w * sig * vd)
    dissipated = _trap(t, w * mu * np.abs(v))
    kinetic = 0.5 * m * (v[-1] ** 2 - v[0] ** 2)
    spring = 0.5 * ((w * sig[-1]) ** 2 - (w * sig[0]) ** 2) / k
    return work, dissipated, kinetic, spring


def test_drive_fields_validated():
    c = ej.Case.preset("default")
    for field, bad in (("drive_stiffness", 0.0), ("drive_stiffness", float("inf")), ("drive_mass", -1.0),
                       ("creep_speed", 0.0)):
        with pytest.raises(ej.ParameterError, match=field):
            c.replace(drive="spring", **{field: bad})
    with pytest.raises(ej.ParameterError, match="drive"):
        c.replace(drive="elastic")
    c.replace(drive_stiffness=0.0)  # unused with prescribed kinematics: not checked
    # a rig's totals over its contact length: the IFAS o-ring segment, L = 4 cm
    arm = c.with_drive(1e5, 0.5, length=0.04)
    assert (arm.drive, arm.drive_stiffness, arm.drive_mass) == ("spring", pytest.approx(2.5e6), pytest.approx(12.5))
    with pytest.raises(ej.ParameterError, match="length"):
        c.with_drive(1e5, length=0.0)


def test_spring_drive_limits_and_energy(base, prescribed):
    """One compiled driven program serves the stiff and the soft drive (k and m are data)."""
    case, tab = base
    r0 = prescribed
    # k → ∞ (massless): the prescribed kinematics, wherever the speed is far above the creep speed
    stiff = ej.transient(case.replace(drive="spring", drive_stiffness=1e9), KIN, T_END, numerics=NUM, tables=tab,
                         time_grid=r0.time_grid)
    sel = r0.speed >= 1e-3
    dmu = np.abs(np.asarray(stiff.mu) - np.asarray(r0.mu))[sel]
    dv = np.abs(np.asarray(stiff.sliding_speed) - r0.speed)[sel] / r0.speed[sel]
    assert dmu.max() <= 1e-4 * np.max(r0.mu), dmu.max()  # measured 5.6e-6 max μ at k = 1e9 N/m²
    assert dv.max() <= 1e-3, dv.max()  # measured 1.0e-4
    np.testing.assert_allclose(stiff.mu_drive[sel], stiff.mu[sel], rtol=1e-6)  # k s = F (massless)

    # a soft drive with a mass: energy balance, and a breakloose peak later and higher than the prescribed one
    soft_case = case.replace(drive="spring", drive_stiffness=1e5, drive_mass=1.0)
    soft = ej.transient(soft_case, KIN, T_END, numerics=NUM, tables=tab)
    work, dissipated, kinetic, spring = energy_balance(soft, soft_case)
    assert abs(work - dissipated - kinetic - spring) <= 1e-3 * work, (work, dissipated, kinetic, spring)
    sig = np.asarray(soft.mu_drive)
    k0, k1 = int(np.argmax(r0.mu)), int(np.argmax(sig))
    assert soft.t[k1] > r0.t[k0] + 0.002, (soft.t[k1], r0.t[k0])  # measured 0.102 s against 0.092 s
    assert sig[k1] > 1.02 * float(r0.mu[k0]), (sig[k1], float(r0.mu[k0]))  # measured 0.2168 against 0.1991
    # the flat lags the drive while the spring loads, then catches up
    lag = np.asarray(soft.speed) - np.asarray(soft.sliding_speed)
    assert lag[soft.t < soft.t[k1]].max() > 0.1 * KIN.v_max

    # chaining: a driven run's final state continues with prescribed kinematics (the drive's entries dropped), and a
    # prescribed run's final state starts a driven one (the spring in equilibrium with the friction)
    n = NUM.n_cells
    on = ej.transient(case, ej.Constant(0.0), 0.02, initial=soft, numerics=NUM, tables=tab, error_check=False)
    assert on.states.shape[1] == 2 * n + 1 and soft.states.shape[1] == 2 * n + 3
    assert float(on.min_gap[0]) == pytest.approx(float(soft.min_gap[-1]), rel=1e-12)
    pulled = ej.transient(soft_case, ej.Constant(0.01), 0.02, initial=r0, numerics=NUM, tables=tab,
                          error_check=False)
    assert pulled.states.shape[1] == 2 * n + 3
    assert float(pulled.sliding_speed[0]) == 0.0 and float(pulled.sliding_speed[-1]) > 0.0
    assert float(pulled.min_gap[0]) == pytest.approx(float(r0.min_gap[-1]), rel=1e-12)


@pytest.mark.slow
def test_stick_slip_at_constant_drive_speed(base):
    """A soft, heavy drive at 5 mm/s: the flat sticks, breaks loose, overshoots the drive speed many times over,
    and sticks again (the mixed-regime friction falls with speed)."""
    case, tab = base
    c = case.replace(drive="spring", drive_stiffness=3e3, drive_mass=1.0)
    vd = 5e-3
    r = ej.transient(c, ej.Constant(vd), 2.0, numerics=NUM, tables=tab)
    v = np.asarray(r.sliding_speed)
    slip = np.flatnonzero(v > 2.0 * vd)
    assert slip.size, v.max()
    first = slip[0]
    assert v.max() > 10.0 * vd  # measured 20.7
    assert np.min(np.abs(v[first:])) < 0.05 * vd  # sticks again (measured at 1.55 s after the slip at 1.34 s)
    assert np.all(np.abs(v[: first // 2]) < 0.2 * vd)  # loading phase: the flat creeps
    work, dissipated, kinetic, spring = energy_balance(r, c)
    assert abs(work - dissipated - kinetic - spring) <= 1e-3 * work


@pytest.mark.slow
def test_drive_gradients_match_finite_differences(base):
    """Reverse mode (the compiled march's discrete adjoint) and forward mode (the Python engine) of ∫μ_drive dt
    with respect to ln k and ln m, against each other and against central differences on the same grids.

    The mass moves ∫μ_drive dt by only ~2e-9 over ±1e-4 in ln m, the size of the Newton tolerance's noise in the
    integral (measured: the ±1e-4 difference quotient scatters between −1.051e-5 and −1.054e-5 from run to run),
    so ln m is differenced with a step of 1e-2: ±1e-3 and ±1e-2 agree to 7e-5 relative and with both modes
    (−1.05207e-5) to 1e-4."""
    import jax
    import jax.numpy as jnp

    case, tab = base
    c = case.replace(drive="spring", drive_stiffness=1e5, drive_mass=1.0)
    r = ej.transient(c, KIN, T_END, numerics=NUM, tables=tab)
    tg, ell = r.time_grid, r.ell

    def f(z, engine):
        cc = c.replace(drive_stiffness=jnp.exp(z[0]), drive_mass=jnp.exp(z[1]))
        rr = ej.transient(cc, KIN, T_END, numerics=NUM, tables=tab, time_grid=tg, length_scale=ell,
                          error_check=False, engine=engine)
        t = jnp.asarray(rr.t)
        return jnp.sum(0.5 * (rr.mu_drive[1:] + rr.mu_drive[:-1]) * jnp.diff(t))

    z = jnp.array([np.log(1e5), 0.0])
    g_rev = np.asarray(jax.grad(f)(z, "graph"))
    steps = (1e-4, 1e-2)  # ln k, ln m (see above)
    fd = np.array([(float(f(z + h * e, "graph")) - float(f(z - h * e, "graph"))) / (2 * h)
                   for h, e in zip(steps, np.eye(2))])
    np.testing.assert_allclose(g_rev, fd, rtol=1e-4, atol=1e-9 * np.max(np.abs(fd)))
    g_fwd = [float(jax.jvp(lambda zz: f(zz, "python"), (z,), (e,))[1]) for e in jnp.eye(2)]
    np.testing.assert_allclose(g_fwd, g_rev, rtol=1e-6)  # the two implicit derivatives of the same solves


@pytest.mark.slow
def test_fit_recovers_drive_stiffness(base):
    """Synthetic ramp data from a drive of k = 1e5 N/m²: ``ej.fit`` from k = 3e5 recovers it."""
    case, tab = base
    truth = case.replace(drive="spring", drive_stiffness=1e5, drive_mass=1.0)
    r = ej.transient(truth, KIN, T_END, numerics=NUM, tables=tab)
    t = np.linspace(0.01, 0.6, 40)
    mu = np.interp(t, r.t, np.abs(np.asarray(r.mu_drive)))
    data = ej.TimeSeriesData(time=t, speed=np.asarray(KIN.v(t)), mu=mu, name="synthetic arm force")
    res = ej.fit(truth.replace(drive_stiffness=3e5), data, params=("drive_stiffness",), numerics=NUM, tables=tab,
                 progress=False)
    assert abs(float(res.case.drive_stiffness) / 1e5 - 1.0) < 0.01, res.case.drive_stiffness


def test_drive_columns_and_toml_round_trip(tmp_path):
    """A spring-driven case reads back from TOML with its drive, and its transient.csv gains the drive's columns."""
    from types import SimpleNamespace

    from ehl_jax.cli.transient import DRIVE_COLUMNS, TRANSIENT_COLUMNS, transient_columns, transient_rows

    c = ej.Case.preset("default").replace(drive="spring", drive_stiffness=2.5e6, drive_mass=0.3, creep_speed=1e-5)
    path = tmp_path / "rig.toml"
    path.write_text(c.to_toml())
    back = ej.Case.from_toml(path)
    assert back.drive == "spring"
    assert (back.drive_stiffness, back.drive_mass, back.creep_speed) == (2.5e6, 0.3, 1e-5)
    n = 3
    arrays = {k: np.arange(n, dtype=float) for k in ("t", "speed", "mu", "mu_contact", "mu_fluid", "solid_load_ratio",
                                                    "contact_area_ratio", "min_gap", "sliding_speed", "mu_drive")}
    driven = SimpleNamespace(case=c, **arrays)
    assert transient_columns(driven) == TRANSIENT_COLUMNS + DRIVE_COLUMNS
    assert set(transient_rows(driven)) == set(TRANSIENT_COLUMNS + DRIVE_COLUMNS)
    plain = SimpleNamespace(case=ej.Case.preset("default"), **arrays)
    assert transient_columns(plain) == TRANSIENT_COLUMNS


@pytest.mark.slow
def test_jit_vmap_over_the_drive_stiffness_matches_the_concrete_runs(base):
    """A design map over the arm's stiffness: ``jax.jit(jax.vmap(...))`` of driven runs (the oscillator step cap
    traced) equals each concrete run. The two are different compiled programs whose round-off differs; the
    adaptive step control turns that into shifts of the step times (measured: up to 1.4e-8 s over 0.3 s, Newton
    iteration counts differing by one at a few steps), and the values at the shifted times differ by up to 3e-7
    relative for μ_drive and 1.5e-5 of the local sliding speed where it is small (k = 1e5; 1.2e-9 s, 9e-8 and
    3e-6 for k = 3e5). So the times are compared to 1e-7 s and the values to 1e-5 (the sliding speed: of its
    largest value); a wrong batch member or a lost drive entry would differ at O(1)."""
    import jax
    import jax.numpy as jnp

    case, tab = base
    c = case.replace(drive="spring", drive_mass=1.0)
    ks = (1e5, 3e5)
    refs = [ej.transient(c.replace(drive_stiffness=k), KIN, 0.3, numerics=NUM, tables=tab, error_check=False)
            for k in ks]
    run = jax.jit(jax.vmap(lambda k: ej.transient(c.replace(drive_stiffness=k), KIN, 0.3, numerics=NUM, tables=tab,
                                                  max_steps=1024)))
    b = run(jnp.asarray(ks))
    for i, r in enumerate(refs):
        n = int(b.n_points[i])
        assert n == r.t.size
        np.testing.assert_allclose(np.asarray(b.t[i, :n]), np.asarray(r.t), rtol=0.0, atol=1e-7)
        np.testing.assert_allclose(np.asarray(b.mu_drive[i, :n]), np.asarray(r.mu_drive), rtol=1e-5, atol=1e-13)
        v = np.asarray(r.sliding_speed)
        np.testing.assert_allclose(np.asarray(b.sliding_speed[i, :n]), v, rtol=0.0, atol=1e-5 * np.max(np.abs(v)))


def test_boundary_slip_is_the_harmonic_oscillator(base):
    """Closed form: with a friction force F0 that does not depend on the speed (boundary lubrication: a thin
    lubricant, η = 1e-4 Pa·s, at 1 mm/s), m dv/dt = k s − F0 and ds/dt = v_d − v give, from the breakloose (v = 0,
    k s = F0), v = v_d (1 − cos ωt) with ω = (k/m)^½: the flat oscillates between 0 and 2 v_d with the period
    2π(m/k)^½ (measured: 0.019878 s against 0.019869 s, v between 0.03 and 1.97 v_d — the small fluid shear damps)."""
    case, tab = base
    k, m, vd = 1e5, 1.0, 1e-3
    c = case.replace(viscosity=1e-4, drive="spring", drive_stiffness=k, drive_mass=m)
    r = ej.transient(c, ej.Constant(vd), 0.3, numerics=NUM, tables=tab, dt_max=2e-4, error_check=False)
    t, v, mu = r.t, np.asarray(r.sliding_speed), np.asarray(r.mu)
    slip = int(np.flatnonzero(v > 0.5 * vd)[0])
    assert np.ptp(mu[slip:]) < 1e-3 * mu[slip]  # the premise: friction independent of the speed
    d = v - vd
    up = np.flatnonzero((d[:-1] < 0) & (d[1:] >= 0) & (t[1:] > t[slip]))
    crossings = t[up] - d[up] * (t[up + 1] - t[up]) / (d[up + 1] - d[up])
    assert crossings.size >= 5
    np.testing.assert_allclose(np.diff(crossings), 2 * np.pi * np.sqrt(m / k), rtol=2e-3)
    assert v[slip:].max() == pytest.approx(2 * vd, rel=0.03)
    assert v[slip + 5 :].min() < 0.1 * vd
