"""The Python-level driver of :func:`transient` (``engine="python"``): jitted chunks of steps with step adaptivity,
rejection and repair between chunks, the initial state, assembly of the result and the step-halving error
estimate."""

from __future__ import annotations

import dataclasses
import math
import sys
import time as _time
import warnings

import jax
import jax.numpy as jnp
import numpy as np
from jax.extend.core import concrete_or_error

from ... import _config  # noqa: F401
from ...errors import ConvergenceError, ConvergenceWarning, ParameterError
from ...friction import FIELDS
from ...kinematics import as_kinematics
from ...line_contact.grid import Numerics, length_scale
from ...tabulate import CaseTables, table_for
from .._blas import single_thread_blas
from ..status import RESULTS
from ..steady import _anonymous, _warn_thick_film, _warn_validity
from ._drive import cap_dt_max
from ._grid import (
    C_GAP,
    C_MU,
    CHUNK,
    GAP_FLOOR,
    GROWTH,
    MAX_STEPS,
    METHODS,
    MU_FLOOR,
    N_MIN,
    REPAIR_MAX_REDUCTION,
    REPAIR_MAX_STEPS,
    REPAIR_SHRINK,
    STARTUP_STEPS,
    SUBSTEPS,
    _c,
    _f64,
    _np,
    _speed_range,
    refine_grid,
    speeds_at,
)
from ._results import TransientResult, TransientState
from ._scheme import (
    _chunk,
    _coefficients,
    _point,
    _xs,
    with_drive,
)
from ._start import (
    _chunk_fn,
    _film_length_scale,
    _has_tracers,
    _initial_state,
    _node_codes,
    _nodes,
    _progress_bar,
    error_window,
    graph_obstacle,
    richardson_estimate,
)


# -- the driver -----------------------------------------------------------------------------------------------------
def _check_inputs(t_end, method, theta, dt_scale, snapshots):
    try:
        te = float(t_end)
    except (TypeError, ValueError):
        raise ParameterError("t_end", t_end, "s", "a finite number > 0") from None
    if not (math.isfinite(te) and te > 0):
        raise ParameterError("t_end", t_end, "s", "a finite number > 0")
    if method not in METHODS:
        raise ParameterError("method", method, "", " or ".join(repr(m) for m in METHODS))
    if theta is not None:
        if method == "bdf2":
            raise ParameterError("theta", theta, "", "None with method 'bdf2' (theta is for the theta-method)")
        if not (0.5 <= float(theta) <= 1.0):
            raise ParameterError("theta", theta, "", "[0.5, 1] (0.5 Crank-Nicolson, 1 implicit Euler)")
    if not (math.isfinite(float(dt_scale)) and float(dt_scale) > 0):
        raise ParameterError("dt_scale", dt_scale, "", "a finite number > 0")
    snaps = np.atleast_1d(np.asarray(snapshots if snapshots is not None else [], dtype=float))
    if snaps.size and (np.any(~np.isfinite(snaps)) or np.any(snaps < 0) or np.any(snaps > te)):
        raise ParameterError("snapshots", snapshots, "s", f"times in [0, t_end = {te:g}]")
    return te, np.unique(snaps)


def _is_jit_traced(tree) -> bool:
    for leaf in jax.tree_util.tree_leaves(tree):
        if isinstance(leaf, jax.core.Tracer):
            try:
                concrete_or_error(None, leaf)
            except Exception:  # noqa: BLE001
                return True
    return False


class _Runner:
    """Python-level stepping over the jitted chunks: the plan of nodes, step adaptivity, repairs, progress and the
    collection of accepted steps."""

    def __init__(self, case, tab, ell, num, kin, method, theta, progress_bar, adapt, dt_scale, dt_min):
        self.case, self.tab, self.ell, self.num, self.kin = case, tab, ell, num, kin
        self.method, self.theta = method, theta
        self.bar = progress_bar
        self.adapt, self.s, self.dt_min = adapt, float(dt_scale), float(dt_min)
        self.out = []  # accepted blocks: (ys, st, res, sc)
        self.t, self.v, self.th, self.sub = [0.0], [], [], []
        self.repairs = self.rejections = self.solved = 0
        self.chunk_fn = _chunk_fn(case)
        # the C_GAP test ignores gaps below GAP_FLOOR h_rms: in percolated full contact ū falls to 1e-60 m and
        # below, and following ln ū there would cost thousands of steps for nothing physical
        self.gap_floor = GAP_FLOOR * _c(case.h_rms)

    # one block of steps
    def run_block(self, carry, dts, vs, restart, dt_prev, startup, method=None):
        method = method or self.method
        dt_eff, c1, c2, th, wex, _ = _coefficients(method, self.theta, dts, dt_prev, restart, startup)
        xs = _xs(dt_eff, c1, c2, th, vs, wex, CHUNK)
        carry = (*carry[:5], jnp.asarray(False))  # a carry frozen by a failure must not skip the next block
        fn = self.chunk_fn
        carry_out, (ys, st, res, sc, gs, os_) = fn(self.case, self.tab, self.ell, carry, xs, self.num)
        if fn is _chunk and not _has_tracers((carry, self.case)):
            # concrete run: work on host arrays (slicing jax arrays of ever new lengths compiles small kernels)
            carry_out, (ys, st, res, sc, gs, os_) = jax.device_get((carry_out, (ys, st, res, sc, gs, os_)))
        conv = _np(st[:, 0])[: dts.size] > 0.5
        n_ok = int(np.argmin(conv)) if not conv.all() else dts.size
        self.solved += min(n_ok + 1, dts.size)
        fail = None if n_ok == dts.size else dict(res=_np(res[n_ok]), st=_np(st[n_ok]))
        thetas = np.where(c2 != 0, np.nan, th)
        return carry_out, n_ok, (ys, st, res, sc, gs, os_), thetas, fail

    def accept(self, out, n, ts, vs, thetas, sub):
        if n == 0:
            return
        ys, st, res, sc = out[:4]
        take = lambda a: a[:n]
        self.out.append((take(ys), take(st), take(res), jax.tree_util.tree_map(take, sc)))
        self.t.extend(np.asarray(ts[:n]).tolist())
        self.v.extend(np.asarray(vs[:n]).tolist())
        self.th.extend(np.asarray(thetas[:n]).tolist())
        self.sub.extend([sub] * n)
        if self.bar is not None:
            self.bar.update(float(ts[n - 1]) - self.bar.n)

    @staticmethod
    def carry_at(carry_in, out, k):
        """The carry after step k−1 of a block (k = 0: the block's input carry)."""
        if k == 0:
            return carry_in
        ys, gs, os_ = out[0], out[4], out[5]
        y_prev, g_prev = (carry_in[0], carry_in[1]) if k == 1 else (ys[k - 2], gs[k - 2])
        return (ys[k - 1], gs[k - 1], g_prev, os_[k - 1], y_prev, jnp.asarray(False))

    def repair(self, carry, t0, t1, dt_prev):
        """Re-solve [t0, t1] from ``carry`` with adaptive implicit-Euler sub-steps: first (t1 − t0)/SUBSTEPS[0];
        after a failed sub-step the step is divided by REPAIR_SHRINK and the march goes on from the last converged
        sub-step; after a block of CHUNK good sub-steps it is doubled. Returns ((carry, last dt), True), or
        (failure info, False) once a sub-step shorter than (t1 − t0)/REPAIR_MAX_REDUCTION (or dt_min) fails.

        (Fixed sub-step counts were not enough for the squeeze-in of the IFAS presets, seed Figs. 10–12: the fluid
        front invades the percolated contact one cell at a time, and a step may only move it by a cell or so.)"""
        span = t1 - t0
        h_min = max(span / REPAIR_MAX_REDUCTION, self.dt_min)
        h = span / SUBSTEPS[0]
        t, c, dtp, first, blocks, last, count = t0, carry, dt_prev, True, [], None, 0
        while t1 - t > 1e-12 * span:
            n_left = math.ceil((t1 - t) / h * (1 - 1e-9))
            if n_left <= CHUNK:
                ts = np.linspace(t, t1, n_left + 1)[1:]
                ts[-1] = t1
            else:
                ts = t + h * np.arange(1, CHUNK + 1)
            dts = np.diff(np.concatenate([[t], ts]))
            vs = speeds_at(self.kin, ts)
            restart = np.zeros(ts.size, bool)
            restart[0] = first
            c_new, n_ok, out, thetas, fail = self.run_block(c, dts, vs, restart, dtp, 0, method="euler")
            if n_ok:
                blocks.append((out, n_ok, ts, vs, thetas))
                c, t, dtp, first, count = c_new, float(ts[n_ok - 1]), float(dts[n_ok - 1]), False, count + n_ok
            if n_ok == ts.size:
                h = min(2.0 * h, span)
                continue
            last = fail
            h = float(dts[n_ok]) / REPAIR_SHRINK
            if h < h_min or count > REPAIR_MAX_STEPS:
                if last is not None:
                    last = {**last, "h": h * REPAIR_SHRINK}
                return last, False
        for out, n, tsb, vsb, thetas in blocks:
            self.accept(out, n, tsb, vsb, thetas, count)
        self.repairs += 1
        return (c, dtp), True

    def violations(self, out, n, dts, mu_prev, lg_prev, mu_ref, exempt):
        """Change indicator r of each step (r > 1: too large a change of μ or ln(min gap) per step). Steps in
        ``exempt`` (those across a jump of v or through v = 0, where μ itself jumps) are never refined."""
        sc = out[3]
        mu = _np(sc["mu"][:n])
        lg = np.log(np.maximum(_np(sc["min_gap"][:n]), self.gap_floor))
        ref = np.maximum(mu_ref, np.maximum.accumulate(np.abs(mu)))
        dmu = np.abs(np.diff(np.concatenate([[mu_prev], mu])))
        dlg = np.abs(np.diff(np.concatenate([[lg_prev], lg])))
        r = np.maximum(dmu / (C_MU * self.s * ref), dlg / (C_GAP * self.s))
        r = np.where((dts[:n] > 2.0 * self.dt_min) & ~exempt[:n], r, 0.0)
        return r, mu, lg, ref

    def march(self, carry, tg, vg, bpg, name):
        """Step through the planned nodes ``tg`` (speeds ``vg``, breakpoint flags ``bpg``), refining where needed."""
        plan_t, plan_v, plan_bp = list(tg), list(vg), list(bpg)
        i, dt_prev, startup = 0, 0.0, 0
        sc0 = carry[6]
        mu_prev = float(_np(sc0["mu"]))
        lg_prev = math.log(max(float(_np(sc0["min_gap"])), self.gap_floor))
        mu_ref = max(abs(mu_prev), MU_FLOOR)
        carry = carry[:6]
        while i < len(plan_t) - 1:
            j = min(i + CHUNK, len(plan_t) - 1)
            ts = np.asarray(plan_t[i + 1 : j + 1])
            dts = ts - np.asarray(plan_t[i:j])
            vs = np.asarray(plan_v[i + 1 : j + 1])
            codes = np.asarray(plan_bp[i:j], int)
            restart = codes > 0
            if i == 0:
                restart[0] = True
            c_out, n_ok, out, thetas, fail = self.run_block(carry, dts, vs, restart, dt_prev, startup)
            n_acc, refined = n_ok, False
            if self.adapt and n_ok:
                v_start = np.asarray(plan_v[i:j])
                exempt = (codes == 2) | (v_start * vs <= 0)
                if i == 0:
                    exempt[0] = True
                r, mu, lg, ref = self.violations(out, n_ok, dts, mu_prev, lg_prev, mu_ref, exempt)
                bad = r > 1.0
                if bad.any():
                    kv = int(np.argmax(bad))
                    n_acc, refined = kv, True
                    self.rejections += 1
                    new_t = [plan_t[i + kv]]
                    for q, m in enumerate(_split_counts(dts[kv:n_ok], r[kv:n_ok], dt_prev if kv == 0 else
                                                        dts[kv - 1]), start=kv):
                        a, b = plan_t[i + q], plan_t[i + q + 1]
                        new_t.extend(list(a + (b - a) * np.arange(1, m + 1) / m))
                    new_t[-1] = plan_t[i + n_ok]
                    tail_t = plan_t[i + n_ok + 1 :]
                    tail_v = plan_v[i + n_ok + 1 :]
                    tail_bp = plan_bp[i + n_ok + 1 :]
                    mid_t = new_t[1:]
                    mid_v = speeds_at(self.kin, mid_t).tolist()
                    mid_bp = [0] * len(mid_t)
                    mid_bp[-1] = plan_bp[i + n_ok]
                    mid_v[-1] = plan_v[i + n_ok]
                    plan_t = plan_t[: i + kv + 1] + mid_t + tail_t
                    plan_v = plan_v[: i + kv + 1] + mid_v + tail_v
                    plan_bp = plan_bp[: i + kv + 1] + mid_bp + tail_bp
                    plan_t, plan_v, plan_bp = _limit_growth(plan_t, plan_v, plan_bp, i + kv + len(mid_t), self.kin)
                    if len(plan_t) > MAX_STEPS:
                        raise ParameterError("dt_scale", self.s, "", f"a value giving fewer than {MAX_STEPS} steps")
                if n_acc:
                    mu_prev, lg_prev, mu_ref = float(mu[n_acc - 1]), float(lg[n_acc - 1]), float(ref[n_acc - 1])
            elif n_ok:
                mus = _np(out[3]["mu"][:n_ok])
                mu_prev = float(mus[-1])
                lg_prev = math.log(max(float(_np(out[3]["min_gap"][n_ok - 1])), self.gap_floor))
                mu_ref = max(mu_ref, float(np.max(np.abs(mus))))
            self.accept(out, n_acc, ts, vs, thetas, 1)
            if n_acc:
                # CN start-up steps still due after the accepted part
                startup = _coefficients(self.method, self.theta, dts[:n_acc], dt_prev, restart[:n_acc], startup)[5]
                dt_prev = float(dts[n_acc - 1])
            carry = c_out if (n_acc == n_ok and not refined) else self.carry_at(carry, out, n_acc)
            i += n_acc
            if refined:
                continue
            if fail is not None:
                fixed, ok = self.repair(carry, plan_t[i], plan_t[i + 1], dt_prev)
                if not ok:
                    info = fixed or fail
                    res = np.asarray(info["res"])
                    raise ConvergenceError(
                        f"transient step did not converge at t = {plan_t[i + 1]:.6g} s (v = {plan_v[i + 1]:.6g} m/s,"
                        f" step from t = {plan_t[i]:.6g} s): max scaled residuals gap {res[0]:.3g}, Reynolds "
                        f"{res[1]:.3g}, load {res[2]:.3g} after {int(info['st'][1])} Newton iterations, also with "
                        f"adaptive implicit-Euler sub-steps down to {info.get('h', 0.0):.3g} s (case {name!r})",
                        time=float(plan_t[i + 1]), speed=float(plan_v[i + 1]), residuals=res.tolist(),
                    )
                carry, dt_prev = fixed
                last = self.out[-1][3]
                mu_prev = float(_np(last["mu"][-1]))
                lg_prev = math.log(max(float(_np(last["min_gap"][-1])), self.gap_floor))
                startup = STARTUP_STEPS if self.method == "cn" else 1
                i += 1
                if self.adapt:
                    # after short repair sub-steps, let the planned steps grow back geometrically (GROWTH) instead
                    # of failing again on the next long step
                    plan_t, plan_v, plan_bp = _limit_growth(plan_t, plan_v, plan_bp, i, self.kin, prev=dt_prev)


def _split_counts(dts, r, dt_before):
    """Sub-steps per planned step: ceil(1.25 r) (≤ 16) where the change indicator r > 1, then more where needed
    so that neighbouring sub-steps differ by at most GROWTH (a refined patch must not leave a long step between
    short ones)."""
    m = np.where(r > 1.0, np.minimum(np.ceil(1.25 * r), 16), 1).astype(int)
    for _ in range(4):
        h = dts / m
        for q in range(1, m.size):  # forward: growth limit
            if h[q] > GROWTH * h[q - 1]:
                m[q] = min(math.ceil(dts[q] / (GROWTH * h[q - 1])), 64)
                h[q] = dts[q] / m[q]
        for q in range(m.size - 2, -1, -1):  # backward: a step before a short one
            if h[q] > GROWTH * h[q + 1]:
                m[q] = min(math.ceil(dts[q] / (GROWTH * h[q + 1])), 64)
                h[q] = dts[q] / m[q]
        if dt_before > 0 and h[0] > GROWTH * dt_before:
            m[0] = min(math.ceil(dts[0] / (GROWTH * dt_before)), 64)
    return m.tolist()


def _limit_growth(plan_t, plan_v, plan_bp, k, kin, prev=None):
    """From node k on, insert nodes so that no step exceeds GROWTH × the one before (until the plan complies);
    ``prev``: the step that ended at node k, if it is not the plan's (a repair's last sub-step)."""
    t, v, bp = list(plan_t), list(plan_v), list(plan_bp)
    k = max(k, 1)
    while k < len(t) - 1:
        prev, dt = (t[k] - t[k - 1] if prev is None else prev), t[k + 1] - t[k]
        if dt <= GROWTH * prev * 1.0001:
            break
        tn = t[k] + GROWTH * prev
        if t[k + 1] - tn < 0.5 * GROWTH * prev:
            tn = 0.5 * (t[k] + t[k + 1])
        t.insert(k + 1, tn)
        v.insert(k + 1, float(speeds_at(kin, [tn])[0]))
        bp.insert(k + 1, 0)
        k += 1
        prev = None
    return t, v, bp


def transient(case, kinematics, t_end, initial="dry", *, method: str = "cn", theta: float | None = None,
              dt_scale: float = 1.0, adapt: bool = True, numerics: Numerics | None = None, tables=None,
              snapshots=(), time_grid: np.ndarray | None = None, dt_max: float | None = None,
              dt_min: float | None = None, v_ref: float | None = None, length_scale: float | None = None,
              error_check: bool = True, progress: bool | None = None, store_states: bool = True,
              engine: str | None = None, max_steps: int | None = None, throw: bool = True) -> TransientResult:
    """Transient run of ``case`` under sliding kinematics v(t) from t = 0 to ``t_end`` (s).

    ``kinematics``: a :mod:`ehl_jax.kinematics` object (Sinus, MultiRamp, AccelDecel, Piecewise, Constant), a SPEC
    string (``"sinus:amplitude=1,frequency=1"``), or any callable v(t) in m/s.

    ``initial``: ``"dry"`` (default; the seed's rough-Hertz state: the steady state at v = 0, all load on the
    asperities, no trapped fluid — spec §2.3, §16 item 8), a :class:`~ehl_jax.SteadyState`, a
    :class:`TransientResult` or :class:`TransientState` (chaining: its final state; the new run's clock starts at
    0), a number h0 in m (an undeformed film ū = h0 + x²/(2R) with no fluid pressure, for squeeze-film runs), or a
    state vector on this run's grid. A chained run keeps the spatial grid of the run before it.

    Options: ``method`` "cn" | "euler" | "bdf2" and ``theta`` (see the module docstring); ``dt_scale`` (the accuracy
    knob: scales every a-priori step and the allowed change per step); ``adapt`` (refine steps whose change of μ
    exceeds C_MU·max|μ| or of ln(min gap) exceeds C_GAP, times dt_scale; off when ``time_grid`` is given and when
    differentiating);
    ``time_grid`` (use exactly these nodes, e.g. ``refine_grid(r.time_grid)``); ``dt_max``, ``dt_min``, ``v_ref``
    (see :func:`time_grid`); ``snapshots`` (times whose fields are stored; they become nodes); ``length_scale`` ℓ
    of the fixed spatial grid (m; default from the largest |v|); ``numerics``; ``error_check`` (step-halving
    estimate on a sample window; skipped when differentiating); ``progress`` (a tqdm bar of the simulated time;
    default: on for long runs on a terminal).

    ``engine``: ``"graph"`` (the default) runs the whole march as one compiled program (:mod:`._compiled`; the
    only engine inside ``jax.jit`` and ``jax.vmap``), reverse-mode differentiable, with
    ``max_steps`` accepted steps at most (default: a power of two ≥ 4× the a-priori grid, 4096 inside ``jax.jit``).
    Inside ``jax.jit`` the arrays of the result have ``max_steps + 1`` entries; ``n_points`` of them are the run, the
    rest repeat its last point (t = t_end), so trapezoidal time integrals and maxima are exact; a run that stops
    early raises at run time (``equinox.error_if``). ``"python"`` steps through jitted chunks of 32 steps with the
    step control in Python; it is chosen by default for forward-mode differentiation (``jax.jvp``) and for
    kinematics JAX cannot trace.

    **The L-stable fallback** (engine "graph", Crank–Nicolson or θ < 1): a step that does not converge even with
    implicit-Euler sub-steps makes the run go on with BDF2 from its last accepted state; if that fails as well,
    the run is repeated with BDF2 from t = 0 (outside ``jax.jit``). Either way a
    :class:`~ehl_jax.ConvergenceWarning` says so and ``result.fallback_time`` is the time from which BDF2 was used
    (NaN: never). Crank–Nicolson does not damp stiff modes; a film front invading the closed contact of a smooth
    soft cylinder excites them.

    ``throw``: a run that stops before ``t_end`` raises :class:`~ehl_jax.ConvergenceError` (a step that fails
    even with sub-steps and the fallbacks) or :class:`~ehl_jax.ParameterError` (``max_steps`` reached; inside
    ``jax.jit``: a runtime error). ``throw=False`` returns the run up to its last accepted step instead, with
    ``result.result`` (:class:`~ehl_jax.RESULTS`: ``step_failed``, ``max_steps_reached``; ``successful`` for a
    complete run), ``result.message`` and, outside ``jax.jit``, ``result.failure`` (the error not raised); under
    ``jax.vmap`` each member carries its own status, so one failed case does not stop a batch.

    Returns a :class:`TransientResult`. Raises :class:`~ehl_jax.ParameterError` for bad input (naming the
    parameter).
    """
    with single_thread_blas():
        return _transient(case, kinematics, t_end, initial, method, theta, dt_scale, adapt, numerics, tables,
                          snapshots, time_grid, dt_max, dt_min, v_ref, length_scale, error_check, progress,
                          store_states, engine, max_steps, throw)


ENGINES = ("python", "graph")


def _graph_capable(case, kin) -> bool:
    return graph_obstacle(case, kin) is None


def _transient(case, kinematics, t_end, initial, method, theta, dt_scale, adapt, numerics, tables, snapshots,
               grid_in, dt_max, dt_min, v_ref, ell_in, error_check, progress, store_states, engine=None,
               max_steps=None, throw=True):
    wall0 = _time.perf_counter()
    t_end, snaps = _check_inputs(t_end, method, theta, dt_scale, snapshots)
    kin = as_kinematics(kinematics)
    traced = _is_jit_traced(case)
    auto = engine is None
    if engine is None:
        engine = "graph" if (traced or _graph_capable(case, kin)) else "python"
    if engine not in ENGINES:
        raise ParameterError("engine", engine, "", " or ".join(repr(e) for e in ENGINES))
    if _is_jit_traced(kin):
        raise ParameterError("kinematics", "jit-traced", "", "concrete kinematics (close over them)",
                             "the time grid's nodes (corners, zero crossings) are found before the run")
    if traced and engine == "python":
        raise ParameterError("engine", engine, "", "'graph' inside jax.jit / jax.vmap",
                             "the python engine steps in Python; call it outside jax.jit (jax.grad is fine)")
    if max_steps is not None and not (isinstance(max_steps, (int, np.integer)) and max_steps >= 1):
        raise ParameterError("max_steps", max_steps, "", "an integer >= 1")
    num = numerics or Numerics()
    if isinstance(tables, CaseTables):
        tab = tables.tab
    elif tables is None and traced:
        raise ParameterError("tables", None, "", "the case's tables (tables=ej.tables(case)) inside jax.jit",
                             "the tables depend on the spectral shape (H, q0, qr, q1, gamma) and are built from "
                             "concrete values before the run")
    else:
        tab = tables if tables is not None else table_for(case)
    name, psd = case.name, case.psd
    case = _anonymous(case)
    th = METHODS[method] if theta is None else float(theta)
    dt_max = cap_dt_max(case, dt_max, t_end, N_MIN)
    differentiating = _has_tracers(case) or _has_tracers(kin)
    if not differentiating:
        _warn_validity(case)
    if engine == "graph":
        from ._graph import transient_graph

        def run_graph(method, th):
            # outside jax.jit the run reports a failure as its status, and the fallbacks below decide
            return transient_graph(case, tab, kin, t_end, initial, method, th, dt_scale, adapt, num, snaps,
                                   grid_in, dt_max, dt_min, v_ref, ell_in, error_check and not differentiating,
                                   progress, store_states, max_steps, traced, wall0, throw=throw and traced)

        result = run_graph(method, th)
        if not traced and result.result == RESULTS.step_failed and th < 1.0 and method != "bdf2":
            # the L-stable fallback from the start: the same compiled program with BDF2 (the history of a
            # Crank-Nicolson run up to its failure, even continued with BDF2, can stall where BDF2 from t = 0
            # does not)
            first = result
            result = run_graph("bdf2", 1.0)
            if result.result == RESULTS.successful:
                result.fallback_time = 0.0
                warnings.warn(ConvergenceWarning(
                    f"transient: the Crank-Nicolson run stopped at t = {first.failure.info['time']:.6g} s (a step "
                    "did not converge even with implicit-Euler sub-steps, nor with BDF2 from there); the whole "
                    "run was repeated with BDF2 (L-stable) from t = 0, and that run is returned (result.method "
                    "'bdf2', result.fallback_time 0)."), stacklevel=3)
            elif result.result == RESULTS.step_failed:
                e, e2 = first.failure, result.failure
                first.failure = ConvergenceError(f"{e}; {e2} [BDF2 from t = 0, tried next]",
                                                 **{**e.info, "bdf2": e2.info})
                first.message = str(first.failure)
                result = first
        if traced or result.result == RESULTS.successful:
            result.case = dataclasses.replace(case, name=name, psd=psd)
            if not (traced or differentiating):
                _warn_thick_film(case, result.speed, result.central_gap, at="t", times=result.t)
            return result
        graph_error = result.failure
        python_next = (result.result == RESULTS.step_failed and auto and not differentiating and max_steps is None)
        if not python_next:
            if throw:
                raise graph_error
            result.case = dataclasses.replace(case, name=name, psd=psd)
            return result
        graph_partial = result
    else:
        graph_error = graph_partial = None

    vmax = _speed_range(kin, t_end)
    chained = initial.final if isinstance(initial, TransientResult) else initial
    if ell_in is not None:
        ell = float(ell_in)
    elif isinstance(chained, TransientState):
        ell = float(chained.ell)  # a chained run keeps the grid of the run before it (mass conservation)
    else:
        ell = max(_c(length_scale(case, vmax)), _film_length_scale(case, chained))
    ell_j = _f64(ell)

    # initial state on the fixed grid
    y0, v0 = _initial_state(case, tab, ell_j, num, initial, kin)
    y0 = with_drive(case, tab, ell_j, y0, v0, num)
    sc0, g0, o0, _ = _point(case, tab, ell_j, y0, _f64(v0), num)

    tg, adapt = _nodes(case, kin, t_end, snaps, grid_in, adapt, dt_scale, dt_max, dt_min, v_ref, _c(sc0["min_gap"]))
    dt_min_eff = float(dt_min) if dt_min is not None else 1e-9 * t_end
    is_bp = _node_codes(kin, t_end, tg)
    v_nodes = speeds_at(kin, tg)
    if not np.all(np.isfinite(v_nodes)):
        k = int(np.flatnonzero(~np.isfinite(v_nodes))[0])
        raise ParameterError("kinematics", f"v({tg[k]:g} s) = {v_nodes[k]}", "m/s", "finite speeds")

    if progress is None:
        progress = tg.size > 8 * CHUNK and sys.stderr.isatty()
    bar = _progress_bar(t_end) if progress else None
    runner = _Runner(case, tab, ell_j, num, kin, method, th, bar, adapt and not differentiating, dt_scale,
                     dt_min_eff)
    t_init = _time.perf_counter()
    try:
        runner.march((y0, g0, g0, o0, y0, jnp.asarray(False), sc0), tg, v_nodes, is_bp, name)
    except ConvergenceError as e:
        err = e if graph_error is None else ConvergenceError(
            f"{graph_error} [the compiled march]; {e} [the Python engine, tried next]",
            **{**graph_error.info, "python_engine": e.info})
        if throw:
            if err is e:
                raise
            raise err from e
        # throw=False: the run up to its last accepted step, with its status
        partial = graph_partial if graph_partial is not None else _assemble(
            runner, sc0, y0, v0, case, tab, ell, num, kin, method, snaps, store_states)
        partial.result, partial.failure, partial.message = RESULTS.step_failed, err, str(err)
        partial.case = dataclasses.replace(case, name=name, psd=psd)
        return partial
    finally:
        if bar is not None:
            bar.close()
    t_march = _time.perf_counter()
    result = _assemble(runner, sc0, y0, v0, case, tab, ell, num, kin, method, snaps, store_states)
    t_assemble = _time.perf_counter()
    if error_check and not differentiating and result.steps >= 4:
        result.error_estimate = _error_estimate(result, case, tab, ell_j, num, kin, method, th)
    result.timings = dict(initial=t_init - wall0, march=t_march - t_init, assemble=t_assemble - t_march,
                          error_check=_time.perf_counter() - t_assemble)
    result.case = dataclasses.replace(case, name=name, psd=psd)
    result.wall_time = _time.perf_counter() - wall0
    if not differentiating:
        _warn_thick_film(case, result.speed, result.central_gap, at="t", times=result.t)
    return result


def _assemble(runner, sc0, y0, v0, case, tab, ell, num, kin, method, snaps, store_states):
    blocks = runner.out
    cat = lambda xs0, xs: jnp.concatenate([xs0[None], *xs]) if xs else xs0[None]
    ys = cat(y0, [b[0] for b in blocks])
    st = np.concatenate([np.zeros((1, 3)), *[_np(b[1]) for b in blocks]]) if blocks else np.zeros((1, 3))
    sc = {k: cat(sc0[k], [b[3][k] for b in blocks]) for k in sc0}
    t = np.asarray(runner.t)
    speed = np.concatenate([[v0], np.asarray(runner.v)])
    thetas = np.concatenate([[np.nan], np.asarray(runner.th)])
    sub = np.concatenate([[1], np.asarray(runner.sub, dtype=int)])
    snap = {"t": np.zeros(0)}
    if snaps.size:
        idx = [int(np.argmin(np.abs(t - s))) for s in snaps]
        fields = [_point(case, tab, _f64(ell), ys[k], _f64(speed[k]), num)[3] for k in idx]
        snap = {"t": t[idx]}
        snap.update({k: jnp.stack([f[k] for f in fields]) for k in FIELDS if k != "x"})
        snap["x"] = fields[0]["x"]
    return TransientResult(
        t=t, speed=speed, **sc, iterations=st[:, 1].astype(int), residual=st[:, 2], theta=thetas, substeps=sub,
        snapshots=snap, states=ys if store_states else ys[-1:], method=method, ell=ell, numerics=num,
        kinematics=kin, repaired_steps=runner.repairs, rejected_chunks=runner.rejections, steps_run=runner.solved,
    )


def _error_estimate(result, case, tab, ell, num, kin, method, th):
    """Re-run the ERROR_WINDOW steps around the largest change of μ with halved steps (from the stored state)."""
    t = result.t
    mu = np.asarray(result.mu)
    n = t.size - 1
    a, b = error_window(t, mu, result.speed)
    if result.states is None or len(result.states) < n + 1:
        return None
    ys = result.states
    ya, yp = ys[a], ys[max(a - 1, 0)]
    _, ga, oa, _ = _point(case, tab, ell, ya, _f64(result.speed[a]), num)
    _, gp, _, _ = _point(case, tab, ell, yp, _f64(result.speed[max(a - 1, 0)]), num)
    carry = (ya, ga, gp, oa, yp, jnp.asarray(False))
    fine_t = refine_grid(t[a : b + 1], 2)
    dts = np.diff(fine_t)
    vs = speeds_at(kin, fine_t[1:])
    # same scheme per coarse step: Euler coarse steps → Euler fine steps
    coarse_th = result.theta[a + 1 : b + 1]
    restart = np.zeros(dts.size, bool)
    restart[0] = a == 0
    dt_prev = float(t[a] - t[a - 1]) if a > 0 else 0.0  # the distance between the carried ū and ū_prev
    euler_coarse = np.repeat(coarse_th == 1.0, 2) if method != "euler" else np.ones(dts.size, bool)
    mus = []
    for s0 in range(0, dts.size, CHUNK):
        s1 = min(s0 + CHUNK, dts.size)
        dt_eff, c1, c2, thv, wex, _ = _coefficients(method, th, dts[s0:s1], dt_prev if s0 == 0 else dts[s0 - 1],
                                                    restart[s0:s1], 0)
        e = euler_coarse[s0:s1]
        dt_eff, c1, c2, thv = np.where(e, dts[s0:s1], dt_eff), np.where(e, 1.0, c1), np.where(e, 0.0, c2), \
            np.where(e, 1.0, thv)
        xs = _xs(dt_eff, c1, c2, thv, vs[s0:s1], wex, CHUNK)
        carry, (_, st, _, sc, _, _) = _chunk(case, tab, ell, carry, xs, num)
        if not np.all(np.asarray(st[: s1 - s0, 0]) > 0.5):
            return None
        mus.append(np.asarray(sc["mu"][: s1 - s0]))
    mu_fine = np.concatenate(mus)[1::2]
    d = float(np.max(np.abs(mu_fine - mu[a + 1 : b + 1])))
    return richardson_estimate(d, mu, method, (t[a], t[b]), b - a)
