"""Newton's method with implicit differentiation (solvers/newton.py): the root's derivatives against closed forms,
forward against reverse mode (dot-product test: reverse mode is JAX's transpose of the structured tangent solve),
the Schur tangent solve against the dense LU on the line-contact model, and vmap against a loop."""

import jax
import jax.numpy as jnp
import numpy as np
import pytest

import ehl_jax as ej
from ehl_jax.line_contact.model import Model
from ehl_jax.solvers.newton import newton_solve
from ehl_jax.solvers.steady import solve_state
from ehl_jax.tabulate import CaseTables, table_for


def _toy(theta):
    """y = (√θ0, θ1 √θ0): the root of F(y; θ) = (y0² − θ0, y1 − θ1 y0), solved from (1, 0)."""
    F = lambda y, th: jnp.stack([y[0] ** 2 - th[0], y[1] - th[1] * y[0]])  # noqa: E731
    y, st = newton_solve(F, jnp.array([1.0, 0.0]), theta, tol=1e-13, max_iter=50, max_dlog=2.0, n_log=0)
    return y, st


def test_root_derivatives_are_the_closed_form():
    th = jnp.array([2.0, 3.0])
    y, st = _toy(th)
    assert bool(st.converged)
    s = np.sqrt(2.0)
    np.testing.assert_allclose(y, [s, 3.0 * s], rtol=1e-13)
    exact = np.array([[0.5 / s, 0.0], [3.0 * 0.5 / s, s]])  # ∂y/∂θ
    np.testing.assert_allclose(jax.jit(jax.jacfwd(lambda t: _toy(t)[0]))(th), exact, rtol=1e-12, atol=1e-15)
    np.testing.assert_allclose(jax.jit(jax.jacrev(lambda t: _toy(t)[0]))(th), exact, rtol=1e-12, atol=1e-15)
    ths = jnp.array([[2.0, 3.0], [5.0, -1.0], [0.5, 0.25]])
    g = jax.grad(lambda t: jnp.sum(_toy(t)[0]))
    batched = jax.jit(jax.vmap(g))(ths)
    looped = np.stack([jax.jit(g)(t) for t in ths])
    np.testing.assert_allclose(batched, looped, rtol=1e-13)


def test_the_status_has_no_derivative():
    g = jax.jit(jax.grad(lambda t: _toy(t)[1].residual + jnp.sum(_toy(t)[0])))(jnp.array([2.0, 3.0]))
    np.testing.assert_allclose(g, [0.5 / np.sqrt(2.0) * (1.0 + 3.0), np.sqrt(2.0)], rtol=1e-12)


def test_a_failed_guess_is_retried_from_the_next_and_the_root_keeps_its_derivatives():
    """``retry_from``: y² = θ from y = 0 (a singular Jacobian: the residual-step fallback, then Newton, do not reach
    the tolerance in 3 iterations) fails; the second guess converges to √θ and the status is that of the second
    attempt. The derivative is the implicit one, d√θ/dθ = 1/(2√θ), in forward and
    reverse mode through the retry loop; with max_iter = 0 nothing is retried."""
    F = lambda y, th: y**2 - th  # noqa: E731

    def solve(th, max_iter=3):
        return newton_solve(F, jnp.array([0.0]), th, tol=1e-13, max_iter=max_iter, max_dlog=2.0, n_log=0,
                            retry_from=jnp.array([[1.0]]))

    th = jnp.array([2.0])
    alone = newton_solve(F, jnp.array([0.0]), th, tol=1e-13, max_iter=3, max_dlog=2.0, n_log=0)[1]
    assert not bool(alone.converged)
    y, st = jax.jit(solve)(th)
    assert bool(st.converged) and float(y[0]) == pytest.approx(np.sqrt(2.0), rel=1e-13)
    assert 0 < int(st.iterations) <= 3  # the second attempt's count
    d = 0.5 / np.sqrt(2.0)
    assert float(jax.jit(jax.jacfwd(lambda t: solve(t)[0]))(th)[0, 0]) == pytest.approx(d, rel=1e-12)
    assert float(jax.jit(jax.grad(lambda t: solve(t)[0][0]))(th)[0]) == pytest.approx(d, rel=1e-12)
    y0, st0 = jax.jit(lambda t: solve(t, max_iter=0))(th)
    assert not bool(st0.converged) and float(y0[0]) == 0.0 and int(st0.iterations) == 0


def test_factors_of_an_earlier_solve_serve_broyden_steps_and_leave_the_root_and_its_derivative():
    """``factors=``: y³ + y = θ, from the root y1 at θ = 1 (a transient's last state). With the factors of the
    Jacobian at y1 the Broyden steps converge at θ = 1.005, so no Jacobian is formed (0 iterations, the factors
    come back unchanged) and the root is the plain solve's to the tolerance. Factors of a distant problem (the
    Jacobian at y = 10, 170 times the slope at the root) would need a step far longer than the first correction:
    the Broyden steps stop and Newton takes over; ``use_factors=False`` is the plain solve. The root's derivative
    is the implicit one, 1/(3y² + 1), whichever factors served."""
    from ehl_jax.solvers.newton import dense_lu

    F = lambda y, th: y**3 + y - th  # noqa: E731
    kw = dict(tol=1e-13, max_iter=50, max_dlog=2.0, n_log=0)
    factor, _ = dense_lu()
    y1, _ = newton_solve(F, jnp.array([0.5]), jnp.array([1.0]), **kw)
    f_near = factor(jax.jacfwd(F)(y1, jnp.array([1.0])))
    f_far = factor(jax.jacfwd(F)(jnp.array([10.0]), jnp.array([1.0])))

    def lagged(th, f, use=True):
        return newton_solve(F, y1, th, factors=f, use_factors=use, **kw)

    th = jnp.array([1.005])
    plain, st_p = newton_solve(F, y1, th, **kw)
    y, st, f_out = jax.jit(lagged)(th, f_near)
    assert bool(st.converged) and int(st.iterations) == 0 < int(st_p.iterations)
    assert float(y[0]) == pytest.approx(float(plain[0]), abs=1e-13)
    for a, b in zip(jax.tree_util.tree_leaves(f_out), jax.tree_util.tree_leaves(f_near)):
        np.testing.assert_array_equal(np.asarray(a), np.asarray(b))
    y2, st2, _ = lagged(th, f_far)
    assert bool(st2.converged) and int(st2.iterations) > 0
    assert float(y2[0]) == pytest.approx(float(plain[0]), abs=1e-13)
    y3, st3, _ = lagged(th, f_near, False)
    assert int(st3.iterations) == int(st_p.iterations) and float(y3[0]) == float(plain[0])
    d = 1.0 / (3.0 * float(plain[0]) ** 2 + 1.0)
    for f in (f_near, f_far):
        assert float(jax.grad(lambda t, f=f: lagged(t, f)[0][0])(th)[0]) == pytest.approx(d, rel=1e-10)


@pytest.mark.parametrize("rank", [1, 3])
def test_broyden_steps_learn_a_low_rank_change_of_the_jacobian_where_chord_steps_stall(rank):
    """A linear system A y = b whose matrix differs from the held factors' B₀ by rank r: A = B₀(I + 0.9 P), P the
    orthogonal projector on r random directions, so ρ(I − B₀⁻¹A) = 0.9 and chord steps with B₀ would contract by
    only 0.9 per step (the transient's film front crossing a cell: a few Reynolds rows change). Broyden's (good)
    method, started with B₀, terminates on a linear system in at most 2n steps and learns a rank-r difference in
    about 2r: the solve converges to A⁻¹b without forming a Jacobian (0 iterations, the factors come back
    unchanged)."""
    from ehl_jax.solvers.newton import LAGGED_BROYDEN, dense_lu

    rng = np.random.default_rng(rank)
    n = 12
    B0 = np.eye(n) * 3.0 + 0.3 * rng.standard_normal((n, n))
    Q, _ = np.linalg.qr(rng.standard_normal((n, rank)))
    A = jnp.asarray(B0 @ (np.eye(n) + 0.9 * Q @ Q.T))
    B0 = jnp.asarray(B0)
    assert np.max(np.abs(np.linalg.eigvals(np.eye(n) - np.linalg.solve(np.asarray(B0), np.asarray(A))))) == \
        pytest.approx(0.9, rel=1e-9)
    b = jnp.asarray(rng.standard_normal(n))
    factor, _ = dense_lu()
    f0 = factor(B0)
    F = lambda y, th: A @ y - th  # noqa: E731
    y, st, f_out = jax.jit(lambda th: newton_solve(F, jnp.zeros(n), th, tol=1e-12, max_iter=20, max_dlog=1e3,
                                                   n_log=0, factors=f0, use_factors=True))(b)
    assert 2 * rank + 2 <= LAGGED_BROYDEN
    assert bool(st.converged) and int(st.iterations) == 0
    np.testing.assert_allclose(np.asarray(y), np.linalg.solve(np.asarray(A), np.asarray(b)), rtol=0, atol=1e-11)
    for a, c in zip(jax.tree_util.tree_leaves(f_out), jax.tree_util.tree_leaves(f0)):
        np.testing.assert_array_equal(np.asarray(a), np.asarray(c))


CASE = ej.Case.preset("default")


@pytest.mark.slow
@pytest.mark.parametrize("v", [2e-3, -2e-3])
def test_structured_tangent_solve_matches_dense_and_its_transpose(v):
    """d y*/dθ for θ = (τ1, η, h_rms, E, load) on a 40-cell model: elastic and Schur tangent solves = dense LU (1e-9),
    and ⟨ȳ, (∂y*/∂θ)·θ̇⟩ = ⟨(∂y*/∂θ)ᵀȳ, θ̇⟩ (reverse mode, JAX's transpose of each structured solve) to 1e-10.
    (Slow only for its three compiles; the default suite checks gradients against finite differences.)"""
    tab = table_for(CASE)
    names = ("tau_contact", "viscosity", "h_rms", "youngs_modulus", "load")
    x0 = jnp.asarray([float(getattr(CASE, k)) for k in names])

    def root(x, solver):
        case = CASE.replace(name="", **{k: x[i] for i, k in enumerate(names)})
        model = Model.build(CaseTables(tab, case), abs(v), ej.Numerics(n_cells=40, linear_solver=solver))
        y, st = solve_state(model, jnp.asarray(v), jax.lax.stop_gradient(model.dry_guess()))
        return y, st.converged

    rng = np.random.default_rng(0)
    xdot = jnp.asarray(rng.standard_normal(5)) * x0
    jv, ok = {}, {}
    for s in ("elastic", "schur", "dense"):
        (_, ok[s]), (jv[s], _) = jax.jit(lambda x, s=s: jax.jvp(lambda z: root(z, s), (x,), (xdot,)))(x0)
    assert all(bool(v) for v in ok.values())
    scale = float(jnp.max(jnp.abs(jv["dense"])))
    for s in ("elastic", "schur"):
        np.testing.assert_allclose(jv[s], jv["dense"], rtol=0, atol=1e-9 * scale, err_msg=s)
        ybar = jnp.asarray(rng.standard_normal(jv[s].size))
        (xbar,) = jax.jit(lambda x, s=s: jax.vjp(lambda z: root(z, s)[0], x)[1](ybar))(x0)
        lhs, rhs = float(ybar @ jv[s]), float(xbar @ xdot)
        assert lhs == pytest.approx(rhs, rel=1e-10), s


def test_a_stalled_iterate_is_accepted_only_within_the_stall_factor_of_the_tolerance():
    """F(y) = y − θ plus a round-off-like floor that Newton cannot see (no derivative) and cannot remove: with a
    floor of a few tol the iteration stalls there and the iterate is accepted (the residual is round-off); with a
    floor of 100 tol it is reported as not converged, with its residual."""
    from ehl_jax.solvers.newton import STALL_FACTOR

    def make(amp):
        def F(y, th):
            noise = amp * (jnp.sin(1e13 * y + jnp.arange(y.shape[0])) - jnp.sin(2e13 * y))
            return y - th + jax.lax.stop_gradient(noise)

        return F

    tol, th = 1e-12, jnp.array([1.0, 2.0, 3.0])
    _, st = newton_solve(make(3e-12), jnp.zeros(3), th, tol=tol, max_iter=50, max_dlog=2.0, n_log=0)
    assert bool(st.converged) and float(st.residual) <= STALL_FACTOR * tol
    _, st = newton_solve(make(1e-10), jnp.zeros(3), th, tol=tol, max_iter=50, max_dlog=2.0, n_log=0)
    assert not bool(st.converged) and float(st.residual) > STALL_FACTOR * tol
