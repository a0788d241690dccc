"""Transient mixed lubrication (seed §2.1 with ∂ū/∂t, §3.2–§3.4; spec §2.3, §9.3).

Two engines run the same θ-scheme (``engine=`` of :func:`transient`): ``"graph"`` (default) marches the whole run
in one compiled ``lax.while_loop`` with in-graph step control (:mod:`._compiled`; it runs under ``jax.jit`` and
``jax.vmap``); ``"python"`` runs the planned time grid in jitted ``lax.scan`` chunks with rejection and repair in
Python (:mod:`._driver`; forward-mode derivatives and untraceable v(t)). The time grid, adaptivity, repair and
error estimate below are described for the Python engine; the compiled engine applies the same limits and
thresholds step by step (see :mod:`._compiled` and docs/design_decisions.md, "Transient engines").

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
threads spin (a small LU takes a hundred times longer), so :func:`transient` runs with one BLAS thread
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

from .._blas import single_thread_blas
from ._driver import ENGINES, transient
from ._grid import (
    GROWTH,
    METHODS,
    film_estimate,
    refine_grid,
    speeds_at,
    squeeze_time,
    time_grid,
)
from ._results import TransientResult, TransientState

__all__ = [
    "ENGINES",
    "GROWTH",
    "METHODS",
    "TransientResult",
    "TransientState",
    "film_estimate",
    "refine_grid",
    "single_thread_blas",
    "speeds_at",
    "squeeze_time",
    "time_grid",
    "transient",
]
