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
extra linear solve per speed and tangent. The compiled function takes the case as an argument, so fits of other
cases with the same grid and static fields reuse it.
"""

from __future__ import annotations

import dataclasses
import math
import time
from collections.abc import Sequence
from functools import partial

import jax
import jax.numpy as jnp
import numpy as np

from .. import _config  # noqa: F401
from ..case import FIELDS, SHAPE_FIELDS
from ..errors import ConvergenceError, InputFileError, ParameterError
from ..line_contact.grid import Numerics
from .data import RigData, TimeSeriesData, load_rig_data
from .grad import _one_blas_thread
from .result import FitResult, FitWarning, issue, verdicts

__all__ = ["DIFF_FIELDS", "FitResult", "FitWarning", "fit", "model_stribeck", "stribeck_jvp", "stribeck_path", "timeseries_jvp"]

#: numeric fields that can be fitted or differentiated (the shape fields enter only through the table build)
DIFF_FIELDS = ("radius", "load", "youngs_modulus", "poisson_ratio", "viscosity", "tau_contact", "h_rms", "cutoff_gap",
               "viscosity_inf", "relaxation_time", "flow_index", "yasuda_a", "eyring_stress", "pressure_viscosity",
               "roelands_z", "roelands_p_ref", "drive_stiffness", "drive_mass", "creep_speed")
#: default fit bounds of fields whose valid range is narrower than the (start/1e3, start·1e3) of the others
DEFAULT_BOUNDS = {"flow_index": (0.05, 2.0)}
#: fields fitted in their own units rather than their logarithm
LINEAR_FIELDS = ("poisson_ratio",)
#: observables returned per speed by :func:`stribeck_jvp`
#: relative residuals divide by max(|μ|, REL_FLOOR·max|μ|) (a start-up from rest passes through μ = 0)
REL_FLOOR = 0.05
OUTPUTS = ("mu", "min_gap", "solid_load_ratio", "mu_contact", "contact_area_ratio")


def check_params(params: Sequence[str]) -> tuple[str, ...]:
    """The names as a tuple; ParameterError for unknown, repeated or table-only (shape) fields."""
    params = tuple(params)
    if not params:
        raise ParameterError("params", params, "", f"at least one of {', '.join(DIFF_FIELDS)}")
    for k in params:
        if k in SHAPE_FIELDS and k != "cutoff_gap":
            raise ParameterError(
                k, "<fitted>", FIELDS[k][0],
                f"one of {', '.join(DIFF_FIELDS)}",
                f"{k} is not differentiable: it enters only through the table build (numpy), which is not "
                "differentiated; fit it by "
                "scanning values with a table rebuild each, or fit the other fields")
        if k not in DIFF_FIELDS:
            raise ParameterError("params", k, "", f"numeric Case fields {', '.join(DIFF_FIELDS)}")
    if len(set(params)) != len(params):
        raise ParameterError("params", params, "", "each name once")
    return params


# -- the differentiable model ---------------------------------------------------------------------------------
def _anonymous(case):
    return case if case.name == "" else dataclasses.replace(case, name="")


@partial(jax.jit, static_argnames=("num",))
def _stribeck_jvp(case, tab, speeds, tangents, num: Numerics):
    from ..solvers.steady import stribeck

    base = jnp.stack([jnp.asarray(getattr(case, k), dtype=jnp.float64) for k in DIFF_FIELDS])

    def f(vals):
        c = case.replace(**{k: vals[i] for i, k in enumerate(DIFF_FIELDS)})
        r = stribeck(c, speeds, numerics=num, tables=tab, throw=False)
        return jnp.stack([jnp.asarray(getattr(r, k)) for k in OUTPUTS]), r.converged

    # the status of the primal solves (the same for every tangent) comes back with the values
    (y, ok), (dy, _) = jax.vmap(lambda t: jax.jvp(f, (base,), (t,)), out_axes=((None, None), 0))(tangents)
    return y, dy, ok


def stribeck_path(speeds, lead_in: int = 2, max_ratio: float = 10.0 ** 0.5, min_len: int = 8):
    """A continuation path through the (positive) ``speeds``: ``lead_in`` speeds a decade apart below the smallest, extra
    speeds wherever neighbours differ by more than ``max_ratio``, padded (repeating the last speed) to a power
    of two ≥ ``min_len`` so paths of similar length share one compiled solver. Returns (path, index of each
    input speed in the path)."""
    s = np.asarray(speeds, dtype=float)
    order = np.argsort(s)
    ss = s[order]
    pts = [ss[0] * 10.0 ** (-k) for k in range(lead_in, 0, -1)]
    idx_sorted = []
    prev = None  # the lead-in is coarse (boundary regime, where μ hardly changes); fill only between data speeds
    for v in ss:
        if prev is not None and v > prev * max_ratio:
            n = int(math.ceil(math.log(v / prev) / math.log(max_ratio)))
            pts.extend(np.geomspace(prev, v, n + 1)[1:-1].tolist())
        idx_sorted.append(len(pts))
        pts.append(float(v))
        prev = v
    n = len(pts)
    m = max(min_len, 1 << (n - 1).bit_length())
    pts.extend([pts[-1]] * (m - n))
    idx = np.empty(len(s), dtype=int)
    idx[order] = idx_sorted
    return np.asarray(pts), idx


def _table(case, tables):
    """The :class:`~ehl_jax.tabulate.Tables` to use (a CaseTables from ``ej.tables`` is unwrapped)."""
    from ..tabulate import CaseTables, table_for

    if tables is None:
        return table_for(case)
    return tables.tab if isinstance(tables, CaseTables) else tables


def _tangents(case, params: Sequence[str]) -> np.ndarray:
    """(p, K) tangent directions: d/d ln(value) for log fields, d/d value for linear ones."""
    T = np.zeros((len(params), len(DIFF_FIELDS)))
    for j, k in enumerate(params):
        i = DIFF_FIELDS.index(k)
        T[j, i] = 1.0 if k in LINEAR_FIELDS else float(getattr(case, k))
    return T


def stribeck_jvp(case, speeds, params: Sequence[str] = (), numerics: Numerics | None = None, tables=None):
    """Steady observables over a continuation path through ``speeds`` and their derivatives.

    Returns (values, derivatives): ``values[name]`` is an array over ``speeds`` (in the given order) for each
    name in :data:`OUTPUTS`; ``derivatives[name]`` has shape (len(params), len(speeds)): ∂/∂ln(field) for positive
    fields, ∂/∂field for ``poisson_ratio``. Forward mode through the implicit-differentiated solves; raises
    :class:`~ehl_jax.ConvergenceError` when a solve on the path does not converge.
    """
    params = check_params(params) if params else ()
    num = numerics or Numerics()
    tab = _table(case, tables)
    path, idx = stribeck_path(speeds)
    T = _tangents(case, params) if params else np.zeros((1, len(DIFF_FIELDS)))
    with _one_blas_thread(()):
        y, dy, ok = _stribeck_jvp(_anonymous(case), tab, jnp.asarray(path), jnp.asarray(T), num)
        y, dy, ok = np.asarray(y), np.asarray(dy), np.asarray(ok)
    if not ok.all():
        k = int(np.flatnonzero(~ok)[0])
        raise ConvergenceError(
            f"steady solve did not converge at v = {path[k]:.3g} m/s on the path {path[0]:.3g} ... {path[-1]:.3g} "
            "m/s for " + ", ".join(f"{k} = {float(getattr(case, k)):.6g}" for k in DIFF_FIELDS), case=case,
            speed=float(path[k]))
    vals = {k: y[i][idx] for i, k in enumerate(OUTPUTS)}
    ders = {k: dy[:, i][:, idx] for i, k in enumerate(OUTPUTS)} if params else {}
    return vals, ders


def model_stribeck(case, speeds, numerics: Numerics | None = None, tables=None) -> dict:
    """Steady observables (:data:`OUTPUTS`) at ``speeds`` by the fitting path (same compiled code as the fit)."""
    return stribeck_jvp(case, speeds, (), numerics, tables)[0]


def _measured_mu(case, r):
    """The μ(t) a rig records: the friction coefficient with prescribed kinematics; with a spring drive the force in
    the spring over the load, |k s|/w (``mu_drive``: what the instrumented arm measures)."""
    if case.drive == "spring":
        return jnp.abs(jnp.asarray(r.mu_drive))
    return jnp.asarray(r.mu)


class _TransientModel:
    """μ(t) of a time-series data set at its times, and its derivatives, through :func:`ehl_jax.transient`.

    The time grid and the spatial length scale are built by a plain (adaptive) run and then held fixed for the
    differentiated run (forward mode: one run carrying a tangent per parameter); they are rebuilt when the
    parameters have moved by more than ``regrid`` (in ln value) since, so the grid follows the fit without making
    the misfit jump at every step."""

    def __init__(self, data: TimeSeriesData, numerics, tables, options, regrid: float = 0.1):
        import ehl_jax

        if not hasattr(ehl_jax, "transient"):
            raise ParameterError("data", data.name, "", "Stribeck tables only",
                                 "fitting a time series needs the transient solver (ehl_jax.transient)")
        self.data, self.num, self.tab, self.regrid = data, numerics, tables, regrid
        self.opts = dict(options or {})
        self.kin = data.kinematics()
        self.grid_at = None  # (z-like vector of DIFF_FIELDS logs, time grid, length scale)

    def _grid(self, case):
        import ehl_jax

        key = np.array([math.log(abs(float(getattr(case, k))) + 1e-300) for k in DIFF_FIELDS])
        if self.grid_at is None or np.max(np.abs(key - self.grid_at[0])) > self.regrid:
            opts = {k: v for k, v in self.opts.items() if k not in ("time_grid", "length_scale")}
            r = ehl_jax.transient(case, self.kin, float(self.data.time[-1]), numerics=self.num, tables=self.tab,
                                  error_check=False, progress=False, **opts)
            self.grid_at = (key, np.asarray(r.time_grid), float(r.ell))
        return self.grid_at[1], self.grid_at[2]

    def __call__(self, case, params):
        import ehl_jax

        tg, ell = self._grid(case)
        t_data = jnp.asarray(self.data.time)
        base = jnp.stack([jnp.asarray(getattr(case, k), dtype=jnp.float64) for k in DIFF_FIELDS])
        opts = {k: v for k, v in self.opts.items() if k not in ("time_grid", "length_scale", "adapt")}

        def f(vals):
            c = case.replace(**{k: vals[i] for i, k in enumerate(DIFF_FIELDS)})
            r = ehl_jax.transient(c, self.kin, float(self.data.time[-1]), numerics=self.num, tables=self.tab,
                                  time_grid=tg, length_scale=ell, error_check=False, progress=False, **opts)
            return jnp.interp(t_data, jnp.asarray(r.t), _measured_mu(c, r))

        T = jnp.asarray(_tangents(case, params))
        # all tangents in one run: the transient's Python-level stepping sees concrete primals, only the tangents
        # are batched (one run instead of one per parameter, the same numbers)
        y, dy = jax.vmap(lambda t: jax.jvp(f, (base,), (t,)), out_axes=(None, 0))(T)
        return np.asarray(y), np.asarray(dy)


def timeseries_jvp(case, data: TimeSeriesData, params: Sequence[str], numerics: Numerics | None = None,
                   tables=None, transient_options: dict | None = None):
    """μ at the data times of a time series (:func:`ehl_jax.transient` driven by ``data.kinematics()``) and its
    derivatives (len(params), n) with respect to ln(field) (forward mode, all tangents in one run)."""
    params = check_params(params)
    tab = _table(case, tables)
    return _TransientModel(data, numerics or Numerics(), tab, transient_options)(_anonymous(case), params)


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
        error: str = "auto", method: str = "lm", max_iter: int | None = None, xtol: float = 1e-6,
        ftol: float = 1e-9, optimizer=None, progress: bool = True, transient_options: dict | None = None,
        grid_check: bool | int = True, log=None) -> FitResult:
    """Fit the named numeric fields of ``case`` to measured friction.

    ``data``: a :class:`~ehl_jax.fitting.data.RigData` (Stribeck table or time series), a CSV path, or a list of
    them (fitted jointly). ``params``: fields to fit (any of :data:`DIFF_FIELDS`; the start values are the case's).
    ``bounds``: {name: (lo, hi)} in SI units (default: start/1000 … start·1000; poisson_ratio (−0.999, 0.5)).
    ``weights``: one per data set (overrides each data set's ``weight``). ``error``: "auto" (the data's sigma if
    it has one, else relative), "relative", "absolute" or "sigma". ``method``: "lm" (Levenberg–Marquardt,
    default; ``max_iter`` 40) or "optax" (``optimizer``, default ``optax.adam(0.05)``, on the loss; ``max_iter``
    300). Stops when the step in the fit coordinates is below ``xtol`` or the relative loss decrease below
    ``ftol``. ``progress``: a tqdm progress bar. Returns a :class:`FitResult`.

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
    if method not in ("lm", "optax"):
        raise ParameterError("method", method, "", "'lm' or 'optax'")
    max_iter = int(max_iter if max_iter is not None else (40 if method == "lm" else 300))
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
        if method == "lm":
            z, r, J, models, it, converged, message = _levenberg_marquardt(
                prob, z, r, J, models, lo, hi, max_iter, xtol, ftol, history, bar)
        else:
            z, r, J, models, it, converged, message = _optax(
                prob, z, r, J, models, lo, hi, max_iter, xtol, ftol, history, bar, optimizer)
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
        message=message, sigma=math.sqrt(s2), dof=dof, at_bounds=at_b, method=method,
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


class _NoBar:
    def update(self, n=1):
        pass

    def set_postfix_str(self, s):
        pass

    def close(self):
        pass


def _progress(total, enabled, desc: str = "fit"):
    if not enabled:
        return _NoBar()
    from tqdm.auto import tqdm

    return tqdm(total=total, desc=desc, unit="it", leave=False)


def _levenberg_marquardt(prob, z, r, J, models, lo, hi, max_iter, xtol, ftol, history, bar):
    """Projected LM with Marquardt scaling and Nielsen's damping update."""
    loss = float(r @ r)
    lam, nu = 1e-3, 2.0
    it = 0
    for it in range(1, max_iter + 1):
        g = J.T @ r
        A = J.T @ J
        D = np.maximum(np.diag(A), 1e-12 * max(np.max(np.diag(A)), 1e-300))
        accepted = False
        while True:
            try:
                dz = -np.linalg.solve(A + lam * np.diag(D), g)
            except np.linalg.LinAlgError:
                dz = -g / (lam * D)
            z_new = np.clip(z + dz, lo, hi)
            step = z_new - z
            if np.max(np.abs(step)) < xtol:
                bar.update(1)
                return z, r, J, models, it, True, f"step below xtol = {xtol:g}"
            pred = -(2.0 * g @ step + step @ A @ step)  # predicted decrease of Σr² (Gauss–Newton model)
            out = prob(z_new)
            if out is not None:
                r_new, J_new, m_new = out
                loss_new = float(r_new @ r_new)
                rho = (loss - loss_new) / pred if pred > 0 else -1.0
                if loss_new < loss:
                    accepted = True
                    break
            lam *= nu
            nu *= 2.0
            if lam > 1e12:
                return z, r, J, models, it, False, "no decrease found (damping exhausted)"
        lam *= max(1.0 / 3.0, 1.0 - (2.0 * rho - 1.0) ** 3) if rho > 0 else 1.0
        nu = 2.0
        dec = (loss - loss_new) / max(loss, 1e-300)
        z, r, J, models, loss = z_new, r_new, J_new, m_new, loss_new
        history.append(loss)
        bar.update(1)
        bar.set_postfix_str(f"loss {loss:.4g}, " + ", ".join(
            f"{k}={getattr(prob.to_case(z), k):.4g}" for k in prob.params))
        if accepted and dec < ftol:
            return z, r, J, models, it, True, f"relative loss decrease below ftol = {ftol:g}"
        if np.max(np.abs(step)) < xtol:
            return z, r, J, models, it, True, f"step below xtol = {xtol:g}"
    return z, r, J, models, it, False, "maximum number of iterations reached"


def _optax(prob, z, r, J, models, lo, hi, max_iter, xtol, ftol, history, bar, optimizer):
    """First-order descent with an optax optimiser on Σr² (gradient 2Jᵀr), projected onto the bounds; an
    evaluation that fails (non-converged solve) halves the step."""
    import optax

    opt = optimizer if optimizer is not None else optax.adam(0.05)
    state = opt.init(jnp.asarray(z))
    loss = float(r @ r)
    it = 0
    for it in range(1, max_iter + 1):
        g = 2.0 * J.T @ r
        upd, state = opt.update(jnp.asarray(g), state, jnp.asarray(z))
        step = np.asarray(upd)
        for _ in range(8):
            z_new = np.clip(z + step, lo, hi)
            out = prob(z_new)
            if out is not None:
                break
            step = 0.5 * step
        else:
            return z, r, J, models, it, False, "model failed along the optimiser's steps"
        r_new, J_new, m_new = out
        loss_new = float(r_new @ r_new)
        dz = np.max(np.abs(z_new - z))
        dec = abs(loss - loss_new) / max(loss, 1e-300)
        z, r, J, models, loss = z_new, r_new, J_new, m_new, loss_new
        history.append(loss)
        bar.update(1)
        bar.set_postfix_str(f"loss {loss:.4g}")
        if dz < xtol or dec < ftol:
            return z, r, J, models, it, True, "step or loss change below tolerance"
    return z, r, J, models, it, False, "maximum number of iterations reached"
