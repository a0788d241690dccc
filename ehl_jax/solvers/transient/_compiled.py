"""The compiled march (``engine="graph"``): a whole transient run as one XLA program.

One ``lax.while_loop`` over step *attempts*. Each attempt proposes a step from the a-priori limits of
:func:`~ehl_jax.solvers.transient.time_grid` (relative speed change C_SPEED, grading C_GRADE after a breakpoint from
dt0 = C_START·τ_sq, dt_max, growth GROWTH, landing on every node: breakpoints, snapshot times, t_end) and the
controller's step, solves it with the θ-scheme of :mod:`._scheme` (Newton from the extrapolated state; if that fails, the same step
is attempted again from the last state), and then

* **fails** (Newton did not converge): the step is divided by REPAIR_SHRINK and retried with implicit Euler (a
  restart of the scheme); below 1/REPAIR_MAX_REDUCTION of the first failed step (or ``dt_min``) a θ-method run with
  θ < 1 (Crank–Nicolson) switches to BDF2 for the rest of the run and tries the failed step again (the *L-stable
  fallback*: Crank–Nicolson does not damp the stiff modes that a film front invading a closed soft contact excites,
  and its ringing can stall Newton at every sub-step, where BDF2 damps them; ``t_switch`` records the time). A run
  already on BDF2 or implicit Euler stops with status "failed" and the time, speed and residuals of the last
  attempt;
* **is rejected** (adaptivity: the change of μ per step exceeds C_MU·max|μ| or of ln(min gap) exceeds C_GAP, times
  ``dt_scale``, with the change indicator r > 1): the step is divided by min(max(r/C_TARGET, 2), 16) and retried;
* **is accepted**: the state, the observables and the step's scheme coefficients are written to buffers of
  ``max_steps + 1`` entries, and the next step may grow to min(GROWTH, C_TARGET/r) times this one.

Everything is traced once per (numerics, buffer size) and kinematics form (every built-in
kinematics has one canonical form, :func:`~ehl_jax.kinematics.canonical`; a user function has its own): every case,
method, θ, speed history of that type and length of run shares the program. ``jax.jit`` and ``jax.vmap`` of
:func:`~ehl_jax.transient` run this engine (a batch of cases marches until its slowest member is done).

Reverse mode is the discrete adjoint over the accepted steps (:func:`._adjoint._chunk_adjoint` on the buffers, a
``custom_vjp``): Newton is neither unrolled nor re-run, and the step control is not differentiated (its decisions
are data). Forward mode (``jax.jvp``) is not available on this engine (``engine="python"`` has it).
"""

from __future__ import annotations

import math
from functools import partial

import jax
import jax.numpy as jnp
import numpy as np

from ... import (
    _config,  # noqa: F401
    _programs,
)
from ..._programs import exported
from ...friction import SCALARS
from ...line_contact.model import Transient
from ._adjoint import _chunk_adjoint
from ._grid import (
    C_GAP,
    C_GRADE,
    C_MU,
    C_SPEED,
    GROWTH,
    REPAIR_MAX_REDUCTION,
    REPAIR_SHRINK,
    STARTUP_STEPS,
)
from ._scheme import EXTRA_SCALARS, _model, _point_values, _residual_norms, _step_solve, step_factors_like

#: status codes of a compiled run
RUNNING, DONE, FAILED, FULL = 0, 1, 2, 3
SC_KEYS = (*SCALARS, *EXTRA_SCALARS)
#: the step controller aims at a change indicator r = C_TARGET (r = 1: the C_MU / C_GAP limit). At 0.4 the time error
#: matches the Python driver's at about the same number of steps (seed Fig. 9 sinus, 80 cells: 463 steps, 0.27 % of
#: max μ against a run with a quarter of the steps; the Python driver: 439 steps, 0.27 %)
C_TARGET = 0.4
XS_KEYS = ("dt_eff", "c1", "c2", "theta", "v", "w_ex")


#: every EXEMPT_EVERY accepted steps (from the run's first) one step is accepted without the adaptivity check: the
#: step control as validated (Fig. 7-12 and the transient tests ran with the march in calls of that many steps)
EXEMPT_EVERY = 1024

#: the progress bar a running compiled march reports to (set by the caller around the run)
PROGRESS: dict = {"bar": None}


def _report_progress(t):
    bar = PROGRESS["bar"]
    if bar is not None:
        t = float(np.max(np.asarray(t)))  # under vmap: the furthest member
        if t > bar.n:
            bar.update(t - bar.n)


def _predictor(y, yp, ypp, dt, h1, h2, wex):
    """The Newton guess of a step of length dt (s) from the last states y, yp, ypp (steps h1 = t(y) − t(yp),
    h2 = t(yp) − t(ypp)): the quadratic through the three where both earlier steps are usable (h2 > 0, wex > 0),
    the line through y and yp (weight wex) where only the last one is, else y."""
    quad = (h2 > 0) & (wex > 0)
    H1 = jnp.where(quad, h1, 1.0)
    H2 = jnp.where(quad, h2, 1.0)
    h = jnp.minimum(dt, 2.0 * H1)  # the extrapolation's reach is capped as the line's (wex ≤ 2)
    a = (h + H1) * (h + H1 + H2) / (H1 * (H1 + H2))
    b = -h * (h + H1 + H2) / (H1 * H2)
    c = h * (h + H1) / ((H1 + H2) * H2)
    return jnp.where(quad, a * y + b * yp + c * ypp, y + wex * (y - yp))


def _startup(method: str) -> int:
    return STARTUP_STEPS if method == "cn" else 1


def _scheme_coefficients(bdf2, theta, dt, prev, euler):
    """dt_eff, c1, c2, θ and the BDF2 flag of one step (traced; see ``_scheme._coefficients``): ``bdf2`` 1.0 for
    the BDF2 method, ``theta`` θ of the θ-method, ``euler`` an implicit-Euler step (start-up, repair)."""
    bdf = (bdf2 > 0.5) & (~euler) & (prev > 0)
    w = dt / jnp.where(prev > 0, prev, 1.0)
    a = (1 + 2 * w) / (1 + w)
    c1 = jnp.where(bdf, (1 + w) / a, 1.0)
    c2 = jnp.where(bdf, -(w * w / (1 + w)) / a, 0.0)
    th = jnp.where(euler | bdf, 1.0, theta)
    return jnp.where(bdf, dt / a, dt), c1, c2, th, bdf


def _march_impl(case, tab, ell, carry0, sc0, kin, nodes, codes, ctrl, resume, *, num, max_steps, progress=False):
    """The compiled march. ``carry0`` = (y, ū, ū_prev, outflow, y_prev) at t = 0; ``sc0`` its scalars; ``nodes``
    (n,) node times padded with +inf past t_end = ``ctrl["t_end"]``, ``codes`` (n,) 1 breakpoint, 2 jump, 0 other,
    plus 4 where the step ending at the node must be implicit Euler;
    ``ctrl``: dict of traced floats bdf2 (1.0: BDF2), theta (θ of the θ-method), startup_n (implicit-Euler steps
    after a breakpoint or a failed step), t0 (start time), v0 (speed at t0), t_end, dt0, dt_max, dt_min, v_ref,
    s (dt_scale), growth (largest step ratio), adapt (1.0: adaptivity on), gap_floor, mu_ref (floor of the μ scale),
    limit (accepted steps of this call at most), k_run (optional: accepted steps of the run before this call), dt_prev (the step before t0, 0 if none), startup (implicit-Euler steps due), restart (1.0: the first step
    restarts the scheme). ``progress`` (static): report the time of every accepted step to :data:`PROGRESS` through a
    host callback (for a bar inside ``jax.jit``; a program with a host callback is neither exported nor written to the
    persistent compilation cache, so runs outside ``jax.jit`` leave it out and update their bar between calls).
    ``resume`` (:data:`RESUME_KEYS`, float64 scalars, and ``lu``, the factors of the last Jacobian; :func:`start`
    or :func:`resume_of`) is
    the step control's state at t0: a run longer than ``max_steps`` accepted steps is a sequence of calls, each
    starting where the last one stopped with status FULL (one compile serves every length of run). With s = dt_max = growth = inf and adapt = 0 every step is a step between given nodes."""
    model = _model(case, tab, ell, num)
    y0, g0, gp0, o0, yp0 = carry0
    f64 = y0.dtype
    M = max_steps
    inf = jnp.asarray(jnp.inf, f64)
    vfun = lambda t: jnp.asarray(kin.v(t), f64).reshape(())  # noqa: E731
    dvfun = jax.grad(vfun)

    def buf(x0, n):
        x0 = jnp.asarray(x0, f64)
        return jnp.zeros((n, *x0.shape), f64).at[0].set(x0)

    R = resume
    S = dict(
        t=R["t"], j=R["j"].astype(jnp.int32), k=jnp.zeros((), jnp.int32), dt_try=R["dt_try"],
        dt_prev=R["dt_prev"], t_bp=R["t_bp"], startup=R["startup"].astype(jnp.int32), restart=R["restart"] > 0.5,
        at_jump=R["at_jump"] > 0.5, streak=R["streak"].astype(jnp.int32), fail_ref=R["fail_ref"],
        plain=R["plain"] > 0.5, bdf2=R["bdf2"], t_switch=R["t_switch"], lu=R["lu"], has_lu=R["has_lu"],
        ypp=R["ypp"], dt_pp=R["dt_pp"],
        status=jnp.asarray(RUNNING, jnp.int32),
        y=y0, g=g0, gp=gp0, o=o0, yp=yp0,
        mu_prev=R["mu_prev"], lg_prev=R["lg_prev"], mu_ref=R["mu_ref"],
        n_att=jnp.zeros((), jnp.int32), n_rej=jnp.zeros((), jnp.int32), n_fail=jnp.zeros((), jnp.int32),
        fail=jnp.zeros(7, f64),  # t, v, step, residuals (3), iterations of the last failed attempt
        T=buf(R["t"], M + 1), V=buf(ctrl["v0"], M + 1), TH=buf(jnp.nan, M + 1), IT=buf(0.0, M + 1),
        RES=buf(0.0, M + 1), SUB=buf(1.0, M + 1), Y=buf(y0, M + 1), G=buf(g0, M + 1), O=buf(o0, M + 1),
        SC={key: buf(sc0[key], M + 1) for key in SC_KEYS},
        XS={key: jnp.zeros(M, f64) for key in XS_KEYS},
    )
    startup_n = ctrl["startup_n"].astype(jnp.int32)
    # the adaptivity check skips the first step of the run and of every EXEMPT_EVERY accepted steps after it
    # (counted over the whole run, so where a call ends does not change the steps)
    k_run0 = ctrl.get("k_run", jnp.zeros((), f64))

    def body(S):
        t = S["t"]
        v0, dv0 = vfun(t), dvfun(t)
        s = ctrl["s"]
        lim = jnp.minimum(s * (ctrl["dt0"] + C_GRADE * (t - S["t_bp"])), ctrl["dt_max"])
        lim = jnp.minimum(lim, jnp.where(S["dt_prev"] > 0, ctrl["growth"] * S["dt_prev"], inf))
        lim = jnp.minimum(lim, jnp.where(jnp.abs(dv0) > 0, s * C_SPEED * (jnp.abs(v0) + ctrl["v_ref"]) /
                                         jnp.where(jnp.abs(dv0) > 0, jnp.abs(dv0), 1.0), inf))
        lim = jnp.maximum(lim, ctrl["dt_min"])
        dt = jnp.minimum(lim, S["dt_try"])
        nxt = nodes[S["j"]]
        rem = nxt - t
        land = rem <= 1.0001 * dt
        dt = jnp.where(land, rem, jnp.where(rem < 2.0 * dt, 0.5 * rem, dt))
        t1 = jnp.where(land, nxt, t + dt)
        v1 = vfun(t1)
        euler = (S["startup"] > 0) | (land & (codes[S["j"]] >= 4))  # code ≥ 4: the step to this node is Euler
        prev = jnp.where(S["restart"], 0.0, S["dt_prev"])
        dt_eff, c1, c2, th, bdf = _scheme_coefficients(S["bdf2"], ctrl["theta"], dt, prev, euler)
        # the guess extrapolates the last two states, unless the step restarts the scheme or the same step just
        # failed from the extrapolated guess (which can overshoot a moving front): then the last state
        wex = jnp.where(S["restart"] | S["plain"] | (S["dt_prev"] <= 0), 0.0,
                        jnp.minimum(dt / jnp.where(S["dt_prev"] > 0, S["dt_prev"], 1.0), 2.0))
        y, g, gp, o, yp = S["y"], S["g"], S["gp"], S["o"], S["yp"]
        tr = Transient(gap_prev=c1 * g + c2 * gp, out_prev=o, dt=dt_eff, theta=th)
        guess = model.cavitation_floor(_predictor(y, yp, S["ypp"], dt, S["dt_prev"], S["dt_pp"], wex))
        # Broyden steps from the last solve's factors first (a fresh Jacobian only where they stop making
        # progress); a failed solve leaves no factors to reuse
        y1, st, lu1 = _step_solve(model, v1, tr, guess, S["lu"], S["has_lu"] > 0.5)
        ok = st[0] > 0.5
        again = (~ok) & (wex > 0.0)  # retry this very step from the last state before shrinking it
        sc, g1, o1 = _point_values(model, y1, v1)
        mu = sc["mu"]
        lg = jnp.log(jnp.maximum(sc["min_gap"], ctrl["gap_floor"]))
        ref = jnp.maximum(S["mu_ref"], jnp.abs(mu))
        r = jnp.maximum(jnp.abs(mu - S["mu_prev"]) / (C_MU * s * ref), jnp.abs(lg - S["lg_prev"]) / (C_GAP * s))
        exempt = (S["at_jump"] | (v0 * v1 <= 0) | (jnp.mod(k_run0 + S["k"], EXEMPT_EVERY) == 0)
                  | (dt <= 2.0 * ctrl["dt_min"]))
        r = jnp.where(exempt | (ctrl["adapt"] < 0.5), 0.0, r)
        r = jnp.where(jnp.isfinite(r), r, 0.0)
        accept = ok & (r <= 1.0)
        reject = ok & (r > 1.0)

        # accepted: write the step
        k1 = S["k"] + 1
        j1 = S["j"] + land.astype(jnp.int32)
        code = jnp.where(land, codes[S["j"]] % 4, 0)
        done = j1 >= nodes.shape[0]
        done = done | (t1 >= ctrl["t_end"])

        at = jnp.where(accept, k1, M + 8)  # a rejected attempt writes past the end: dropped (cheap under vmap)

        def put(B, x):
            return B.at[at].set(jnp.asarray(x, f64), mode="drop")

        new = dict(S)
        for key, x in (("T", t1), ("V", v1), ("TH", jnp.where(bdf, jnp.nan, th)), ("IT", st[1]), ("RES", st[2]),
                       ("SUB", 1.0 + S["streak"]), ("Y", y1), ("G", g1), ("O", o1)):
            new[key] = put(S[key], x)
        new["SC"] = {key: put(S["SC"][key], sc[key]) for key in SC_KEYS}
        xs = dict(dt_eff=dt_eff, c1=c1, c2=c2, theta=th, v=v1, w_ex=wex)
        new["XS"] = {key: S["XS"][key].at[at - 1].set(jnp.asarray(xs[key], f64), mode="drop") for key in XS_KEYS}
        sel = lambda a, b: jnp.where(accept, a, b)  # noqa: E731
        for key, x in (("y", y1), ("g", g1), ("gp", g), ("o", o1), ("yp", y), ("ypp", yp)):
            new[key] = sel(x, S[key])
        # the interval before a restarting step (a breakpoint, a repaired step) is not extrapolated across
        new["dt_pp"] = sel(jnp.where(S["restart"], 0.0, S["dt_prev"]), S["dt_pp"])
        new["t"] = sel(t1, t)
        new["j"] = jnp.where(accept, j1, S["j"])
        new["k"] = jnp.where(accept, k1, S["k"])
        new["dt_prev"] = sel(dt, S["dt_prev"])
        new["t_bp"] = jnp.where(accept & (code >= 1), t1, S["t_bp"])
        startup_acc = jnp.where(code >= 1, startup_n, jnp.maximum(S["startup"] - 1, 0))
        failed = (~ok) & (~again)
        new["startup"] = jnp.where(accept, startup_acc, jnp.where(failed, startup_n, S["startup"]))
        new["restart"] = jnp.where(accept, code >= 1, jnp.where(failed, True, S["restart"]))
        new["plain"] = again
        new["at_jump"] = jnp.where(accept, code == 2, S["at_jump"])
        # a failed solve's factors are not used (has_lu = 0): no N² select
        new["lu"] = lu1
        new["has_lu"] = ok.astype(f64)
        new["mu_prev"] = sel(mu, S["mu_prev"])
        new["lg_prev"] = sel(lg, S["lg_prev"])
        new["mu_ref"] = sel(ref, S["mu_ref"])
        grow = jnp.minimum(GROWTH, C_TARGET / jnp.maximum(r, 1e-12))
        shrink = jnp.minimum(jnp.maximum(r / C_TARGET, 2.0), 16.0)
        fail_ref = jnp.where(S["fail_ref"] > 0, S["fail_ref"], dt)
        new["dt_try"] = jnp.where(accept, dt * grow, jnp.where(reject, dt / shrink,
                                                                jnp.where(again, dt, dt / REPAIR_SHRINK)))
        new["streak"] = jnp.where(accept, 0, jnp.where(failed, S["streak"] + 1, S["streak"]))
        new["fail_ref"] = jnp.where(accept, 0.0, jnp.where(failed, fail_ref, S["fail_ref"]))
        new["n_att"] = S["n_att"] + 1
        new["n_rej"] = S["n_rej"] + reject.astype(jnp.int32)
        new["n_fail"] = S["n_fail"] + failed.astype(jnp.int32)
        # the residual blocks are only reported for a failed attempt (a cond: one branch runs, outside jax.vmap)
        res = jax.lax.cond(ok, lambda: jnp.zeros(3, f64), lambda: _residual_norms(model, y1, v1, tr))
        new["fail"] = jnp.where(ok, S["fail"], jnp.concatenate([jnp.stack([t1, v1, dt]), res, st[1:2]]))
        too_small = failed & (dt / REPAIR_SHRINK < jnp.maximum(fail_ref / REPAIR_MAX_REDUCTION, ctrl["dt_min"]))
        # the L-stable fallback: a θ-method run (θ < 1) that cannot repair a step goes on with BDF2 from its last
        # accepted state, starting again at the first failed step
        switch = too_small & (S["bdf2"] < 0.5) & (ctrl["theta"] < 1.0)
        too_small = too_small & ~switch
        new["bdf2"] = jnp.where(switch, 1.0, S["bdf2"])
        new["t_switch"] = jnp.where(switch, t, S["t_switch"])
        new["dt_try"] = jnp.where(switch, fail_ref, new["dt_try"])
        new["fail_ref"] = jnp.where(switch, 0.0, new["fail_ref"])
        new["streak"] = jnp.where(switch, 0, new["streak"])
        # the buffers are full, or the caller's step limit is reached: the caller resumes or reports
        full = (accept & (k1 >= jnp.minimum(M, ctrl["limit"])) & ~done) | (S["n_att"] + 1 >= 8 * M)
        new["status"] = jnp.where(too_small, FAILED, jnp.where(accept & done, DONE,
                                                                jnp.where(full, FULL, RUNNING))).astype(jnp.int32)
        if progress:
            jax.debug.callback(_report_progress, new["t"], ordered=False)
        return new

    S = jax.lax.while_loop(lambda S: S["status"] == RUNNING, body, S)
    # entries past the last accepted step repeat it (t = t_end: trapezoidal time integrals stay exact)
    k = S["k"]
    keep = jnp.arange(M + 1) <= k

    def hold(B):
        m = keep.reshape((-1,) + (1,) * (B.ndim - 1))
        return jnp.where(m, B, B[k])

    for key in ("T", "V", "TH", "IT", "RES", "SUB", "Y", "G", "O"):
        S[key] = hold(S[key])
    S["SC"] = {key: hold(B) for key, B in S["SC"].items()}
    return S


@partial(jax.custom_vjp, nondiff_argnums=(10, 11, 12))
def _march_diff(case, tab, ell, carry0, sc0, kin, nodes, codes, ctrl, resume, num, max_steps, progress=False):
    return _march(case, tab, ell, carry0, sc0, kin, nodes, codes, ctrl, resume, num=num, max_steps=max_steps,
                  progress=progress)


def _march_fwd(case, tab, ell, carry0, sc0, kin, nodes, codes, ctrl, resume, num, max_steps, progress=False):
    # the primal values are concrete under an eager jax.vjp: the exported program (the plain run's, already
    # compiled in this process or cached on disk) instead of tracing and compiling the march again
    run = _march if progress else _march_exported
    S = run(case, tab, ell, carry0, sc0, kin, nodes, codes, ctrl, resume, num=num, max_steps=max_steps,
            progress=progress)
    return S, (case, tab, ell, carry0, sc0, kin, nodes, codes, ctrl, resume, S)


def _march_bwd(num, max_steps, progress, resid, cot):
    """The discrete adjoint over the accepted steps, with its bookkeeping, as one program (:func:`_cotangents`)."""
    case, tab, ell, carry0, sc0, kin, nodes, codes, ctrl, resume, S = resid
    sym = jax.custom_derivatives.SymbolicZero
    cot = jax.tree_util.tree_map(lambda x: None if type(x) is sym else x, cot, is_leaf=lambda x: type(x) is sym)
    case_bar, carry_bar, sc0_bar = _cotangents(case, tab, ell, carry0, sc0, S, cot, num=num, max_steps=max_steps)
    # the tables, ℓ, kinematics, nodes, control and resume state are not differentiated: None is a zero cotangent
    # (no eager zeros per leaf)
    return case_bar, None, None, carry_bar, sc0_bar, None, None, None, None, None


def _cotangents(case, tab, ell, carry0, sc0, S, cot, *, num, max_steps):
    """(case, carry0, sc0) cotangents of the march."""
    case_leaves, carry_bar, sc0_bar = _cotangents_flat(case, tab, ell, carry0, sc0, S, cot, num=num,
                                                       max_steps=max_steps)
    return jax.tree_util.tree_unflatten(jax.tree_util.tree_structure(case), case_leaves), carry_bar, sc0_bar


@exported(static_argnames=("num", "max_steps"))
def _cotangents_flat(case, tab, ell, carry0, sc0, S, cot, *, num, max_steps):
    """The adjoint as an exported program (a fresh process neither traces nor lowers it); the case's cotangents
    as the leaves of its pytree (the output's structure is pickled with the export: plain containers only)."""
    M, k = max_steps, S["k"]

    def dense(x, like):
        return jnp.zeros_like(like) if x is None else x

    def fold(cb):
        """Entries past the last step repeat it: their cotangents belong to entry k."""
        past = (jnp.arange(M + 1) > k).reshape((-1,) + (1,) * (cb.ndim - 1))
        extra = jnp.sum(jnp.where(past, cb, 0.0), axis=0)
        return jnp.where(past, 0.0, cb).at[k].add(extra)

    ran = jnp.arange(M) < k
    one = S["T"].dtype
    xs = dict(S["XS"], active=ran.astype(one))
    st = jnp.stack([ran.astype(one), S["IT"][1:], S["RES"][1:]], axis=1)
    c_sc = {key: fold(dense(cot["SC"][key], S["SC"][key])) for key in SC_KEYS}
    c_y, c_g, c_o = (fold(dense(cot[key], S[key])) for key in ("Y", "G", "O"))
    # the final carry's own cotangents enter at the last step; entry 0 (the initial state) goes to carry0 directly
    c_carry = tuple(dense(cot[key], S[key]) for key in ("y", "g", "gp", "o", "yp"))
    case_bar, carry_bar = _chunk_adjoint(case, tab, ell, carry0, xs, S["Y"][1:], st, S["G"][1:], S["O"][1:],
                                         c_carry, c_y[1:], {key: x[1:] for key, x in c_sc.items()}, c_g[1:], c_o[1:],
                                         num)
    carry_bar = list(carry_bar)
    carry_bar[0] = carry_bar[0] + c_y[0]
    carry_bar[1] = carry_bar[1] + c_g[0]
    carry_bar[3] = carry_bar[3] + c_o[0]
    sc0_bar = {key: (c_sc[key][0] if key in c_sc else jnp.zeros_like(x)) for key, x in sc0.items()}
    return tuple(jax.tree_util.tree_leaves(case_bar)), tuple(carry_bar), sc0_bar


_march_diff.defvjp(_march_fwd, _march_bwd)

_march = jax.jit(_march_impl, static_argnames=("num", "max_steps", "progress"))
#: the march for concrete calls (no tracers, no transformation): a cached ``jax.export`` of it, so a fresh process
#: neither traces nor lowers it (:mod:`ehl_jax._programs`); the persistent compilation cache covers the compile
_march_exported = exported(static_argnames=("num", "max_steps", "progress"))(_march_impl)


def march(case, tab, ell, carry0, sc0, kin, nodes, codes, ctrl, resume, num, max_steps, progress=False):
    """The march as the caller needs it: the exported program for a concrete call without a progress callback,
    else the differentiable one (``custom_vjp``: under ``jax.grad``, ``jax.jit``, ``jax.vmap``)."""
    args = (case, tab, ell, carry0, sc0, kin, nodes, codes, ctrl, resume)
    concrete = not any(isinstance(x, jax.core.Tracer) for x in jax.tree_util.tree_leaves(args))
    if concrete and not progress and _programs.enabled():
        return _march_exported(*args, num=num, max_steps=max_steps, progress=False)
    return _march_diff(*args, num, max_steps, progress)


RESUME_KEYS = ("t", "j", "dt_try", "dt_prev", "t_bp", "startup", "restart", "at_jump", "streak", "fail_ref",
               "plain", "bdf2", "t_switch", "mu_prev", "lg_prev", "mu_ref", "has_lu", "dt_pp")

#: zeros shaped as the step factorisation, per (numerics, state length): the march's "no factors yet"
_NO_FACTORS: dict = {}


def _factor_zeros_impl(case, tab, ell, y0, g0, o0, num):
    model = _model(case, tab, ell, num)
    tr = Transient(gap_prev=g0, out_prev=o0, dt=jnp.ones((), y0.dtype), theta=jnp.ones((), y0.dtype))
    return step_factors_like(model, y0, jnp.zeros((), y0.dtype), tr)


#: the zeros as a program of its own: a fresh process loads it instead of tracing the factorisation for its shapes
_factor_zeros = exported(static_argnames=("num",))(_factor_zeros_impl)


def no_factors(case, tab, ell, y0, g0, o0, num):
    """Zeros shaped as a step's factorisation (``resume["lu"]`` before the first Jacobian of a run): the exported
    program for concrete arguments, else by ``jax.eval_shape`` (once per numerics and state length)."""
    args = (case, tab, ell, y0, g0, o0)
    if not any(isinstance(x, jax.core.Tracer) for x in jax.tree_util.tree_leaves(args)):
        return _factor_zeros(*args, num=num)
    key = (num, y0.shape)
    if key not in _NO_FACTORS:
        # from the export's output shapes (loaded from the cache folder: no trace of the factorisation)
        _NO_FACTORS[key] = _factor_zeros.shapes(*args, num=num) or jax.eval_shape(
            partial(_factor_zeros_impl, num=num), *args)
    return jax.tree_util.tree_map(lambda a: jnp.zeros(a.shape, a.dtype), _NO_FACTORS[key])


def start(ctrl, sc0, codes, lu0, y0) -> dict:
    """The step control's state at the start of a run (t0 = ctrl["t0"], the first node done); ``lu0``:
    :func:`no_factors` of the run, ``y0`` its state. (One small program: eagerly, each scalar operation compiles or
    loads its own.)"""
    return _start(ctrl, sc0, float(codes[0] % 4 == 2), lu0, y0)


@jax.jit
def _start(ctrl, sc0, at_jump, lu0, y0) -> dict:
    f = lambda x: jax.lax.stop_gradient(jnp.asarray(x, jnp.float64))  # noqa: E731
    return dict(t=f(ctrl["t0"]), j=f(1.0), dt_try=f(jnp.inf), dt_prev=f(ctrl["dt_prev"]), t_bp=f(ctrl["t0"]),
                startup=f(ctrl["startup"]), restart=f(ctrl["restart"]), at_jump=f(at_jump),
                streak=f(0.0), fail_ref=f(0.0), plain=f(0.0), bdf2=f(ctrl["bdf2"]), t_switch=f(jnp.nan),
                mu_prev=f(sc0["mu"]),
                lg_prev=f(jnp.log(jnp.maximum(sc0["min_gap"], ctrl["gap_floor"]))),
                mu_ref=f(jnp.maximum(jnp.abs(sc0["mu"]), ctrl["mu_ref"])), has_lu=f(0.0), dt_pp=f(0.0),
                lu=jax.lax.stop_gradient(lu0), ypp=f(y0))


def resume_of(S) -> dict:
    """The step control's state where a call stopped (status FULL), to resume from (with the factors of its last
    Jacobian, so that where a call ends does not change the steps)."""
    R = {k: jax.lax.stop_gradient(jnp.asarray(S[k], jnp.float64)) for k in RESUME_KEYS}
    R["lu"] = jax.lax.stop_gradient(S["lu"])
    R["ypp"] = jax.lax.stop_gradient(S["ypp"])
    return R


#: node arrays have at least this many entries (given time grids of up to this many nodes share one compile)
NODES_MIN = 4096


def pad_nodes(nodes, codes, size: int | None = None):
    """Node times and codes padded to a power of two (≥ NODES_MIN, ≥ ``size``) with +inf / 0 (one compile serves many runs)."""
    n = len(nodes)
    m = max(size or 0, NODES_MIN, 1 << max(0, math.ceil(math.log2(max(n, 1)))))
    t = np.full(m, np.inf)
    t[:n] = nodes
    c = np.zeros(m, np.int32)
    c[:n] = codes
    return t, c


def pow2_at_least(n: int) -> int:
    """The smallest power of two ≥ max(n, 256)."""
    return 1 << max(8, math.ceil(math.log2(max(int(n), 1))))


def steps_bound(n: int) -> int:
    """Buffer size for an a-priori grid of n steps: a power of two ≥ max(4n, 256)."""
    return pow2_at_least(4 * n)
