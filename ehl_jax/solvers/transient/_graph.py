"""``engine="graph"`` of :func:`~ehl_jax.transient`: the inputs of the compiled march (:mod:`._compiled`), its
status (errors), and the result (trimmed outside ``jax.jit``, padded inside), snapshots and the error estimate."""

from __future__ import annotations

import math
import sys
import time as _time
import warnings
from functools import partial

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np

from ... import _config  # noqa: F401
from ..._programs import exported
from ...errors import ConvergenceError, ConvergenceWarning, ParameterError
from ...friction import FIELDS
from ...kinematics import canonical
from ...line_contact.grid import length_scale
from ..status import RESULTS
from ..steady import film_estimate
from ._compiled import (
    DONE,
    FAILED,
    PROGRESS,
    SC_KEYS,
    _startup,
    march,
    no_factors,
    pad_nodes,
    pow2_at_least,
    resume_of,
    start,
)
from ._drive import oscillator_step
from ._grid import (
    C_START,
    GAP_FLOOR,
    GROWTH,
    MU_FLOOR,
    N_MIN,
    REPAIR_MAX_REDUCTION,
    _c,
    _f64,
    _np,
    _speed_range,
    refine_grid,
    squeeze_time_traced,
)
from ._results import TransientResult, TransientState
from ._scheme import _dry_guess, _film_state, _point, _step_solve, point_reverse, with_drive
from ._start import (
    _check_state_shape,
    _film_length_scale,
    _initial_state,
    _node_codes,
    _nodes,
    _progress_bar,
    error_window,
    graph_obstacle,
    richardson_estimate,
)

#: ``max_steps`` inside ``jax.jit`` when not given (the a-priori grid needs concrete case values)
MAX_STEPS_TRACED = 4096


@exported(static_argnames=("num",))
def _dry_state(case, tab, ell, num):
    """The dry steady state (v = 0, all load on the asperities): one implicit step of 'infinite' length from the
    rough-Hertz guess; (y, converged). (Its own small program: the Python driver's chunk is not compiled for it;
    exported, so a fresh process does not trace its Newton solve.)"""
    from ._scheme import _model

    model = _model(case, tab, ell, num)
    guess = _dry_guess(case, tab, ell, num)
    y, st = _step_solve(model, _f64(0.0), _dry_tr(model, guess), guess)
    return y, st[0] > 0.5


def _dry_tr(model, guess):
    """The step data of the dry state's implicit step from the rough-Hertz ``guess`` (its gap is ū^n)."""
    from ...line_contact.model import Transient
    from ._grid import DT_DRY

    g = model.fields(guess, friction=False)["gap"]
    return Transient(gap_prev=g, out_prev=jnp.zeros(model.n), dt=_f64(DT_DRY), theta=_f64(1.0))


@partial(jax.custom_vjp, nondiff_argnums=(3,))
def dry_state_reverse(case, tab, ell, num):
    """:func:`_dry_state` for reverse mode only (``jax.grad``, ``jax.vjp``; not ``jax.jvp``): under an eager
    ``jax.vjp`` the primal runs the exported program, and the cotangents are the implicit function theorem's,
    λ = J⁻ᵀȳ at the dry state and case̅ = −(∂F/∂case)ᵀλ (an exported program): neither Newton's loop nor its
    tangent solve is traced. The tables and ℓ are not differentiated."""
    return _dry_state(case, tab, ell, num)


def _dry_state_reverse_fwd(case, tab, ell, num):
    y, ok = _dry_state(case, tab, ell, num)
    return (y, ok), (case, tab, ell, y)


def _dry_state_reverse_bwd(num, res, cot):
    case, tab, ell, y = res
    case_leaves = _dry_state_vjp(case, tab, ell, y, cot[0], num=num)
    case_bar = jax.tree_util.tree_unflatten(jax.tree_util.tree_structure(case), case_leaves)
    return case_bar, None, None  # None: a zero cotangent (the tables and ℓ)


dry_state_reverse.defvjp(_dry_state_reverse_fwd, _dry_state_reverse_bwd)


@exported(static_argnames=("num",))
def _dry_state_vjp(case, tab, ell, y, y_bar, num):
    """The case's cotangents (the leaves of its pytree) of the dry state y for its cotangent ``y_bar``."""
    from ..newton import root_cotangents
    from ._scheme import _model, _step_linear_solver, _step_residual

    v = _f64(0.0)
    model = _model(case, tab, ell, num)
    factor, solve = _step_linear_solver(model, y, v, _dry_tr(model, _dry_guess(case, tab, ell, num)))

    def F(c):
        m = _model(c, tab, ell, num)
        return _step_residual(m, y, v, _dry_tr(m, _dry_guess(c, tab, ell, num)))

    return tuple(jax.tree_util.tree_leaves(root_cotangents(factor(y), solve, y_bar, F, case)))


@jax.jit
def _first_step(case, vmax, min_gap):
    """dt0 = C_START·τ_sq of the thinner of the fast film (at the run's largest speed vmax, m/s) and the initial
    minimum gap (m): one small program (eagerly, each scalar operation compiles or loads one of its own)."""
    h_fast = film_estimate(case, vmax)
    return C_START * jnp.minimum(squeeze_time_traced(case, h_fast), squeeze_time_traced(case, min_gap))


def _v0(kin) -> float:
    with jax.ensure_compile_time_eval():
        return float(np.asarray(kin.v(0.0)))


def _initial_traced(case, tab, ell, num, initial, kin):
    n = num.n_cells
    if isinstance(initial, str):
        if initial != "dry":
            raise ParameterError("initial", initial, "", "'dry', h0 in m or a state vector inside jax.jit")
        y, ok = dry_state_reverse(case, tab, ell, num)
        y = eqx.error_if(y, ~ok, "ehl_jax.transient: the dry initial state (v = 0) did not converge inside jax.jit "
                                 "(run the case outside jax.jit for the fallback and the residuals)")
        return y, 0.0
    if isinstance(initial, (int, float)) and not isinstance(initial, bool):
        if not (math.isfinite(initial) and initial > 0):
            raise ParameterError("initial", initial, "m", "a film thickness > 0")
        return _film_state(case, tab, ell, _f64(float(initial)), num), _v0(kin)
    if isinstance(initial, (TransientResult, TransientState)):
        st = initial.final if isinstance(initial, TransientResult) else initial
        y = jnp.asarray(st.state)
        if case.drive != "spring":
            y = y[: 2 * n + 1]  # a driven run's state continued with prescribed kinematics
        return y, float(st.speed)
    y = jnp.asarray(initial, dtype=jnp.float64)
    _check_state_shape(case, y, n)
    return y, _v0(kin)


def _check_engine_inputs(case, kin):
    obstacle = graph_obstacle(case, kin)
    if obstacle is not None:
        raise obstacle


def transient_graph(case, tab, kin, t_end, initial, method, th, dt_scale, adapt, num, snaps, grid_in, dt_max,
                    dt_min, v_ref, ell_in, error_check, progress, store_states, max_steps, traced, wall0,
                    throw: bool = True):
    """The compiled march's run. ``throw=False``: a run that stops early (a step that does not converge, or
    ``max_steps``) is returned up to its last accepted step, with ``result.result`` (:class:`RESULTS`) and
    ``result.message`` saying why, and (outside ``jax.jit``) ``result.failure``: the error it would have raised."""
    _check_engine_inputs(case, kin)
    concrete = not any(isinstance(x, jax.core.Tracer) for x in jax.tree_util.tree_leaves(case))
    vmax = _speed_range(kin, t_end)
    chained = initial.final if isinstance(initial, TransientResult) else initial
    if ell_in is not None:
        ell = _f64(float(ell_in))
    elif isinstance(chained, TransientState):
        ell = _f64(float(chained.ell))
    elif traced:
        ell = length_scale(case, vmax)
        if isinstance(initial, (int, float)) and not isinstance(initial, bool):
            ell = jnp.maximum(ell, jnp.sqrt(4.0 * case.load * case.radius / (jnp.pi * case.e_star)
                                            + 2.0 * case.radius * float(initial)))
        ell = jax.lax.stop_gradient(jnp.asarray(ell, jnp.float64))
    else:
        ell = _f64(max(_c(length_scale(case, vmax)), _film_length_scale(case, chained)))

    if traced:
        y0, v0 = _initial_traced(case, tab, ell, num, initial, kin)
    elif isinstance(initial, str) and initial == "dry":
        y0, ok = dry_state_reverse(case, tab, ell, num)
        v0 = 0.0
        if not bool(_np(ok)):  # the Python driver's start, with the steady solver's fallback
            y0, v0 = _initial_state(case, tab, ell, num, initial, kin)
    else:
        y0, v0 = _initial_state(case, tab, ell, num, initial, kin)
    y0 = with_drive(case, tab, ell, y0, v0, num)
    sc0, g0, o0, _ = point_reverse(case, tab, ell, y0, _f64(v0), num)

    # nodes: breakpoints, snapshot times and t_end (the march chooses its own steps), or the given grid
    if grid_in is not None:
        tg, _ = _nodes(case, kin, t_end, snaps, grid_in, False, dt_scale, dt_max, dt_min, v_ref, None)
    else:
        tg = np.unique(np.concatenate([[0.0, t_end], kin.breakpoints(t_end), snaps]))
        tg = tg[(tg >= 0) & (tg <= t_end)]
    codes = _node_codes(kin, t_end, tg)
    nodes_p, codes_p = pad_nodes(tg, codes)
    # outside jax.jit: calls of SEGMENT steps, each resuming where the last stopped (one compile for every length);
    # inside: one call with buffers of max_steps (a power of two ≥ it) entries
    size = SEGMENT if not traced else (pow2_at_least(max_steps) if max_steps is not None else MAX_STEPS_TRACED)
    limit = int(max_steps) if max_steps is not None else (2**62 if not traced else size)

    dt0 = _first_step(case, _f64(vmax), sc0["min_gap"])
    given = grid_in is not None
    ctrl = dict(
        t0=0.0, v0=v0, t_end=t_end, dt0=dt0,
        dt_max=np.inf if given else (float(dt_max) if dt_max is not None else t_end / N_MIN),
        dt_min=float(dt_min) if dt_min is not None else 1e-9 * t_end,
        v_ref=float(v_ref) if v_ref is not None else max(1e-3 * vmax, 1e-12),
        s=np.inf if given else float(dt_scale), growth=np.inf if given else GROWTH,
        adapt=0.0 if (given or not adapt) else 1.0,
        bdf2=1.0 if method == "bdf2" else 0.0, theta=1.0 if method == "bdf2" else float(th),
        startup_n=float(_startup(method)),
        gap_floor=GAP_FLOOR * (case.h_rms if isinstance(case.h_rms, jax.core.Tracer) else float(case.h_rms)),
        mu_ref=MU_FLOOR, dt_prev=0.0, startup=float(_startup(method)),
        restart=1.0, limit=float(min(limit, size)),
    )
    if case.drive == "spring" and not given:  # traced drive fields too (jax.jit, jax.vmap over k or m)
        ctrl["dt_max"] = jnp.minimum(ctrl["dt_max"], oscillator_step(case))
    ctrl = {k: jax.lax.stop_gradient(jnp.asarray(v, jnp.float64)) for k, v in ctrl.items()}

    if progress is None:
        progress = concrete and sys.stderr.isatty()
    bar = _progress_bar(t_end) if progress else None
    PROGRESS["bar"] = bar
    # inside jax.jit the bar follows a host callback in the program; outside, the march stops every PROGRESS_STEPS
    # accepted steps and the bar is updated between calls (the program stays free of callbacks: cached, exported)
    in_graph_bar = bool(progress and traced)
    per_call = PROGRESS_STEPS if (bar is not None and not traced) else size
    ctrl["limit"] = jnp.asarray(float(min(limit, size, per_call)), jnp.float64)
    ctrl["k_run"] = jnp.zeros((), jnp.float64)
    lu0 = no_factors(case, tab, ell, y0, g0, o0, num)
    carry, sc_k, resume = (y0, g0, g0, o0, y0), sc0, start(ctrl, sc0, codes_p, lu0, y0)
    kin_g = canonical(kin)  # one compiled program for every kinematics of the canonical form
    nodes_j, codes_j = jax.device_put(nodes_p), jax.device_put(codes_p)  # (jnp.asarray compiles a copy program)
    parts, total, stopped = [], 0, None
    t_init = _time.perf_counter()
    try:
        while True:
            S = march(case, tab, ell, carry, sc_k, kin_g, nodes_j, codes_j, ctrl, resume, num, int(size),
                      in_graph_bar)
            if traced:
                break
            status, k = int(_np(S["status"])), int(_np(S["k"]))
            parts.append((S, k))
            total += k
            if bar is not None:
                bar.update(max(0.0, min(float(_np(S["t"])), t_end) - bar.n))
            if status == FAILED:
                f = _np(S["fail"])
                t_sw = float(_np(S["t_switch"]))
                also = (f", and with BDF2 from t = {t_sw:.6g} s (the L-stable fallback of Crank-Nicolson)"
                        if math.isfinite(t_sw) else "")
                err = ConvergenceError(
                    f"transient step did not converge at t = {f[0]:.6g} s (v = {f[1]:.6g} m/s, step {f[2]:.3g} s): "
                    f"max scaled residuals gap {f[3]:.3g}, Reynolds {f[4]:.3g}, load {f[5]:.3g} after {int(f[6])} "
                    "Newton iterations, also with implicit-Euler sub-steps down to "
                    f"1/{REPAIR_MAX_REDUCTION:.3g} of the step{also} "
                    "(engine 'graph')",
                    time=float(f[0]), speed=float(f[1]), residuals=f[3:6].tolist(),
                    fallback_time=t_sw if math.isfinite(t_sw) else None,
                )
                if throw:
                    raise err
                stopped = (RESULTS.step_failed, err)
                break
            if status == DONE:
                break
            if total >= limit or k == 0:
                err = ParameterError("max_steps", limit if max_steps is not None else None, "steps",
                                     "enough accepted steps for the run", f"the run reached t = "
                                     f"{float(_np(S['t'])):.6g} s of t_end = {t_end:g} s after {total} steps; pass "
                                     "a larger max_steps= or a larger dt_scale")
                if throw:
                    raise err
                stopped = (RESULTS.max_steps_reached, err)
                break
            carry = (S["y"], S["g"], S["gp"], S["o"], S["yp"])
            sc_k = {key: S["SC"][key][k] for key in SC_KEYS}
            resume = resume_of(S)
            ctrl = dict(ctrl, limit=jnp.asarray(float(min(limit - total, size, per_call)), jnp.float64),
                        k_run=jnp.asarray(float(total), jnp.float64))
    finally:
        PROGRESS["bar"] = None
        if bar is not None:
            bar.close()
    t_march = _time.perf_counter()

    if traced:
        if throw:
            S["T"] = eqx.error_if(S["T"], S["status"] != DONE,
                                  "ehl_jax.transient (engine 'graph'): the run stopped before t_end - a step did not "
                                  "converge even with implicit-Euler sub-steps, or max_steps was reached (run the "
                                  "case outside jax.jit for the time, speed and residuals, or pass a larger "
                                  "max_steps)")
        result = _result([(S, None)], case, tab, ell, num, kin, method, snaps, store_states, traced=True)
        result.n_points = S["k"] + 1
        result.fallback_time = S["t_switch"]
        result.result = RESULTS.where(S["status"] == DONE, RESULTS.successful,
                                      RESULTS.where(S["status"] == FAILED, RESULTS.step_failed,
                                                    RESULTS.max_steps_reached))
        return result

    result = _result(parts, case, tab, ell, num, kin, method, snaps, store_states or error_check,
                     traced=False)
    result.fallback_time = float(_np(parts[-1][0]["t_switch"]))
    if math.isfinite(result.fallback_time) and stopped is None:
        warnings.warn(ConvergenceWarning(
            f"transient: a Crank-Nicolson step at t = {result.fallback_time:.6g} s did not converge even with "
            f"implicit-Euler sub-steps down to 1/{REPAIR_MAX_REDUCTION:.3g} of the step; the run went on with BDF2 "
            "(L-stable) from there to t_end (result.fallback_time; result.theta is NaN on the BDF2 steps). "
            "Pass method='bdf2' to use one scheme throughout."), stacklevel=5)
    t_assemble = _time.perf_counter()
    if stopped is not None:
        result.result, result.failure = stopped
        result.message = str(stopped[1])
    if error_check and result.steps >= 4 and concrete and stopped is None:
        result.error_estimate = _error_estimate(result, case, tab, ell, num, kin, method, ctrl, nodes_p, int(size))
    if not store_states:
        result.states = result.states[-1:]
    result.timings = dict(initial=t_init - wall0, march=t_march - t_init, assemble=t_assemble - t_march,
                          error_check=_time.perf_counter() - t_assemble)
    result.wall_time = _time.perf_counter() - wall0
    return result


#: accepted steps per call of the compiled march outside jax.jit
SEGMENT = 1024
#: accepted steps per call outside jax.jit while a progress bar is shown (the bar is updated between calls)
PROGRESS_STEPS = 64


def _result(parts, case, tab, ell, num, kin, method, snaps, store_states, traced):
    """The TransientResult of the calls ``parts`` ((S, k) each; k None: the whole padded buffers, inside jit)."""
    has_tracers = any(isinstance(x, jax.core.Tracer) for x in jax.tree_util.tree_leaves([p[0] for p in parts]))
    if not has_tracers:
        parts = [(jax.device_get(S), k) for S, k in parts]  # host arrays (no small compiles for slices)
    xp = jnp if has_tracers else np

    def cat(get):
        if traced:
            return get(parts[0][0])
        pieces = [get(S)[(0 if i == 0 else 1) : k + 1] for i, (S, k) in enumerate(parts)]
        return pieces[0] if len(pieces) == 1 else xp.concatenate(pieces)

    T, V = cat(lambda S: S["T"]), cat(lambda S: S["V"])
    sc = {key: cat(lambda S, key=key: S["SC"][key]) for key in SC_KEYS}
    Y = cat(lambda S: S["Y"]) if store_states else None
    stats = {name: cat(lambda S, key=key: S[key]) for name, key in
             (("iterations", "IT"), ("residual", "RES"), ("theta", "TH"), ("substeps", "SUB"))}
    if not traced:
        stats = {k: _np(v) for k, v in stats.items()}
        stats["iterations"] = stats["iterations"].astype(int)
        stats["substeps"] = stats["substeps"].astype(int)
    counts = {name: sum(S[key] for S, _ in parts) for name, key in
              (("repaired_steps", "n_fail"), ("rejected_chunks", "n_rej"), ("steps_run", "n_att"))}
    if not traced:
        counts = {k: int(_np(v)) for k, v in counts.items()}
    if Y is None:  # only the final state
        S_last, k_last = parts[-1]
        # traced: the buffers repeat the final point past the run, so their last entry is the final state
        Y = S_last["Y"][-1:] if k_last is None else S_last["Y"][k_last : k_last + 1]
    snap = {"t": np.zeros(0)}
    if len(snaps):
        if traced:
            idx = jnp.argmin(jnp.abs(T[None, :] - jnp.asarray(snaps)[:, None]), axis=1)
            fields = jax.vmap(lambda y, v: _point(case, tab, ell, y, v, num)[3])(Y[idx], V[idx])
            snap = {"t": T[idx], **{k: fields[k] for k in FIELDS if k != "x"}, "x": fields["x"][0]}
        else:
            t_np = _np(T)
            idx = [int(np.argmin(np.abs(t_np - s))) for s in snaps]
            flds = [point_reverse(case, tab, ell, jax.device_put(np.asarray(Y[k])), _f64(float(_np(V[k]))), num)[3]
                    for k in idx]
            snap = {"t": t_np[idx]}
            snap.update({k: jnp.stack([f[k] for f in flds]) for k in FIELDS if k != "x"})
            snap["x"] = flds[0]["x"]
    t_out = T if traced else _np(T)
    v_out = V if traced else _np(V)
    ell_out = ell if traced else float(_np(ell))
    n = None if traced else int(t_out.size)
    return TransientResult(
        t=t_out, speed=v_out, **sc, **stats, snapshots=snap, states=Y, method=method, ell=ell_out, numerics=num,
        kinematics=kin, **counts, n_points=n,
    )


def _error_estimate(result, case, tab, ell, num, kin, method, ctrl, nodes_p, size):
    """Re-run the ERROR_WINDOW steps around the largest change of μ with halved steps (from the stored state) on
    the same compiled program: the window's refined nodes are given, every fine step of a coarse Euler step is
    Euler, adaptivity off."""
    t, mu, v = result.t, np.asarray(result.mu), result.speed
    a, b = error_window(t, mu, v)
    p = max(a - 1, 0)
    ya, yp = jax.device_put(np.asarray(result.states[a])), jax.device_put(np.asarray(result.states[p]))
    _, ga, oa, _ = _point(case, tab, ell, ya, _f64(float(v[a])), num)
    _, gp, _, _ = _point(case, tab, ell, yp, _f64(float(v[p])), num)
    fine_t = refine_grid(t[a : b + 1], 2)
    coarse_euler = np.asarray(result.theta[a + 1 : b + 1]) == 1.0
    on_bdf2 = method == "bdf2" or bool(np.any(np.isnan(np.asarray(result.theta[a + 1 : b + 1]))))
    euler = np.repeat(coarse_euler, 2) if method != "euler" else np.ones(fine_t.size - 1, bool)
    codes = np.concatenate([[0], 4 * euler.astype(int)])
    nodes_w, codes_w = pad_nodes(fine_t, codes, size=len(nodes_p))
    sc_a = {k: jnp.asarray(np.asarray(getattr(result, k))[a]) for k in SC_KEYS}
    w = dict(ctrl, bdf2=1.0 if on_bdf2 else 0.0, t0=t[a], v0=v[a], t_end=t[b], dt_max=np.inf,
             s=np.inf, growth=np.inf, adapt=0.0,
             dt_prev=float(t[a] - t[a - 1]) if a > 0 else 0.0, startup=0.0, restart=1.0 if a == 0 else 0.0,
             limit=float(size))
    w = {k: jnp.asarray(x, jnp.float64) for k, x in w.items()}
    S2 = march(case, tab, ell, (ya, ga, gp, oa, yp), sc_a, canonical(kin), jax.device_put(nodes_w),
               jax.device_put(codes_w), w, start(w, sc_a, codes_w, no_factors(case, tab, ell, ya, ga, oa, num), ya), num,
               size)
    S2 = jax.device_get(S2)
    if int(S2["status"]) != DONE:
        return None
    k2 = int(S2["k"])
    mu_fine = S2["SC"]["mu"][1 : k2 + 1]
    t_fine = S2["T"][1 : k2 + 1]
    mu_at = np.interp(t[a + 1 : b + 1], t_fine, mu_fine)  # (sub-steps of a failed fine step are extra nodes)
    d = float(np.max(np.abs(mu_at - mu[a + 1 : b + 1])))
    return richardson_estimate(d, mu, method, (t[a], t[b]), b - a)
