"""Damped Newton's method for F(y; θ) = 0 with implicit differentiation (custom JVP at the root).

* Linear systems by the caller's factorisation (``linsolve``: for the line contact the reduced (N+1)² system of
  :meth:`Model.linear_solver`), or by default an LU of the forward-mode Jacobian.
* Step control: the step is scaled so that no ln p_cont entry changes by more than ``max_dlog``; then halving
  (up to 20 times) until Deuflhard's natural-monotonicity test holds, ‖J⁻¹F(y + t·dy)‖ ≤ (1 − t/4)‖dy‖ (the
  simplified correction with the same factors); failing that, a trial that lowers ‖F‖ (Armijo on ‖F‖) or that
  is converged is accepted. A trial step that yields a non-finite residual counts as a failed trial, never as a
  result. After a full, contracting step, chord steps reuse the factors while they contract by ½. A sequence of
  neighbouring problems (the time steps of a transient) may pass the last solve's factors in: Broyden steps with
  them as the initial Jacobian come first, and a Jacobian is formed only where they stop making progress.
* Convergence: max-norm of the scaled residual ≤ tol, or ≤ STALL_FACTOR·tol at an iterate where the damped step
  stalls (no trial passes any test: the iterate cannot be improved in float64). Such floors occur at a film front
  invading a closed soft contact: the front cell's Reynolds row moves by 1e5 per unit of the ln π two cells
  upstream (the second-order upwind face's limiter), which Newton knows to ~1e-14, so the row's floor is ~1e-9
  (measured: 1.3e-9 against tol = 1e-9, a 6.6 nm seed-spectrum cylinder at t = 0.017 s, with the Reynolds rows
  scaled without ``Numerics.volume_floor``; with it, that run and the 1 nm and 3 nm glass invasions finish with
  STALL_FACTOR = 1 too, so the acceptance is a safeguard). The returned status
  says whether it converged, in how many iterations, and the final residual, so the caller can retry or report;
  the root itself is never NaN-poisoned silently (a failed solve returns its last finite iterate with
  ``converged = False``).
* Gradients: the implicit function theorem, dy*/dθ = −J⁻¹ ∂F/∂θ — never by unrolling. The iteration runs on
  stop-gradient copies of the parameters; a custom JVP at the root (:func:`_at_root`) solves the tangent system
  with the same structured factorisation the Newton steps use (``linsolve``), and JAX transposes that linear
  solve for reverse mode. So one gradient costs one extra factorisation and one JVP of F per solve, not a dense
  ``jacfwd`` Jacobian and a (2N+1)² LU.
"""

from __future__ import annotations

from typing import Callable, NamedTuple

import equinox as eqx
import jax
import jax.numpy as jnp

from .. import _config  # noqa: F401

#: a stalled iterate is accepted if its residual is within this factor of the tolerance (see the module docstring)
STALL_FACTOR = 10.0
#: Broyden steps at most from the factors of an earlier solve (``newton_solve(..., factors=)``): B₀ is that
#: Jacobian, and each step's rank-one update learns where the new problem's Jacobian differs from it. A film front
#: crossing a cell changes a few Reynolds rows; chord steps with the old factors then stall (contraction 0.75),
#: while Broyden's method learns that low-rank difference (seed Fig. 9 at t ≈ 0.2 s: 7–10 steps to ~5e-12)
LAGGED_BROYDEN = 12
#: after this many Broyden steps, their best iterate must have cut the merit ‖B₀⁻¹F‖ to BROYDEN_PROGRESS of the
#: first correction's size, else Newton takes over (a diverging or wandering sequence is not run to the cap)
BROYDEN_PATIENCE = 3
BROYDEN_PROGRESS = 0.05


class NewtonStatus(NamedTuple):
    converged: jax.Array
    iterations: jax.Array
    residual: jax.Array  # max-norm of the final scaled residual


def dense_lu():
    """``(factor(J), solve(factors, b))`` by lineax's partial-pivoting LU: factor once, solve many (the Newton
    step, its line-search corrections and chord steps share one factorisation); linear in b, so JAX transposes the
    solve for reverse mode."""
    import lineax as lx

    lu = lx.LU()

    def factor(J):
        return lu.init(lx.MatrixLinearOperator(J), {})

    def solve(state, b):
        return lu.compute(state, b, {})[0]

    return factor, solve


def _dense_linsolve(F):
    factor_J, solve = dense_lu()

    def make(args):
        def factor(y):
            return factor_J(jax.jacfwd(F)(y, args))

        return factor, solve

    return make


def _stop(tree):
    return jax.tree_util.tree_map(lambda x: jax.lax.stop_gradient(x) if eqx.is_inexact_array(x) else x, tree)


@eqx.filter_custom_jvp
def _at_root(y, args, *, F, linsolve):
    """Identity on the root y* of F(·; args); its JVP is the implicit function theorem."""
    return y


@_at_root.def_jvp
def _at_root_jvp(primals, tangents, *, F, linsolve):
    y, args = primals
    _, t_args = tangents
    if all(t is None for t in jax.tree_util.tree_leaves(t_args, is_leaf=lambda t: t is None)):
        return y, None
    t_args = jax.tree_util.tree_map(lambda a, t: jnp.zeros_like(a) if (t is None and eqx.is_inexact_array(a)) else t,
                                    args, t_args, is_leaf=lambda t: t is None)
    _, dF = eqx.filter_jvp(lambda a: F(y, a), (args,), (t_args,))
    factor, solve = linsolve(args)
    return y, -solve(factor(y), dF)  # linear in dF: JAX transposes it (triangular/tridiagonal solves) for grad


def root_cotangents(factors, solve, y_bar, residual_of, params):
    """Reverse mode at a root y* of F(y; params) = 0 (implicit function theorem): λ = J⁻ᵀȳ with the Newton
    factorisation ``factors`` of J = ∂F/∂y at y* (``solve(factors, b)`` = J⁻¹b, transposed by JAX), and the
    parameters' cotangents −(∂F/∂params)ᵀλ, ``residual_of(params)`` being F(y*; params)."""
    (lam,) = jax.linear_transpose(lambda b: solve(factors, b), y_bar)(y_bar)
    _, pullback = jax.vjp(residual_of, params)
    (bar,) = pullback(-lam)
    return bar


def newton_solve(F: Callable, y0, args=None, *, tol: float, max_iter: int, max_dlog: float, n_log: int,
                 chord: int = 4, linsolve: Callable | None = None, weights: Callable | None = None,
                 retry_from=None, factors=None, use_factors=None):
    """Solve F(y, args) = 0 from y0; the root is differentiable in ``args`` (any pytree; its inexact arrays) by
    the implicit function theorem. ``n_log``: the first n_log entries are logarithms (step-limited);
    ``linsolve(args)`` → ``(factor(y), solve(factors, b))`` for the linear systems J(y)·d = b (default: LU of
    ``jax.jacfwd(F)``; e.g. ``lambda a: Model.linear_solver(...)``), used by the Newton steps and by the tangent
    solve; ``chord``: most chord (simplified-Newton) steps per Jacobian.

    Damping is affine covariant (Deuflhard's natural monotonicity test): a trial y + t·Δy is accepted when the
    simplified Newton correction Δ̄ = −J⁻¹F(y + tΔy), computed with the same LU factors, satisfies
    ‖Δ̄‖ ≤ (1 − t/4)‖Δy‖. Unlike a test on ‖F‖, it does not depend on how the equations are scaled — which
    matters here: the far-field gap rows of a line contact respond to the total load through the log kernel
    and would otherwise dominate a residual-norm merit function and stall the iteration.

    ``weights(y, args)``: per-equation factors (≤ 1) of |F| in the convergence test max|w·F| ≤ tol (default 1),
    for equations whose round-off floor would otherwise reach the tolerance; the iterates do not depend on them.

    ``retry_from`` (m, n): further guesses, each solved in turn while the solves before it failed (and
    ``max_iter`` > 0); the result and status are those of the last attempt. The attempts are one loop around one
    iteration, so the compiled program holds a single copy of the solver: each copy costs seconds of XLA compile.

    The program holds one copy of the residual and one linear solve per loop it appears in (the start, the damped
    trial — its first try is the loop's first pass, not a separate evaluation — and the chord steps).

    ``factors`` (with the traced flag ``use_factors``): the factorisation of an earlier solve (of a neighbouring
    problem: the last time step). Before any Jacobian is formed, Broyden's (good) method runs with that Jacobian
    as B₀ (:data:`LAGGED_BROYDEN` steps at most, in Kelley's recursion: one residual, one solve with the factors
    and a few dot products per step). It stops where a step is longer than the first correction, changes a live
    ln π by more than ``max_dlog`` or yields a non-finite residual, or where after :data:`BROYDEN_PATIENCE` steps
    the best merit ‖B₀⁻¹F‖ is still above BROYDEN_PROGRESS of the first; Newton then goes on from the iterate of
    least merit. Returns ``(y, status, factors)``: the factors of the last Jacobian formed (``factors`` itself if
    none was). The root does not depend on the factors used on the way, except within the tolerance.
    """

    if linsolve is None:
        linsolve = _dense_linsolve(F)
    lagged = factors is not None
    if lagged and retry_from is not None:
        raise ValueError("newton_solve: factors and retry_from cannot be combined")
    # the iteration sees no tangents (stop-gradient parameters): it is never differentiated or unrolled
    args_c = _stop(args)
    factor, lsolve = linsolve(args_c)

    def Fc(y):
        return F(y, args_c)

    def rnorm(y, r):
        return jnp.max(jnp.abs(r) if weights is None else jnp.abs(r) * weights(y, args_c))

    def finite_norm(v):
        ok = jnp.all(jnp.isfinite(v))
        return jnp.where(ok, jnp.linalg.norm(v), jnp.inf)

    def big_log_change(y, dy):
        """The largest change of a live ln π entry (far from contact ln π is a linear proxy of the gap)."""
        if not n_log:
            return jnp.asarray(0.0, y.dtype)
        lg, dlg = y[:n_log], dy[:n_log]
        live = (lg > -40.0) | (lg + dlg > -40.0)
        return jnp.max(jnp.where(live, jnp.abs(dlg), 0.0))

    def lagged_broyden(y, r, f, use):
        """Broyden's (good) method with B₀ the earlier Jacobian of the factors ``f`` (see :data:`LAGGED_BROYDEN`)."""
        s0 = lsolve(f, -r)
        n0 = finite_norm(s0)
        go = use & jnp.isfinite(n0) & (big_log_change(y, s0) <= max_dlog) & (rnorm(y, r) > tol)
        m = LAGGED_BROYDEN
        S = jnp.zeros((m + 1, y.shape[0]), y.dtype).at[0].set(jnp.where(go, s0, 0.0))
        Q = jnp.zeros((m + 1, m + 1), y.dtype).at[0, 0].set(jnp.where(go, n0**2, 0.0))  # Gram matrix S Sᵀ
        idx = jnp.arange(m)

        def c_(c):
            return c[-1] & (c[7] < m)

        def b_(c):
            yc, rc, yb, rb, nb, S, Q, k, _ = c
            s = S[k]
            yt = yc + s
            rt = Fc(yt)
            fin = jnp.all(jnp.isfinite(rt))
            done = fin & (rnorm(yt, rt) <= tol)
            z0 = lsolve(f, -rt)  # −B₀⁻¹F: the merit of yt, and the start of the next step's recursion
            nz = finite_norm(z0)
            better = fin & (done | (nz < nb))
            yb, rb, nb = jnp.where(better, yt, yb), jnp.where(better, rt, rb), jnp.where(better, nz, nb)
            # the next step from the stored ones, Kelley's recursion for B_k⁻¹ (Sherman–Morrison) in closed form:
            # z = z0 + Σ_j c_j S[j+1] (j < k), with (SS_j c_j − Σ_{i<j} (S_j·S_{i+1}) c_i) = S_j·z0, a lower
            # triangular m×m system on the Gram matrix (a handful of operations instead of one per stored step)
            live = idx < k
            diag = jnp.maximum(jnp.diag(Q)[:m], 1e-300)
            A = jnp.where(live[:, None] & (idx[None, :] < idx[:, None]), -Q[:m, 1:], 0.0)
            A = A + jnp.diag(jnp.where(live, diag, 1.0))
            g = jnp.where(live, S[:m] @ z0, 0.0)
            cj = jax.lax.linalg.triangular_solve(A, g[:, None], left_side=True, lower=True)[:, 0]
            z = z0 + cj @ S[1:]
            ss = jnp.maximum(Q[k, k], 1e-300)
            den = 1.0 - jnp.vdot(s, z) / ss
            sn = z / jnp.where(den != 0.0, den, 1.0)
            nsn = finite_norm(sn)
            ok = (fin & (den != 0.0) & (nsn <= n0) & (big_log_change(yt, sn) <= max_dlog)
                  & ((k < BROYDEN_PATIENCE) | (nb <= BROYDEN_PROGRESS * n0)))
            sn = jnp.where(ok, sn, 0.0)
            S = S.at[k + 1].set(sn)
            q = S @ sn
            Q = Q.at[k + 1, :].set(q).at[:, k + 1].set(q)
            return (jnp.where(fin, yt, yc), jnp.where(fin, rt, rc), yb, rb, nb, S, Q, k + 1, ok & ~done & fin)

        c0 = (y, r, y, r, n0, S, Q, jnp.asarray(0), go)
        _, _, yb, rb, *_ = jax.lax.while_loop(c_, b_, c0)
        return yb, rb

    def solve(y_init, f_init=None, use_init=None):
        def cond(c):
            y, r, it, stalled = c[:4]
            return (rnorm(y, r) > tol) & (it < max_iter) & (~stalled)

        def body(c):
            y, r, it, _ = c[:4]
            lu = factor(y)
            dy = lsolve(lu, -r)
            dy = jnp.where(jnp.all(jnp.isfinite(dy)), dy, -r)  # singular Jacobian: fall back to a residual step
            # limit the change of ln p only where p matters
            big = big_log_change(y, dy)
            t0 = jnp.minimum(1.0, max_dlog / jnp.maximum(big, 1e-300))  # first trial damping
            ndy = jnp.linalg.norm(dy)

            def trial(t):
                rt = Fc(y + t * dy)
                dbar = lsolve(lu, -rt)  # the simplified correction: monotonicity test, then the first chord step
                return rt, dbar, finite_norm(dbar)

            def ls_cond(s):
                t, _, _, nbar, k = s
                return (nbar > (1.0 - 0.25 * t) * ndy) & (k < 20)

            # the first trial (t = t0) is the loop's first pass (k = −1 → 0) and is kept for the test below
            def ls_body(s):
                t, _, _, _, k, f0 = s
                t = jnp.where(k < 0, t0, 0.5 * t)
                out = trial(t)
                return (t, *out, k + 1, jax.tree_util.tree_map(lambda a, b: jnp.where(k < 0, a, b), out, f0))

            blank = (r, dy, jnp.asarray(jnp.inf))
            t, rt, dbar, nbar, k, first = jax.lax.while_loop(
                lambda s: ls_cond(s[:5]) | (s[4] < 0), ls_body, (t0, *blank, jnp.asarray(-1), blank))
            accept = jnp.isfinite(nbar) & (nbar <= (1.0 - 0.25 * t) * ndy)
            # near the tolerance the monotonicity test can fail on round-off of the corrections (ln π of a
            # far-field gap of 10⁵ h_rms is ≈ −10⁵): there the first trial is taken if it halves the residual
            r0 = rnorm(y, r)
            take0 = (~accept) & (r0 <= 1e3 * tol) & jnp.all(jnp.isfinite(first[0])) & (
                rnorm(y + t0 * dy, first[0]) <= 0.5 * r0)
            t, rt, dbar, nbar = (jnp.where(take0, a, b) for a, b in zip((t0, *first), (t, rt, dbar, nbar)))
            accept = accept | take0
            # fallback: the smallest trial still lowers the residual norm (Armijo on ‖F‖)
            accept = accept | (jnp.all(jnp.isfinite(rt)) & (jnp.linalg.norm(rt) < (1.0 - 1e-4 * t) * jnp.linalg.norm(r)))
            # a converged-to-round-off correction may not shrink any further: accept it if the residual is small
            accept = accept | (jnp.all(jnp.isfinite(rt)) & (rnorm(y + t * dy, rt) <= tol))
            y_new = jnp.where(accept, y + t * dy, y)
            r_new = jnp.where(accept, rt, r)

            # Chord steps (Shamanskii): after a full step in the contracting phase the simplified correction −J⁻¹F
            # with the same LU factors is a cheap next iterate (one residual and one back-substitution instead of a
            # Jacobian and a factorisation); taken while it contracts by at least ½ per step. The state carries the
            # correction d at yc, so the contraction test comes before the residual it would cost (and the first d
            # is the line search's simplified correction, not solved again).
            def ch_cond(s):
                yc, rc, d, nd, dprev, k, go = s
                return go & (nd <= 0.5 * dprev) & (rnorm(yc, rc) > tol) & (k < chord)

            def ch_body(s):
                yc, rc, d, nd, dprev, k, _ = s
                yt = yc + d
                rt2 = Fc(yt)
                ok = jnp.all(jnp.isfinite(rt2))
                d2 = lsolve(lu, -rt2)
                return (jnp.where(ok, yt, yc), jnp.where(ok, rt2, rc), d2, finite_norm(d2), nd, k + 1, ok)

            theta = nbar / jnp.maximum(ndy, 1e-300)  # Deuflhard's contraction estimate of the step just taken
            go = accept & (t == 1.0) & (theta < 0.5) & (chord > 0)
            y_new, r_new, *_ = jax.lax.while_loop(ch_cond, ch_body, (y_new, r_new, dbar, nbar, ndy, jnp.asarray(0), go))
            return (y_new, r_new, it + 1, ~accept) + ((lu,) if f_init is not None else ())

        r0 = Fc(y_init)
        if f_init is not None:
            y_init, r0 = lagged_broyden(y_init, r0, f_init, use_init)
        extra = (f_init,) if f_init is not None else ()
        y, r, it, stalled, *f_out = jax.lax.while_loop(cond, body,
                                                       (y_init, r0, jnp.asarray(0), jnp.asarray(False), *extra))
        rn = jnp.where(jnp.all(jnp.isfinite(r)), rnorm(y, r), jnp.inf)
        # a stalled iterate (no damped trial passes any test) cannot be improved in float64: within STALL_FACTOR of
        # the tolerance its residual is the round-off floor of an ill-conditioned row, and it is accepted
        st = NewtonStatus((rn <= tol) | (stalled & (rn <= STALL_FACTOR * tol)), it.astype(jnp.int32), rn)
        return (y, st, f_out[0]) if f_init is not None else (y, st)

    y0 = jax.lax.stop_gradient(y0)
    if lagged:
        y, status, f_out = solve(y0, _stop(factors), jnp.asarray(use_factors, bool))
        return _at_root(y, args, F=F, linsolve=linsolve), status, f_out
    if retry_from is None:
        y, status = solve(y0)
    else:
        guesses = jnp.concatenate([y0[None], jax.lax.stop_gradient(jnp.asarray(retry_from, y0.dtype))])

        def a_cond(c):
            k, _, st = c
            return (k < guesses.shape[0]) & ~st.converged & ((k == 0) | (jnp.asarray(max_iter) > 0))

        def a_body(c):
            k, _, _ = c
            return (k + 1, *solve(guesses[k]))

        none = NewtonStatus(jnp.asarray(False), jnp.asarray(0, jnp.int32), jnp.asarray(jnp.inf, y0.dtype))
        _, y, status = jax.lax.while_loop(a_cond, a_body, (jnp.asarray(0), y0, none))
    return _at_root(y, args, F=F, linsolve=linsolve), status
