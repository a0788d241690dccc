"""Steady mixed lubrication (seed §2 with ∂ū/∂t = 0) and Stribeck curves (seed §3.1).

``stribeck`` solves every speed by continuation (warm start from the previous speed, remapped to the grid of the
new speed) inside one jitted ``lax.scan``. Speeds whose Newton solve fails are repaired: first every failed speed
from there on by the descent from full film (a film-estimate start at the full-film speed, reached by
continuation in the load for heavily loaded soft contacts, then marched down), then from the last converged
neighbour by pseudo-transient continuation (adaptive implicit-Euler steps to the steady state), else by geometric
sub-steps in speed, and the speeds after it are marched again from the repaired state; if everything fails a
:class:`ConvergenceError` names the speed, the regime and what makes the case hard. ``steady`` starts from full
film. Inside ``jax.jit`` (no Python retries possible) a failed solve raises at run time through
``equinox.error_if`` instead of returning NaN; under ``jax.grad``/``jax.jvp`` outside jit the curve is solved with
every repair on the primal values first and differentiated at its roots.
"""

from __future__ import annotations

import dataclasses
import functools
import math
from functools import partial

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np

from .. import _config  # noqa: F401
from .._programs import exported
from .._typing import AnyArray, Bool, Float, Int
from ..case import SHAPE_IN_TABLES
from ..errors import ConvergenceError, ParameterError
from ..friction import FIELDS, SCALARS, observables
from ..line_contact.elasticity import unit_elastic_operators, unit_influence_matrix
from ..line_contact.grid import Numerics, make_grid
from ..line_contact.model import Model, Transient
from ..tabulate import CaseTables, table_for
from ._reverse import is_reverse_only
from .newton import NewtonStatus, newton_solve, root_cotangents
from .status import RESULTS


def _is_traced(*trees) -> bool:
    return any(isinstance(x, jax.core.Tracer) for t in trees for x in jax.tree_util.tree_leaves(t))


def _residual(y, args):
    """F(y; model, v, tr): the residual as a pure function of the state and its parameters (for implicit diff)."""
    model, v, tr = args
    return model.residual(y, v, tr)


def _weights(y, args):
    return args[0].test_weights(y)


def _linsolve(args):
    model, v, tr = args
    return model.linear_solver(v, tr)


def solve_state(model: Model, v, guess, tr: Transient | None = None, max_iter=None, retry_from=None,
                factors=None, use_factors=None):
    """Newton solve of the line-contact system at speed v (m/s), steady or (with ``tr``) one θ-method step;
    differentiable in the model's case, v and tr by the implicit function theorem. ``max_iter`` (may be traced)
    overrides ``Numerics.max_iter``; ``retry_from``: a second guess, solved from where the first fails;
    ``factors``/``use_factors``: an earlier solve's factorisation for Broyden steps before the first Jacobian (then
    the factors of the last Jacobian are returned too; see :func:`~ehl_jax.solvers.newton.newton_solve`)."""
    num = model.num
    return newton_solve(_residual, guess, (model, v, tr), tol=num.tol,
                        max_iter=num.max_iter if max_iter is None else max_iter,
                        max_dlog=num.max_dlog, n_log=num.n_cells, linsolve=_linsolve, weights=_weights,
                        retry_from=None if retry_from is None else retry_from[None], factors=factors,
                        use_factors=use_factors)


def _solve(model: Model, v, guess):
    return solve_state(model, v, guess)


def _old_model(ct, ell, num):
    return Model(ct=ct, grid=make_grid(ell, num), M=jnp.zeros((0, 0)), num=num)


def _cont_param(v):
    """Continuation parameter: asinh(v/1 nm/s) — logarithmic in |v| and smooth through v = 0."""
    return jnp.arcsinh(v / 1e-9)


@exported(static_argnames=("num",))
def _march(case, tab, speeds, y_start, ell_start, num: Numerics):
    """Continuation over ``speeds`` from state ``y_start`` on the grid of length scale ``ell_start``.

    Predictor: secant through the last two converged states (remapped to the new grid) in asinh(v); if Newton
    fails from it, the plain warm start (the last state) is tried. After a failed speed the rest get zero Newton
    iterations (reported as not converged unless the guess already is): continuing from the stale state only
    burns max_iter iterations per speed, and :func:`_repair` marches them again from the repaired state.
    """
    ct = CaseTables(tab, case)
    # the same for every speed's grid (x/ℓ only): built once, not per speed
    ops = unit_elastic_operators(num) if num.linear_solver.kernel_inverse else None
    M = unit_influence_matrix(num) if ops is None else None

    def step(carry, v):
        y1, e1, s1, y2, e2, s2, n_ok, dead = carry
        model = Model.build(ct, v, num, M=M, ops=ops)
        g1 = model.remap(y1, _old_model(ct, e1, num))
        g2 = model.remap(y2, _old_model(ct, e2, num))
        sv = _cont_param(v)
        w = jnp.where(n_ok >= 2, (sv - s1) / jnp.where(s1 != s2, s1 - s2, 1.0), 0.0)
        w = jnp.clip(w, 0.0, 2.0)

        # the secant predictor, then the plain warm start where Newton fails from it (one solver in the compiled
        # program serves both); after a failure the speed gets zero Newton iterations (a traced iteration cap)
        y, st = solve_state(model, v, g1 + w * (g1 - g2), max_iter=jnp.where(dead, 0, num.max_iter), retry_from=g1)
        obs = observables(model, y, v)
        res = model.block_norms(model.residual(y, v), y)
        ok = st.converged
        new = (y, model.grid.ell, sv, y1, e1, s1, n_ok + 1, dead)
        carry = jax.tree_util.tree_map(lambda a, b: jnp.where(ok, a, b), new, carry)
        carry = carry[:-1] + (dead | ~ok,)
        return carry, (obs, y, model.grid.ell, st, res)

    s0 = _cont_param(jnp.asarray(0.0))
    init = (y_start, ell_start, s0, y_start, ell_start, s0, jnp.asarray(1), jnp.asarray(False))
    _, out = jax.lax.scan(step, init, speeds)
    return out


#: the march and the re-solve at the roots run over the speeds padded to a power of two ≥ SPEEDS_MIN: curves of up to
#: 32 speeds (and single solves, and the repairs' partial marches) share one compiled program per grid
SPEEDS_MIN = 32


def _padded_length(n: int) -> int:
    """The power of two ≥ max(n, SPEEDS_MIN) that a march of n speeds is padded to."""
    return max(SPEEDS_MIN, 1 << (n - 1).bit_length())


def _prepare_march(case, tab, n_speeds: int, num):
    """Load or compile the march's program (of ``n_speeds`` speeds) in the background while the start's program
    loads or compiles and runs: on a cold cache the two XLA compiles overlap on two cores
    (:func:`ehl_jax._programs.exported`)."""
    f64 = jnp.float64
    _march.prepare(case, tab, jax.ShapeDtypeStruct((_padded_length(n_speeds),), f64),
                   jax.ShapeDtypeStruct((2 * num.n_cells + 1,), f64), jax.ShapeDtypeStruct((), f64), num=num)


def _march_padded(case, tab, speeds, y_start, ell_start, num):
    """:func:`_march` over the speeds padded (repeating the last) to a power of two ≥ :data:`SPEEDS_MIN`, so curves of different
    lengths share compiled code; the padding converges in zero iterations and is cut off. The padding is done
    before the jitted march (not inside it: the jitted program would then be keyed on the unpadded length)."""
    n = speeds.shape[0]
    m = _padded_length(n)
    padded = jnp.concatenate([speeds, jnp.broadcast_to(speeds[-1:], (m - n,))]) if m > n else speeds
    out = _march(case, tab, padded, y_start, ell_start, num=num)
    return jax.tree_util.tree_map(lambda a: a[:n], out)


def _primal(tree):
    """The primal values of ``tree`` (a pytree of arrays) when it is traced by differentiation outside ``jax.jit``
    (JVP/linearize tracers with concrete primals), with the tracers' tangents dropped; None where a leaf is
    jit-traced (no concrete value exists)."""
    from jax.extend.core import concrete_or_error

    leaves, treedef = jax.tree_util.tree_flatten(tree)
    out = []
    for x in leaves:
        if isinstance(x, jax.core.Tracer):
            try:
                x = np.asarray(concrete_or_error(np.asarray, jax.lax.stop_gradient(x), ""))
            except Exception:  # noqa: BLE001 - jit-traced
                return None
        out.append(x)
    return jax.tree_util.tree_unflatten(treedef, out)


@partial(jax.jit, static_argnames=("num",))
def _at_roots(case, tab, speeds, ys, ells, num: Numerics):
    """Each speed re-solved from its own converged state ``ys`` (on grids of scale ``ells``): zero Newton
    iterations, and the implicit-function-theorem tangents of every root in the case's traced fields. Outputs as
    :func:`_march`."""
    ct = CaseTables(tab, case)
    ops = unit_elastic_operators(num) if num.linear_solver.kernel_inverse else None
    M = unit_influence_matrix(num) if ops is None else None

    def step(_, inp):
        v, y0, e = inp
        model = Model.build(ct, v, num, M=M, ops=ops)
        y, st = solve_state(model, v, model.remap(y0, _old_model(ct, e, num)))
        return None, (observables(model, y, v), y, model.grid.ell, st, model.block_norms(model.residual(y, v), y))

    _, out = jax.lax.scan(step, None, (speeds, ys, ells))
    return out


def _at_roots_padded(case, tab, speeds, ys, ells, num):
    """:func:`_at_roots` padded (repeating the last speed and state) like the march."""
    n = speeds.shape[0]
    m = _padded_length(n)
    pad = partial(_repeat_last, m=m)
    out = _at_roots(case, tab, pad(speeds), pad(jnp.asarray(ys)), pad(jnp.asarray(ells)), num=num)
    return jax.tree_util.tree_map(lambda a: a[:n], out)


def _repeat_last(a, m: int):
    """``a`` padded to ``m`` entries along its first axis by repeating its last entry (the padded speeds)."""
    return jnp.concatenate([a, jnp.repeat(a[-1:], m - a.shape[0], axis=0)]) if m > a.shape[0] else a


@partial(jax.custom_vjp, nondiff_argnums=(5,))
def _roots_reverse(case, tab, speeds, ys, outs, num):
    """The outputs ``outs`` (observables, states, ℓ) of a Stribeck curve solved on the primal values, as functions
    of the case for reverse mode: each speed's state y_k is a root of F(y; case, v_k) on the grid of ℓ(case, v_k),
    so case̅ = Σ_k [(∂post/∂case)ᵀ(obs̅_k, ℓ̅_k) − (∂F/∂case)ᵀλ_k] with λ_k = J_k⁻ᵀ(ȳ_k + (∂obs/∂y)ᵀobs̅_k)
    (:func:`_stribeck_vjp`). The tables, speeds and states are inputs only. The same derivative as the implicit
    JVP of :func:`_at_roots`, by reverse mode only (``jax.jvp`` does not apply)."""
    return outs


def _roots_reverse_fwd(case, tab, speeds, ys, outs, num):
    return outs, (case, tab, speeds, ys)


def _roots_reverse_bwd(num, res, cot):
    case, tab, speeds, ys = res
    c_obs, c_ys, c_ells = cot[0], cot[1], cot[2]
    n = speeds.shape[0]
    m = _padded_length(n)
    pad = lambda a: jnp.concatenate([a, jnp.zeros((m - n, *a.shape[1:]), a.dtype)]) if m > n else a  # noqa: E731
    rep = partial(_repeat_last, m=m)
    c_obs = {k: pad(jnp.asarray(v, jnp.float64)) for k, v in c_obs.items()}
    c_ys, c_ells = pad(c_ys), pad(c_ells)
    # a speed whose outputs carry no cotangent (the padding; the continuation path of ej.steady before its speed)
    # needs no factorisation
    active = functools.reduce(jnp.logical_or, [jnp.any(a.reshape(m, -1) != 0, axis=1)
                                               for a in (*c_obs.values(), c_ys, c_ells[:, None])])
    leaves = _stribeck_vjp(case, tab, rep(jnp.asarray(speeds, jnp.float64)), rep(ys), c_obs, c_ys, c_ells, active,
                           num=num)
    case_bar = jax.tree_util.tree_unflatten(jax.tree_util.tree_structure(case), leaves)
    return case_bar, None, None, None, None  # None: a zero cotangent (no eager zeros per leaf)


_roots_reverse.defvjp(_roots_reverse_fwd, _roots_reverse_bwd)


@exported(static_argnames=("num",))
def _stribeck_vjp(case, tab, speeds, ys, c_obs, c_ys, c_ells, active, num: Numerics):
    """The case's cotangents (the leaves of its pytree) of a Stribeck curve's roots ``ys`` at ``speeds`` for the
    cotangents of their observables, states and ℓ (:func:`_roots_reverse`): one factorisation, one transposed
    solve and two VJPs per speed where ``active`` (its outputs carry a cotangent), summed over the speeds."""
    ops = unit_elastic_operators(num) if num.linear_solver.kernel_inverse else None
    M = unit_influence_matrix(num) if ops is None else None

    def model_of(cs, v):
        return Model.build(CaseTables(tab, cs), v, num, M=M, ops=ops)

    def run(acc, inp):
        v, y, co, cy, ce = inp

        def post(cs, y_):
            model = model_of(cs, v)
            obs = observables(model, y_, v)
            return {k: obs[k] for k in co}, model.grid.ell

        _, pullback = jax.vjp(post, case, y)
        case_p, y_p = pullback((co, ce))
        ybar = cy + y_p
        factor, solve = model_of(case, v).linear_solver(v)
        case_F = root_cotangents(factor(y), solve, ybar, lambda cs: model_of(cs, v).residual(y, v), case)
        return jax.tree_util.tree_map(lambda a, b, c: a + b + c, acc, case_p, case_F)

    def step(acc, inp):
        active, rest = inp
        return jax.lax.cond(active, run, lambda a, _: a, acc, rest), None

    zero = jax.tree_util.tree_map(jnp.zeros_like, case)
    case_bar, _ = jax.lax.scan(step, zero, (active, (speeds, ys, c_obs, c_ys, c_ells)))
    return tuple(jax.tree_util.tree_leaves(case_bar))


def _dry_start(case, tab, v, num: Numerics):
    """The rough-Hertz guess on the grid of speed v."""
    ct = CaseTables(tab, case)
    model = Model.build(ct, v, num)
    # ℓ as a strongly typed float64 (it is weakly typed here), the type of the converged ℓ the repairs march from:
    # one compiled _march_padded serves both
    return model.dry_guess(), jnp.asarray(model.grid.ell, dtype=jnp.float64)


#: the first speed is solved first on a grid of n_cells // COARSE_FACTOR cells (when that is ≥ COARSE_MIN_CELLS)
COARSE_FACTOR, COARSE_MIN_CELLS = 4, 40


@exported(static_argnames=("num",))
def _coarse_start(case, tab, v, num: Numerics):
    """The start of a march at speed v: the rough-Hertz guess solved at v on a grid of a quarter of the cells, then
    interpolated to the full grid (:meth:`Model.remap`); the plain rough-Hertz guess where that solve fails.

    From the dry guess, Newton spends most of its first solve moving the outlet cavitation front, one or two cells
    per iteration (the complementarity rows change branch only where the last iterate crossed over). On the coarse
    grid the front has a quarter of the cells to travel at a fraction of the cost per iteration, and from its
    interpolated solution the full grid needs a few iterations."""
    numc = dataclasses.replace(num, n_cells=num.n_cells // COARSE_FACTOR)
    ct = CaseTables(tab, case)
    coarse = Model.build(ct, v, numc)
    y, st = solve_state(coarse, v, coarse.dry_guess())
    fine = Model.build(ct, v, num)
    start = jnp.where(st.converged, fine.remap(y, coarse), fine.dry_guess())
    return start, jnp.asarray(fine.grid.ell, dtype=jnp.float64)


def _start(case, tab, v, num: Numerics):
    """(state, ℓ) to march from towards the first speed v: :func:`_coarse_start` on grids of ≥ 4·COARSE_MIN_CELLS
    cells, else the rough-Hertz guess (:func:`_dry_start`) at v → 0. Not differentiated (the march's solves are
    differentiated implicitly at their roots; where they start does not matter)."""
    case, tab = jax.tree_util.tree_map(
        lambda a: jax.lax.stop_gradient(a) if eqx.is_inexact_array(a) else a, (case, tab))
    if num.n_cells // COARSE_FACTOR >= COARSE_MIN_CELLS:
        return _coarse_start(case, tab, v, num)
    return _dry_start(case, tab, jnp.sign(v) * jnp.minimum(jnp.abs(v), 1e-9), num)


#: the film estimate (:func:`film_estimate`) at which the descent from full film starts, in units of h_rms
LAMBDA_TOP = 5.0
#: speeds of a descent from full film (one compiled march serves every descent)
DESCENT_SPEEDS = 32


def film_estimate(case, speed):
    """Central film estimate at sliding speed |v| (m; traceable): h_rms + max(soft EHL 1.4 R U^0.6 W^−0.2 at the
    mean speed (spec §11), rigid Martin 2.45 η|v|R/w). The start of a full-film solve, not a result."""
    R, w, eta, E = case.radius, case.load, case.viscosity, case.e_star
    v = jnp.abs(speed)
    soft = 1.4 * R * (eta * v / (E * R)) ** 0.6 * (w / (E * R)) ** -0.2
    return case.h_rms + jnp.maximum(soft, 2.45 * eta * v * R / w)


def full_film_speed(case, lam: float = LAMBDA_TOP) -> float:
    """The sliding speed (m/s, > 0) at which :func:`film_estimate` reaches h_rms·(1 + lam): above it the contact
    runs in full film (the inverse of both film formulas, the smaller speed)."""
    R, w, eta, E = (float(jax.lax.stop_gradient(x)) for x in (case.radius, case.load, case.viscosity, case.e_star))
    h = lam * float(jax.lax.stop_gradient(case.h_rms))
    soft = (h / (1.4 * R * (w / (E * R)) ** -0.2)) ** (1 / 0.6) * E * R / eta
    rigid = h * w / (2.45 * eta * R)
    return min(soft, rigid)


@partial(jax.jit, static_argnames=("num",))
def _film_start(case, tab, v, num: Numerics):
    """(state, ℓ): the full-film guess (:meth:`Model.film_guess`) at speed v on the grid of v."""
    model = Model.build(CaseTables(tab, case), v, num)
    return model.film_guess(film_estimate(case, v)), jnp.asarray(model.grid.ell, dtype=jnp.float64)


def difficulty(case, speed, first: bool = False) -> tuple[str, str]:
    """(regime, explanation) of a steady state that would not converge: the regime from the film estimate
    Λ = film_estimate/h_rms − 1 ("dry start" for the first speed of a march or v = 0, "boundary" Λ < 1, "mixed"
    Λ < 3, "full film"), and what makes the case hard with what the user can do."""
    h, w, R = (float(jax.lax.stop_gradient(getattr(case, k))) for k in ("h_rms", "load", "radius"))
    e_star = float(jax.lax.stop_gradient(case.e_star))
    a = math.sqrt(4.0 * w * R / (math.pi * e_star))
    D = 4.0 * w / (math.pi**2 * e_star)
    lam = float(film_estimate(jax.lax.stop_gradient(case), speed)) / h - 1.0
    regime = "dry start" if (first or speed == 0) else ("boundary" if lam < 1 else ("mixed" if lam < 3 else
                                                                                      "full film"))
    why = []
    if h < 1e-3 * D:
        why.append(f"h_rms/D = {h / D:.1e} with D = 4w/(pi^2 E*) = {D:.3g} m the elastic displacement (h_rms/a = "
                   f"{h / a:.1e}): the contact law is very stiff, the asperities close completely under the load")
    if h > a:
        why.append(f"h_rms = {h:.3g} m exceeds the Hertz half-width a = {a:.3g} m: the contact is a few asperities "
                   "and the mean-field roughness model does not apply")
    if lam > 1e4:
        why.append(f"the film is {lam:.1e} h_rms thick: smooth full film, the roughness plays no role")
    why.append("Try a finer grid (numerics=ej.Numerics(n_cells=2*n)), more speeds around this one, or a start from a "
               "converged state at a nearby speed (initial=...)")
    return regime, ". ".join(why) + "."


def _warn_validity(case) -> None:
    """A :class:`~ehl_jax.errors.ValidityWarning` where the mean-field model is stretched: roughness taller than the
    Hertz half-width (a contact of a few asperities)."""
    # from host floats: the derived quantities of a case of float64 arrays would be eager JAX operations, each
    # compiling a program of its own in a fresh process (~30 ms each)
    c = jax.tree_util.tree_map(lambda x: float(x) if isinstance(x, jax.Array) and x.ndim == 0 else x, case)
    h, a = float(c.h_rms), float(c.hertz_half_width)
    if h > a:
        import warnings

        from ..errors import ValidityWarning

        warnings.warn(f"h_rms = {h:.3g} m exceeds the Hertz half-width a = {a:.3g} m: the contact holds a few "
                      "asperities, while the model averages over many (results are a mean-field estimate)",
                      ValidityWarning, stacklevel=3)


#: the largest film, as a fraction of the radius, that the thin-film model covers: the Reynolds equation and the
#: parabolic gap x²/2R need h ≪ R over the pressure zone √(2Rh)
THIN_FILM = 0.01


def _warn_thick_film(case, speeds, gaps, at: str = "v", times=None) -> None:
    """A :class:`~ehl_jax.errors.ValidityWarning` where a converged film is no longer thin (central gap above
    :data:`THIN_FILM`·R): the answer is the model's, but the model does not apply there. ``at="t"`` with ``times``
    names the first time instead of the speed (transients)."""
    g = np.atleast_1d(np.asarray(gaps, dtype=float))
    R = float(case.radius)
    bad = np.flatnonzero(np.isfinite(g) & (g > THIN_FILM * R))
    if bad.size:
        import warnings

        from ..errors import ValidityWarning

        k = int(bad[0])
        v = float(np.atleast_1d(np.asarray(speeds, dtype=float))[k])
        where = f"v = {v:.3g} m/s" if at == "v" else f"t = {float(np.asarray(times)[k]):.3g} s (v = {v:.3g} m/s)"
        what = "speeds" if at == "v" else "time points"
        warnings.warn(f"the film is not thin: central gap {g[k]:.3g} m = {g[k] / R:.2g} R at {where} "
                      f"({bad.size} of {g.size} {what} above {THIN_FILM:g} R); the Reynolds equation and the "
                      "parabolic gap x^2/2R assume h << R, and fluid inertia (neglected) grows with v: results there "
                      "are outside the model", ValidityWarning, stacklevel=3)


def _descent(case, tab, num, v_to):
    """The steady state at v_to (≠ 0) reached from full film (:func:`_descent_through`); (obs, y, ℓ, status,
    residuals) or None."""
    for _, fixed in _descent_through(case, tab, num, np.full(1, float(v_to)), [0]):
        return fixed
    return None


def _anonymous(case):
    """The case as the solvers see it once its tables are built: no (static) name, the spectrum replaced by
    :data:`~ehl_jax.case.SHAPE_IN_TABLES` and every number a strongly typed float64 array, so that differently
    named cases, every spectral shape, and concrete and differentiated calls (where the traced fields are float64
    arrays and the others Python floats) share one compiled solver."""
    case = dataclasses.replace(case, name="", psd=SHAPE_IN_TABLES)
    return jax.tree_util.tree_map(
        # (a numpy float64 is put on the device as it is; a Python float would compile a conversion program)
        lambda x: jnp.asarray(np.float64(x)) if isinstance(x, (float, int)) and not isinstance(x, bool) else x,
        case)


def _check_speeds(speeds) -> np.ndarray:
    s = np.atleast_1d(np.asarray(speeds, dtype=float))
    if s.ndim != 1 or s.size == 0:
        raise ParameterError("speeds", speeds, "m/s", "a non-empty 1-D array")
    if not np.all(np.isfinite(s)):
        raise ParameterError("speeds", s[~np.isfinite(s)][0], "m/s", "finite")
    return s


class StribeckResult(eqx.Module):
    """Steady states at each speed. Scalars are arrays over speed (SI units); fields are (n_speeds, N) arrays.

    A pytree (an equinox Module): it leaves ``jax.jit`` and ``jax.vmap``. ``converged`` (bool per speed) is the
    status of each solve; with ``throw=False`` a curve that did not converge everywhere is returned with it (and
    ``failures``: the error message of each failed speed) instead of raising."""

    speed: Float[np.ndarray, " speeds"]
    mu: Float[AnyArray, " speeds"]
    mu_contact: Float[AnyArray, " speeds"]
    mu_fluid: Float[AnyArray, " speeds"]
    solid_load_ratio: Float[AnyArray, " speeds"]
    contact_width: Float[AnyArray, " speeds"]
    contact_area_ratio: Float[AnyArray, " speeds"]
    min_gap: Float[AnyArray, " speeds"]
    central_gap: Float[AnyArray, " speeds"]
    u0: Float[AnyArray, " speeds"]
    x: Float[AnyArray, "speeds cells"]
    gap: Float[AnyArray, "speeds cells"]
    p_fluid: Float[AnyArray, "speeds cells"]
    p_cont: Float[AnyArray, "speeds cells"]
    shear_stress: Float[AnyArray, "speeds cells"]
    contact_area: Float[AnyArray, "speeds cells"]
    iterations: Int[AnyArray, " speeds"]
    residuals: Float[AnyArray, "speeds 3"]  # max-norm of the gap, Reynolds and load residuals
    states: Float[AnyArray, "speeds unknowns"] | None = eqx.field(repr=False, default=None)
    ell: Float[AnyArray, " speeds"] | None = eqx.field(repr=False, default=None)
    numerics: Numerics = eqx.field(repr=False, default=None, static=True)
    converged: Bool[AnyArray, " speeds"] | None = None
    failures: tuple = eqx.field(default=(), static=True)

    @property
    def result(self):
        """:class:`~ehl_jax.RESULTS` per speed: ``successful``, or ``newton_failed`` where ``converged`` is False."""
        ok = jnp.ones(np.shape(self.speed), bool) if self.converged is None else jnp.asarray(self.converged, bool)
        return jax.vmap(lambda c: RESULTS.where(c, RESULTS.successful, RESULTS.newton_failed))(ok)

    def __getitem__(self, i) -> "SteadyState":
        d = {k: getattr(self, k)[i] for k in (*SCALARS, *FIELDS, "iterations", "residuals")}
        cv = None if self.converged is None else self.converged[i]
        return SteadyState(speed=self.speed[i], state=self.states[i], ell=self.ell[i], numerics=self.numerics,
                           converged=cv, **d)


class SteadyState(eqx.Module):
    """One steady state: scalars and fields in SI units, plus the solver state (for warm starts). A pytree (an
    equinox Module); ``converged`` is the status of its solve."""

    speed: Float[AnyArray, ""] | float
    mu: Float[AnyArray, ""]
    mu_contact: Float[AnyArray, ""]
    mu_fluid: Float[AnyArray, ""]
    solid_load_ratio: Float[AnyArray, ""]
    contact_width: Float[AnyArray, ""]
    contact_area_ratio: Float[AnyArray, ""]
    min_gap: Float[AnyArray, ""]
    central_gap: Float[AnyArray, ""]
    u0: Float[AnyArray, ""]
    x: Float[AnyArray, " cells"]
    gap: Float[AnyArray, " cells"]
    p_fluid: Float[AnyArray, " cells"]
    p_cont: Float[AnyArray, " cells"]
    shear_stress: Float[AnyArray, " cells"]
    contact_area: Float[AnyArray, " cells"]
    iterations: Int[AnyArray, ""]
    residuals: Float[AnyArray, "3"]
    state: Float[AnyArray, " unknowns"] | None = eqx.field(repr=False, default=None)
    ell: Float[AnyArray, ""] | None = eqx.field(repr=False, default=None)
    numerics: Numerics = eqx.field(repr=False, default=None, static=True)
    converged: Bool[AnyArray, ""] | None = None


#: pseudo-transient continuation: first and last implicit-Euler step (s), growth after a converged step, cut after
#: a failed one, the most steps (converged or not) before giving up, and the Newton iterations per step
PTC_DT0, PTC_DT_MAX, PTC_GROW, PTC_CUT, PTC_MAX_STEPS, PTC_MAX_ITER = 1e-6, 1e6, 2.0, 0.25, 400, 30


@partial(jax.jit, static_argnames=("num",))
def _pseudo_transient(case, tab, v, y_from, ell_from, num: Numerics):
    """Pseudo-transient continuation to the steady state at v: implicit-Euler steps of the real transient problem
    (the storage term dx·∂ū/∂t regularises the Reynolds rows) from the state y_from, i.e. the physical path of a
    sudden speed change held until steady, then the steady solve. The step is adaptive: Δt starts at 1 µs, doubles
    after a converged step and is cut to a quarter after a failed one (the step is then retried from the same
    state), until a converged step of Δt = 1e6 s (steady to round-off), or 400 steps, or Δt < 1e-12 s.

    Needed where the steady state moves too fast for continuation in speed: on the IFAS presets (printed spectrum:
    a percolated, fully closed contact centre) the squeezed-in fluid invades the closed zone between 3.49e-3 and
    3.52e-3 m/s (R = 2.5 mm; solid load 0.79 → 0.39), the front advancing about one cell per Newton iteration;
    a fixed Δt schedule failed near Δt ≈ 8 s there, while the invasion itself takes tens of seconds."""
    ct = CaseTables(tab, case)
    model = Model.build(ct, v, num)
    y0 = model.remap(y_from, _old_model(ct, ell_from, num))
    # a time step that needs many Newton iterations is better cut than iterated
    stepper = dataclasses.replace(model, num=dataclasses.replace(num, max_iter=PTC_MAX_ITER))

    def cond(c):
        _, dt, k, done = c
        return (~done) & (k < PTC_MAX_STEPS) & (dt >= 1e-12)

    def body(c):
        y, dt, k, _ = c
        tr = Transient(gap_prev=model.fields(y, friction=False)["gap"], out_prev=jnp.zeros(num.n_cells), dt=dt,
                       theta=jnp.asarray(1.0))
        y_new, st = solve_state(stepper, v, y, tr)
        ok = st.converged
        done = ok & (dt >= PTC_DT_MAX)
        dt_next = jnp.where(ok, jnp.minimum(PTC_GROW * dt, PTC_DT_MAX), PTC_CUT * dt)
        return jnp.where(ok, y_new, y), dt_next, k + 1, done

    init = (y0, jnp.asarray(PTC_DT0, dtype=y0.dtype), jnp.asarray(0), jnp.asarray(False))
    y, _, _, _ = jax.lax.while_loop(cond, body, init)
    y, st = _solve(model, v, y)
    obs = observables(model, y, v)
    res = model.block_norms(model.residual(y, v), y)
    return obs, y, model.grid.ell, st, res


#: load homotopy of the top state: loads geometric from LOAD_HOMOTOPY_FACTOR·w to w in LOAD_HOMOTOPY_STEPS steps
LOAD_HOMOTOPY_FACTOR, LOAD_HOMOTOPY_STEPS = 1e-3, 32


@partial(jax.jit, static_argnames=("num",))
def _load_march(case, tab, v, loads, num: Numerics):
    """The steady state at speed v (m/s) reached by continuation in the load over ``loads`` (N/m, increasing to
    case.load), from the full-film guess at the first (lightest) load: there the elastic displacement
    D = 4w/(π²E*) is small against the film, so the guess is close; each heavier load starts from the last state
    on its own grid (the same in x/ℓ). Returns (y, ℓ, converged at every load, the status per load). Not differentiated (a
    start)."""
    ops = unit_elastic_operators(num) if num.linear_solver.kernel_inverse else None
    M = unit_influence_matrix(num) if ops is None else None
    c0 = dataclasses.replace(case, load=loads[0])
    m0 = Model.build(CaseTables(tab, c0), v, num, M=M, ops=ops)
    y0 = m0.film_guess(film_estimate(c0, v))

    def step(carry, w):
        y, ell, w_prev, ok_all = carry
        ct = CaseTables(tab, dataclasses.replace(case, load=w))
        model = Model.build(ct, v, num, M=M, ops=ops)
        # the last state as it is, i.e. mapped in x/ℓ (the pressure zone scales with ℓ as the load grows)
        y1, st = solve_state(model, v, y, max_iter=jnp.where(ok_all, num.max_iter, 0))
        ok = st.converged & ok_all
        return (jnp.where(ok, y1, y), jnp.where(ok, model.grid.ell, ell), w, ok), st

    init = (y0, jnp.asarray(m0.grid.ell, dtype=jnp.float64), loads[0], jnp.asarray(True))
    (y, ell, _, ok), st = jax.lax.scan(step, init, loads)
    return y, ell, ok, st


def _descent_through(case, tab, num, speeds, index):
    """Steady states at ``speeds`` (m/s, one sign, in descending |v|) marched down from full film: from the film
    guess at the top speed max(full_film_speed, |speeds[0]|) (×10, ×100 if that solve fails), through geometric
    speeds (4 per decade) down to the first of ``speeds``, then through them (:func:`_robust_march`). Where the
    contact law is stiff (smooth surfaces, hard solids) the film thins and the asperities take the load gradually
    this way, whereas the march up from the dry state meets the whole hydrodynamic pressure of the inlet wedge at
    once. Yields (index[i], (obs, y, ℓ, status, residuals)) for each speed solved before the first failure."""
    speeds = np.asarray(speeds, dtype=float)
    sgn = np.sign(speeds[0])
    top = abs(speeds[0])
    for boost in (1.0, 10.0, 100.0):
        v_top = max(full_film_speed(case) * boost, top)
        lead = np.zeros(0)
        if v_top > top:
            lead = np.geomspace(v_top, top, max(2, int(np.ceil(4 * np.log10(v_top / top))) + 1))[:-1]
        path = np.concatenate([sgn * lead, speeds])
        start = _film_start(case, tab, jnp.asarray(path[0]), num)
        solved = _robust_march(case, tab, num, path, *start)
        first = next(solved, None)
        if first is not None:  # the top speed converged
            break
        # a heavily loaded soft contact (D = 4w/(π²E*) ≫ film): reach the top state from a lighter load
        loads = float(case.load) * np.geomspace(LOAD_HOMOTOPY_FACTOR, 1.0, LOAD_HOMOTOPY_STEPS)
        y, ell, ok, _ = _load_march(case, tab, jnp.asarray(path[0]), jnp.asarray(loads), num)
        if bool(ok):
            solved = _robust_march(case, tab, num, path, y, ell)
            first = next(solved, None)
            if first is not None:
                break
    else:
        return
    by_path = dict([first, *solved])
    for i, j in enumerate(index):
        m = lead.size + i
        if m not in by_path:
            return
        yield j, by_path[m]


def _robust_march(case, tab, num, path, y0, ell0):
    """:func:`_march` over ``path`` from (y0, ℓ0); where a speed fails, :func:`_retry` from the speed before it
    (pseudo-transient continuation, then sub-steps) and the march goes on from the repaired state. Yields
    (path index, (obs, y, ℓ, status, residuals)) in order until a speed cannot be repaired."""
    n = len(path)
    i, y, ell = 0, y0, ell0
    prev = None  # the last repaired speed: where a march that fails at once continues from
    while i < n:
        rest = np.concatenate([path[i:], np.repeat(path[-1:], i)])  # the full length: one compiled march
        out = _march_padded(case, tab, jnp.asarray(rest), y, ell, num)
        conv = np.asarray(out[3].converged)[: n - i]
        n_ok = int(np.argmin(conv)) if not conv.all() else n - i
        for m in range(n_ok):
            yield i + m, jax.tree_util.tree_map(lambda a, m=m: a[m], out)
        if n_ok == n - i:
            return
        if i + n_ok == 0:
            return
        last = jax.tree_util.tree_map(lambda a, m=n_ok - 1: a[m], out) if n_ok else prev
        i += n_ok
        fixed = _retry(case, tab, num, float(path[i - 1]), last[1], last[2], float(path[i]))
        if fixed is None:
            return
        yield i, fixed
        prev = fixed
        y, ell = fixed[1], fixed[2]
        i += 1


def _retry(case, tab, num, v_from, y_from, ell_from, v_to, levels=(4, 16)):
    """Re-solve v_to from a converged state at v_from by pseudo-transient continuation, then by geometric
    sub-steps in speed; None if everything fails."""
    fixed = _pseudo_transient(case, tab, jnp.asarray(v_to, dtype=jnp.float64), y_from, ell_from, num)
    if bool(fixed[3].converged):
        return fixed
    for n in levels:
        if v_from == 0:  # from rest: geometric from 1e-4 v_to (a jump from v = 0 is a jump of the whole film)
            sub = np.geomspace(1e-4 * v_to, v_to, n)
        elif np.sign(v_from) != np.sign(v_to):
            sub = np.linspace(v_from, v_to, n + 1)[1:]
        else:
            sub = np.geomspace(v_from, v_to, n + 1)[1:]
        obs, ys, ells, st, res = _march_padded(case, tab, jnp.asarray(sub), y_from, ell_from, num)
        if bool(np.all(np.asarray(st.converged))):
            return jax.tree_util.tree_map(lambda a: a[-1], (obs, ys, ells, st, res))
    return None


def stribeck(case, speeds, numerics: Numerics | None = None, tables=None, initial: SteadyState | None = None,
             throw: bool = True):
    """Steady states over ``speeds`` (m/s), solved in the given order by continuation.

    Starts from the dry rough-Hertz state (or ``initial``); speeds the march cannot reach are repaired (the descent
    from full film, pseudo-transient continuation, sub-steps; see :func:`_repair`). Returns a
    :class:`StribeckResult`. Differentiable with respect to the case's numeric fields (implicit differentiation of
    each converged state): under ``jax.grad``/``jax.jvp`` outside ``jax.jit`` the curve is first solved on the
    primal values with every repair, then each speed is re-solved from its root for the tangents; inside
    ``jax.jit`` it is the plain march (no Python-level repair can run there). The shape fields (hurst, q0, qr, q1,
    gamma) must be concrete (see :func:`ehl_jax.grad`).

    ``throw``: a speed that does not converge (after every repair) raises :class:`~ehl_jax.ConvergenceError`
    (inside ``jax.jit``: a runtime error). ``throw=False`` returns the curve instead, with
    ``StribeckResult.converged`` False at those speeds (and, outside jit, their messages in ``failures``); their
    values are the last iterates, not solutions.
    """
    num = numerics or Numerics()
    tab = tables if tables is not None else table_for(case)
    case = _anonymous(case)
    traced = _is_traced(case, speeds)
    speeds_np = None if traced else _check_speeds(speeds)
    if not traced:
        _warn_validity(case)
    sp = jnp.atleast_1d(jnp.asarray(speeds, dtype=jnp.float64))
    primal = _primal((case, sp)) if traced and initial is None else None
    if initial is not None:
        y0, ell0 = initial.state, initial.ell
    elif primal is None:
        if not traced:
            _prepare_march(case, tab, sp.shape[0], num)
        y0, ell0 = _start(case, tab, sp[0], num)
    if traced:
        if primal is not None:
            # jax.grad / jax.jvp outside jit: the curve solved on the primal values (with every repair), then
            # each speed re-solved from its own root (zero Newton iterations) for the implicit-function tangents
            base = stribeck(primal[0], primal[1], num, tab)
            if is_reverse_only() and not _is_traced(tab, speeds):
                # reverse mode only (ej.value_and_grad): the primal curve's roots, and their adjoint on exported
                # programs (nothing traced under jax.linearize)
                ys0, ells0 = jnp.asarray(base.states), jnp.asarray(base.ell)
                obs0 = {k: jnp.asarray(getattr(base, k)) for k in (*SCALARS, *FIELDS)}
                obs, ys, ells = _roots_reverse(case, tab, jnp.asarray(primal[1], jnp.float64), ys0,
                                               (obs0, ys0, ells0), num)
                # the status and residual norms are the primal curve's (not differentiated; the status residual
                # is not part of the result)
                st = NewtonStatus(jnp.asarray(base.converged), jnp.asarray(base.iterations), jnp.zeros(ys0.shape[0]))
                res = jnp.asarray(base.residuals)
            else:
                obs, ys, ells, st, res = _at_roots_padded(case, tab, sp, base.states, base.ell, num)
        else:
            obs, ys, ells, st, res = _march_padded(case, tab, sp, y0, ell0, num)
        if throw:
            obs = eqx.error_if(obs, ~jnp.all(st.converged),
                               "ehl_jax.stribeck: a steady Newton solve did not converge")
        failures = ()
    else:
        from ._blas import single_thread_blas  # small dense LUs: threads only spin (see there)

        with single_thread_blas():
            obs, ys, ells, st, res = _march_padded(case, tab, sp, y0, ell0, num)
            obs, ys, ells, st, res, failures = _repair(case, tab, num, speeds_np, y0, ell0, obs, ys, ells, st, res,
                                                        throw)
            jax.block_until_ready((obs, ys))
        _warn_thick_film(case, speeds_np, np.where(np.asarray(st.converged), np.asarray(obs["central_gap"]), np.nan))
    return StribeckResult(
        speed=speeds_np if speeds_np is not None else sp, iterations=st.iterations, residuals=res, states=ys,
        ell=ells, numerics=num, converged=st.converged, failures=failures,
        **{k: obs[k] for k in (*SCALARS, *FIELDS)},
    )


def _repair(case, tab, num, speeds, y0, ell0, obs, ys, ells, st, res, throw: bool = True):
    """Retry the speeds whose Newton solve failed, in order: each from the last converged speed before it
    (:func:`_retry`); after a repair the speeds beyond it are marched again from the repaired state (the
    continuation had carried on from the older state) while any of them had failed. A speed that cannot be
    repaired raises (``throw``) or is left unconverged, its message in the returned ``failures``."""
    conv = np.asarray(st.converged)
    if conv.all():
        return obs, ys, ells, st, res, ()
    obs = jax.tree_util.tree_map(np.array, obs)
    ys, ells, res = np.array(ys), np.array(ells), np.array(res)
    it, cv, rn = np.array(st.iterations), conv.copy(), np.array(st.residual)

    def store(k, o, y, e, s, r):
        for name in obs:
            obs[name][k] = np.asarray(o[name])
        ys[k], ells[k], res[k] = y, e, r
        it[k], cv[k], rn[k] = s.iterations, s.converged, s.residual

    descended: set[int] = set()
    given_up: dict[int, str] = {}
    while True:
        todo = [j for j in np.flatnonzero(~cv) if int(j) not in given_up]
        if not todo:
            break
        k = int(todo[0])
        if speeds[k] != 0 and k not in descended:
            # every failed speed from k on, of v_k's sign, marched down from full film in one go
            descended.add(k)
            tail = [j for j in range(k, speeds.size) if not cv[j] and speeds[j] * speeds[k] > 0]
            tail.sort(key=lambda j: -abs(speeds[j]))
            for j, fixed in _descent_through(case, tab, num, speeds[tail], tail):
                store(j, *fixed)
            if cv[k]:
                continue
        prev = [j for j in range(k) if cv[j]]
        if prev:
            j = prev[-1]
            v_from, y_from, ell_from = speeds[j], ys[j], ells[j]
        else:
            v_from, (y_from, ell_from) = 0.0, (y0, ell0)
        fixed = _retry(case, tab, num, v_from, jnp.asarray(y_from), jnp.asarray(ell_from), speeds[k])
        if fixed is None:
            regime, why = difficulty(case, speeds[k], first=not prev)
            msg = (f"steady solve did not converge at speed v = {speeds[k]:.6g} m/s ({regime}): "
                   f"max scaled residuals gap {res[k][0]:.3g}, Reynolds {res[k][1]:.3g}, load {res[k][2]:.3g} "
                   f"after {it[k]} Newton iterations, also with the march down from full film, pseudo-transient "
                   f"continuation and sub-stepping from v = {v_from:.6g} m/s. {why}")
            if throw:
                raise ConvergenceError(msg, speed=float(speeds[k]), residuals=res[k].tolist(), regime=regime)
            given_up[k] = msg
            continue
        store(k, *fixed)
        rest = speeds[k + 1:]
        if rest.size and not cv[k + 1:].all():
            # padded to the full length (repeating the last speed: zero iterations) to reuse the compiled march
            padded = np.concatenate([rest, np.repeat(rest[-1:], k + 1)])
            o2, y2, e2, s2, r2 = _march_padded(case, tab, jnp.asarray(padded), jnp.asarray(ys[k]),
                                               jnp.asarray(ells[k]), num)
            for i in range(rest.size):
                store(k + 1 + i, {name: o2[name][i] for name in obs}, y2[i], e2[i],
                      jax.tree_util.tree_map(lambda a, i=i: a[i], s2), r2[i])

    return obs, ys, ells, NewtonStatus(cv, it, rn), res, tuple(given_up[k] for k in sorted(given_up))


def steady(case, speed, numerics: Numerics | None = None, tables=None, initial: SteadyState | None = None):
    """One steady state at sliding speed ``speed`` (m/s, either sign, or 0: the dry rough contact at rest);
    returns a :class:`SteadyState`.

    Without ``initial``: above the full-film speed (:func:`full_film_speed`) solved directly from the full-film
    guess; below it marched down from there (:func:`_descent`); at v = 0 the dry state. Where that fails, the
    continuation up from the dry state (:func:`stribeck` through a few speeds, with its repairs). With
    ``initial``: one Newton solve from that state."""
    num = numerics or Numerics()
    if initial is None and not _is_traced(case, speed):
        v = float(speed)
        if not np.isfinite(v):
            raise ParameterError("speed", speed, "m/s", "finite")
        if v == 0:
            return stribeck(case, np.zeros(1), num, tables)[0]
        _warn_validity(case)
        tab = tables if tables is not None else table_for(case)
        from ._blas import single_thread_blas

        with single_thread_blas():
            fixed = _descent(_anonymous(case), tab, num, v)
        if fixed is not None:
            obs, y, ell, st, res = fixed
            _warn_thick_film(case, [v], obs["central_gap"])
            return SteadyState(speed=v, iterations=st.iterations, residuals=res, state=y, ell=ell, numerics=num,
                               converged=st.converged, **{k: obs[k] for k in (*SCALARS, *FIELDS)})
        lo = min(abs(v), 1e-7)
        path = np.geomspace(lo, abs(v), max(2, int(np.ceil(np.log10(abs(v) / lo))) + 1)) * (1 if v > 0 else -1)
        return stribeck(case, path, num, tab)[-1]
    return stribeck(case, jnp.atleast_1d(speed), num, tables, initial)[0]
