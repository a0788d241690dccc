"""Gradient-based design: choose numeric case fields within bounds to minimise a friction metric subject to
constraints on the steady state at given speeds.

Example (the seal-design notebook)::

    import numpy as np, ehl_jax as ej
    res = ej.optimize_design(
        ej.Case.preset("default").replace(radius=2e-3, h_rms=0.5e-6),
        speeds=np.geomspace(1e-4, 1.0, 20),                     # the operating range
        params=("radius", "h_rms"),
        bounds={"radius": (1e-3, 8e-3), "h_rms": (0.3e-6, 3e-6)},
        constraints=[ej.Constraint("min_gap", speed=1.0, op=">=", limit=25e-6)],  # a film at full speed
    )
    print(res.summary())

Objective (``objective=``): ``"peak_mu"`` — a smooth maximum of μ over the speeds, (Σ μᵢᵏ)^{1/k} with k =
``sharpness`` (32: within 10 % of the true peak for 20 speeds, and differentiable where the peak jumps between
speeds), so it captures the boundary plateau and the mixed-regime peak alike; ``"mean_mu"`` — the mean of μ over the
(log-spaced) speeds; ``"breakloose"`` — the smooth peak of μ(t) of a ramp start-up from rest, sampled at uniform
times (a plain transient run and one forward-mode differentiated run per evaluation; needs ``ramp=``); or any
JAX-traceable callable of the dict of steady observables over the speeds (:data:`ehl_jax.fitting.model.OUTPUTS`,
each an array over ``speeds``).

Constraints: :class:`Constraint` (quantity at a speed, ``">="`` or ``"<="`` a limit) — imposed exactly by SLSQP
(``method="slsqp"``, the default) or as a quadratic penalty with L-BFGS-B (``method="penalty"``). Design variables
are ln(value) inside the bounds; gradients come from the same forward-mode implicit differentiation as the fit.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

import jax
import jax.numpy as jnp
import numpy as np

from .. import _config  # noqa: F401
from ..case import FIELDS
from ..errors import ConvergenceError, ParameterError
from ..line_contact.grid import Numerics
from ._optimizers import _progress
from .model import LINEAR_FIELDS, OUTPUTS, _table, check_params, stribeck_jvp

__all__ = ["Constraint", "DesignResult", "describe_objective", "optimize_design", "regime", "smooth_peak"]


@dataclass(frozen=True)
class Constraint:
    """``quantity`` (one of :data:`~ehl_jax.fitting.model.OUTPUTS`, e.g. "min_gap" in m) at sliding ``speed`` (m/s)
    must be ``op`` (">=" or "<=") ``limit`` (SI)."""

    quantity: str
    speed: float
    op: str
    limit: float

    def __post_init__(self):
        if self.quantity not in OUTPUTS:
            raise ParameterError("Constraint.quantity", self.quantity, "", f"one of {', '.join(OUTPUTS)}")
        if self.op not in (">=", "<="):
            raise ParameterError("Constraint.op", self.op, "", "'>=' or '<='")
        if not (math.isfinite(self.speed) and self.speed > 0):
            raise ParameterError("Constraint.speed", self.speed, "m/s", "> 0")
        if not (math.isfinite(self.limit) and self.limit > 0):
            raise ParameterError("Constraint.limit", self.limit, "", "> 0 (constraints are imposed on a log scale)")

    def margin(self, value: float) -> float:
        """ln(value/limit) for ">=", ln(limit/value) for "<=": ≥ 0 when satisfied."""
        v = max(float(value), 1e-300)
        return math.log(v / self.limit) if self.op == ">=" else math.log(self.limit / v)

    def describe(self) -> str:
        return f"{self.quantity}(v = {self.speed:g} m/s) {self.op} {self.limit:g}"


def smooth_peak(mu, sharpness: float = 32.0):
    """(Σ μᵢᵏ)^{1/k}, computed stably: a differentiable upper bound of max μ (≤ n^{1/k}·max)."""
    mu = jnp.abs(jnp.asarray(mu))
    m = jax.lax.stop_gradient(jnp.max(mu))
    return m * jnp.sum((mu / m) ** sharpness) ** (1.0 / sharpness)


#: regimes by the share of the load the asperities carry (solid load ratio): ≥ BOUNDARY boundary, ≤ FULL_FILM full
#: film, between them mixed
BOUNDARY, FULL_FILM = 0.9, 0.05


def regime(solid_load_ratio: float) -> str:
    """The lubrication regime of a steady state from its solid load ratio (see :data:`BOUNDARY`, :data:`FULL_FILM`)."""
    s = float(solid_load_ratio)
    return "boundary" if s >= BOUNDARY else ("full film" if s <= FULL_FILM else "mixed")


#: a constraint is reported as active when its log margin |ln(value/limit)| is below this
ACTIVE = 1e-3


@dataclass
class DesignResult:
    """Outcome of :func:`optimize_design`. ``values``/``initial``: dicts name → SI value; ``objective`` and
    ``objective_initial`` (what they measure: ``objective_description``); ``peak_mu``/``peak_mu_initial``: the true
    max of μ over the speeds; ``constraints``/``constraints_initial``: list of dicts (constraint, value, limit,
    margin, satisfied, active); ``curves``/``curves_initial``: the steady observables over ``speeds``;
    ``history``: objective of each accepted evaluation; ``case``/``start_case``: the designed and the starting Case;
    ``extra``: for ``objective="breakloose"``, the true max |μ(t)| of the start-up (``breakloose_peak``,
    ``breakloose_peak_initial``). :meth:`peak` says where the peak of μ sits (speed, regime)."""

    params: tuple
    values: dict
    initial: dict
    objective: float
    objective_initial: float
    peak_mu: float
    peak_mu_initial: float
    constraints: list
    constraints_initial: list
    speeds: np.ndarray
    curves: dict
    curves_initial: dict
    history: list
    case: object
    success: bool
    message: str
    iterations: int
    evaluations: int
    method: str
    seconds: float
    extra: dict = field(default_factory=dict)
    objective_description: str = ""
    bounds: dict = field(default_factory=dict)
    start_case: object = None

    @property
    def feasible(self) -> bool:
        """Every constraint holds at the design."""
        return all(c["satisfied"] for c in self.constraints)

    @property
    def feasible_initial(self) -> bool:
        """Every constraint holds at the start."""
        return all(c["satisfied"] for c in self.constraints_initial)

    @property
    def active_constraints(self) -> list[str]:
        """The constraints that hold with equality at the design (they limit it)."""
        return [c["constraint"] for c in self.constraints if c["active"]]

    def peak(self, initial: bool = False) -> dict:
        """Where max μ over the speeds sits: {"mu", "speed", "regime", "edge"} (edge: "lowest speed", "highest speed"
        or "" when the peak is inside the range)."""
        cv = self.curves_initial if initial else self.curves
        mu = np.asarray(cv["mu"], dtype=float)
        i = int(np.argmax(mu))
        edge = "lowest speed" if i == 0 else ("highest speed" if i == mu.size - 1 else "")
        return {"mu": float(mu[i]), "speed": float(self.speeds[i]),
                "regime": regime(np.asarray(cv["solid_load_ratio"])[i]), "edge": edge}

    def _bounded(self) -> list[str]:
        out = []
        for k in self.params:
            lo, hi = self.bounds.get(k, (None, None))
            v = self.values[k]
            if lo is not None and abs(math.log(v / lo)) < ACTIVE:
                out.append(f"{k} at its lower bound")
            elif hi is not None and abs(math.log(hi / v)) < ACTIVE:
                out.append(f"{k} at its upper bound")
        return out

    def summary(self) -> str:
        def where(p):
            at = f" (at the {p['edge']} of the range)" if p["edge"] else ""
            return f"{p['mu']:.4f} at v = {p['speed']:.3g} m/s, {p['regime']}{at}"

        def feas(ok):
            return "feasible" if ok else "INFEASIBLE"

        p0, p1 = self.peak(initial=True), self.peak()
        lines = [f"design ({self.method}): {self.message}; {self.iterations} iterations, {self.evaluations} "
                 f"evaluations, {self.seconds:.1f} s",
                 f"  objective: {self.objective_description or 'user function'}",
                 f"  objective {self.objective_initial:.5g} -> {self.objective:.5g}",
                 f"  peak mu: start {where(p0)}",
                 f"           design {where(p1)}"]
        if "breakloose_peak" in self.extra:
            lines.append(f"  breakloose peak mu of the start-up {self.extra['breakloose_peak_initial']:.4f} -> "
                         f"{self.extra['breakloose_peak']:.4f}")
        for k in self.params:
            lo, hi = self.bounds.get(k, (float("nan"), float("nan")))
            lines.append(f"  {k:>15s}: {self.initial[k]:.5g} -> {self.values[k]:.5g} {FIELDS[k][0]}   "
                         f"[bounds {lo:.3g} ... {hi:.3g}]")
        if self.constraints:
            lines.append(f"  start {feas(self.feasible_initial)}, design {feas(self.feasible)}")
        for c0, c in zip(self.constraints_initial, self.constraints):
            state = "active" if c["active"] else ("satisfied" if c["satisfied"] else "VIOLATED")
            lines.append(f"  {c['constraint']}: {c0['value']:.4g} ({'ok' if c0['satisfied'] else 'violated'}) -> "
                         f"{c['value']:.4g} ({state})")
        limits = [f"constraint {a}" for a in self.active_constraints] + self._bounded()
        lines.append("  limited by: " + (", ".join(limits) if limits else "nothing (an interior optimum)"))
        return "\n".join(lines)

    def __repr__(self) -> str:
        vals = ", ".join(f"{k}={self.values[k]:.5g}" for k in self.params)
        return (f"DesignResult({vals}; objective {self.objective_initial:.4g} -> {self.objective:.4g}, peak mu "
                f"{self.peak_mu_initial:.4g} -> {self.peak_mu:.4g}, {'feasible' if self.feasible else 'INFEASIBLE'}; "
                ".summary() for the report)")

    def to_dict(self) -> dict:
        return {
            "params": list(self.params), "values": self.values, "initial": self.initial,
            "objective": self.objective, "objective_initial": self.objective_initial,
            "objective_description": self.objective_description, "peak_mu": self.peak_mu,
            "peak_mu_initial": self.peak_mu_initial, "peak": self.peak(), "peak_initial": self.peak(initial=True),
            "feasible": self.feasible, "feasible_initial": self.feasible_initial,
            "active_constraints": self.active_constraints, "bounds": {k: list(v) for k, v in self.bounds.items()},
            "constraints": self.constraints,
            "constraints_initial": self.constraints_initial, "speeds_m_s": self.speeds.tolist(),
            "curves": {k: np.asarray(v).tolist() for k, v in self.curves.items()},
            "curves_initial": {k: np.asarray(v).tolist() for k, v in self.curves_initial.items()},
            "history": self.history, "success": self.success, "message": self.message,
            "iterations": self.iterations, "evaluations": self.evaluations, "method": self.method,
            "seconds": self.seconds, **self.extra,
        }


def describe_objective(objective, sharpness: float, n: int, ramp=None) -> str:
    """What an objective measures, in words (for reports)."""
    if objective == "peak_mu":
        return (f"smooth maximum of mu over the {n} speeds, (sum mu_i^k)^(1/k) with k = {sharpness:g}: an upper bound "
                f"of max mu, at most {n ** (1.0 / sharpness):.3f} x max mu")
    if objective == "mean_mu":
        return f"mean of mu over the {n} speeds"
    if objective == "breakloose":
        kin = ramp.get("kinematics") if isinstance(ramp, dict) else None
        what = f" ({kin.describe()}, t_end = {float(ramp['t_end']):g} s)" if kin is not None else ""
        return (f"smooth maximum (k = {sharpness:g}) of mu(t) of a start-up from rest{what}, sampled at "
                f"{BREAKLOOSE_SAMPLES + 1} uniform times")
    return f"user function {getattr(objective, '__name__', 'objective')} of the steady observables"


def _objective_fn(objective, sharpness) -> Callable:
    if callable(objective):
        return objective
    if objective == "peak_mu":
        return lambda o: smooth_peak(o["mu"], sharpness)
    if objective == "mean_mu":
        return lambda o: jnp.mean(o["mu"])
    raise ParameterError("objective", objective, "", "'peak_mu', 'mean_mu', 'breakloose' or a callable")


def optimize_design(case, speeds, params: Sequence[str] = ("radius", "h_rms"), *, bounds: dict,
                    constraints: Sequence[Constraint] = (), objective="peak_mu", sharpness: float = 32.0,
                    numerics: Numerics | None = None, tables=None, method: str = "slsqp", max_iter: int = 30,
                    penalty: float = 100.0, ramp=None, progress: bool = True) -> DesignResult:
    """Minimise ``objective`` over the named fields of ``case`` within ``bounds`` ({name: (lo, hi)}, SI, required
    for every param) subject to ``constraints``; steady states over ``speeds`` (m/s, > 0) plus every constraint
    speed. See the module docstring. ``ramp``: for ``objective="breakloose"``, a dict with the kinematics
    (``kinematics``) and ``t_end`` of a start-up from rest, run by :func:`ehl_jax.transient`. Returns a
    :class:`DesignResult`.
    """
    from scipy.optimize import minimize

    t_start = time.perf_counter()
    params = check_params(params)
    for k in params:
        if k in LINEAR_FIELDS:
            raise ParameterError("params", k, "", "positive fields (designed on a log scale)")
        if k not in bounds:
            raise ParameterError(f"bounds[{k}]", None, FIELDS[k][0], "(lo, hi) with 0 < lo < hi")
    lo = np.array([math.log(float(bounds[k][0])) for k in params])
    hi = np.array([math.log(float(bounds[k][1])) for k in params])
    if np.any(~(lo < hi)):
        raise ParameterError("bounds", bounds, "", "0 < lo < hi for every param")
    if method not in ("slsqp", "penalty"):
        raise ParameterError("method", method, "", "'slsqp' or 'penalty'")
    constraints = list(constraints)
    speeds = np.asarray(speeds, dtype=float)
    if speeds.ndim != 1 or speeds.size < 1 or np.any(speeds <= 0):
        raise ParameterError("speeds", speeds, "m/s", "a 1-D array of speeds > 0")
    all_speeds = np.concatenate([speeds, [c.speed for c in constraints]])
    num = numerics or Numerics()
    tab = _table(case, tables)
    breakloose = objective == "breakloose"
    obj_fn = None if breakloose else _objective_fn(objective, sharpness)
    if breakloose and ramp is None:
        raise ParameterError("ramp", None, "", "a dict(kinematics=..., t_end=...) for objective='breakloose'")
    n = speeds.size

    cache: dict = {}
    n_eval = [0]
    bar = _progress(None, progress, "design")
    history: list[float] = []

    def to_case(z):
        return case.replace(**{k: float(np.exp(z[j])) for j, k in enumerate(params)})

    def evaluate(z):
        key = tuple(np.round(z, 14))
        if key in cache:
            return cache[key]
        n_eval[0] += 1
        c = to_case(z)
        try:
            vals, ders = stribeck_jvp(c, all_speeds, params, num, tab)
            peak_t = None
            if breakloose:
                f, g, peak_t = _breakloose(c, params, num, tab, ramp, sharpness)
            else:
                o = {k: jnp.asarray(vals[k][:n]) for k in OUTPUTS}
                f, go = jax.value_and_grad(obj_fn)(o)
                f = float(f)
                g = sum(np.asarray(ders[k][:, :n]) @ np.asarray(go[k]) for k in OUTPUTS)
            cons = []
            for i, con in enumerate(constraints):
                q = float(vals[con.quantity][n + i])
                dq = np.asarray(ders[con.quantity][:, n + i])
                sgn = 1.0 if con.op == ">=" else -1.0
                cons.append((con.margin(q), sgn * dq / max(q, 1e-300), q))
            out = (f, np.asarray(g, dtype=float), cons, {k: v[:n] for k, v in vals.items()}, peak_t)
        except ConvergenceError:
            out = None
        cache[key] = out
        bar.update(1)
        if out is not None:
            bar.set_postfix_str(f"objective {out[0]:.4g}")
        return out

    z0 = np.array([math.log(float(getattr(case, k))) for k in params])
    if np.any(z0 < lo - 1e-12) or np.any(z0 > hi + 1e-12):
        raise ParameterError("start", {k: float(getattr(case, k)) for k in params}, "", "within the bounds")
    first = evaluate(z0)
    if first is None:
        raise ConvergenceError("optimize_design: the model does not converge at the start values")
    f0 = first[0]
    scale = 1.0 / f0 if f0 > 0 else 1.0
    bad = 10.0  # objective value (scaled) returned where a solve fails: the line search backs off

    def fun(z):
        out = evaluate(z)
        if out is None:
            return bad, np.zeros_like(z)
        return out[0] * scale, out[1] * scale

    def con_fun(i):
        def c(z):
            out = evaluate(z)
            return -1.0 if out is None else out[2][i][0]

        def cj(z):
            out = evaluate(z)
            return np.zeros_like(z) if out is None else out[2][i][1]

        return c, cj

    def callback(zk, *a):
        out = evaluate(zk)
        if out is not None:
            history.append(out[0])

    history.append(f0)
    box = list(zip(lo, hi))
    try:
        if method == "slsqp":
            cons = []
            for i in range(len(constraints)):
                c, cj = con_fun(i)
                cons.append({"type": "ineq", "fun": c, "jac": cj})
            res = minimize(fun, z0, jac=True, method="SLSQP", bounds=box, constraints=cons, callback=callback,
                           options={"maxiter": max_iter, "ftol": 1e-6})
        else:
            def pen(z):
                f, g = fun(z)
                out = evaluate(z)
                if out is None:
                    return f, g
                for m, dm, _ in out[2]:
                    if m < 0:
                        f += penalty * m * m
                        g = g + 2.0 * penalty * m * dm
                return f, g

            res = minimize(pen, z0, jac=True, method="L-BFGS-B", bounds=box, callback=callback,
                           options={"maxiter": max_iter})
    finally:
        bar.close()
    z = np.clip(res.x, lo, hi)
    final = evaluate(z)
    if final is None:
        raise ConvergenceError("optimize_design: the model does not converge at the final design")

    def con_report(out):
        return [{"constraint": con.describe(), "quantity": con.quantity, "speed": con.speed, "op": con.op,
                 "value": q, "limit": con.limit, "margin": m,
                 "satisfied": bool(m >= -1e-6), "active": bool(abs(m) < ACTIVE)}
                for con, (m, _, q) in zip(constraints, out[2])]

    designed = to_case(z)
    return DesignResult(
        params=params, values={k: float(getattr(designed, k)) for k in params},
        initial={k: float(getattr(case, k)) for k in params}, objective=float(final[0]), objective_initial=f0,
        peak_mu=float(np.max(final[3]["mu"])), peak_mu_initial=float(np.max(first[3]["mu"])),
        constraints=con_report(final), constraints_initial=con_report(first), speeds=speeds,
        curves={k: np.asarray(v) for k, v in final[3].items()},
        curves_initial={k: np.asarray(v) for k, v in first[3].items()}, history=history, case=designed,
        success=bool(res.success), message=str(res.message), iterations=int(getattr(res, "nit", 0)),
        evaluations=n_eval[0], method=method, seconds=time.perf_counter() - t_start,
        extra=({"breakloose_peak": final[4], "breakloose_peak_initial": first[4]} if breakloose else {}),
        objective_description=describe_objective(objective, sharpness, n, ramp),
        bounds={k: (float(bounds[k][0]), float(bounds[k][1])) for k in params}, start_case=case,
    )


#: μ(t) of the breakloose objective is sampled at this many uniform times (linear interpolation of the run): the
#: smooth peak then does not depend on how many nodes the adaptive time grid of each evaluation has, nor on where
#: it clusters them
BREAKLOOSE_SAMPLES = 400


def _breakloose(case, params, num, tab, ramp, sharpness):
    """Smooth peak of μ(t) of a start-up from rest (sampled at :data:`BREAKLOOSE_SAMPLES` + 1 uniform times), its
    gradient (d/d ln field) and the true max |μ| of the run: a plain (adaptive) run of :func:`ehl_jax.transient`
    fixes the time grid and length scale, then one forward-mode run (``jax.jvp``, a tangent per parameter)
    differentiates every implicitly solved step on that grid."""
    import ehl_jax

    kin, t_end = ramp["kinematics"], float(ramp["t_end"])
    opts = {k: v for k, v in ramp.items() if k not in ("kinematics", "t_end")}
    r0 = ehl_jax.transient(case, kin, t_end, numerics=num, tables=tab, error_check=False, progress=False, **opts)
    tg, ell = np.asarray(r0.time_grid), float(r0.ell)
    opts.pop("adapt", None)
    base = jnp.asarray([float(getattr(case, k)) for k in params])
    ts = jnp.linspace(0.0, t_end, BREAKLOOSE_SAMPLES + 1)

    def f(x):
        c = case.replace(**{k: x[j] for j, k in enumerate(params)})
        r = ehl_jax.transient(c, kin, t_end, numerics=num, tables=tab, time_grid=tg, length_scale=ell,
                              error_check=False, progress=False, **opts)
        return smooth_peak(jnp.interp(ts, jnp.asarray(r.t), jnp.asarray(r.mu)), sharpness)

    # all tangents (d/d ln field) in one differentiated run; the primal is not batched
    v, g = jax.vmap(lambda t: jax.jvp(f, (base,), (t,)), out_axes=(None, 0))(base * jnp.eye(len(params)))
    return float(v), np.asarray(g, dtype=float), float(np.max(np.abs(np.asarray(r0.mu))))
