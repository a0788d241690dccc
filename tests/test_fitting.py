"""Issue 5: gradients for users — rig-data loader, ``ehl_jax.fit`` (recovery with standard errors), design,
``vmap`` over cases, and the ``ehl-jax fit`` command.

Kept small for a 2-core CPU: a 96-cell grid and one 30-speed continuation path (32 with the lead-in), so the
gradient checks, the recovery fit, the design example and the CLI share one compiled solver.
"""

import json
import math

import jax
import jax.numpy as jnp
import numpy as np
import pytest

import ehl_jax as ej
from ehl_jax.errors import InputFileError, ParameterError
from ehl_jax.fitting import StribeckData, TimeSeriesData, example_path, parse_rig_csv, stribeck_jvp
from ehl_jax.fitting.fit import stribeck_path
from ehl_jax.solvers.transient import single_thread_blas
from ehl_jax.tabulate import table_for

NUM = ej.Numerics(n_cells=96)
TRUTH = ej.Case.preset("default")
SPEEDS = np.geomspace(1e-5, 1.0, 30)  # boundary plateau → mixed → full film


# -- loader ---------------------------------------------------------------------------------------------------
def test_loader_stribeck_units_and_sorting():
    d = parse_rig_csv("# rig A\n\nspeed [mm/s], mu [-]\n10, 0.1\n1, 0.2\n# c\n100, 0.05\n", source="a.csv")
    assert isinstance(d, StribeckData) and d.name == "a"
    np.testing.assert_allclose(d.speed, [1e-3, 1e-2, 1e-1])  # converted and sorted
    np.testing.assert_allclose(d.mu, [0.2, 0.1, 0.05])
    d = parse_rig_csv("Velocity [cm/s];Friction coefficient;sigma [-]\n1;0.1;0.01\n", source="b.csv")
    assert d.speed[0] == pytest.approx(0.01) and d.sigma[0] == 0.01


def test_loader_timeseries_forces():
    text = "time [ms], speed [m/s], friction force [mN], normal force [N]\n0, 0, 0, 2\n5, 0.01, 300, 2\n10, 0.02, 200, 2\n"
    d = parse_rig_csv(text, source="r.csv")
    assert isinstance(d, TimeSeriesData)
    np.testing.assert_allclose(d.time, [0, 5e-3, 10e-3])
    np.testing.assert_allclose(d.mu, [0, 0.15, 0.1])
    kin = d.kinematics()  # collinear samples thinned to the corners
    np.testing.assert_allclose(np.asarray(kin.times), [0, 10e-3])


def test_packaged_examples_load():
    s = ej.load_rig_data(example_path("stribeck"))
    r = ej.load_rig_data(example_path("ramp"))
    assert isinstance(s, StribeckData) and len(s) == 30 and s.speed[0] == pytest.approx(1e-5)
    assert isinstance(r, TimeSeriesData) and r.time[-1] == pytest.approx(0.25)
    assert len(r.kinematics().times) == 3  # (0, 0), (50 ms, 0.1 m/s), end


@pytest.mark.parametrize("text, where", [
    ("speed [m/s]\n1\n", "no friction column"),
    ("mu [-]\n0.1\n", "no speed column"),
    ("speed [m/s], mu [-]\n1, 0.1\n2, abc\n", "line 3, column 2 ('mu [-]'): 'abc' is not a number"),
    ("speed [m/s], mu [-]\n1, 0.1\n2, nan\n", "line 3, column 2 ('mu [-]'): 'nan' is not finite"),
    ("speed [m/s], mu [-]\n1, 0.1\n2, \n", "line 3, column 2 ('mu [-]'): empty value"),
    ("speed [kg], mu [-]\n1, 0.1\n", "line 1, column 1 ('speed [kg]'): unit 'kg' is not a speed unit"),
    ("speed, mu [-]\n1, 0.1\n", "line 1, column 1 ('speed'): no unit"),
    ("time [s], speed [m/s], mu [-]\n0, 0, 0\n# x\n2, 1, 0.1\n1, 1, 0.1\n", "line 5, column 1 ('time [s]'): time 1 is "
                                                                           "not after 2 on line 4"),
    ("speed [m/s], mu [-]\n1, 0.1, 3\n", "line 2: 3 fields, the header has 2"),
    ("speed [m/s], mu [-]\n-1, 0.1\n", "line 2, column 1 ('speed [m/s]'): speed -1 <= 0"),
    ("speed [m/s], friction force [N]\n1, 0.1\n", "found friction force but not the other"),
    ("# only a comment\n", "no header line"),
    ("speed [m/s], mu [-]\n", "no data rows"),
])
def test_loader_errors_name_line_and_column(text, where):
    with pytest.raises(InputFileError) as e:
        parse_rig_csv(text, source="bad.csv")
    assert "bad.csv" in str(e.value) and where in str(e.value)


def test_loader_missing_file(tmp_path):
    with pytest.raises(InputFileError, match="not found"):
        ej.load_rig_data(tmp_path / "nope.csv")


@pytest.mark.parametrize("name", ["hurst", "q1"])
def test_shape_fields_are_refused_with_a_clear_error(name):
    """hurst and q1 enter only through the (numpy) table build: fit, grad (both modes) and a raw jax.grad through
    a table build refuse them with a ParameterError that says so (never a silent zero gradient)."""
    data = StribeckData(speed=[1e-3], mu=[0.1])
    with pytest.raises(ParameterError, match=f"{name} is not differentiable: it enters only through the table build"):
        ej.fit(TRUTH, data, params=(name,), numerics=NUM)
    fn = lambda c: jnp.sum(ej.stribeck(c, [1e-3], numerics=NUM).mu)
    for mode in ("reverse", "forward"):
        with pytest.raises(ParameterError, match=f"{name} is not differentiable"):
            ej.grad(fn, TRUTH, ("tau_contact", name), mode=mode)
    with pytest.raises(ParameterError, match=f"{name} = '<traced>'.*table build"):
        jax.grad(lambda x: fn(TRUTH.replace(**{name: x})))(float(getattr(TRUTH, name)))


def test_grad_argument_errors():
    fn = lambda c: c.tau_contact
    with pytest.raises(ParameterError, match="sequence of field names"):
        ej.grad(fn, TRUTH, "tau_contact")
    with pytest.raises(ParameterError, match="each name once"):
        ej.grad(fn, TRUTH, ("tau_contact", "tau_contact"))
    with pytest.raises(ParameterError, match="'reverse' or 'forward'"):
        ej.grad(fn, TRUTH, ("tau_contact",), mode="sideways")
    # no solver involved: both modes give the exact derivative of an explicit function of the fields
    g = lambda c: c.tau_contact ** 2 * c.h_rms
    for mode in ("reverse", "forward"):
        d = ej.grad(g, TRUTH, ("tau_contact", "h_rms"), mode=mode)
        assert float(d["tau_contact"]) == pytest.approx(2 * TRUTH.tau_contact * TRUTH.h_rms, rel=1e-14)
        assert float(d["h_rms"]) == pytest.approx(TRUTH.tau_contact ** 2, rel=1e-14)


def test_path_contains_every_speed():
    path, idx = stribeck_path(SPEEDS)
    assert path.size == 32 and np.allclose(path[idx], SPEEDS) and np.all(np.diff(path) >= 0)


# -- gradients ------------------------------------------------------------------------------------------------
@pytest.fixture(scope="module")
def tab():
    return table_for(TRUTH)


@pytest.fixture(scope="module")
def truth_curve(tab):
    return stribeck_jvp(TRUTH, SPEEDS, ("tau_contact", "h_rms"), NUM, tab)


@pytest.mark.parametrize("pair", [("tau_contact", "viscosity"), ("h_rms", "youngs_modulus"), ("radius", "load")])
def test_steady_gradients_match_central_differences(pair, tab, truth_curve):
    """∂μ/∂ln(field) at every speed (forward mode through the implicit-differentiated solves) against central
    differences in ln(field) with a relative step of 1e-4: within 1e-4 relative at every speed where the
    derivative is at least 5 % of its largest value over the curve, and within 1e-5 of that largest value
    everywhere. (Where a derivative is ~1 % of its peak, in full film, the table interpolants' C¹ joins limit
    the agreement to ~1e-4; measured worst: 8.5e-5 for h_rms at 0.30 m/s.)"""
    _, ders = stribeck_jvp(TRUTH, SPEEDS, pair, NUM, tab)
    eps = 1e-4
    worst, worst_norm = {}, {}
    for j, k in enumerate(pair):
        x = float(getattr(TRUTH, k))
        up = stribeck_jvp(TRUTH.replace(**{k: x * math.exp(eps)}), SPEEDS, pair, NUM, tab)[0]["mu"]
        dn = stribeck_jvp(TRUTH.replace(**{k: x * math.exp(-eps)}), SPEEDS, pair, NUM, tab)[0]["mu"]
        fd = (up - dn) / (2 * eps)
        g = ders["mu"][j]
        scale = np.abs(fd).max()
        relevant = np.abs(fd) > 0.05 * scale
        worst[k] = float((np.abs(g - fd)[relevant] / np.abs(fd)[relevant]).max())
        worst_norm[k] = float(np.abs(g - fd).max() / scale)
        print(k, "relative error per speed:", np.array2string(np.abs(g - fd) / np.abs(fd), precision=1))
    print("max relative error of d mu / d ln field:", worst, "; max-norm relative:", worst_norm)
    assert all(e < 1e-4 for e in worst.values()), worst
    assert all(e < 1e-5 for e in worst_norm.values()), worst_norm


@pytest.mark.slow
def test_reverse_mode_equals_forward_mode(tab, truth_curve):
    """jax.grad (reverse mode, through ej.grad) of Σμ over the path equals the forward-mode derivatives."""
    path, idx = stribeck_path(SPEEDS)
    names = ("tau_contact", "viscosity", "h_rms", "youngs_modulus", "radius", "load")
    with single_thread_blas():
        g = ej.grad(lambda c: jnp.sum(ej.stribeck(c, jnp.asarray(path), numerics=NUM, tables=tab).mu[idx]), TRUTH,
                    names)
    for pair in (names[:2], names[2:4], names[4:]):
        _, ders = stribeck_jvp(TRUTH, SPEEDS, pair, NUM, tab)
        for j, k in enumerate(pair):
            fwd = float(np.sum(ders["mu"][j])) / float(getattr(TRUTH, k))  # d/d ln x → d/dx
            assert float(g[k]) == pytest.approx(fwd, rel=1e-8), k


def test_reverse_adjoint_equals_forward_mode_on_the_fitting_path(tab, truth_curve):
    """``ej.grad`` (reverse mode: the Stribeck curve's own adjoint) of Σμ over the fitting path equals the
    forward-mode derivatives of :func:`stribeck_jvp` (the truth curve's tangents) for τ1 and h_rms."""
    path, idx = stribeck_path(SPEEDS)
    with single_thread_blas():
        g = ej.grad(lambda c: jnp.sum(ej.stribeck(c, jnp.asarray(path), numerics=NUM, tables=tab).mu[idx]), TRUTH,
                    ("tau_contact", "h_rms"))
    _, ders = truth_curve
    for j, k in enumerate(("tau_contact", "h_rms")):
        fwd = float(np.sum(ders["mu"][j])) / float(getattr(TRUTH, k))  # d/d ln x → d/dx
        assert float(g[k]) == pytest.approx(fwd, rel=1e-8), k


@pytest.mark.slow  # compiles the general implicit-JVP path of the curve, ~45 s
def test_stribeck_reverse_adjoint_equals_the_implicit_jvp_path(tab):
    """``ej.value_and_grad`` (reverse mode only: the Stribeck curve's own adjoint, λ_k = J_k⁻ᵀ ȳ_k per speed, on
    exported programs) gives the derivatives of ``jax.value_and_grad`` through the general implicit JVP of every
    root (which also serves ``jax.jvp``), for six fields and a loss on μ and the minimum gap."""
    speeds = np.geomspace(1e-3, 1.0, 4)
    names = ("tau_contact", "viscosity", "h_rms", "youngs_modulus", "radius", "load")

    def loss(c):
        r = ej.stribeck(c, speeds, numerics=NUM, tables=tab)
        return jnp.sum(r.mu) + jnp.sum(jnp.log(r.min_gap))

    val, g = ej.value_and_grad(loss, TRUTH, names)
    x0 = {k: jnp.asarray(getattr(TRUTH, k), jnp.float64) for k in names}
    val_j, g_j = jax.value_and_grad(lambda x: loss(TRUTH.replace(**x)))(x0)
    assert float(val) == pytest.approx(float(val_j), rel=1e-9)
    for k in names:
        assert float(g[k]) == pytest.approx(float(g_j[k]), rel=1e-7), k


@pytest.mark.slow
def test_steady_jacfwd_and_grad_match_central_differences(tab):
    """``ej.steady`` at one speed of the mixed regime: ``jax.jacfwd`` (forward) and ``jax.grad`` (reverse) of μ
    with respect to the ln of the six listed fields against central differences (relative step 1e-4) of plain
    ``ej.steady`` calls: within 1e-4 relative, and forward equals reverse."""
    names = ("tau_contact", "viscosity", "h_rms", "youngs_modulus", "radius", "load")
    v = 3e-3
    z0 = jnp.log(jnp.asarray([float(getattr(TRUTH, k)) for k in names]))

    def mu(z):
        c = TRUTH.replace(**{k: jnp.exp(z[i]) for i, k in enumerate(names)})
        return ej.steady(c, v, numerics=NUM, tables=tab).mu

    with single_thread_blas():
        fwd = np.asarray(jax.jacfwd(mu)(z0))
        rev = np.asarray(jax.grad(mu)(z0))
    eps, worst = 1e-4, {}
    for i, k in enumerate(names):
        x = float(getattr(TRUTH, k))
        up = float(ej.steady(TRUTH.replace(**{k: x * math.exp(eps)}), v, numerics=NUM, tables=tab).mu)
        dn = float(ej.steady(TRUTH.replace(**{k: x * math.exp(-eps)}), v, numerics=NUM, tables=tab).mu)
        fd = (up - dn) / (2 * eps)
        worst[k] = (abs(fwd[i] - fd) / abs(fd), abs(rev[i] - fd) / abs(fd))
    print(f"steady at {v} m/s: relative error of d mu / d ln field (jacfwd, grad) vs central differences:", worst)
    np.testing.assert_allclose(rev, fwd, rtol=1e-8)
    assert all(np.all(np.isfinite(e)) and max(e) < 1e-4 for e in worst.values()), worst


@pytest.mark.slow
def test_vmap_over_cases_equals_loop(tab, truth_curve):
    """jax.vmap of ej.stribeck over a batch of cases (numeric fields only) equals solving them one by one.
    (Slow: the batched solver is a compile of its own, 40-90 s on a 2-core CPU.)"""
    path, idx = stribeck_path(SPEEDS)
    cases = [TRUTH.replace(name=""), TRUTH.replace(tau_contact=2e6, h_rms=1.5e-6, name=""),
             TRUTH.replace(viscosity=0.2, youngs_modulus=5e6, name="")]
    batch = jax.tree_util.tree_map(lambda *xs: jnp.stack([jnp.asarray(x, dtype=jnp.float64) for x in xs]), *cases)
    with single_thread_blas():  # small LUs: multi-threaded OpenBLAS spins on a busy CPU (measured 80× slower)
        rb = jax.vmap(lambda c: ej.stribeck(c, jnp.asarray(path), numerics=NUM, tables=tab))(batch)
    assert isinstance(rb, ej.StribeckResult) and np.asarray(rb.converged).all()  # a pytree: it leaves vmap
    mu_b = rb.mu
    loop = [stribeck_jvp(c, SPEEDS, ("tau_contact", "h_rms"), NUM, tab)[0]["mu"] for c in cases]
    for b, ref in zip(np.asarray(mu_b), loop):
        np.testing.assert_allclose(b[idx], ref, rtol=1e-9, atol=0)


def test_unconverged_speeds_are_a_status_with_throw_false(tab, monkeypatch):
    """A speed that no repair reaches (simulated: the march reports speed 7 unconverged and every repair fails)
    raises ConvergenceError naming it by default; with throw=False the curve comes back with converged False there
    and the message in ``failures``. (60 speeds: the compiled march of the dense fit figure.)"""
    from ehl_jax.errors import ConvergenceError
    from ehl_jax.solvers import steady

    real = steady._march_padded

    def march(case, tab_, speeds, y, ell, num):
        obs, ys, ells, st, res = real(case, tab_, speeds, y, ell, num)
        bad = jnp.arange(st.converged.shape[0]) == 7
        return obs, ys, ells, st._replace(converged=st.converged & ~bad), res

    monkeypatch.setattr(steady, "_march_padded", march)
    monkeypatch.setattr(steady, "_retry", lambda *a, **k: None)
    monkeypatch.setattr(steady, "_descent_through", lambda *a, **k: iter(()))
    v = np.geomspace(1e-4, 1.0, 60)
    with pytest.raises(ConvergenceError, match=f"v = {v[7]:.6g} m/s"):
        ej.stribeck(TRUTH, v, numerics=NUM, tables=tab)
    r = ej.stribeck(TRUTH, v, numerics=NUM, tables=tab, throw=False)
    cv = np.asarray(r.converged)
    assert not cv[7] and cv.sum() == 59 and len(r.failures) == 1 and f"{v[7]:.6g}" in r.failures[0]
    assert r[7].converged == cv[7]
    codes = np.asarray(r.result._value)  # the same as RESULTS codes: newton_failed at speed 7 only
    assert codes[7] == ej.RESULTS.newton_failed._value and np.all(np.delete(codes, 7) == ej.RESULTS.successful._value)


# -- fitting --------------------------------------------------------------------------------------------------
def _noisy(mu, seed=1, noise=0.02):
    return mu * (1.0 + noise * np.random.default_rng(seed).standard_normal(mu.size))


def test_recovery_from_2x_off_start(tab, truth_curve):
    """Data from a known case with 2 % noise; the fit from a start 2× off in τ1 and h_rms recovers both within
    3 %, with standard errors that cover the truth (|error| ≤ 2σ). (Calibration, measured over 24 noise seeds
    with this set-up: std of error/σ = 1.05 for τ1 and 1.03 for h_rms; 92 % and 96 % within 2σ.)"""
    data = StribeckData(speed=SPEEDS, mu=_noisy(truth_curve[0]["mu"]), name="synthetic")
    start = TRUTH.replace(tau_contact=2e6, h_rms=2e-6)
    res = ej.fit(start, data, ("tau_contact", "h_rms"), numerics=NUM, tables=tab, progress=False)
    print(res.summary())
    assert res.converged
    assert res.loss < 1e-3 * res.loss_history[0] and np.all(np.diff(res.loss_history) <= 0)
    for k in ("tau_contact", "h_rms"):
        truth = float(getattr(TRUTH, k))
        err = res.values[k] - truth
        print(f"{k}: relative error {err / truth:+.3%}, standard error {res.std_errors[k] / truth:.3%}")
        assert abs(err) < 0.03 * truth
        assert abs(err) <= 2.0 * res.std_errors[k]
        assert 0 < res.rel_std_errors[k] < 0.03
    assert res.sigma == pytest.approx(0.02, rel=0.35)  # residual std ≈ the 2 % noise
    assert res.case.tau_contact == res.values["tau_contact"]
    # result fields: residuals are the relative misfits of the returned model, which is the fitted case's curve
    np.testing.assert_allclose(res.residuals[0], (res.model[0] - data.mu) / np.abs(data.mu), rtol=1e-12)
    assert res.loss == pytest.approx(float(np.sum(res.residuals[0] ** 2)), rel=1e-12)
    np.testing.assert_allclose(res.model[0], stribeck_jvp(res.case, SPEEDS, res.params, NUM, tab)[0]["mu"], rtol=1e-9)
    for j, k in enumerate(res.params):  # log-parameters: σ of ln(value), std error = value · σ
        assert res.rel_std_errors[k] == pytest.approx(math.sqrt(res.covariance[j, j]), rel=1e-12)
        assert res.std_errors[k] == pytest.approx(res.values[k] * res.rel_std_errors[k], rel=1e-12)
    d = res.to_dict()
    json.dumps(d)
    assert d["datasets"][0]["points"] == 30
    # the grid error: the fit on twice the cells (Gauss–Newton steps from the optimum; compared with a full fit
    # there in test_grid_check_equals_the_fit_on_the_finer_grid)
    gc = res.grid_check
    assert gc["cells"] == 2 * NUM.n_cells and gc["cells_fit"] == NUM.n_cells
    for k in ("tau_contact", "h_rms"):
        assert 1e-4 < gc["rel_errors"][k] < 0.1
        assert gc["errors"][k] == pytest.approx(abs(gc["values"][k] - res.values[k]), rel=1e-12)
    assert "grid ±" in res.summary() and "statistical" in res.summary()
    assert len(repr(res).splitlines()) == 1 and len(repr(res)) < 400


@pytest.mark.slow
def test_grid_check_equals_the_fit_on_the_finer_grid(tab, truth_curve):
    """The grid check's values (Gauss–Newton steps from the 96-cell optimum on 192 cells) equal a full fit on
    192 cells to 2 % of the shift."""
    data = StribeckData(speed=SPEEDS, mu=_noisy(truth_curve[0]["mu"]), name="synthetic")
    res = ej.fit(TRUTH.replace(tau_contact=2e6, h_rms=2e-6), data, ("tau_contact", "h_rms"), numerics=NUM,
                 tables=tab, progress=False)
    gc = res.grid_check
    fine = ej.fit(res.case, data, ("tau_contact", "h_rms"), numerics=ej.Numerics(n_cells=gc["cells"]),
                  tables=tab, progress=False, grid_check=False)
    for k in ("tau_contact", "h_rms"):
        shift = fine.values[k] - res.values[k]
        print(f"{k}: fit on {gc['cells']} cells moves it by {shift / res.values[k]:+.3%}; the check "
              f"{(gc['values'][k] - res.values[k]) / res.values[k]:+.3%}")
        assert gc["errors"][k] == pytest.approx(abs(shift), rel=0.02, abs=1e-4 * res.values[k])


def test_poor_fit_and_grid_error_warnings(tab, truth_curve):
    """A fit whose residual std (15 % scatter) is far above the POOR_FIT level warns, names it in the summary
    and in ``warnings``; a grid check on the fit's own grid is skipped with a note."""
    from ehl_jax.fitting.result import POOR_FIT

    data = StribeckData(speed=SPEEDS, mu=_noisy(truth_curve[0]["mu"], seed=5, noise=0.15), name="scattered")
    with pytest.warns(ej.FitWarning, match="poor fit"):
        res = ej.fit(TRUTH, data, ("tau_contact", "h_rms"), numerics=NUM, tables=tab, max_iter=2, progress=False,
                     grid_check=NUM.n_cells)
    assert res.sigma > POOR_FIT["relative"] and any("poor fit" in w for w in res.warnings)
    assert "warning: poor fit" in res.summary() and "grid error not estimated" in res.summary()
    assert res.grid_check is None
    good = StribeckData(speed=SPEEDS, mu=_noisy(truth_curve[0]["mu"], seed=5, noise=0.01), name="good")
    res = ej.fit(TRUTH, good, ("tau_contact", "h_rms"), numerics=NUM, tables=tab, max_iter=2, progress=False,
                 grid_check=False)
    assert not any("poor" in w for w in res.warnings)
    # the optimiser as an object: the same iterations as its shorthand "lm" with max_iter=2
    obj = ej.fit(TRUTH, good, ("tau_contact", "h_rms"), numerics=NUM, tables=tab, progress=False, grid_check=False,
                 method=ej.LevenbergMarquardt(max_iter=2))
    assert obj.method == "lm" and obj.iterations == res.iterations and obj.values == res.values


def test_fit_figure_draws_the_model_on_a_dense_grid(tmp_path, tab, truth_curve, monkeypatch):
    """fit.png: the fitted and the starting model as lines of 60 speeds over the data's range (a peak between
    data points shows), the 8 data as markers; the dense model agrees with the model at the data speeds."""
    import ehl_jax.plotting as plotting
    from ehl_jax.plotting import plot_fit

    idx = np.arange(0, 30, 4)[:8]
    data = StribeckData(speed=SPEEDS[idx], mu=truth_curve[0]["mu"][idx], name="eight")
    res = ej.fit(TRUTH.replace(tau_contact=1.2e6), data, ("tau_contact", "h_rms"), numerics=NUM, tables=tab,
                 max_iter=1, progress=False, grid_check=False)
    figs = []
    real_save = plotting._save
    monkeypatch.setattr(plotting, "_save", lambda fig, path: (figs.append(fig), real_save(fig, path))[1])
    plot_fit(res, tmp_path / "fit.png")
    lines = {ln.get_label(): ln for ln in figs[0].axes[0].get_lines()}
    assert len(lines["fitted model"].get_xdata()) == 60 and len(lines["start"].get_xdata()) == 60
    assert len(lines["data (eight)"].get_xdata()) == 8
    cv = res.curves()[0]
    np.testing.assert_allclose(np.interp(np.log(data.speed), np.log(cv["x"]), cv["fitted"]), res.model[0],
                               rtol=0.02)
    assert (tmp_path / "fit.png").stat().st_size > 10_000


def test_two_datasets_with_weights(tab, truth_curve):
    mu = truth_curve[0]["mu"]
    a = StribeckData(speed=SPEEDS, mu=_noisy(mu, 1), name="a")
    b = StribeckData(speed=SPEEDS, mu=_noisy(mu, 2), name="b")
    res = ej.fit(TRUTH, [a, b], ("tau_contact", "h_rms"), weights=[1.0, 0.25], numerics=NUM, tables=tab,
                 max_iter=1, progress=False, grid_check=False)
    assert [len(r) for r in res.residuals] == [30, 30]
    np.testing.assert_allclose(res.residuals[1], 0.5 * (res.model[1] - b.mu) / b.mu, rtol=1e-12)
    assert res.jacobian.shape == (60, 2)


def test_bounds_at_bounds_flag_and_progress_bar(tab, truth_curve, capsys):
    """A bound that excludes the truth (τ1 ≥ 1.2 MPa; the data are exact, from τ1 = 1 MPa) holds the fit on it,
    flagged in ``at_bounds``; h_rms stays free. The tqdm progress bar goes to stderr. A start outside its bounds
    and a bound with lo ≥ hi are refused."""
    data = StribeckData(speed=SPEEDS, mu=truth_curve[0]["mu"], name="exact")
    start = TRUTH.replace(tau_contact=2e6, h_rms=1.2e-6)
    res = ej.fit(start, data, ("tau_contact", "h_rms"), bounds={"tau_contact": (1.2e6, 3e6)}, numerics=NUM,
                 tables=tab, max_iter=6, progress=True, grid_check=False)
    print(res.summary())
    assert res.values["tau_contact"] == pytest.approx(1.2e6, rel=1e-12)
    assert res.at_bounds == {"tau_contact": True, "h_rms": False}
    assert res.loss < res.loss_history[0] and res.loss > 1e-6  # the bound keeps it off the exact answer
    err = capsys.readouterr().err
    assert "fit:" in err and ("it/s" in err or "s/it" in err)
    with pytest.raises(ParameterError, match="within its bounds"):
        ej.fit(start, data, ("tau_contact",), bounds={"tau_contact": (1e5, 1e6)}, numerics=NUM, tables=tab)
    with pytest.raises(ParameterError, match="lo < hi"):
        ej.fit(start, data, ("tau_contact",), bounds={"tau_contact": (3e6, 1e6)}, numerics=NUM, tables=tab)
    with pytest.raises(ParameterError, match="bounds only for fitted params"):
        ej.fit(start, data, ("tau_contact",), bounds={"h_rms": (1e-7, 1e-5)}, numerics=NUM, tables=tab)


def test_optax_method_lowers_the_loss(tab, truth_curve):
    data = StribeckData(speed=SPEEDS, mu=_noisy(truth_curve[0]["mu"]), name="synthetic")
    res = ej.fit(TRUTH.replace(tau_contact=1.3e6), data, ("tau_contact", "h_rms"), method="optax", max_iter=6,
                 numerics=NUM, tables=tab, progress=False, grid_check=False)
    assert res.method == "optax" and res.loss < 0.5 * res.loss_history[0]
    import optax

    obj = ej.fit(TRUTH.replace(tau_contact=1.3e6), data, ("tau_contact", "h_rms"), numerics=NUM, tables=tab,
                 progress=False, grid_check=False, method=ej.OptaxDescent(optimizer=optax.adam(0.05), max_iter=6))
    assert obj.method == "optax" and obj.values == res.values
    with pytest.raises(ej.ParameterError, match="max_iter"):
        ej.LevenbergMarquardt(max_iter=0)
    with pytest.raises(ej.ParameterError, match="LevenbergMarquardt"):
        ej.fit(TRUTH, data, ("tau_contact",), method="bfgs", numerics=NUM, tables=tab)


# -- design ---------------------------------------------------------------------------------------------------
def test_design_improves_objective_and_honours_constraint(tab):
    """Choose radius and h_rms within bounds to lower the peak Stribeck friction while keeping a minimum gap of
    25 µm at full speed (1 m/s). The start (R = 2 mm, h_rms = 0.5 µm) violates the constraint; the unconstrained
    optimum (R ≈ 5 mm: a larger cylinder raises the full-film friction) would too, so it ends active."""
    start = TRUTH.replace(radius=2e-3, h_rms=0.5e-6)
    limit = 25e-6
    con = ej.Constraint("min_gap", speed=1.0, op=">=", limit=limit)
    bounds = {"radius": (1e-3, 8e-3), "h_rms": (0.3e-6, 3e-6)}
    res = ej.optimize_design(start, SPEEDS[-28:], ("radius", "h_rms"), bounds=bounds, constraints=[con],
                             numerics=NUM, tables=tab, max_iter=20, progress=False)
    print(res.summary())
    assert not res.constraints_initial[0]["satisfied"]
    assert res.constraints[0]["satisfied"] and res.constraints[0]["value"] >= limit * (1 - 1e-6)
    assert res.constraints[0]["value"] < 1.02 * limit  # active at the optimum
    assert res.objective < 0.8 * res.objective_initial and res.peak_mu < res.peak_mu_initial
    for k, (lo, hi) in bounds.items():
        assert lo * (1 - 1e-9) <= res.values[k] <= hi * (1 + 1e-9)
    # the penalty formulation (L-BFGS-B) gets close to the same design
    pen = ej.optimize_design(start, SPEEDS[-28:], ("radius", "h_rms"), bounds=bounds, constraints=[con],
                             numerics=NUM, tables=tab, method="penalty", penalty=1e3, max_iter=20, progress=False)
    print(pen.summary())
    assert pen.objective < 0.8 * pen.objective_initial and pen.constraints[0]["margin"] > -0.02
    # the report: what the objective is, where the peak sits, feasibility of start and design, what limits it
    text = res.summary()
    print(text)
    assert "smooth maximum of mu over the 28 speeds" in text
    assert "start INFEASIBLE, design feasible" in text and "(active)" in text
    assert res.active_constraints == [con.describe()] and "limited by: constraint min_gap" in text
    for initial in (True, False):
        p = res.peak(initial=initial)
        cv = res.curves_initial if initial else res.curves
        k = int(np.argmax(cv["mu"]))
        assert p["speed"] == SPEEDS[-28:][k] and p["mu"] == pytest.approx(float(np.max(cv["mu"])))
        assert p["regime"] in ("boundary", "mixed", "full film") and f"v = {p['speed']:.3g} m/s, {p['regime']}" in text
    assert len(repr(res).splitlines()) == 1 and len(repr(res)) < 400
    json.dumps(res.to_dict())


# -- command line ---------------------------------------------------------------------------------------------
def test_cli_fit_writes_json_and_png(tmp_path, tab, truth_curve):
    from ehl_jax.cli import main

    out = tmp_path / "fit"
    rc = main(["-q", "fit", str(example_path("stribeck")), "--case", "default", "--fit", "tau_contact,h_rms",
               "--cells", "96", "--max-iter", "3", "--out", str(out)])
    assert rc == 0
    doc = json.loads((out / "fit.json").read_text())
    assert set(doc["values"]) == {"tau_contact", "h_rms"} and doc["iterations"] <= 3
    assert doc["loss_history"][-1] < doc["loss_history"][0]
    assert (out / "fit.png").stat().st_size > 10_000 and (out / "case.json").exists()
    # the example data were made with tau_contact = 1.5 MPa, h_rms = 1.3 µm (default grid)
    assert doc["values"]["tau_contact"] == pytest.approx(1.5e6, rel=0.1)
    assert doc["values"]["h_rms"] == pytest.approx(1.3e-6, rel=0.1)


def test_cli_design_writes_report_figure_and_case(tmp_path, capsys):
    """``ehl-jax design SPEC.toml``: design.json (feasibility, active constraints, objective description, peak),
    design.png and case.json; a spec with a missing bound names the file and the key."""
    from ehl_jax.cli import main

    spec = tmp_path / "design.toml"
    spec.write_text(f"""case = "default"
params = ["radius", "h_rms"]
speeds = {SPEEDS[-28:].tolist()}
max_iter = 3
cells = 96
[start]
radius = 2e-3
h_rms = 0.5e-6
[bounds]
radius = [1e-3, 8e-3]
h_rms = [0.3e-6, 3e-6]
[[constraints]]
quantity = "min_gap"
speed = 1.0
op = ">="
limit = 25e-6
""")
    out = tmp_path / "design"
    assert main(["design", str(spec), "--out", str(out)]) == 0
    err = capsys.readouterr().err
    assert "start INFEASIBLE" in err and "limited by" in err
    doc = json.loads((out / "design.json").read_text())
    assert doc["feasible_initial"] is False and "smooth maximum" in doc["objective_description"]
    assert set(doc["peak"]) == {"mu", "speed", "regime", "edge"} and doc["iterations"] <= 3
    assert (out / "design.png").stat().st_size > 10_000 and (out / "case.json").exists()
    bad = tmp_path / "bad.toml"
    bad.write_text(spec.read_text().replace("h_rms = [0.3e-6, 3e-6]\n", ""))
    assert main(["design", str(bad), "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err
    assert "bad.toml" in err and "bounds.h_rms" in err
    from ehl_jax.fitting.design_spec import read_design_spec

    assert read_design_spec(example_path("design")).constraints[0].limit == 25e-6


def test_cli_fit_bad_input(tmp_path, capsys):
    from ehl_jax.cli import main

    bad = tmp_path / "bad.csv"
    bad.write_text("speed [m/s], mu [-]\n1, x\n")
    assert main(["fit", str(bad), "--case", "default", "--out", str(tmp_path / "o")]) == 2
    assert "line 2, column 2" in capsys.readouterr().err
    good = example_path("stribeck")
    assert main(["fit", str(good), "--case", "default", "--fit", "q1", "--out", str(tmp_path / "o")]) == 2
    assert "table build" in capsys.readouterr().err


# -- transient (slow: the differentiated transient steps compile for ~1.5 min) ---------------------------------
RAMP = ej.Piecewise([0.0, 0.05], [0.0, 0.1])  # start-up from rest to 0.1 m/s in 50 ms
T_END = 0.25


@pytest.fixture(scope="module")
def ramp_run(tab):
    return ej.transient(TRUTH, RAMP, T_END, numerics=NUM, tables=tab, progress=False, error_check=False)


NAMES6 = ("tau_contact", "viscosity", "h_rms", "youngs_modulus", "radius", "load")


@pytest.fixture(scope="module")
def ramp_metric(tab, ramp_run):
    """mean μ over the start-up on the fixed time grid and length scale of a first run, and its central
    differences in ln x (relative step 1e-4) for the six listed fields."""
    tg, ell = ramp_run.time_grid, ramp_run.ell

    def metric(case):
        r = ej.transient(case, RAMP, T_END, numerics=NUM, tables=tab, time_grid=tg, length_scale=ell,
                         progress=False, error_check=False)
        return jnp.mean(jnp.asarray(r.mu))

    eps, fd = 1e-4, {}
    for k in NAMES6:
        x = float(getattr(TRUTH, k))
        fd[k] = (float(metric(TRUTH.replace(**{k: x * math.exp(eps)})))
                 - float(metric(TRUTH.replace(**{k: x * math.exp(-eps)})))) / (2 * eps)  # d/d ln x
    return metric, fd


@pytest.mark.slow
def test_transient_metric_forward_gradients_match_central_differences(ramp_run, ramp_metric):
    """d(mean μ over the start-up)/d ln x for the six listed fields through every implicitly differentiated step:
    forward mode (``ej.grad(mode="forward")``, six tangents in one run, and ``jax.jacfwd`` in ln x) against
    central differences: within 1e-4 relative. (``jax.vmap`` over *cases* does not pass through
    ``ej.transient``, whose stepping is Python-level on concrete primals: it refuses batch tracers with a
    ParameterError; batched tangents are fine.)"""
    metric, fd = ramp_metric
    x0 = np.array([float(getattr(TRUTH, k)) for k in NAMES6])
    val, fwd = ej.value_and_grad(metric, TRUTH, NAMES6, mode="forward")
    assert float(val) == pytest.approx(float(metric(TRUTH)), rel=1e-12)  # the batched-tangent run's primal
    # (the adaptive first run itself differs from a rerun on its own final grid by ~3e-5 relative)
    assert float(val) == pytest.approx(float(np.mean(np.asarray(ramp_run.mu))), rel=1e-4)
    jac = np.asarray(jax.jacfwd(lambda z: metric(TRUTH.replace(**{k: jnp.exp(z[i]) for i, k in enumerate(NAMES6)})))(
        jnp.log(jnp.asarray(x0))))
    worst = {k: (abs(float(fwd[k]) * x0[i] - fd[k]) / abs(fd[k]), abs(float(jac[i]) - fd[k]) / abs(fd[k]))
             for i, k in enumerate(NAMES6)}
    print("transient: relative error of d(mean mu)/d ln x (ej.grad forward, jax.jacfwd) vs central differences:",
          worst)
    assert all(np.all(np.isfinite(e)) and max(e) < 1e-4 for e in worst.values()), worst
    with pytest.raises(ParameterError, match="jit-traced"):
        jax.vmap(lambda tau: metric(TRUTH.replace(tau_contact=tau)))(jnp.asarray([1e6, 2e6]))


@pytest.mark.slow
def test_transient_metric_reverse_gradients_match_central_differences(ramp_metric):
    """The same derivatives by reverse mode (``ej.grad``: the discrete adjoint through every step, with the
    transposed Schur solve) against central differences: finite and within 1e-4 relative for all six fields.
    (E, R and w reach the dry start's Hertz gap, whose masked branch holds √(X²−1) at X = 1: their gradients must
    stay finite.)"""
    metric, fd = ramp_metric
    rev = ej.grad(metric, TRUTH, NAMES6)
    worst = {k: abs(float(rev[k]) * float(getattr(TRUTH, k)) - fd[k]) / abs(fd[k]) for k in NAMES6}
    print("transient: relative error of d(mean mu)/d ln x (ej.grad reverse) vs central differences:", worst)
    bad = [k for k in NAMES6 if not (np.isfinite(worst[k]) and worst[k] < 1e-4)]
    assert not bad, worst


@pytest.mark.slow
def test_recovery_from_ramp_startup_and_joint_fit(tab, ramp_run, truth_curve):
    """A ramp start-up time series (2 % noise) fitted from 2× off in τ1 and h_rms: standard errors cover the
    truth. Jointly with the 30-point Stribeck curve (weights 1 and 0.5): both within 3 % and covered."""
    t = np.arange(0.0, T_END + 1e-12, 0.0025)
    mu = np.interp(t, ramp_run.t, np.asarray(ramp_run.mu))
    ramp = TimeSeriesData(time=t, speed=np.asarray(RAMP.v(t)), mu=_noisy(mu, 3), name="ramp")
    curve = StribeckData(speed=SPEEDS, mu=_noisy(truth_curve[0]["mu"]), name="stribeck")
    start = TRUTH.replace(tau_contact=2e6, h_rms=2e-6)
    alone = ej.fit(start, ramp, ("tau_contact", "h_rms"), numerics=NUM, tables=tab, progress=False,
                   grid_check=False)
    joint = ej.fit(start, [curve, ramp], ("tau_contact", "h_rms"), weights=[1.0, 0.5], numerics=NUM, tables=tab,
                   progress=False, grid_check=False)
    for res, z in ((alone, 2.5), (joint, 2.0)):
        print(res.summary())
        assert res.converged
        for k in ("tau_contact", "h_rms"):
            truth = float(getattr(TRUTH, k))
            err = res.values[k] - truth
            print(f"  {k}: relative error {err / truth:+.3%}, standard error {res.std_errors[k] / truth:.3%}")
            assert abs(err) <= z * res.std_errors[k]
            if res is joint:
                assert abs(err) < 0.03 * truth


@pytest.mark.slow
def test_design_breakloose_objective(tab):
    """The breakloose peak of a ramp start-up as the design objective (forward mode through the transient run)."""
    ramp = dict(kinematics=RAMP, t_end=0.1)
    res = ej.optimize_design(TRUTH, SPEEDS[-28:], ("radius", "h_rms"),
                             bounds={"radius": (2e-3, 8e-3), "h_rms": (0.5e-6, 3e-6)},
                             constraints=[ej.Constraint("min_gap", speed=1.0, op=">=", limit=15e-6)],
                             objective="breakloose", ramp=ramp, numerics=NUM, tables=tab, max_iter=4, progress=False)
    print(res.summary())
    assert res.objective < res.objective_initial and res.feasible
