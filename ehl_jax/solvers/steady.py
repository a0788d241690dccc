"""Steady mixed lubrication (seed §2 with ∂ū/∂t = 0) and Stribeck curves (seed §3.1).

``stribeck`` solves every speed by continuation (warm start from the previous speed, remapped to the grid of the
new speed) inside one jitted ``lax.scan``; speeds whose Newton solve fails are retried from the last converged
neighbour with geometric sub-steps in speed, and if that fails too a :class:`ConvergenceError` names the speed
and its residuals. Inside ``jax.jit``/``grad`` tracing (no Python retries possible) a failed solve raises at run
time through ``equinox.error_if`` instead of returning NaN.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field
from functools import partial

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np

from .. import _config  # noqa: F401
from ..errors import ConvergenceError, ParameterError
from ..friction import FIELDS, SCALARS, observables
from ..line_contact.grid import Numerics, make_grid
from ..line_contact.model import Model, Transient
from ..tabulate import CaseTables, table_for
from .newton import newton_solve


def _is_traced(*trees) -> bool:
    return any(isinstance(x, jax.core.Tracer) for t in trees for x in jax.tree_util.tree_leaves(t))


def _solve(model: Model, v, guess):
    num = model.num
    return newton_solve(lambda y: model.residual(y, v), guess, tol=num.tol, max_iter=num.max_iter,
                        max_dlog=num.max_dlog, n_log=num.n_cells, linsolve=model.linear_solver(v))


def _old_model(ct, ell, num):
    return Model(ct=ct, grid=make_grid(ell, num), M=jnp.zeros((0, 0)), num=num)


def _cont_param(v):
    """Continuation parameter: asinh(v/1 nm/s) — logarithmic in |v| and smooth through v = 0."""
    return jnp.arcsinh(v / 1e-9)


@partial(jax.jit, static_argnames=("num",))
def _march(case, tab, speeds, y_start, ell_start, num: Numerics):
    """Continuation over ``speeds`` from state ``y_start`` on the grid of length scale ``ell_start``.

    Predictor: secant through the last two converged states (remapped to the new grid) in asinh(v); if Newton
    fails from it, the plain warm start (the last state) is tried.
    """
    ct = CaseTables(tab, case)

    def step(carry, v):
        y1, e1, s1, y2, e2, s2, n_ok = carry
        model = Model.build(ct, v, num)
        g1 = model.remap(y1, _old_model(ct, e1, num))
        g2 = model.remap(y2, _old_model(ct, e2, num))
        sv = _cont_param(v)
        w = jnp.where(n_ok >= 2, (sv - s1) / jnp.where(s1 != s2, s1 - s2, 1.0), 0.0)
        w = jnp.clip(w, 0.0, 2.0)
        y, st = _solve(model, v, g1 + w * (g1 - g2))
        y, st = jax.lax.cond(st.converged, lambda: (y, st), lambda: _solve(model, v, g1))
        obs = observables(model, y, v)
        res = model.block_norms(model.residual(y, v))
        ok = st.converged
        new = (y, model.grid.ell, sv, y1, e1, s1, n_ok + 1)
        carry = jax.tree_util.tree_map(lambda a, b: jnp.where(ok, a, b), new, carry)
        return carry, (obs, y, model.grid.ell, st, res)

    s0 = _cont_param(jnp.asarray(0.0))
    init = (y_start, ell_start, s0, y_start, ell_start, s0, jnp.asarray(1))
    _, out = jax.lax.scan(step, init, speeds)
    return out


@partial(jax.jit, static_argnames=("num",))
def _march_padded(case, tab, speeds, y_start, ell_start, num):
    """:func:`_march` over the speeds padded (by repeating the last) to a power of two ≥ 8, so curves of different
    lengths share compiled code; the padding converges in zero iterations and is cut off."""
    n = speeds.shape[0]
    m = max(8, 1 << (n - 1).bit_length())
    padded = jnp.concatenate([speeds, jnp.broadcast_to(speeds[-1:], (m - n,))]) if m > n else speeds
    out = _march(case, tab, padded, y_start, ell_start, num)
    return jax.tree_util.tree_map(lambda a: a[:n], out)


def _dry_start(case, tab, v, num: Numerics):
    """The rough-Hertz guess on the grid of speed v."""
    ct = CaseTables(tab, case)
    model = Model.build(ct, v, num)
    return model.dry_guess(), model.grid.ell


def _anonymous(case):
    """The case without its (static) name, so differently named cases share one compiled solver."""
    return case if case.name == "" else dataclasses.replace(case, name="")


def _check_speeds(speeds) -> np.ndarray:
    s = np.atleast_1d(np.asarray(speeds, dtype=float))
    if s.ndim != 1 or s.size == 0:
        raise ParameterError("speeds", speeds, "m/s", "a non-empty 1-D array")
    if not np.all(np.isfinite(s)):
        raise ParameterError("speeds", s[~np.isfinite(s)][0], "m/s", "finite")
    return s


@dataclass
class StribeckResult:
    """Steady states at each speed. Scalars are arrays over speed (SI units); fields are (n_speeds, N) arrays."""

    speed: np.ndarray
    mu: object
    mu_contact: object
    mu_fluid: object
    solid_load_ratio: object
    contact_width: object
    contact_area_ratio: object
    min_gap: object
    central_gap: object
    u0: object
    x: object
    gap: object
    p_fluid: object
    p_cont: object
    shear_stress: object
    contact_area: object
    iterations: object
    residuals: object  # (n_speeds, 3): max-norm of gap, Reynolds, load residuals
    states: object = field(repr=False, default=None)
    ell: object = field(repr=False, default=None)
    numerics: Numerics = field(repr=False, default=None)

    def __getitem__(self, i) -> "SteadyState":
        d = {k: getattr(self, k)[i] for k in (*SCALARS, *FIELDS, "iterations", "residuals")}
        return SteadyState(speed=self.speed[i], state=self.states[i], ell=self.ell[i], numerics=self.numerics, **d)


@dataclass
class SteadyState:
    """One steady state: scalars and fields in SI units, plus the solver state (for warm starts)."""

    speed: float
    mu: object
    mu_contact: object
    mu_fluid: object
    solid_load_ratio: object
    contact_width: object
    contact_area_ratio: object
    min_gap: object
    central_gap: object
    u0: object
    x: object
    gap: object
    p_fluid: object
    p_cont: object
    shear_stress: object
    contact_area: object
    iterations: object
    residuals: object
    state: object = field(repr=False, default=None)
    ell: object = field(repr=False, default=None)
    numerics: Numerics = field(repr=False, default=None)


@partial(jax.jit, static_argnames=("num",))
def _pseudo_transient(case, tab, v, y_from, ell_from, num: Numerics):
    """Pseudo-transient continuation to the steady state at v: implicit-Euler steps of the real transient problem
    (the storage term dx·∂ū/∂t regularises the Reynolds rows) with Δt growing from 1 µs to 1e6 s, then the
    steady solve. Physically the path of a sudden speed change held until steady."""
    ct = CaseTables(tab, case)
    model = Model.build(ct, v, num)
    y0 = model.remap(y_from, _old_model(ct, ell_from, num))

    def step(carry, dt):
        y, ok = carry
        tr = Transient(gap_prev=model.fields(y)["gap"], out_prev=jnp.zeros(num.n_cells), dt=dt,
                       theta=jnp.asarray(1.0))
        y_new, st = newton_solve(lambda z: model.residual(z, v, tr), y, tol=num.tol, max_iter=num.max_iter,
                                 max_dlog=num.max_dlog, n_log=num.n_cells, linsolve=model.linear_solver(v, tr))
        good = st.converged & ok
        return (jnp.where(good, y_new, y), good), None

    dts = jnp.logspace(-6, 6, 49)
    (y, ok), _ = jax.lax.scan(step, (y0, jnp.asarray(True)), dts)
    y, st = _solve(model, v, y)
    obs = observables(model, y, v)
    res = model.block_norms(model.residual(y, v))
    return obs, y, model.grid.ell, st, res


def _retry(case, tab, num, v_from, y_from, ell_from, v_to, levels=(4, 16)):
    """Re-solve v_to by geometric sub-steps from a converged state at v_from, then by pseudo-transient
    continuation; None if everything fails."""
    fixed = _pseudo_transient(case, tab, jnp.asarray(v_to, dtype=jnp.float64), y_from, ell_from, num)
    if bool(fixed[3].converged):
        return fixed
    for n in levels:
        if v_from == 0 or np.sign(v_from) != np.sign(v_to):
            sub = np.linspace(v_from, v_to, n + 1)[1:]
        else:
            sub = np.geomspace(v_from, v_to, n + 1)[1:]
        obs, ys, ells, st, res = _march_padded(case, tab, jnp.asarray(sub), y_from, ell_from, num)
        if bool(np.all(np.asarray(st.converged))):
            return jax.tree_util.tree_map(lambda a: a[-1], (obs, ys, ells, st, res))
    return None


def stribeck(case, speeds, numerics: Numerics | None = None, tables=None, initial: SteadyState | None = None):
    """Steady states over ``speeds`` (m/s), solved in the given order by continuation.

    Starts from the dry rough-Hertz state (or ``initial``). Returns a :class:`StribeckResult`. Differentiable with
    respect to the case's numeric fields (implicit differentiation of each converged state); the shape fields
    (hurst, q0, qr, q1, gamma) must be concrete (see :func:`ehl_jax.grad`).
    """
    num = numerics or Numerics()
    tab = tables if tables is not None else table_for(case)
    case = _anonymous(case)
    traced = _is_traced(case, speeds)
    speeds_np = None if traced else _check_speeds(speeds)
    sp = jnp.atleast_1d(jnp.asarray(speeds, dtype=jnp.float64))
    if initial is not None:
        y0, ell0 = initial.state, initial.ell
    else:
        v_start = sp[0] if traced else jnp.asarray(min(abs(speeds_np[0]), 1e-9) * (1 if speeds_np[0] >= 0 else -1))
        y0, ell0 = _dry_start(case, tab, v_start, num)
    if traced:
        obs, ys, ells, st, res = _march_padded(case, tab, sp, y0, ell0, num)
        obs = eqx.error_if(obs, ~jnp.all(st.converged), "ehl_jax.stribeck: a steady Newton solve did not converge")
    else:
        from .transient import single_thread_blas  # small dense LUs: threads only spin (see there)

        with single_thread_blas():
            obs, ys, ells, st, res = _march_padded(case, tab, sp, y0, ell0, num)
            obs, ys, ells, st, res = _repair(case, tab, num, speeds_np, y0, ell0, obs, ys, ells, st, res)
            jax.block_until_ready((obs, ys))
    return StribeckResult(
        speed=speeds_np if speeds_np is not None else sp, iterations=st.iterations, residuals=res, states=ys,
        ell=ells, numerics=num, **{k: obs[k] for k in (*SCALARS, *FIELDS)},
    )


def _repair(case, tab, num, speeds, y0, ell0, obs, ys, ells, st, res):
    conv = np.asarray(st.converged)
    if conv.all():
        return obs, ys, ells, st, res
    obs = jax.tree_util.tree_map(np.array, obs)
    ys, ells, res = np.array(ys), np.array(ells), np.array(res)
    it, cv, rn = np.array(st.iterations), conv.copy(), np.array(st.residual)
    for k in np.flatnonzero(~conv):
        prev = [j for j in range(k) if cv[j]]
        if prev:
            j = prev[-1]
            v_from, y_from, ell_from = speeds[j], ys[j], ells[j]
        else:
            v_from, (y_from, ell_from) = 0.0, (y0, ell0)
        fixed = _retry(case, tab, num, v_from, jnp.asarray(y_from), jnp.asarray(ell_from), speeds[k])
        if fixed is None:
            raise ConvergenceError(
                f"steady solve did not converge at speed v = {speeds[k]:.6g} m/s: "
                f"max scaled residuals gap {res[k][0]:.3g}, Reynolds {res[k][1]:.3g}, load {res[k][2]:.3g} "
                f"after {it[k]} Newton iterations, also with sub-stepping from v = {v_from:.6g} m/s",
                speed=float(speeds[k]), residuals=res[k].tolist(),
            )
        o, y, e, s, r = fixed
        for name in obs:
            obs[name][k] = np.asarray(o[name])
        ys[k], ells[k], res[k] = y, e, r
        it[k], cv[k], rn[k] = s.iterations, True, s.residual
    from .newton import NewtonStatus

    return obs, ys, ells, NewtonStatus(cv, it, rn), res


def steady(case, speed, numerics: Numerics | None = None, tables=None, initial: SteadyState | None = None):
    """One steady state at sliding speed ``speed`` (m/s). Reached by continuation from the dry state through a
    few intermediate speeds (or from ``initial``); returns a :class:`SteadyState`."""
    num = numerics or Numerics()
    if initial is None and not _is_traced(case, speed):
        v = float(speed)
        lo = min(abs(v), 1e-7)
        path = np.geomspace(lo, abs(v), max(2, int(np.ceil(np.log10(abs(v) / lo))) + 1)) * (1 if v >= 0 else -1)
        if v == 0:
            path = np.array([0.0])
        return stribeck(case, path, num, tables)[-1]
    return stribeck(case, jnp.atleast_1d(speed), num, tables, initial)[0]
