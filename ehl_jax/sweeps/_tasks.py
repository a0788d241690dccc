"""What a sweep computes per case: a Stribeck curve, a transient on a shared time grid, or a user function.

A task is an immutable description (picklable, so Dask workers receive it) with ``outputs`` (the observables it
returns, each over the task's ``axis``), ``member()`` — the per-case JAX function ``(case, tables) -> (values,
converged)`` that a batch runs under ``jax.vmap`` (:mod:`._run` compiles it once per task and batch shape) — and
``run_one(case, tables)``, the full solver for a case alone.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Callable

import jax.numpy as jnp
import numpy as np

from ..errors import ParameterError
from ..friction import SCALARS
from ..line_contact.grid import Numerics
from ..solvers.status import RESULTS

#: observables of a Stribeck task, over speed (units as in StribeckResult)
STRIBECK_OUTPUTS = SCALARS
#: observables of a transient task, over time
#: the flat's sliding speed (m/s) and the drive's force over the load come last: they differ from ``speed`` and
#: ``mu`` only with a spring drive (``Case.drive = "spring"``)
TRANSIENT_OUTPUTS = ("speed", *SCALARS, "sliding_speed", "mu_drive")


def _stribeck_one(case, tab, speeds, num: Numerics):
    """One case's plain continuation over ``speeds`` from its dry start: the concrete ``ej.stribeck`` without its
    repairs; the observables over the speeds and whether every speed converged."""
    from ..solvers.steady import _march_padded, _start

    y0, ell0 = _start(case, tab, speeds[0], num)
    obs, _, _, st, _ = _march_padded(case, tab, speeds, y0, ell0, num)  # padded as the concrete curve is
    return {k: obs[k] for k in STRIBECK_OUTPUTS}, jnp.all(st.converged)


@dataclass(frozen=True)
class StribeckTask:
    """A steady Stribeck curve at ``speeds`` (m/s, in the order solved) on ``numerics``' grid.

    Outputs (case, speed): ``mu, mu_contact, mu_fluid, solid_load_ratio, contact_width`` (m),
    ``contact_area_ratio, min_gap, central_gap, u0`` (m). A batch runs the plain continuation of every case in one
    program; a case whose continuation does not converge there is solved alone by :func:`ehl_jax.stribeck` with
    all its repairs.
    """

    speeds: tuple
    numerics: Numerics = field(default_factory=Numerics)

    def __post_init__(self):
        s = np.atleast_1d(np.asarray(self.speeds, dtype=float))
        if s.ndim != 1 or s.size == 0 or not np.all(np.isfinite(s)):
            raise ParameterError("speeds", self.speeds, "m/s", "a non-empty 1-D array of finite speeds")
        object.__setattr__(self, "speeds", tuple(float(v) for v in s))

    kind = "stribeck"
    axis = "speed"
    outputs = STRIBECK_OUTPUTS

    @property
    def coords(self) -> np.ndarray:
        return np.asarray(self.speeds)

    def describe(self) -> dict:
        return dict(kind=self.kind, speeds=list(self.speeds), n_cells=self.numerics.n_cells)

    def key(self) -> tuple:
        """What the compiled batch program depends on (besides the shapes of the cases and tables)."""
        return ("stribeck", self.speeds, self.numerics)

    def member(self):
        """The per-case function ``(case, tables) -> (observables, converged)`` that a batch vmaps."""
        sp, num = np.asarray(self.speeds), self.numerics

        def one(case, tab):
            return _stribeck_one(case, tab, jnp.asarray(sp), num)

        return one

    def run_one(self, case, tab) -> dict:
        from ..solvers.steady import stribeck

        r = stribeck(case, np.asarray(self.speeds), numerics=self.numerics, tables=tab)
        return {k: np.asarray(getattr(r, k)) for k in STRIBECK_OUTPUTS}


@dataclass(frozen=True)
class TransientTask:
    """A transient run under ``kinematics`` (an :mod:`ehl_jax.kinematics` object or SPEC string) from the dry start
    to ``t_end`` (s), reported at ``times`` points evenly spaced on [0, t_end] (linear interpolation of the
    adaptive run: every case on one shared time grid). Outputs (case, time): ``speed`` (m/s), the Stribeck
    observables, ``sliding_speed`` (m/s) and ``mu_drive`` (the spring force over the load with a spring drive). Each case's run is the compiled march (``engine="graph"``) with at most ``max_steps`` steps.
    """

    kinematics: Any
    t_end: float
    times: int = 201
    numerics: Numerics = field(default_factory=Numerics)
    max_steps: int = 4096

    kind = "transient"
    axis = "time"
    outputs = TRANSIENT_OUTPUTS

    def __post_init__(self):
        from ..kinematics import parse_kinematics

        if isinstance(self.kinematics, str):
            object.__setattr__(self, "kinematics", parse_kinematics(self.kinematics))
        if not (np.isfinite(self.t_end) and self.t_end > 0):
            raise ParameterError("t_end", self.t_end, "s", "> 0")
        if not (isinstance(self.times, (int, np.integer)) and self.times >= 2):
            raise ParameterError("times", self.times, "", "an integer >= 2")

    @property
    def coords(self) -> np.ndarray:
        return np.linspace(0.0, float(self.t_end), int(self.times))

    def describe(self) -> dict:
        return dict(kind=self.kind, kinematics=repr(self.kinematics), t_end=float(self.t_end), times=int(self.times),
                    n_cells=self.numerics.n_cells, max_steps=int(self.max_steps))

    def key(self) -> tuple:
        import hashlib
        import pickle

        return ("transient", hashlib.sha1(pickle.dumps((self.kinematics, float(self.t_end)))).hexdigest(),
                int(self.times), self.numerics, int(self.max_steps))

    def member(self):
        """The per-case function of a batch: the compiled march (``engine="graph"``), interpolated onto the
        task's times. The kinematics and t_end are concrete inputs of the march (its time grid's nodes are found
        before it runs), so they are closed over. Each member returns its status (``throw=False``): a member that
        stops early is marked not converged and solved again on its own, with every fallback of
        :func:`~ehl_jax.transient`, while the rest of its batch is kept."""
        from ..solvers.transient import transient

        kin, t_end, num, tq, ms = self.kinematics, float(self.t_end), self.numerics, self.coords, int(self.max_steps)

        def one(case, tab):
            r = transient(case, kin, t_end, numerics=num, tables=tab, max_steps=ms, error_check=False,
                          progress=False, store_states=False, engine="graph", throw=False)
            ok = r.result == RESULTS.successful
            return {k: jnp.interp(jnp.asarray(tq), r.t, getattr(r, k)) for k in TRANSIENT_OUTPUTS}, ok

        return one

    def run_one(self, case, tab) -> dict:
        from ..solvers.transient import transient

        r = transient(case, self.kinematics, float(self.t_end), numerics=self.numerics, tables=tab,
                      error_check=False, progress=False, store_states=False)
        return {k: np.interp(self.coords, np.asarray(r.t), np.asarray(getattr(r, k))) for k in TRANSIENT_OUTPUTS}


@dataclass(frozen=True)
class FunctionTask:
    """A user function ``fn(case) -> {name: array}`` (arrays of length ``len(coords)`` over ``axis``, or scalars
    when ``coords`` is None). Run case by case in Python (wrap ``fn`` in ``jax.jit`` yourself to compile it)."""

    fn: Callable
    outputs: tuple
    axis: str | None = None
    coords: Any = None

    kind = "function"

    def __post_init__(self):
        object.__setattr__(self, "outputs", tuple(self.outputs))
        if self.coords is not None:
            object.__setattr__(self, "coords", np.asarray(self.coords, dtype=float))
            if self.axis is None:
                object.__setattr__(self, "axis", "x")

    def describe(self) -> dict:
        return dict(kind=self.kind, fn=getattr(self.fn, "__qualname__", repr(self.fn)), outputs=list(self.outputs))

    member = None

    def run_one(self, case, tab) -> dict:
        out = self.fn(case)
        missing = [k for k in self.outputs if k not in out]
        if missing:
            raise ParameterError("task outputs", missing, "", f"the function returns every name of {self.outputs}")
        return {k: np.asarray(out[k], dtype=float) for k in self.outputs}
