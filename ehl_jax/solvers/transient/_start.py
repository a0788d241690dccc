"""What both engines of :func:`~ehl_jax.transient` share before the march: the initial state on the fixed grid,
the grid scale a film needs, the time nodes and their codes, the progress bar, and the chunk runner for the
differentiation mode (the dry start's fallback runs through it)."""

from __future__ import annotations

import math

import jax
import jax.numpy as jnp
import numpy as np

from ... import _config  # noqa: F401
from ...errors import ParameterError
from ..steady import SteadyState
from ._adjoint import _chunk_diff
from ._grid import (
    CHUNK,
    DT_DRY,
    ERROR_WINDOW,
    _c,
    _f64,
    _np,
    time_grid,
)
from ._results import TransientResult, TransientState
from ._scheme import (
    _chunk,
    _dry_guess,
    _film_state,
    _point,
    _remap,
    _xs,
)


def _check_state_shape(case, y, n: int) -> None:
    """A state vector of a run on n cells: 2n + 1 entries (a film state), or 2n + 3 (with a spring drive's)."""
    sizes = (2 * n + 1, 2 * n + 3) if case.drive == "spring" else (2 * n + 1,)
    if y.shape not in [(m,) for m in sizes]:
        raise ParameterError("initial", f"array of shape {y.shape}", "",
                             " or ".join(f"a state vector of shape ({m},)" for m in sizes))


def _film_remap(case, tab, ell, y, ell_old, num):
    """Remap a (possibly driven) state to the grid of ``ell``; the drive's entries are kept."""
    nf = 2 * num.n_cells + 1
    yf = _remap(case, tab, ell, jnp.asarray(y)[:nf], _f64(ell_old), num)
    return jnp.concatenate([yf, jnp.asarray(y)[nf:]])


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


def _progress_bar(t_end):
    from tqdm.auto import tqdm

    return tqdm(total=t_end, unit="s", desc="transient (simulated time)", leave=False,
                bar_format="{desc}: {percentage:3.0f}%|{bar}| {n:.4g}/{total:.4g} s [{elapsed}<{remaining}]")


def _nodes(case, kin, t_end, snaps, grid_in, adapt, dt_scale, dt_max, dt_min, v_ref, h_start):
    """The time nodes of the run (the a-priori grid, or the given ``time_grid`` with the snapshot times added) and
    whether adaptivity stays on (off for a given grid)."""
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
        return tg, False
    tg = time_grid(case, kin, t_end, dt_scale=dt_scale, dt_max=dt_max, dt_min=dt_min, v_ref=v_ref, nodes=snaps,
                   h_start=h_start)
    return tg, adapt


def _node_codes(kin, t_end, tg) -> np.ndarray:
    """Code of each node: 1 breakpoint (the step from it restarts the scheme), 2 jump of v (also exempt from the
    adaptivity), 0 other."""
    is_bp = np.zeros(tg.size, int)
    for code, times in ((1, np.concatenate([[0.0], kin.breakpoints(t_end)])), (2, kin.jumps(t_end))):
        for b in times:
            k = int(np.argmin(np.abs(tg - b)))
            if abs(tg[k] - b) <= 1e-9 * t_end + 1e-15:
                is_bp[k] = max(is_bp[k], code)
    return is_bp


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
        from ..steady import stribeck

        s = stribeck(case, np.zeros(1), numerics=num, tables=tab)[0]  # (steady(case, 0.0) divides by |v|)
        return _remap(case, tab, ell, jnp.asarray(s.state), _f64(s.ell), num), 0.0
    if isinstance(initial, SteadyState):  # a steady state of any grid (its own numerics)
        return (_remap(case, tab, ell, jnp.asarray(initial.state), _f64(initial.ell), num, initial.numerics),
                float(initial.speed))
    if isinstance(initial, TransientResult):
        initial = initial.final
    if isinstance(initial, TransientState):
        if initial.numerics is not None and initial.numerics.n_cells != n:
            raise ParameterError("initial", f"state on {initial.numerics.n_cells} cells", "",
                                 f"a state on this run's {n} cells (numerics.n_cells)")
        y = jnp.asarray(initial.state)
        if y.shape[0] != 2 * n + 1 and case.drive != "spring":
            y = y[: 2 * n + 1]  # a driven run's state continued with prescribed kinematics
        if not np.isclose(float(initial.ell), float(ell), rtol=1e-12):
            y = _film_remap(case, tab, ell, y, float(initial.ell), num)
        return y, float(initial.speed)
    if isinstance(initial, (int, float)) and not isinstance(initial, bool):
        if not (math.isfinite(initial) and initial > 0):
            raise ParameterError("initial", initial, "m", "a film thickness > 0")
        return _film_state(case, tab, ell, _f64(float(initial)), num), float(np.asarray(kin.v(0.0)))
    y = jnp.asarray(initial, dtype=jnp.float64)
    _check_state_shape(case, y, n)
    return y, float(np.asarray(kin.v(0.0)))


def graph_obstacle(case, kin) -> ParameterError | None:
    """Why the compiled march cannot run this call (a ParameterError to raise), or None: it needs a JAX-traceable
    v(t) and is reverse-mode only (forward-mode tracers need the Python engine)."""
    from ...kinematics import Function

    if isinstance(kin, Function):
        try:
            jax.eval_shape(lambda t: kin.v(t), jnp.zeros(()))
        except Exception:  # noqa: BLE001
            return ParameterError("kinematics", "a Python callable", "", "a JAX-traceable v(t) for engine 'graph'",
                                  "use a kinematics class or engine='python'")
    if any(type(x).__name__ == "JVPTracer" for x in jax.tree_util.tree_leaves((case, kin))):
        return ParameterError("engine", "graph", "", "reverse mode (jax.grad, jax.vjp) with engine 'graph'",
                              "forward mode (jax.jvp, jax.jacfwd) needs engine='python'")
    return None


def error_window(t, mu, v) -> tuple[int, int]:
    """Steps [a, b] of the step-halving error estimate: ERROR_WINDOW steps ending a little after the fastest change
    of μ (steps across v = 0, where μ itself jumps, and the first step excluded); errors propagate, so the window
    starts before the feature."""
    steps = t.size - 1
    dmu = np.where(v[:-1] * v[1:] > 0, np.abs(np.diff(mu)), 0.0)
    dmu[0] = 0.0
    m = int(np.argmax(dmu))
    a = max(0, min(m - (3 * ERROR_WINDOW) // 4, steps - ERROR_WINDOW))
    return a, min(steps, a + ERROR_WINDOW)


def richardson_estimate(d, mu, method, window, steps) -> dict:
    """The error estimate from the largest change d of μ under step halving: Richardson-scaled by 2^p/(2^p − 1)
    (p = 1 for implicit Euler, else 2), absolute and relative to max|μ|; ``window`` (t_a, t_b) s, ``steps`` in it."""
    order = 1 if method == "euler" else 2
    err = d * 2**order / (2**order - 1)
    scale = float(np.max(np.abs(mu))) or 1.0
    a_t, b_t = window
    return dict(mu_abs=err, mu_rel=err / scale, mu_halving_diff=d, window=(float(a_t), float(b_t)), order=order,
                method=f"step halving on {steps} steps around the fastest change of mu, "
                       "Richardson 2^p/(2^p-1)")
