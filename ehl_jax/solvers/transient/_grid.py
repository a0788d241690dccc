"""Time grid and step control of a transient run: scales (squeeze time, film estimate), the a-priori grid
built from the kinematics, step-halving refinement, and the constants of the step control."""

from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np
from jax.extend.core import concrete_or_error

from ... import _config  # noqa: F401
from ...errors import ParameterError
from ...kinematics import Kinematics, as_kinematics
from ..steady import film_estimate as _steady_film_estimate

#: method → θ of the θ-method (None: BDF2)
METHODS = {"cn": 0.5, "euler": 1.0, "bdf2": None}
#: implicit-Euler steps after each breakpoint for Crank–Nicolson (Rannacher start-up)
STARTUP_STEPS = 2
#: steps per jitted scan call
CHUNK = 32
#: sub-step levels of the repair of a failed step
SUBSTEPS = (4,)  # first sub-step count of the repair of a failed step (then adaptive, see _Runner.repair)
REPAIR_SHRINK = 4.0  # a failed sub-step is divided by this
REPAIR_MAX_REDUCTION = 4.0**12  # smallest repair sub-step: the failed step / 4^12 (film fronts invading a closed
# contact of a smooth soft cylinder need sub-steps of ~0.1 µs within steps of ms)
REPAIR_MAX_STEPS = 50_000  # sub-steps of one repair at most
#: time-grid constants (all steps are multiplied by dt_scale)
C_SPEED = 0.2  # largest relative speed change per step, |Δv| ≤ C_SPEED (|v| + v_ref)
C_GRADE = 0.25  # after a breakpoint: dt ≤ dt0 + C_GRADE (t − t_bp)
C_MU = 0.03  # adaptivity: largest change of μ per step, relative to max|μ| so far (times dt_scale)
C_GAP = 0.1  # adaptivity: largest change of ln(min gap) per step (times dt_scale)
MU_FLOOR = 1e-3  # floor of the μ scale of C_MU
GAP_FLOOR = 1e-3  # C_GAP follows ln max(min gap, GAP_FLOOR h_rms): smaller gaps are contact, not film
MAX_STEPS = 2_000_000
C_START = 0.02  # dt0 = C_START · (shortest squeeze time of the run)
GROWTH = 1.5  # largest ratio of consecutive steps
N_MIN = 100  # dt ≤ t_end / N_MIN (also the resolution of the plotted time series)
DT_DRY = 1e30  # "time step" of the steady dry solve (the time derivative vanishes)
ERROR_WINDOW = 32  # coarse steps re-run with halved steps for the error estimate


# -- scales and the time grid ---------------------------------------------------------------------------------------
def _c(x) -> float:
    """A concrete float (also inside jax.grad, where primal values are concrete; not inside jax.jit)."""
    try:
        return float(concrete_or_error(np.asarray, x, "a concrete value is needed here"))
    except Exception as e:
        raise ParameterError(
            "case", "traced", "", "concrete values for building the grids",
            "inside jax.jit pass time_grid= and length_scale= (e.g. from a run outside jit)",
        ) from e


def _f64(x):
    """A strongly typed float64 array (weak-typed Python floats would give jitted functions a second compile)."""
    return jnp.asarray(x, dtype=jnp.float64)


def _np(x) -> np.ndarray:
    """Concrete numpy value of an array (also of a jax.grad tracer, via its primal value)."""
    if isinstance(x, np.ndarray):
        return x
    return np.asarray(concrete_or_error(np.asarray, jax.lax.stop_gradient(x), "transient: concrete value"))


def film_estimate(case, speed) -> float:
    """:func:`ehl_jax.solvers.steady.film_estimate` as a concrete float (m): h_rms + max(soft EHL, rigid Martin)
    at speed |v| (spec §11). Only used to size time steps."""
    return _c(jax.lax.stop_gradient(_steady_film_estimate(case, float(speed))))


def squeeze_time_traced(case, h):
    """Squeeze time scale τ_sq = 12 η L² / (p h²) of a film of thickness h (m) carrying the load over the
    half-width L = max(a, √(2Rh)) at the mean pressure p = w/(2L), s (for h ≪ L it is the time in which the
    film thickness changes by its own size); ∞ for a closed contact (ū ≈ 1e-170 m: h² underflows, nothing to
    squeeze). Traceable."""
    R, w, eta, E = case.radius, case.load, case.viscosity, case.e_star
    a = jnp.sqrt(4 * w * R / (jnp.pi * E))
    L = jnp.maximum(a, jnp.sqrt(2 * R * h))
    p = w / (2 * L)
    h2 = h * h
    return jnp.where(h2 > 0, 12 * eta * L * L / (p * jnp.where(h2 > 0, h2, 1.0)), jnp.inf)


def squeeze_time(case, h) -> float:
    """:func:`squeeze_time_traced` as a concrete float (s)."""
    return _c(jax.lax.stop_gradient(squeeze_time_traced(case, jnp.asarray(h, jnp.float64))))


_SPEED_JITS: dict = {}


def speeds_at(kin: Kinematics, t) -> np.ndarray:
    """v(t) (numpy) through one jitted evaluation per kinematics, on arrays padded to a multiple of 64 (eager
    evaluation would compile small kernels for every new array length)."""
    t = np.atleast_1d(np.asarray(t, dtype=float))
    n = t.size
    m = max(64, -(-n // 64) * 64)
    key = (type(kin), jax.tree_util.tree_structure(kin))
    try:
        f = _SPEED_JITS.get(key)
        if f is None:
            f = _SPEED_JITS[key] = jax.jit(lambda k, ts: k.v(ts))
        out = f(kin, jnp.asarray(np.concatenate([t, np.full(m - n, t[-1] if n else 0.0)])))
        return np.asarray(out, dtype=float)[:n]
    except Exception:  # noqa: BLE001 - not jit-traceable (a plain Python function): evaluate directly
        return np.asarray(kin.v(jnp.asarray(t)), dtype=float).reshape(n)


def _speed_fn(kin: Kinematics):
    f = jax.jit(lambda t: (kin.v(t), jax.vmap(jax.grad(lambda s: kin.v(s)))(t)))

    def g(t):
        t = np.atleast_1d(np.asarray(t, dtype=float))
        try:
            v, dv = f(jnp.asarray(t))
            v, dv = np.asarray(v, dtype=float), np.asarray(dv, dtype=float)
        except Exception:  # noqa: BLE001 - not differentiable by JAX: finite differences
            v = np.asarray(kin.v(jnp.asarray(t)), dtype=float)
            eps = 1e-7 * max(1.0, float(np.max(np.abs(t))))
            dv = (np.asarray(kin.v(jnp.asarray(t + eps)), dtype=float) - v) / eps
        return v, dv

    return g


def _speed_range(kin: Kinematics, t_end: float) -> float:
    ts = np.unique(np.concatenate([np.linspace(0.0, t_end, 4001), kin.breakpoints(t_end)]))
    with jax.ensure_compile_time_eval():  # concrete kinematics, also while a caller's jax.jit traces
        try:  # one small program (eagerly, each operation of v(t) would compile one of its own)
            v = np.asarray(jax.jit(kin.v)(jnp.asarray(ts)), dtype=float)
        except Exception:  # noqa: BLE001 - a speed history JAX cannot trace: evaluated eagerly
            v = np.asarray(kin.v(jnp.asarray(ts)), dtype=float)
    if not np.all(np.isfinite(v)):
        k = int(np.flatnonzero(~np.isfinite(v))[0])
        raise ParameterError("kinematics", f"v({ts[k]:g} s) = {v[k]}", "m/s", "finite speeds")
    return float(np.max(np.abs(v)))


def time_grid(case, kinematics, t_end: float, *, dt_scale: float = 1.0, dt_max: float | None = None,
              dt_min: float | None = None, v_ref: float | None = None, nodes=(), h_start: float | None = None):
    """The time nodes (s) of a transient run, from 0 to ``t_end`` (numpy, built before the run).

    Each step obeys (times ``dt_scale``): |Δv| ≤ C_SPEED(|v| + v_ref) (``v_ref`` default 10⁻³ max|v|);
    dt ≤ dt0 + C_GRADE(t − t_bp) after the last breakpoint t_bp (corners, jumps, zero crossings; dt0 = C_START ×
    the shortest squeeze time, of the film at max|v| or of the starting film ``h_start``); dt ≤ ``dt_max``
    (default t_end/N_MIN); consecutive steps grow by at most GROWTH. Breakpoints and ``nodes`` (e.g. snapshot times) are nodes of the grid. Returns a float array.
    """
    kin = as_kinematics(kinematics)
    t_end = float(t_end)
    s = float(dt_scale)
    vmax = _speed_range(kin, t_end)
    v_ref = float(v_ref) if v_ref is not None else max(1e-3 * vmax, 1e-12)
    h_fast = film_estimate(case, vmax)
    tau_fast = squeeze_time(case, h_fast)
    if h_start is not None and h_start > 0:
        tau_fast = min(tau_fast, squeeze_time(case, h_start))
    dt0 = C_START * tau_fast
    dt_max = float(dt_max) if dt_max is not None else t_end / N_MIN
    dt_min = float(dt_min) if dt_min is not None else 1e-9 * t_end
    bps = kin.breakpoints(t_end)
    extra = np.asarray([x for x in np.atleast_1d(np.asarray(nodes, dtype=float)) if 0 < x < t_end])
    all_nodes = np.unique(np.concatenate([[0.0, t_end], bps, extra]))
    all_nodes = all_nodes[(all_nodes >= 0) & (all_nodes <= t_end)]
    bp_set = set(np.round(np.concatenate([[0.0], bps]), 15).tolist())
    vfun = _speed_fn(kin)

    out = [0.0]
    t, t_bp, dt_prev = 0.0, 0.0, dt0
    k_node = 1
    while t < t_end and k_node < all_nodes.size:
        nxt = all_nodes[k_node]
        v, dv = vfun(t)
        v, dv = float(v[0]), float(dv[0])
        lims = [s * (dt0 + C_GRADE * (t - t_bp)), dt_max, GROWTH * dt_prev]
        if abs(dv) > 0:
            lims.append(s * C_SPEED * (abs(v) + v_ref) / abs(dv))
        lim = max(min(lims), dt_min)
        rem = nxt - t
        if rem <= 1.0001 * lim:
            dt, t_new = rem, nxt
        elif rem < 2.0 * lim:
            dt, t_new = 0.5 * rem, t + 0.5 * rem
        else:
            dt, t_new = lim, t + lim
        if t_new >= nxt:
            t_new = nxt
            k_node += 1
            if round(nxt, 15) in bp_set:
                t_bp = nxt
        out.append(t_new)
        t, dt_prev = t_new, dt
        if len(out) > 2_000_000:
            raise ParameterError("dt_scale", dt_scale, "", "a value giving fewer than 2e6 steps")
    grid = np.asarray(out)
    # reset the grading right after a breakpoint: the step ending at a breakpoint may be long, the next is dt0
    return grid


def refine_grid(t, factor: int = 2) -> np.ndarray:
    """Split every step of the time grid ``t`` into ``factor`` equal steps (for step-halving studies)."""
    t = np.asarray(t, dtype=float)
    k = np.arange(factor)[None, :] / factor
    fine = (t[:-1, None] + k * np.diff(t)[:, None]).ravel()
    return np.concatenate([fine, t[-1:]])
