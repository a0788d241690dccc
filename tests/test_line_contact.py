"""The line-contact residual's structured Jacobian and the structured linear solvers ("elastic", "schur"; issue 3),
checked against forward-mode autodiff and a dense LU on perturbed states of a small grid, for every Couette scheme,
both sliding directions and v = 0, steady and transient (θ-method) rows."""

import jax
import jax.numpy as jnp
import numpy as np
import pytest

import ehl_jax as ej
from ehl_jax.line_contact.model import Model, Transient
from ehl_jax.tabulate import CaseTables, table_for

CASE = ej.Case.preset("default")


def _states(model, rng):
    """The rough-Hertz start, and the same with a film: positive fluid pressure in the centre, random perturbations."""
    y0 = model.dry_guess()
    n = model.n
    P = jnp.asarray(0.3 * np.exp(-(np.asarray(model.grid.x) / float(model.grid.ell)) ** 2))
    y1 = y0.at[n : 2 * n].set(P) + 0.05 * jnp.asarray(rng.standard_normal(y0.size))
    return y0, y1


CONFIGS = [("upwind2", 2e-3, False, "chks"), ("upwind2", -2e-3, True, "chks"), ("upwind2", -2e-3, False, "fb"),
           ("upwind2", 0.0, True, "chks"), ("upwind", -2e-3, False, "chks"), ("central", 2e-3, False, "chks")]


@pytest.mark.parametrize("config", [*CONFIGS[:3], *[pytest.param(c, marks=pytest.mark.slow) for c in CONFIGS[3:]]])
def test_structured_jacobian_and_schur_solve(config):
    """(The default suite runs upwind2 forward steady and reverse transient, and the Fischer–Burmeister rows; v = 0,
    upwind, central are slow: one compile each.)"""
    rng = np.random.default_rng(1)
    ct = CaseTables(table_for(CASE), CASE.replace(name=""))
    for couette, v, transient, ncp in [config]:
        models = [Model.build(ct, v, ej.Numerics(n_cells=40, couette=couette, linear_solver=s, complementarity=ncp))
                  for s in ("elastic", "schur", "dense")]
        model = models[0]

        @jax.jit
        def check(y, b):
            tr = None
            if transient:
                tr = Transient(gap_prev=1.02 * model.fields(y)["gap"], out_prev=jnp.zeros(model.n),
                               dt=jnp.asarray(1e-3), theta=jnp.asarray(0.5))
            J_ad = jax.jacfwd(lambda z: model.residual(z, v, tr))(y)
            xs = [solve(factor(y), b) for factor, solve in (m.linear_solver(v, tr) for m in models)]
            return J_ad, model.jacobian(y, v, tr), jnp.linalg.solve(J_ad, b), xs

        for y in _states(model, rng):
            J_ad, J, x_ref, xs = check(y, jnp.asarray(rng.standard_normal(y.size)))
            where = (couette, v, transient, ncp)
            assert float(jnp.max(jnp.abs(J - J_ad))) <= 1e-12 * float(jnp.max(jnp.abs(J_ad))), where
            for name, x in zip(("elastic", "schur", "dense"), xs):
                assert float(jnp.linalg.norm(x - x_ref)) <= 1e-9 * float(jnp.linalg.norm(x_ref)), (name, *where)


@pytest.mark.slow
def test_stribeck_schur_equals_dense():
    speeds = np.geomspace(1e-6, 1.0, 8)
    b = ej.stribeck(CASE, speeds, numerics=ej.Numerics(n_cells=96, linear_solver="dense"))
    for solver in ("elastic", "schur"):
        a = ej.stribeck(CASE, speeds, numerics=ej.Numerics(n_cells=96, linear_solver=solver))
        np.testing.assert_allclose(np.asarray(a.mu), np.asarray(b.mu), rtol=1e-9, err_msg=solver)
        np.testing.assert_allclose(np.asarray(a.min_gap), np.asarray(b.min_gap), rtol=1e-9, err_msg=solver)


def test_numerics_rejects_unknown_options():
    with pytest.raises(ValueError, match="linear_solver"):
        ej.Numerics(linear_solver="qr")
    with pytest.raises(ValueError, match="complementarity"):
        ej.Numerics(complementarity="min")
    with pytest.raises(ej.ParameterError, match="Numerics.couette.*'upwind2' \\(Upwind2\\(\\)\\)"):
        ej.Numerics(couette=2)
    with pytest.raises(ej.ParameterError, match="Numerics.linear_solver"):
        ej.Numerics(linear_solver=ej.Upwind())  # a scheme of another kind


def test_numerics_choices_are_objects_and_the_names_are_shorthands():
    """A name and its object give the same Numerics (equal and of equal hash, so one compiled program serves both)
    and the same residual; every scheme of a kind is reachable by its name, default first."""
    pairs = [("couette", ej.CouetteScheme, [ej.Upwind2(), ej.Upwind(), ej.Central()]),
             ("complementarity", ej.Complementarity, [ej.CHKS(), ej.FischerBurmeister()]),
             ("linear_solver", ej.LinearSolver, [ej.ElasticLU(), ej.SchurLU(), ej.DenseLU()])]
    default = ej.Numerics()
    for field, kind, objects in pairs:
        assert [c.name for c in kind.choices()] == [str(o) for o in objects], field
        assert getattr(default, field) == objects[0], field
        for obj in objects:
            a, b = ej.Numerics(n_cells=40, **{field: obj}), ej.Numerics(n_cells=40, **{field: obj.name})
            assert a == b and hash(a) == hash(b) and isinstance(getattr(b, field), type(obj)), (field, obj)
    ct = CaseTables(table_for(CASE), CASE.replace(name=""))
    m_obj = Model.build(ct, 1e-3, ej.Numerics(n_cells=40, couette=ej.Central(), complementarity=ej.FischerBurmeister()))
    m_str = Model.build(ct, 1e-3, ej.Numerics(n_cells=40, couette="central", complementarity="fb"))
    y = jnp.concatenate([jnp.full(40, -3.0), jnp.full(40, 0.1), jnp.ones(1)])
    assert np.array_equal(np.asarray(m_obj.residual(y, 1e-3)), np.asarray(m_str.residual(y, 1e-3)))


def test_ncp_functions_vanish_exactly_on_the_smoothed_complementarity_set():
    """Both NCP functions are zero iff a ≥ 0, b ≥ 0 and a·b = ε² (so "chks" and "fb" define the same discrete
    solution), positive inside the positive quadrant below that hyperbola and negative where a or b < 0."""
    from ehl_jax.line_contact.reynolds import chks, fischer_burmeister

    eps = 1e-9
    rng = np.random.default_rng(3)
    a = eps * np.exp(rng.uniform(-10, 10, 2000))  # wider ratios: f is below the round-off of max(a, b)
    on = (a, eps**2 / a)
    for f in (chks, fischer_burmeister):
        scale = np.maximum(on[0], on[1])
        assert np.max(np.abs(np.asarray(f(*on, eps))) / scale) < 1e-14, f.__name__
        assert np.all(np.asarray(f(0.5 * on[0], 0.5 * on[1], eps)) < 0)  # inside: a·b < ε²
        assert np.all(np.asarray(f(2.0 * on[0], 2.0 * on[1], eps)) > 0)  # outside: a·b > ε²
        assert np.all(np.asarray(f(-on[0], on[1], eps)) < 0) and np.all(np.asarray(f(on[0], -on[1], eps)) < 0)


@pytest.mark.slow
def test_chks_and_fischer_burmeister_give_the_same_stribeck_curve():
    """Same complementarity (p·R = ε²), different Newton paths: the curves agree to the Newton tolerance (measured
    ≤ 4e-6 relative at 320 cells; the solid load ratio is the most sensitive, where it is small). Slow: two
    compiles; the default suite checks the Fischer–Burmeister rows and their Jacobian in
    test_structured_jacobian_and_schur_solve."""
    speeds = np.geomspace(1e-6, 1.0, 8)
    a = ej.stribeck(CASE, speeds, numerics=ej.Numerics(n_cells=96))
    b = ej.stribeck(CASE, speeds, numerics=ej.Numerics(n_cells=96, complementarity="fb"))
    for key in ("mu", "min_gap", "central_gap"):
        np.testing.assert_allclose(np.asarray(getattr(a, key)), np.asarray(getattr(b, key)), rtol=1e-6, err_msg=key)
    sl_a, sl_b = np.asarray(a.solid_load_ratio), np.asarray(b.solid_load_ratio)
    assert np.max(np.abs(sl_a - sl_b)) < 1e-7


def test_the_cavitation_floor_of_a_guess_raises_negative_fluid_pressures_to_zero_and_nothing_else():
    """``Model.cavitation_floor``: every root has P > 0 (the NCP functions vanish only where p·R = ε², p, R ≥ 0), so a
    guess's negative fluid pressures are raised to 0; ln π, u0 and the entries after the film state (a driven
    state's) are left as they are."""
    ct = CaseTables(table_for(CASE), CASE)
    m = Model.build(ct, 1e-3, ej.Numerics(n_cells=24))
    rng = np.random.default_rng(5)
    y = jnp.asarray(rng.standard_normal(2 * 24 + 1 + 2))  # film state and two drive entries
    out = np.asarray(m.cavitation_floor(y))
    y = np.asarray(y)
    np.testing.assert_array_equal(out[24:48], np.maximum(y[24:48], 0.0))
    np.testing.assert_array_equal(np.delete(out, np.s_[24:48]), np.delete(y, np.s_[24:48]))
    assert np.any(y[24:48] < 0)


@pytest.mark.parametrize("n", [97, 161, 321, 641])
def test_blocked_lu_solve_matches_a_dense_solve_and_its_transpose(n):
    """The reduced system's solve with the LU factors cut into blocks (:func:`tri_blocks`: 1, 2, 4 and 8 blocks at
    these sizes): aᵀx = b to round-off, and its transpose (reverse mode) solves a x = c."""
    from ehl_jax.line_contact.linear_solvers import _lu_factors, _lu_solve_t, tri_blocks

    rng = np.random.default_rng(n)
    a = rng.standard_normal((n, n)) + np.diag(rng.uniform(1.0, 3.0, n)) * np.sqrt(n)
    b, c = rng.standard_normal(n), rng.standard_normal(n)
    f = jax.jit(_lu_factors)(jnp.asarray(a))
    assert ("lu" in f) == (tri_blocks(n) == 1) and len(f.get("diag", (0,))) == tri_blocks(n)
    x = jax.jit(_lu_solve_t)(f, jnp.asarray(b))
    np.testing.assert_allclose(np.asarray(x), np.linalg.solve(a.T, b), rtol=0, atol=1e-12 * np.abs(x).max())
    xt = jax.jit(lambda c: jax.linear_transpose(lambda r: _lu_solve_t(f, r), jnp.asarray(b))(c)[0])(jnp.asarray(c))
    np.testing.assert_allclose(np.asarray(xt), np.linalg.solve(a, c), rtol=0, atol=1e-12 * np.abs(xt).max())
