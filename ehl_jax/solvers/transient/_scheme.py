"""The θ-scheme of one time step (Crank–Nicolson, implicit Euler, variable-step BDF2): the model of a fixed grid,
one implicit step, the per-step observables and coefficients, and the jitted chunk of steps (``lax.scan``)."""

from __future__ import annotations

from functools import partial

import jax
import jax.numpy as jnp
import numpy as np

from ... import _config  # noqa: F401
from ..._programs import exported
from ...friction import FIELDS, SCALARS, observables
from ...line_contact.elasticity import influence_matrix, unit_elastic_operators
from ...line_contact.grid import make_grid
from ...line_contact.model import Model, Transient
from ...tabulate import CaseTables
from ..steady import solve_state
from . import _drive
from ._grid import STARTUP_STEPS

#: per-step scalars besides the observables: fluid volume, boundary outflow, the flat's sliding speed (the
#: kinematics' speed unless a spring drives it) and the drive's force over the load
EXTRA_SCALARS = ("volume", "boundary_outflow", "sliding_speed", "mu_drive")


# -- the jitted pieces ----------------------------------------------------------------------------------------------
def _model(case, tab, ell, num, ops=None) -> Model:
    """The model of a step; ``ops`` (:func:`unit_elastic_operators` of ``num``) where the caller computed them once
    outside its loops, else built here (the operators depend on x/ℓ only)."""
    grid = make_grid(ell, num)
    if num.linear_solver.kernel_inverse:
        ops = unit_elastic_operators(num) if ops is None else ops
        return Model(ct=CaseTables(tab, case), grid=grid, M=ops.M, num=num, ops=ops)
    return Model(ct=CaseTables(tab, case), grid=grid, M=influence_matrix(grid), num=num)


def _step_solve(model, v, tr, guess, factors=None, use_factors=None):
    """One implicit step: y* with F(y*; model, v, tr) = 0, and the status as floats [converged, iterations,
    residual]. Differentiated implicitly (:func:`ehl_jax.solvers.newton.newton_solve`: the tangent system is
    solved with the same Schur factorisation as the Newton steps; reverse mode transposes it). With ``factors``
    (an earlier step's factorisation, used where ``use_factors``): Broyden steps from them first, and the factors
    of the step's last Jacobian are returned as well."""
    solve = _drive.solve_step if _drive.is_driven(model, guess) else solve_state  # driven: v is the drive's speed
    out = solve(model, v, jax.lax.stop_gradient(guess), tr, factors=factors, use_factors=use_factors)
    y, st = out[:2]
    st = jnp.stack([st.converged.astype(y.dtype), st.iterations.astype(y.dtype), st.residual])
    return (y, st) if factors is None else (y, st, out[2])


def step_factors_like(model, y, v, tr):
    """Zeros shaped as the step's factorisation (the march's carry before its first Jacobian)."""
    factor, _ = _step_linear_solver(model, y, v, tr)
    shapes = jax.eval_shape(factor, y)
    return jax.tree_util.tree_map(lambda a: jnp.zeros(a.shape, a.dtype), shapes)


def _step_residual(model, y, v, tr):
    """The step's residual (film, or film + drive for a driven state)."""
    return _drive.residual(model, y, v, tr) if _drive.is_driven(model, y) else model.residual(y, v, tr)


def _step_linear_solver(model, y, v, tr):
    """``(factor, solve)`` of the step's Newton systems (``y`` only for its shape)."""
    return _drive.linear_solver(model, v, tr) if _drive.is_driven(model, y) else model.linear_solver(v, tr)


def _residual_norms(model, y, v, tr):
    """Max-norms of the film's residual blocks (gap, Reynolds, load) of a step's state."""
    r = _step_residual(model, y, v, tr)
    n2 = 2 * model.n + 1
    return model.block_norms(r[:n2], y[:n2])


def _boundary(model: Model, F, v):
    J, _ = model.fluxes(F, v)
    return J[-1] - J[0]


def _observables(model: Model, y, v):
    """(observables, film state, sliding speed) of a state at the kinematics' speed v (m/s)."""
    if _drive.is_driven(model, y):
        yf, vs = _drive.film_part(model, y), _drive.sliding_speed(model, y)
        obs = observables(model, yf, vs, direction=_drive.direction(model.ct.case, vs))
        return obs, yf, vs
    return observables(model, y, v), y, v


def _point_values(model: Model, y, v):
    """Observables (scalars with :data:`EXTRA_SCALARS`), gap and net outflow of a state at the kinematics' speed v;
    for a driven state the gap and outflow vectors end with the drive's entries and their rates."""
    obs, yf, vs = _observables(model, y, v)
    F = model.fields(yf, friction=False)
    out, _ = model.outflow(F, vs)
    sc = {k: obs[k] for k in SCALARS}
    sc["volume"] = jnp.sum(F["gap"] * model.grid.dx)
    sc["boundary_outflow"] = _boundary(model, F, vs)
    sc["sliding_speed"] = jnp.asarray(vs, y.dtype)
    gap = F["gap"]
    if _drive.is_driven(model, y):
        z, rate = _drive.rates(model, y, v, obs["force_ratio"])
        sc["mu_drive"] = z[1]
        gap, out = jnp.concatenate([gap, z]), jnp.concatenate([out, rate])
    else:
        sc["mu_drive"] = obs["force_ratio"]
    return sc, gap, out


@exported(static_argnames=("num",))
def _point(case, tab, ell, y, v, num):
    """Observables, gap, outflow and fields of a state (exported: a fresh process does not trace it)."""
    model = _model(case, tab, ell, num)
    sc, gap, out = _point_values(model, y, v)
    obs, _, _ = _observables(model, y, v)
    return sc, gap, out, {k: obs[k] for k in FIELDS}


@partial(jax.custom_vjp, nondiff_argnums=(5,))
def point_reverse(case, tab, ell, y, v, num):
    """:func:`_point` for reverse mode only (``jax.grad``, ``jax.vjp``; not ``jax.jvp``): under an eager
    ``jax.vjp`` the primal runs the exported program and the cotangents an exported VJP program, so neither
    is traced in a process that has them in its cache folder. The tables and ℓ are not differentiated."""
    return _point(case, tab, ell, y, v, num)


def _point_reverse_fwd(case, tab, ell, y, v, num):
    return _point(case, tab, ell, y, v, num), (case, tab, ell, y, v)


def _point_reverse_bwd(num, res, cot):
    case, tab, ell, y, v = res
    case_leaves, y_bar, v_bar = _point_vjp(case, tab, ell, y, v, cot, num=num)
    case_bar = jax.tree_util.tree_unflatten(jax.tree_util.tree_structure(case), case_leaves)
    return case_bar, None, None, y_bar, v_bar  # None: a zero cotangent (the tables and ℓ)


point_reverse.defvjp(_point_reverse_fwd, _point_reverse_bwd)


@exported(static_argnames=("num",))
def _point_vjp(case, tab, ell, y, v, cot, num):
    """Cotangents of :func:`_point` in (case, y, v) for the output cotangents ``cot``; the case's as the leaves of
    its pytree (an export pickles its output structure: plain containers only)."""
    _, pullback = jax.vjp(lambda c, y_, v_: _point(c, tab, ell, y_, v_, num), case, y, v)
    case_bar, y_bar, v_bar = pullback(cot)
    return tuple(jax.tree_util.tree_leaves(case_bar)), y_bar, v_bar


@partial(jax.jit, static_argnames=("num",))
def _augment(case, tab, ell, y, v, num):
    """The driven state of a film state ``y`` at sliding speed v (m/s), the spring in equilibrium."""
    return _drive.augment(_model(case, tab, ell, num), y, v)


def with_drive(case, tab, ell, y, v, num):
    """``y`` with the drive's entries when ``case.drive`` is "spring" and ``y`` is a film state; else ``y``."""
    if case.drive != "spring" or y.shape[0] != 2 * num.n_cells + 1:
        return y
    return _augment(case, tab, ell, y, jnp.asarray(v, jnp.float64), num)


@partial(jax.jit, static_argnames=("num",))
def _dry_guess(case, tab, ell, num):
    return _model(case, tab, ell, num).dry_guess()


@partial(jax.jit, static_argnames=("num",))
def _film_state(case, tab, ell, h0, num):
    """ū = h0 + x²/(2R) (undeformed cylinder), no fluid pressure, u0 = h0."""
    model = _model(case, tab, ell, num)
    g = h0 + model.grid.x**2 / (2.0 * case.radius)
    lp = model.ct.tab.log_pi_of_s_fn(g / case.h_rms)
    return jnp.concatenate([lp, jnp.zeros(num.n_cells), (h0 / case.h_rms)[None]])


@partial(jax.jit, static_argnames=("num", "num_old"))
def _remap(case, tab, ell, y_old, ell_old, num, num_old=None):
    """A state on the grid of scale ``ell_old`` (m) and numerics ``num_old`` (default ``num``: the same cells)
    mapped to this run's grid."""
    num_old = num if num_old is None else num_old
    model = _model(case, tab, ell, num)
    old = Model(ct=model.ct, grid=make_grid(ell_old, num_old), M=jnp.zeros((0, 0)), num=num_old)
    return model.remap(y_old, old)


@partial(jax.jit, static_argnames=("num",))
def _chunk(case, tab, ell, carry, xs, num):
    """``lax.scan`` over one chunk of steps. carry = (y, ū, ū_prev, outflow, y_prev, failed); xs per step:
    dt_eff, c1, c2, θ, v, w_ex, active (see :func:`_plan`). A failed (or inactive) step leaves the carry as it
    is and, once failed, every later step of the chunk is skipped."""
    model = _model(case, tab, ell, num)
    def do(carry, x):
        y, g, g_prev, o, y_prev, failed = carry
        tr = Transient(gap_prev=x["c1"] * g + x["c2"] * g_prev, out_prev=o, dt=x["dt_eff"], theta=x["theta"])
        guess = model.cavitation_floor(y + x["w_ex"] * (y - y_prev))
        y1, st = _step_solve(model, x["v"], tr, guess)
        # an extrapolated guess can overshoot a moving front (a film invading a closed contact): then the last state
        y1, st = jax.lax.cond((st[0] > 0.5) | (x["w_ex"] == 0.0), lambda: (y1, st),
                              lambda: _step_solve(model, x["v"], tr, y))
        sc, g1, o1 = _point_values(model, y1, x["v"])
        res = _residual_norms(model, y1, x["v"], tr)
        ok = st[0] > 0.5
        new = (y1, g1, g, o1, y, failed)
        carry = jax.tree_util.tree_map(lambda a, b: jnp.where(ok, a, b), new, carry)
        carry = carry[:5] + (~ok,)
        return carry, (y1, st, res, sc, g1, o1)

    def skip(carry, x):
        y = carry[0]
        sc = {k: jnp.zeros((), y.dtype) for k in (*SCALARS, *EXTRA_SCALARS)}
        st = jnp.array([0.0, 0.0, jnp.inf])
        return carry, (y, st, jnp.full(3, jnp.inf), sc, carry[1], carry[3])

    def body(carry, x):
        run = (x["active"] > 0.5) & (~carry[5])
        return jax.lax.cond(run, do, skip, carry, x)

    return jax.lax.scan(jax.checkpoint(body), carry, xs)



# -- planning the steps ---------------------------------------------------------------------------------------------
def _coefficients(method, theta, dts, dt_prev, restart, startup):
    """Per-step dt_eff, c1, c2, θ, w_ex for ``dts`` (numpy), given the step before them and restart flags
    (a step that starts at a breakpoint). ``startup`` counts implicit-Euler steps still due (CN/BDF2)."""
    n = dts.size
    dt_eff, c1, c2, th, wex = np.empty(n), np.ones(n), np.zeros(n), np.empty(n), np.empty(n)
    todo = startup
    for i in range(n):
        dt = dts[i]
        prev = dt_prev if i == 0 else dts[i - 1]
        if restart[i]:
            todo = STARTUP_STEPS if method == "cn" else 1
        euler = todo > 0 or method == "euler"
        if method == "bdf2" and not euler and prev > 0:
            w = dt / prev
            a = (1 + 2 * w) / (1 + w)
            c1[i], c2[i] = (1 + w) / a, -(w * w / (1 + w)) / a
            dt_eff[i], th[i] = dt / a, 1.0
        else:
            dt_eff[i] = dt
            th[i] = 1.0 if euler else theta
        wex[i] = 0.0 if (restart[i] or prev <= 0) else min(dt / prev, 2.0)
        todo = max(todo - 1, 0)
    return dt_eff, c1, c2, th, wex, todo


def _xs(dt_eff, c1, c2, th, v, wex, K):
    n = dt_eff.size
    pad = K - n

    def p(a, fill):
        return jnp.asarray(np.concatenate([np.asarray(a, dtype=float), np.full(pad, fill)]))

    return dict(dt_eff=p(dt_eff, 1.0), c1=p(c1, 1.0), c2=p(c2, 0.0), theta=p(th, 1.0), v=p(v, 0.0),
                w_ex=p(wex, 0.0), active=p(np.ones(n), 0.0))
