"""Transient mixed lubrication (seed §2.1 with ∂ū/∂t, §3.2–§3.4; spec §2.3, §9.3): Newton inside ``lax.scan``.

Each time step solves the same pure residual as the steady solver — gap (eq. 4) + averaged Reynolds with
cavitation (eqs. 5–7) + load (eq. 2) — with the time derivative of eq. (7) discretised by

* ``method="cn"``: Crank–Nicolson (the seed's scheme; θ = ½), second order. A-stable but not L-stable: stiff modes
  excited by a jump or a corner of v(t) would ring, so the first ``STARTUP_STEPS`` steps after every breakpoint
  (start, ramp corners, jumps, zero crossings of v) are implicit Euler steps (Rannacher start-up);
* ``method="euler"``: implicit Euler (θ = 1), first order, L-stable;
* ``method="bdf2"``: variable-step BDF2, second order, L-stable (first step after a breakpoint: implicit Euler);
* ``theta=`` overrides θ of the θ-method (½ ≤ θ ≤ 1; e.g. 0.55 damps CN's stiff modes).

Time grid (:func:`time_grid`): built in numpy before the run, from the kinematics (a bounded relative change
of the speed per step, |Δv| ≤ C_SPEED(|v| + v_ref), so steps shrink where |dv/dt| is large and geometrically
towards v = 0), geometric grading after every breakpoint starting from a fraction of the squeeze time scale of the
film (τ_sq = 12ηL²/(p h²), of the thickest film of the run and of the starting film: the relaxation after a jump,
a corner or the start), a largest step, and the breakpoints and snapshot times as nodes. ``dt_scale`` scales every
step (the accuracy knob: 0.5 halves them). The grid is run in chunks of ``CHUNK`` steps by one jitted
``lax.scan`` (so any length shares one compile, and a progress bar can follow the simulated time). With
``adapt=True`` (default) the plan is refined between chunks where a step changed μ by more than C_MU·max|μ| or
ln(min gap) by more than C_GAP (both times ``dt_scale``): the chunk is re-run from the last good step with those
steps split (neighbouring steps differ by at most GROWTH). The nodes actually used are ``result.time_grid``;
with ``time_grid=`` given, exactly those nodes are used and nothing is adapted (the mode for gradients and for
step-halving studies, :func:`refine_grid`).

Failures: a step whose Newton solve fails is re-solved from the last converged state with adaptive implicit-Euler
sub-steps (a quarter of the step first; a failed sub-step is divided by 4 and the march goes on from the last
converged one; down to 1/4^12 of the step), after which the planned steps grow back geometrically; the sub-steps
become nodes of the returned time grid, so re-running on ``result.time_grid`` needs no repair. If the smallest
sub-step fails too, :class:`~ehl_jax.ConvergenceError` names the time, the speed and the residuals. Output is
never NaN. (A percolated contact — the IFAS presets of seed Figs. 10–12 — is invaded by the squeezed-in fluid
about one cell per step at most: that is where repairs happen.) The adaptivity's ln(min gap) test ignores gaps
below GAP_FLOOR·h_rms (contact, where ū falls to 1e-60 m).

Error estimate (``error_check=True``): the window of ERROR_WINDOW steps ending a little after the fastest change of
μ (steps across v = 0 excluded) is re-run from its stored start state with every step halved; max|μ_Δt − μ_Δt/2|,
Richardson-scaled by 2^p/(2^p − 1), is reported in ``result.error_estimate`` (absolute and relative to max|μ|).
On the seed's Fig. 7 and 9 runs it matched the change of μ under halving all steps of the run to within 20 %.

Performance: the per-step factorisation (the reduced (N+1)² LU of :meth:`Model.linear_solver`) dominates. On a busy 2-core CPU scipy's OpenBLAS
threads spin (a 201×201 LU took 125 ms instead of 0.7 ms), so :func:`transient` runs with one BLAS thread
(:func:`single_thread_blas`; set ``OPENBLAS_NUM_THREADS`` to override).

Spatial grid: fixed for the whole run (mass conservation), built from the largest |v| of the kinematics
(:func:`~ehl_jax.line_contact.grid.length_scale`), symmetric, so reversal of v just flips the upwinding.

Differentiable: ``jax.grad`` of e.g. the mean μ with respect to the case's numeric fields (τ1, η, h_rms, E*, …)
works through the whole run (outside ``jax.jit``; pass ``time_grid=`` and ``length_scale=`` from a first run so
that the perturbed runs of a finite-difference check use the same grids). Each step's solution is differentiated
implicitly, never by unrolling Newton: reverse mode is the discrete adjoint of every chunk (:func:`_chunk_diff`:
λ = J⁻ᵀȳ by the transposed Schur solve at the stored converged state, then −(∂F/∂θ)ᵀλ — the implicit-function
theorem step by step), which stores only the states, O(steps × N) memory, and never re-runs Newton; forward mode
(``jax.jvp``) uses the custom JVP of each step (dy = −J⁻¹ ∂F/∂θ dθ). The scan body is ``jax.checkpoint``-ed, so
reverse mode through the plain scan (e.g. inside a user's own ``jax.vjp`` of :func:`_chunk`) is bounded too.
Kinematics parameters are not differentiable (the speeds enter the scan as data).
"""

from __future__ import annotations

import contextlib
import ctypes
import dataclasses
import glob
import math
import os
import sys
import time as _time
from dataclasses import dataclass, field
from functools import partial

import jax
import jax.numpy as jnp
import numpy as np
from jax.extend.core import concrete_or_error

from .. import _config  # noqa: F401
from ..errors import ConvergenceError, ParameterError
from ..friction import FIELDS, SCALARS, observables
from ..kinematics import Kinematics, as_kinematics
from ..line_contact.elasticity import influence_matrix, unit_elastic_operators
from ..line_contact.grid import Numerics, length_scale, make_grid
from ..line_contact.model import Model, Transient
from ..tabulate import CaseTables, table_for
from .steady import SteadyState, _anonymous, _warn_validity, solve_state
from .steady import film_estimate as _steady_film_estimate

__all__ = [
    "METHODS",
    "TransientResult",
    "TransientState",
    "refine_grid",
    "squeeze_time",
    "time_grid",
    "transient",
]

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


# -- BLAS threads ---------------------------------------------------------------------------------------------------
def _openblas_setters():
    """``(get, set)`` of the thread count of every loaded OpenBLAS (scipy's bundled one does jax's LU on CPU)."""
    out = []
    try:
        import scipy

        libs = glob.glob(os.path.join(os.path.dirname(scipy.__file__), os.pardir, "scipy.libs", "*openblas*.so*"))
    except Exception:  # noqa: BLE001
        libs = []
    for path in libs:
        try:
            lib = ctypes.CDLL(path)
        except OSError:
            continue
        for pre in ("scipy_openblas_", "openblas_", "scipy_openblas64_"):
            g, s = getattr(lib, pre + "get_num_threads", None), getattr(lib, pre + "set_num_threads", None)
            if g is not None and s is not None:
                g.restype = ctypes.c_int
                s.argtypes = [ctypes.c_int]
                out.append((g, s))
                break
    return out


@contextlib.contextmanager
def single_thread_blas():
    """Run with one OpenBLAS thread (restored afterwards) unless ``OPENBLAS_NUM_THREADS`` is set.

    The per-step LU of a (2N+1)² Jacobian is small; with the default multi-threaded OpenBLAS on a busy 2-core CPU a
    201×201 LU measured 125 ms instead of 0.7 ms (threads spinning). No-op where OpenBLAS is not found."""
    if "OPENBLAS_NUM_THREADS" in os.environ:
        yield
        return
    setters = _openblas_setters()
    old = []
    for g, s in setters:
        try:
            old.append(g())
            s(1)
        except Exception:  # noqa: BLE001
            old.append(None)
    try:
        yield
    finally:
        for (g, s), n in zip(setters, old):
            if n is not None:
                s(n)


# -- results --------------------------------------------------------------------------------------------------------
@dataclass
class TransientState:
    """A solver state at one time: for chaining runs (``initial=``) and for inspection."""

    t: float
    speed: float
    state: object  # y = [ln π (N), p_fluid/p_ref (N), u0/h_rms]
    ell: float  # length scale of the (fixed) grid, m
    numerics: Numerics


@dataclass
class TransientResult:
    """Time series of a transient run (arrays over the time points ``t``, SI units), field snapshots, the time grid,
    Newton statistics and the time-error estimate.

    Scalars (``t`` and the rest, shape (n_t,)): ``speed, mu, mu_contact, mu_fluid, solid_load_ratio, contact_width,
    contact_area_ratio, min_gap, central_gap, u0``; ``volume`` (fluid volume per unit length Σ ū dx, m²) and
    ``boundary_outflow`` (net volume outflow through the two ends of the domain, m²/s). ``iterations`` (Newton
    iterations of the step ending at each point; 0 at t = 0), ``residual`` (max-norm of the final scaled
    residual), ``theta`` (θ of the step ending at each point; NaN for BDF2 steps and at t = 0), ``substeps``
    (1, or the repair sub-step count of the planned step). ``snapshots``: dict with ``t`` (k,), ``x`` (N,) and the
    fields ``gap, p_fluid, p_cont, shear_stress, contact_area`` (k, N). ``states`` (n_t, 2N+1) solver states.
    ``error_estimate``: dict (``mu_abs``, ``mu_rel``, ``window``, ``order``, ``method``), or None.
    """

    t: np.ndarray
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
    volume: object
    boundary_outflow: object
    iterations: np.ndarray
    residual: np.ndarray
    theta: np.ndarray
    substeps: np.ndarray
    snapshots: dict
    states: object = field(repr=False, default=None)
    error_estimate: dict | None = None
    method: str = "cn"
    ell: float = 0.0
    numerics: Numerics = field(repr=False, default=None)
    kinematics: object = field(repr=False, default=None)
    case: object = field(repr=False, default=None)
    wall_time: float = 0.0
    repaired_steps: int = 0
    rejected_chunks: int = 0  # chunks re-run from a rejected step by the adaptivity
    timings: dict = field(default_factory=dict)  # wall seconds of the phases: initial, march, assemble, error_check
    steps_run: int = 0  # steps solved in all (including rejected and re-run ones, repairs, the error check)

    @property
    def time_grid(self) -> np.ndarray:
        """The time nodes actually used (s), including repair sub-steps: pass as ``time_grid=`` to re-run."""
        return self.t

    @property
    def dt(self) -> np.ndarray:
        return np.diff(self.t)

    @property
    def steps(self) -> int:
        return int(self.t.size - 1)

    @property
    def newton_iterations(self) -> int:
        """Total Newton iterations of the run."""
        return int(np.sum(self.iterations))

    @property
    def time_error(self) -> float | None:
        """Estimated max-norm time error of μ relative to max|μ| (None without an error check)."""
        return None if self.error_estimate is None else self.error_estimate["mu_rel"]

    def state_at(self, k: int) -> TransientState:
        return TransientState(t=float(self.t[k]), speed=float(self.speed[k]), state=self.states[k], ell=self.ell,
                              numerics=self.numerics)

    @property
    def final(self) -> TransientState:
        """The state at the end of the run (pass as ``initial=`` to chain runs)."""
        return self.state_at(-1)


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


def squeeze_time(case, h) -> float:
    """Squeeze time scale τ_sq = 12 η L² / (p h²) of a film of thickness h (m) carrying the load over the
    half-width L = max(a, √(2Rh)) at the mean pressure p = w/(2L), s (for h ≪ L it is the time in which the
    film thickness changes by its own size)."""
    R, w, eta, E = _c(case.radius), _c(case.load), _c(case.viscosity), _c(case.e_star)
    a = math.sqrt(4 * w * R / (math.pi * E))
    L = max(a, math.sqrt(2 * R * h))
    p = w / (2 * L)
    if not h * h > 0:  # a closed contact (ū ≈ 1e-170 m: h² underflows): nothing to squeeze, τ_sq = ∞
        return math.inf
    return 12 * eta * L * L / (p * h * h)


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


# -- the jitted pieces ----------------------------------------------------------------------------------------------
def _model(case, tab, ell, num) -> Model:
    grid = make_grid(ell, num)
    if num.linear_solver == "elastic":  # the operators depend on x/ℓ only (constants of the compiled step)
        ops = unit_elastic_operators(num)
        return Model(ct=CaseTables(tab, case), grid=grid, M=ops.M, num=num, ops=ops)
    return Model(ct=CaseTables(tab, case), grid=grid, M=influence_matrix(grid), num=num)


def _step_solve(model, v, tr, guess):
    """One implicit step: y* with F(y*; model, v, tr) = 0, and the status as floats [converged, iterations,
    residual]. Differentiated implicitly (:func:`ehl_jax.solvers.newton.newton_solve`: the tangent system is
    solved with the same Schur factorisation as the Newton steps; reverse mode transposes it)."""
    y, st = solve_state(model, v, jax.lax.stop_gradient(guess), tr)
    return y, jnp.stack([st.converged.astype(y.dtype), st.iterations.astype(y.dtype), st.residual])


def _boundary(model: Model, F, v):
    from ..line_contact.reynolds import face_fluxes

    J, _ = face_fluxes(F["p_fluid"], F["gap"], F["S"], F["K"], v, model.grid, model.ct.case.viscosity,
                       model.num.couette)
    return J[-1] - J[0]


def _point_values(model: Model, y, v):
    """Observables (scalars), fluid volume, boundary outflow, gap and net outflow of a state."""
    F = model.fields(y)
    out, _ = model.outflow(F, v)
    obs = observables(model, y, v)
    sc = {k: obs[k] for k in SCALARS}
    sc["volume"] = jnp.sum(F["gap"] * model.grid.dx)
    sc["boundary_outflow"] = _boundary(model, F, v)
    return sc, F["gap"], out


@partial(jax.jit, static_argnames=("num",))
def _point(case, tab, ell, y, v, num):
    model = _model(case, tab, ell, num)
    sc, gap, out = _point_values(model, y, v)
    obs = observables(model, y, v)
    return sc, gap, out, {k: obs[k] for k in FIELDS}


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


@partial(jax.jit, static_argnames=("num",))
def _remap(case, tab, ell, y_old, ell_old, num):
    model = _model(case, tab, ell, num)
    old = Model(ct=model.ct, grid=make_grid(ell_old, num), M=jnp.zeros((0, 0)), num=num)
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
        guess = y + x["w_ex"] * (y - y_prev)
        y1, st = _step_solve(model, x["v"], tr, guess)
        # an extrapolated guess can overshoot a moving front (a film invading a closed contact): then the last state
        y1, st = jax.lax.cond((st[0] > 0.5) | (x["w_ex"] == 0.0), lambda: (y1, st),
                              lambda: _step_solve(model, x["v"], tr, y))
        sc, g1, o1 = _point_values(model, y1, x["v"])
        res = model.block_norms(model.residual(y1, x["v"], tr), y1)
        ok = st[0] > 0.5
        new = (y1, g1, g, o1, y, failed)
        carry = jax.tree_util.tree_map(lambda a, b: jnp.where(ok, a, b), new, carry)
        carry = carry[:5] + (~ok,)
        return carry, (y1, st, res, sc, g1, o1)

    def skip(carry, x):
        y = carry[0]
        sc = {k: jnp.zeros((), y.dtype) for k in (*SCALARS, "volume", "boundary_outflow")}
        st = jnp.array([0.0, 0.0, jnp.inf])
        return carry, (y, st, jnp.full(3, jnp.inf), sc, carry[1], carry[3])

    def body(carry, x):
        run = (x["active"] > 0.5) & (~carry[5])
        return jax.lax.cond(run, do, skip, carry, x)

    return jax.lax.scan(jax.checkpoint(body), carry, xs)


# -- reverse mode: the discrete adjoint of a chunk ------------------------------------------------------------------
@partial(jax.custom_vjp, nondiff_argnums=(5,))
def _chunk_diff(case, tab, ell, carry, xs, num):
    """:func:`_chunk` with a hand-written reverse mode (the discrete adjoint): for each step, backwards,
    λ = J⁻ᵀ ȳ with the Newton steps' structured (Schur) factorisation of J = ∂F/∂y at the converged state, and the cotangents of the case and of
    the previous carry are −(∂F/∂·)ᵀλ (implicit function theorem). Newton is never differentiated or re-run, so
    the backward pass costs about one forward step per step and stores only the states (O(steps × N))."""
    return _chunk(case, tab, ell, carry, xs, num)


def _chunk_diff_fwd(case, tab, ell, carry, xs, num):
    out = _chunk(case, tab, ell, carry, xs, num)
    _, (ys, st, _, _, gs, os_) = out
    return out, (case, tab, ell, carry, xs, ys, st, gs, os_)


def _chunk_diff_bwd(num, resid, cot):
    case, tab, ell, carry, xs, ys, st, gs, os_ = resid
    c_carry, (c_ys, _, _, c_sc, c_gs, c_os) = cot
    zero = lambda a: jnp.zeros_like(a)
    c_carry = tuple(jnp.zeros_like(a) if type(c) is jax.custom_derivatives.SymbolicZero else c
                    for a, c in zip(carry[:5], c_carry[:5]))
    case_bar, carry_bar = _chunk_adjoint(case, tab, ell, carry[:5], xs, ys, st, gs, os_, c_carry, c_ys, c_sc, c_gs,
                                         c_os, num)
    f0 = np.zeros(np.shape(carry[5]), dtype=jax.dtypes.float0)
    return (case_bar, jax.tree_util.tree_map(zero, tab), zero(ell), (*carry_bar, f0),
            jax.tree_util.tree_map(zero, xs))


_chunk_diff.defvjp(_chunk_diff_fwd, _chunk_diff_bwd)


@partial(jax.jit, static_argnames=("num",))
def _chunk_adjoint(case, tab, ell, carry, xs, ys, st, gs, os_, c_carry, c_ys, c_sc, c_gs, c_os, num):
    y0, g0, gp0, o0, _ = carry
    y_in = jnp.concatenate([y0[None], ys[:-1]])
    g_in = jnp.concatenate([g0[None], gs[:-1]])
    gp_in = jnp.concatenate([gp0[None], g0[None], gs[:-2]])
    o_in = jnp.concatenate([o0[None], os_[:-1]])
    ran = jnp.cumprod((st[:, 0] > 0.5) & (xs["active"] > 0.5)) > 0
    del y_in
    case_zero = jax.tree_util.tree_map(jnp.zeros_like, case)

    def tr_of(x, g, gp, o):
        return Transient(gap_prev=x["c1"] * g + x["c2"] * gp, out_prev=o, dt=x["dt_eff"], theta=x["theta"])

    def run(state, inp):
        (cy, cg, cgp, co, cyp), cbar_case = state
        y1, g, gp, o, x, cy_o, csc, cg_o, co_o = inp
        v = x["v"]

        def post(cs, y):
            m = _model(cs, tab, ell, num)
            sc, g1, o1 = _point_values(m, y, v)
            return sc, g1, o1

        _, vjp_post = jax.vjp(post, case, y1)
        case_p, y_p = vjp_post((csc, cg + cg_o, co + co_o))
        ybar = cy + cy_o + y_p
        model = _model(case, tab, ell, num)
        tr = tr_of(x, g, gp, o)
        factor, solve = model.linear_solver(v, tr)
        f = factor(y1)
        (lam,) = jax.linear_transpose(lambda b: solve(f, b), ybar)(ybar)  # λ = J⁻ᵀȳ, the Newton factorisation

        def F(cs, g_, gp_, o_):
            return _model(cs, tab, ell, num).residual(y1, v, tr_of(x, g_, gp_, o_))

        _, vjp_F = jax.vjp(F, case, g, gp, o)
        case_F, gb, gpb, ob = vjp_F(-lam)
        cbar_case = jax.tree_util.tree_map(lambda a, b, c: a + b + c, cbar_case, case_p, case_F)
        return ((cyp, cgp + gb, gpb, ob, jnp.zeros_like(cyp)), cbar_case)

    def skip(state, inp):
        (cy, cg, cgp, co, cyp), cbar_case = state
        _, _, _, _, _, cy_o, _, cg_o, co_o = inp
        return ((cy + cy_o, cg + cg_o, cgp, co + co_o, cyp), cbar_case)

    def body(state, inp):
        return jax.lax.cond(inp[0], run, skip, state, inp[1:]), None

    inps = (ran, ys, g_in, gp_in, o_in, xs, c_ys, c_sc, c_gs, c_os)
    (cbar, case_bar), _ = jax.lax.scan(body, (tuple(c_carry), case_zero), inps, reverse=True)
    return case_bar, cbar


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


def _has_tracers(tree) -> bool:
    return any(isinstance(x, jax.core.Tracer) for x in jax.tree_util.tree_leaves(tree))


def _chunk_fn(tree):
    """The chunk runner for the differentiation mode of ``tree``: forward mode (``jax.jvp``/``jacfwd``: JVP
    tracers) differentiates each step's custom JVP; reverse mode (``jax.grad``/``vjp``) uses the discrete adjoint
    :func:`_chunk_diff`; no tracers: the plain :func:`_chunk`."""
    leaves = [x for x in jax.tree_util.tree_leaves(tree) if isinstance(x, jax.core.Tracer)]
    if not leaves:
        return _chunk
    if any(type(x).__name__ == "JVPTracer" for x in leaves):
        return _chunk
    return _chunk_diff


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
              error_check: bool = True, progress: bool | None = None, store_states: bool = True) -> TransientResult:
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

    Returns a :class:`TransientResult`. Raises :class:`~ehl_jax.ParameterError` for bad input (naming the
    parameter) and :class:`~ehl_jax.ConvergenceError` if a step fails even with sub-steps.
    """
    with single_thread_blas():
        return _transient(case, kinematics, t_end, initial, method, theta, dt_scale, adapt, numerics, tables,
                          snapshots, time_grid, dt_max, dt_min, v_ref, length_scale, error_check, progress,
                          store_states)


def _transient(case, kinematics, t_end, initial, method, theta, dt_scale, adapt, numerics, tables, snapshots,
               grid_in, dt_max, dt_min, v_ref, ell_in, error_check, progress, store_states):
    wall0 = _time.perf_counter()
    t_end, snaps = _check_inputs(t_end, method, theta, dt_scale, snapshots)
    kin = as_kinematics(kinematics)
    if _is_jit_traced((case, kin)):
        raise ParameterError("case", "jit-traced", "", "concrete values or jax.grad tracers",
                             "ehl_jax.transient runs Python-level stepping; call it outside jax.jit (jax.grad is fine)")
    num = numerics or Numerics()
    if isinstance(tables, CaseTables):
        tab = tables.tab
    else:
        tab = tables if tables is not None else table_for(case)
    name = case.name
    case = _anonymous(case)
    th = METHODS[method] if theta is None else float(theta)
    differentiating = _has_tracers(case) or _has_tracers(kin)
    if not differentiating:
        _warn_validity(case)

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
    sc0, g0, o0, _ = _point(case, tab, ell_j, y0, _f64(v0), num)

    # time grid
    if grid_in is not None:
        tg = np.array(grid_in, dtype=float)
        if tg.ndim != 1 or tg.size < 2 or tg[0] != 0.0 or np.any(np.diff(tg) <= 0) or not np.all(np.isfinite(tg)):
            raise ParameterError("time_grid", f"array of {tg.size} times", "s",
                                 "a strictly increasing 1-D array starting at 0")
        if not np.isclose(tg[-1], t_end, rtol=1e-12, atol=0):
            raise ParameterError("time_grid", f"ending at {tg[-1]:g}", "s", f"ending at t_end = {t_end:g}")
        tg[-1] = t_end
        missing = [s for s in snaps if not np.any(np.isclose(tg, s, rtol=0, atol=1e-12 * t_end))]
        if missing:
            tg = np.unique(np.concatenate([tg, missing]))
        adapt = False
    else:
        tg = time_grid(case, kin, t_end, dt_scale=dt_scale, dt_max=dt_max, dt_min=dt_min, v_ref=v_ref, nodes=snaps,
                       h_start=_c(sc0["min_gap"]))
    dt_min_eff = float(dt_min) if dt_min is not None else 1e-9 * t_end
    # node codes: 1 = breakpoint (the step from it restarts the scheme), 2 = jump of v (also exempt from adaptivity)
    is_bp = np.zeros(tg.size, int)
    for code, times in ((1, np.concatenate([[0.0], kin.breakpoints(t_end)])), (2, kin.jumps(t_end))):
        for b in times:
            k = int(np.argmin(np.abs(tg - b)))
            if abs(tg[k] - b) <= 1e-9 * t_end + 1e-15:
                is_bp[k] = max(is_bp[k], code)
    v_nodes = speeds_at(kin, tg)
    if not np.all(np.isfinite(v_nodes)):
        k = int(np.flatnonzero(~np.isfinite(v_nodes))[0])
        raise ParameterError("kinematics", f"v({tg[k]:g} s) = {v_nodes[k]}", "m/s", "finite speeds")

    if progress is None:
        progress = tg.size > 8 * CHUNK and sys.stderr.isatty()
    bar = None
    if progress:
        from tqdm.auto import tqdm

        bar = tqdm(total=t_end, unit="s", desc="transient (simulated time)", leave=False,
                   bar_format="{desc}: {percentage:3.0f}%|{bar}| {n:.4g}/{total:.4g} s [{elapsed}<{remaining}]")
    runner = _Runner(case, tab, ell_j, num, kin, method, th, bar, adapt and not differentiating, dt_scale,
                     dt_min_eff)
    t_init = _time.perf_counter()
    try:
        runner.march((y0, g0, g0, o0, y0, jnp.asarray(False), sc0), tg, v_nodes, is_bp, name)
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
    result.case = case if name == "" else dataclasses.replace(case, name=name)
    result.wall_time = _time.perf_counter() - wall0
    return result


def _film_length_scale(case, initial) -> float:
    """ℓ (m) that the film of the initial state needs: a steady state's own grid scale (the pressure zone of its
    film, (a² + 2R h_hd(v))^½), or (a² + 2R h0)^½ for an undeformed film h0; 0 for the dry start. The spatial grid
    is the larger of this and the kinematics' ℓ, so a film carried into a slower run (a squeeze after sliding)
    keeps the cells its pressure extends over."""
    if isinstance(initial, SteadyState):
        return _c(initial.ell)
    if isinstance(initial, (int, float)) and not isinstance(initial, bool) and math.isfinite(initial) and initial > 0:
        a2 = 4.0 * _c(case.load) * _c(case.radius) / (math.pi * _c(case.e_star))
        return math.sqrt(a2 + 2.0 * _c(case.radius) * float(initial))
    return 0.0


def _initial_state(case, tab, ell, num, initial, kin):
    n = num.n_cells
    if isinstance(initial, str):
        if initial != "dry":
            raise ParameterError("initial", initial, "", "'dry', a SteadyState, a TransientResult/State, h0 in m "
                                                         "or a state vector")
        guess = _dry_guess(case, tab, ell, num)
        g = _point(case, tab, ell, guess, _f64(0.0), num)[1]
        carry = (guess, g, g, jnp.zeros(n), guess, jnp.asarray(False))
        xs = _xs(np.array([DT_DRY]), np.ones(1), np.zeros(1), np.ones(1), np.zeros(1), np.zeros(1), CHUNK)
        fn = _chunk_fn(case)
        _, (ys, st, _, _, _, _) = fn(case, tab, ell, carry, xs, num)
        if float(_np(st[0, 0])) > 0.5:
            return ys[0], 0.0
        from .steady import stribeck

        s = stribeck(case, np.zeros(1), numerics=num, tables=tab)[0]  # (steady(case, 0.0) divides by |v|)
        return _remap(case, tab, ell, jnp.asarray(s.state), _f64(s.ell), num), 0.0
    if isinstance(initial, SteadyState):
        return _remap(case, tab, ell, jnp.asarray(initial.state), _f64(initial.ell), num), float(initial.speed)
    if isinstance(initial, TransientResult):
        initial = initial.final
    if isinstance(initial, TransientState):
        if initial.numerics is not None and initial.numerics.n_cells != n:
            raise ParameterError("initial", f"state on {initial.numerics.n_cells} cells", "",
                                 f"a state on this run's {n} cells (numerics.n_cells)")
        y = jnp.asarray(initial.state)
        if not np.isclose(float(initial.ell), float(ell), rtol=1e-12):
            y = _remap(case, tab, ell, y, _f64(initial.ell), num)
        return y, float(initial.speed)
    if isinstance(initial, (int, float)) and not isinstance(initial, bool):
        if not (math.isfinite(initial) and initial > 0):
            raise ParameterError("initial", initial, "m", "a film thickness > 0")
        return _film_state(case, tab, ell, _f64(float(initial)), num), float(np.asarray(kin.v(0.0)))
    y = jnp.asarray(initial, dtype=jnp.float64)
    if y.shape != (2 * n + 1,):
        raise ParameterError("initial", f"array of shape {y.shape}", "", f"a state vector of shape ({2 * n + 1},)")
    return y, float(np.asarray(kin.v(0.0)))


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
    v = result.speed
    dmu = np.where(v[:-1] * v[1:] > 0, np.abs(np.diff(mu)), 0.0)
    dmu[0] = 0.0
    m = int(np.argmax(dmu))
    a = max(0, min(m - (3 * ERROR_WINDOW) // 4, n - ERROR_WINDOW))  # errors propagate: start before the feature
    b = min(n, a + ERROR_WINDOW)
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
    p = 1 if method == "euler" else 2
    err = d * 2**p / (2**p - 1)
    scale = float(np.max(np.abs(mu))) or 1.0
    return dict(mu_abs=err, mu_rel=err / scale, mu_halving_diff=d, window=(float(t[a]), float(t[b])), order=p,
                method=f"step halving on {b - a} steps around the fastest change of mu, Richardson 2^p/(2^p-1)")
