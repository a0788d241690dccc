"""Results of a transient run: :class:`TransientResult` (time series, snapshots, statistics) and
:class:`TransientState` (one state, for chaining runs)."""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field

import jax
import numpy as np

from ... import _config  # noqa: F401
from ..._typing import AnyArray, Float, Int
from ...line_contact.grid import Numerics
from ..status import RESULTS


# -- results --------------------------------------------------------------------------------------------------------
@dataclass
class TransientState:
    """A solver state at one time: for chaining runs (``initial=``) and for inspection."""

    t: float
    speed: float
    state: Float[AnyArray, " unknowns"]  # y = [ln π (N), p_fluid/p_ref (N), u0/h_rms]
    ell: float  # length scale of the (fixed) grid, m
    numerics: Numerics


@dataclass
class TransientResult:
    """Time series of a transient run (arrays over the time points ``t``, SI units), field snapshots, the time grid,
    Newton statistics and the time-error estimate.

    Scalars (``t`` and the rest, shape (n_t,)): ``speed, mu, mu_contact, mu_fluid, solid_load_ratio, contact_width,
    contact_area_ratio, min_gap, central_gap, u0``; ``volume`` (fluid volume per unit length Σ ū dx, m²) and
    ``boundary_outflow`` (net volume outflow through the two ends of the domain, m²/s); ``sliding_speed`` (m/s,
    the flat's speed v: ``speed`` itself with prescribed kinematics, a state of the run with ``Case.drive =
    "spring"``, where ``speed`` is the drive's) and ``mu_drive`` (the force that drives the flat over the load,
    signed with the drive direction: k s/w of the spring, what an instrumented arm measures; with prescribed
    kinematics the friction force over the load, sgn(v)·μ). ``iterations`` (Newton
    iterations of the step ending at each point; 0 at t = 0), ``residual`` (max-norm of the final scaled
    residual), ``theta`` (θ of the step ending at each point; NaN for BDF2 steps and at t = 0), ``substeps``
    (1, or the repair sub-step count of the planned step). ``snapshots``: dict with ``t`` (k,), ``x`` (N,) and the
    fields ``gap, p_fluid, p_cont, shear_stress, contact_area`` (k, N). ``states`` (n_t, 2N+1) solver states.
    ``error_estimate``: dict (``mu_abs``, ``mu_rel``, ``window``, ``order``, ``method``), or None.
    ``fallback_time`` (s): the time from which a Crank–Nicolson run (engine "graph") went on with BDF2 because a
    step would not converge even with implicit-Euler sub-steps (a :class:`~ehl_jax.ConvergenceWarning` says so;
    0 when the whole run was repeated with BDF2); NaN when the run kept its method. ``result`` (:class:`~ehl_jax.RESULTS`): ``successful``, or, for a run with
    ``throw=False`` that stopped early, ``step_failed`` or ``max_steps_reached`` (the arrays then end at the last
    accepted step, ``message`` says where and why and ``failure`` is the error that was not raised).
    """

    t: Float[AnyArray, " times"]
    speed: Float[AnyArray, " times"]
    mu: Float[AnyArray, " times"]
    mu_contact: Float[AnyArray, " times"]
    mu_fluid: Float[AnyArray, " times"]
    solid_load_ratio: Float[AnyArray, " times"]
    contact_width: Float[AnyArray, " times"]
    contact_area_ratio: Float[AnyArray, " times"]
    min_gap: Float[AnyArray, " times"]
    central_gap: Float[AnyArray, " times"]
    u0: Float[AnyArray, " times"]
    volume: Float[AnyArray, " times"]
    boundary_outflow: Float[AnyArray, " times"]
    sliding_speed: Float[AnyArray, " times"]
    mu_drive: Float[AnyArray, " times"]
    iterations: Int[AnyArray, " times"]
    residual: Float[AnyArray, " times"]
    theta: Float[AnyArray, " times"]
    substeps: Int[AnyArray, " times"]
    snapshots: dict
    states: Float[AnyArray, "times unknowns"] | None = field(repr=False, default=None)
    error_estimate: dict | None = None
    method: str = "cn"
    ell: float = 0.0
    numerics: Numerics = field(repr=False, default=None)
    kinematics: object = field(repr=False, default=None)
    case: object = field(repr=False, default=None)
    wall_time: float = 0.0
    repaired_steps: int = 0  # python engine: planned steps repaired by sub-steps; graph: failed Newton attempts
    rejected_chunks: int = 0  # python engine: chunks re-run from a rejected step; graph: rejected step attempts
    timings: dict = field(default_factory=dict)  # wall seconds of the phases: initial, march, assemble, error_check
    steps_run: int = 0  # steps solved in all (including rejected and re-run ones and repairs)
    # points of the run in the arrays (all of them outside jax.jit; see ``transient``)
    n_points: Int[AnyArray, ""] | int | None = None
    # s: where a Crank–Nicolson run went on with BDF2 (NaN: it did not)
    fallback_time: Float[AnyArray, ""] | float = float("nan")
    result: object = field(default_factory=lambda: RESULTS.successful)  # RESULTS: why the run stopped
    message: str = ""  # "" for a successful run, else what stopped it
    failure: object = field(repr=False, default=None)  # the error a run with throw=False did not raise

    @property
    def successful(self) -> bool:
        """Whether the run reached t_end (outside ``jax.jit``; inside, compare ``result`` with RESULTS)."""
        return bool(self.result == RESULTS.successful)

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


# results pass through jax.jit / jax.vmap (engine "graph"): every field is a child except the static method,
# numerics and message, and the host-only failure
_META = ("method", "numerics", "message")
_HOST = ("failure",)  # host-only (an exception object): not a pytree child; None after a pytree round trip
_CHILDREN = tuple(f.name for f in dataclasses.fields(TransientResult) if f.name not in _META + _HOST)


def _flatten(r):
    return tuple(getattr(r, k) for k in _CHILDREN), tuple(getattr(r, k) for k in _META)


def _unflatten(meta, children):
    r = object.__new__(TransientResult)
    for k, v in zip(_CHILDREN, children):
        object.__setattr__(r, k, v)
    for k, v in zip(_META, meta):
        object.__setattr__(r, k, v)
    for k in _HOST:
        object.__setattr__(r, k, None)
    return r


jax.tree_util.register_pytree_node(TransientResult, _flatten, _unflatten)
