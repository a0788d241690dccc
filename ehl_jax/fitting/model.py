"""The differentiable model that ``ehl_jax.fit`` fits: μ of a Stribeck data set (one jitted continuation over its
speeds carrying forward tangents, :func:`stribeck_jvp`) or of a time series (:func:`ehl_jax.transient` in forward
mode on a held time grid, :func:`timeseries_jvp`), with the fittable fields and their parametrisation.

Every Newton solve is differentiated by the implicit function theorem, so a Jacobian costs about one extra linear
solve per speed (or time step) and tangent. The compiled Stribeck function takes the case as an argument, so fits
of other cases with the same grid and static fields reuse it.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Sequence
from functools import partial

import jax
import jax.numpy as jnp
import numpy as np

from .. import _config  # noqa: F401
from ..case import FIELDS, SHAPE_FIELDS
from ..errors import ConvergenceError, ParameterError
from ..line_contact.grid import Numerics
from .data import TimeSeriesData
from .grad import _one_blas_thread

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
