"""``ehl_jax.fit``: least-squares fitting of case parameters to measured friction, by Levenberg–Marquardt on the
residual Jacobian (forward mode through the implicit-differentiated Newton solves) or by an optax optimiser.

Parametrisation. Every positive field is fitted as z = ln(value) (positivity for free; steps are relative);
``poisson_ratio`` is fitted as itself. Bounds are boxes in the same coordinates (steps are clipped onto them).

Residuals. For data set d with weight w_d and points i: r = √w_d (μ_model − μ_data)/s_i with s_i the data's
``sigma`` if it has one, else |μ_data| (relative misfit; ``error="absolute"``: s_i = 1). The loss is Σr².

Standard errors. At the optimum, cov(z) = s² (JᵀJ)⁻¹ with J = ∂r/∂z and s² = Σr²/(m − p) (m residuals, p
parameters); the standard error of a log-parameter is value·σ_z (first order). They assume the scaled residuals are
independent with a common variance — true when the weights are inverse variance ratios.

Cost. One LM iteration evaluates the model and its Jacobian together: a Stribeck data set is one jitted
continuation over its speeds (the data speeds plus a short lead-in from the boundary regime) carrying p forward
tangents; every Newton solve is differentiated by the implicit function theorem, so a Jacobian costs about one
extra linear solve per speed and tangent (the model: :mod:`ehl_jax.fitting.model`; the optimisers:
:mod:`ehl_jax.fitting._optimizers`).
"""

from __future__ import annotations

import dataclasses
import math
import time
from collections.abc import Sequence

import numpy as np

from .. import _config  # noqa: F401
from ..case import FIELDS
from ..errors import ConvergenceError, InputFileError, ParameterError
from ..line_contact.grid import Numerics
from ._optimizers import _progress, as_optimizer
from .data import RigData, TimeSeriesData, load_rig_data
from .model import (
    DEFAULT_BOUNDS,
    DIFF_FIELDS,
    LINEAR_FIELDS,
    REL_FLOOR,
    _anonymous,
    _table,
    _TransientModel,
    check_params,
    model_stribeck,
    stribeck_jvp,
    stribeck_path,
    timeseries_jvp,
)
from .result import FitResult, FitWarning, issue, verdicts

__all__ = ["DIFF_FIELDS", "FitResult", "FitWarning", "fit", "model_stribeck", "stribeck_jvp", "stribeck_path", "timeseries_jvp"]

# -- data handling --------------------------------------------------------------------------------------------
def _datasets(data, weights) -> list[RigData]:
    if isinstance(data, (RigData, str)) or hasattr(data, "__fspath__"):
        data = [data]
    out = []
    for d in data:
        if isinstance(d, RigData):
            out.append(d)
        elif isinstance(d, str) or hasattr(d, "__fspath__"):
            out.append(load_rig_data(d))
        else:
            raise InputFileError(f"fit data: expected a RigData or a CSV path, got {type(d).__name__}")
    if weights is not None:
        w = list(np.atleast_1d(np.asarray(weights, dtype=float)))
        if len(w) != len(out):
            raise ParameterError("weights", weights, "", f"one weight per data set ({len(out)})")
        out = [d.with_weight(x) for d, x in zip(out, w)]
    return out


def _scale(d: RigData, error: str) -> np.ndarray:
    if error == "auto":
        error = "sigma" if d.sigma is not None else "relative"
    if error == "sigma":
        if d.sigma is None:
            raise ParameterError("error", "sigma", "", "'relative', 'absolute' or 'auto'",
                                 f"data set {d.name!r} has no sigma column")
        return d.sigma
    if error == "relative":
        s = np.maximum(np.abs(d.mu), REL_FLOOR * np.max(np.abs(d.mu)))
        if np.any(s == 0):
            raise ParameterError("error", "relative", "", "'absolute' or 'sigma'", f"data set {d.name!r} has μ ≡ 0")
        return s
    if error == "absolute":
        return np.ones_like(d.mu)
    raise ParameterError("error", error, "", "'auto', 'relative', 'absolute' or 'sigma'")


# -- the fit --------------------------------------------------------------------------------------------------
class _Problem:
    """Residuals r(z) and Jacobian ∂r/∂z of all data sets at fit coordinates z."""

    def __init__(self, case, datasets, params, numerics, tables, error, transient_options):
        self.case, self.datasets, self.params, self.error = case, datasets, params, error
        self.num, self.tab, self.topts = numerics, tables, transient_options
        self.scales = [_scale(d, error) for d in datasets]
        self.transient = {i: _TransientModel(d, numerics, tables, transient_options)
                          for i, d in enumerate(datasets) if isinstance(d, TimeSeriesData)}
        self.sqrt_w = [math.sqrt(d.weight) for d in datasets]
        self.evaluations = 0

    def to_case(self, z):
        vals = {k: float(z[j]) if k in LINEAR_FIELDS else float(np.exp(z[j])) for j, k in enumerate(self.params)}
        return self.case.replace(**vals)

    def __call__(self, z):
        """(r, J, model per data set) or None if a solve fails at z."""
        self.evaluations += 1
        try:
            c = self.to_case(z)
        except ParameterError:
            return None
        rs, Js, ms = [], [], []
        for i, (d, s, w) in enumerate(zip(self.datasets, self.scales, self.sqrt_w)):
            try:
                if i in self.transient:
                    m, dm = self.transient[i](c, self.params)
                else:
                    vals, ders = stribeck_jvp(c, d.speed, self.params, self.num, self.tab)
                    m, dm = vals["mu"], ders["mu"]
            except ConvergenceError:
                return None
            if not (np.all(np.isfinite(m)) and np.all(np.isfinite(dm))):
                return None
            rs.append(w * (m - d.mu) / s)
            Js.append((w * dm / s).T)
            ms.append(m)
        return np.concatenate(rs), np.concatenate(Js, axis=0), ms


def _bounds(case, params, bounds) -> tuple[np.ndarray, np.ndarray]:
    bounds = dict(bounds or {})
    unknown = set(bounds) - set(params)
    if unknown:
        raise ParameterError("bounds", sorted(unknown)[0], "", f"bounds only for fitted params {params}")
    lo, hi = np.empty(len(params)), np.empty(len(params))
    for j, k in enumerate(params):
        v = float(getattr(case, k))
        if k not in LINEAR_FIELDS and not v > 0:
            raise ParameterError(k, v, FIELDS[k][0], "> 0 as a start value (positive fields are fitted as ln value)")
        if k in LINEAR_FIELDS:
            a, b = bounds.get(k, (-0.999, 0.5))
        else:
            a, b = bounds.get(k, DEFAULT_BOUNDS.get(k, (v / 1e3, v * 1e3)))
        a, b = float(a), float(b)
        if not (a < b) or (k not in LINEAR_FIELDS and a <= 0):
            raise ParameterError(f"bounds[{k}]", (a, b), FIELDS[k][0], "lo < hi" + ("" if k in LINEAR_FIELDS else
                                                                                      ", lo > 0"))
        if not (a <= v <= b):
            raise ParameterError(k, v, FIELDS[k][0], f"within its bounds [{a:g}, {b:g}] (the start value)")
        lo[j], hi[j] = (a, b) if k in LINEAR_FIELDS else (math.log(a), math.log(b))
    return lo, hi


def fit(case, data, params: Sequence[str] = ("tau_contact", "h_rms"), *, bounds: dict | None = None,
        weights: Sequence[float] | None = None, numerics: Numerics | None = None, tables=None,
        error: str = "auto", method="lm", max_iter: int | None = None, xtol: float = 1e-6,
        ftol: float = 1e-9, optimizer=None, progress: bool = True, transient_options: dict | None = None,
        grid_check: bool | int = True, log=None) -> FitResult:
    """Fit the named numeric fields of ``case`` to measured friction.

    ``data``: a :class:`~ehl_jax.fitting.data.RigData` (Stribeck table or time series), a CSV path, or a list of
    them (fitted jointly). ``params``: fields to fit (any of :data:`DIFF_FIELDS`; the start values are the case's).
    ``bounds``: {name: (lo, hi)} in SI units (default: start/1000 … start·1000; poisson_ratio (−0.999, 0.5)).
    ``weights``: one per data set (overrides each data set's ``weight``). ``error``: "auto" (the data's sigma if
    it has one, else relative), "relative", "absolute" or "sigma". ``method``: an optimiser object,
    :class:`~ehl_jax.fitting.LevenbergMarquardt` or :class:`~ehl_jax.fitting.OptaxDescent` (its own ``max_iter``,
    ``xtol``, ``ftol`` and optax ``optimizer`` apply), or a shorthand: "lm" (Levenberg–Marquardt, default;
    ``max_iter`` 40) or "optax" (``optimizer``, default ``optax.adam(0.05)``, on the loss; ``max_iter`` 300),
    configured by this function's ``max_iter``, ``xtol``, ``ftol`` and ``optimizer``. Stops when the step in the fit
    coordinates is below ``xtol`` or the relative loss decrease below ``ftol``. ``progress``: a tqdm progress bar. Returns a :class:`FitResult`.

    Time series (ramp start-ups) need :func:`ehl_jax.transient`; ``transient_options`` are passed to it.

    ``grid_check``: estimate the grid error of the fitted values by repeating the fit (Gauss–Newton steps from the
    optimum) on twice the cells (an int: on that many cells; False: skip). The fit then reports it next to the
    statistical error and warns (:class:`FitWarning`) when it dominates, when the fit is poor (residual std above
    :data:`~ehl_jax.fitting.result.POOR_FIT`), at a bound, or not converged; ``FitResult.warnings`` lists them.
    ``log``: a function receiving one-line messages at each phase (start evaluation, iterations, grid check) with
    their times, the XLA compile time apart (the command line passes its progress printer).
    """
    t_start = time.perf_counter()
    params = check_params(params)
    datasets = _datasets(data, weights)
    num = numerics or Numerics()
    tab = _table(case, tables)
    opt = as_optimizer(method, max_iter, xtol, ftol, optimizer)
    max_iter = opt.max_iter
    lo, hi = _bounds(case, params, bounds)
    prob = _Problem(_anonymous(case), datasets, params, num, tab, error, transient_options)
    z0 = np.array([float(getattr(case, k)) if k in LINEAR_FIELDS else math.log(float(getattr(case, k)))
                   for k in params])
    from .._compile_clock import Stopwatch

    say = log or (lambda msg: None)
    say(f"evaluating the model at the start values ({sum(len(d) for d in datasets)} points, {num.n_cells} cells) ...")
    with Stopwatch("start evaluation", live=None if log is not None else False) as sw:
        first = prob(z0)
    say(f"  start evaluation {sw.split()}")
    if first is None:
        raise ConvergenceError("fit: the model does not converge at the start values "
                               + ", ".join(f"{k} = {float(getattr(case, k)):.6g}" for k in params))
    r, J, models = first
    initial_models = models
    z, loss = z0.copy(), float(r @ r)
    history = [loss]
    bar = _progress(max_iter, progress)
    converged, message, it = False, "maximum number of iterations reached", 0
    try:
        z, r, J, models, it, converged, message = opt.run(prob, z, r, J, models, lo, hi, history, bar)
    finally:
        bar.close()
    loss = float(r @ r)
    m, p = r.size, len(params)
    dof = max(m - p, 1)
    s2 = loss / dof
    A = J.T @ J
    try:
        cov = s2 * np.linalg.inv(A)
    except np.linalg.LinAlgError:
        cov = s2 * np.linalg.pinv(A)
    sd = np.sqrt(np.clip(np.diag(cov), 0.0, None))
    corr = cov / np.outer(np.where(sd > 0, sd, 1.0), np.where(sd > 0, sd, 1.0))
    fitted = prob.to_case(z)
    values = {k: float(getattr(fitted, k)) for k in params}
    initial = {k: float(getattr(case, k)) for k in params}
    std = {k: float(sd[j] if k in LINEAR_FIELDS else values[k] * sd[j]) for j, k in enumerate(params)}
    rel = {k: float(sd[j] / abs(values[k]) if k in LINEAR_FIELDS else sd[j]) for j, k in enumerate(params)}
    at_b = {k: bool(np.isclose(z[j], lo[j], rtol=0, atol=1e-9) or np.isclose(z[j], hi[j], rtol=0, atol=1e-9))
            for j, k in enumerate(params)}
    split = np.cumsum([len(d) for d in datasets])[:-1]
    modes = {("sigma" if d.sigma is not None else "relative") if error == "auto" else error for d in datasets}
    res = FitResult(
        params=params, values=values, initial=initial, std_errors=std, rel_std_errors=rel, covariance=cov,
        correlation=corr, loss=loss, loss_history=np.asarray(history), residuals=np.split(r, split),
        model=list(models), initial_model=list(initial_models), datasets=datasets,
        case=fitted.replace(name=case.name), iterations=it, evaluations=prob.evaluations, converged=converged,
        message=message, sigma=math.sqrt(s2), dof=dof, at_bounds=at_b, method=opt.name,
        seconds=time.perf_counter() - t_start, jacobian=J,
        error_mode=modes.pop() if len(modes) == 1 else "relative",
        coordinates={k: ("value" if k in LINEAR_FIELDS else "ln value") for k in params},
        context={"start": _anonymous(case), "numerics": num, "tables": tab, "transient_options": transient_options},
    )
    say(f"  fit: {message} after {it} iterations ({time.perf_counter() - t_start:.1f} s in all)")
    if grid_check is not False and grid_check is not None:
        cells = 2 * num.n_cells if grid_check is True else int(grid_check)
        say(f"grid check: the fit repeated on {cells} cells ...")
        with Stopwatch("grid check", live=None if log is not None else False) as sw:
            res.grid_check, res.grid_check_note = _grid_check(prob, z, lo, hi, values, cells, num)
        say(f"  grid check {sw.split()}")
        res.seconds = time.perf_counter() - t_start
    res.warnings = verdicts(res)
    issue(res)
    return res


def _grid_check(prob, z, lo, hi, values, cells, num, steps: int = 2):
    """(grid_check dict or None, note): the fit repeated on ``cells`` cells by up to ``steps`` Gauss–Newton steps
    from ``z`` (the optimum moves by a few per cent between grids, well inside Gauss–Newton's reach)."""
    if cells == num.n_cells:
        return None, f"the check grid has the fit's {cells} cells"
    coarse = dataclasses.replace(num, n_cells=cells)
    cprob = _Problem(prob.case, prob.datasets, prob.params, coarse, prob.tab, prob.error, prob.topts)
    zc = z.copy()
    for _ in range(steps):
        out = cprob(zc)
        if out is None:
            return None, f"the model does not converge on {cells} cells"
        rc, Jc, _ = out
        step = -np.linalg.lstsq(Jc, rc, rcond=None)[0]
        zc = np.clip(zc + step, lo, hi)
        if np.max(np.abs(step)) < 1e-6:
            break
    vals = {k: float(getattr(prob.to_case(zc), k)) for k in prob.params}
    errs = {k: abs(vals[k] - values[k]) for k in prob.params}
    rel = {k: errs[k] / abs(values[k]) if values[k] != 0 else float("inf") for k in prob.params}
    return {"cells": cells, "cells_fit": num.n_cells, "values": vals, "errors": errs, "rel_errors": rel}, ""
