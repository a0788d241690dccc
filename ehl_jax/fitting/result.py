"""The outcome of :func:`ehl_jax.fit`: values with their statistical and grid errors, the quality verdict, and the
fitted and starting models on a dense speed (or time) grid for figures.

Two errors, reported side by side. The *statistical* error s²(JᵀJ)⁻¹ says how well the data pin the parameters
down, given the model. The *grid* error says how much the model itself moves them: the fit is repeated
(Gauss–Newton steps from the optimum) on a grid of twice the cells, and the change of each value is reported. For
a scheme converging at order p the fit's own error is that change times 1/(1 − 2^−p): 1.3× at second order (the
measured order of the fitted values is about 2.5: 96 → 192 → 320 cells on the packaged example), 2× at first.
Where the grid error exceeds the statistical one the error bars understate the uncertainty, and the fit says so.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass, field

import numpy as np

from .._typing import Float
from ..case import FIELDS
from ..errors import ConvergenceError, EhlError

__all__ = ["FitResult", "FitWarning", "POOR_FIT"]

#: the residual standard deviation above which a fit is reported as poor, per residual scaling: relative residuals
#: (a fraction of μ), sigma-scaled residuals (in units of the data's σ: the reduced χ is ≈ 1 for a good model), and
#: absolute residuals (as a fraction of the data's mean |μ|)
POOR_FIT = {"relative": 0.05, "sigma": 2.0, "absolute": 0.05}


class FitWarning(UserWarning):
    """A fit that finished but should not be trusted as is: poor, at a bound, not converged, or dominated by the
    grid error (the message says which and what to do)."""


@dataclass
class FitResult:
    """Outcome of :func:`ehl_jax.fit` (SI units).

    ``values``/``initial``/``std_errors``: dicts name → float; ``rel_std_errors``: σ of ln(value) (≈ relative
    standard error) for log-fitted fields, σ/|value| for linear ones; ``covariance``/``correlation``: in the fit
    coordinates (ln value, or value for poisson_ratio), ordered as ``params``; ``loss_history``: Σr² after each
    iteration (index 0: the start); ``residuals``/``model``/``initial_model``: per data set, at the data points;
    ``case``: the fitted Case. ``grid_check``: the grid error (see the module docstring) — ``cells`` (the check
    grid), ``cells_fit``, ``values`` (the fit there), ``errors`` {name: |change|} and ``rel_errors`` — or None where it was not
    run or failed (``grid_check_note`` says why). ``warnings``: the quality verdicts (also issued as
    :class:`FitWarning`). :meth:`curves` gives the models on a dense grid.
    """

    params: tuple
    values: dict
    initial: dict
    std_errors: dict
    rel_std_errors: dict
    covariance: Float[np.ndarray, "params params"]
    correlation: Float[np.ndarray, "params params"]
    loss: float
    loss_history: Float[np.ndarray, " iterations"]
    residuals: list
    model: list
    initial_model: list
    datasets: list
    case: object
    iterations: int
    evaluations: int
    converged: bool
    message: str
    sigma: float
    dof: int
    at_bounds: dict
    method: str
    seconds: float
    jacobian: Float[np.ndarray, "points params"] | None = field(repr=False, default=None)
    error_mode: str = "relative"
    grid_check: dict | None = None
    grid_check_note: str = ""
    warnings: list = field(default_factory=list)
    #: name → "ln value" or "value": the coordinate each parameter is fitted in (the covariance's)
    coordinates: dict = field(default_factory=dict)
    #: what :meth:`curves` needs to evaluate the model again: the start case, numerics, tables, transient options
    context: dict | None = field(repr=False, default=None)
    _curves: dict = field(repr=False, default_factory=dict)

    # -- reading ---------------------------------------------------------------------------------------------
    def residual_scale(self) -> str:
        """The residual std in words (what ``sigma`` means under this fit's residual scaling)."""
        if self.error_mode == "relative":
            return f"{100 * self.sigma:.3g} % of mu"
        if self.error_mode == "sigma":
            return f"{self.sigma:.3g} data sigma (reduced chi)"
        scale = np.mean(np.concatenate([np.abs(d.mu) for d in self.datasets]))
        return f"{self.sigma:.3g} in mu ({100 * self.sigma / scale:.3g} % of the mean |mu|)"

    def summary(self) -> str:
        lines = [f"fit ({self.method}): {self.message}; {self.iterations} iterations, {self.evaluations} evaluations, "
                 f"{self.seconds:.1f} s; loss {self.loss_history[0]:.4g} -> {self.loss:.4g}, residual std "
                 f"{self.residual_scale()}, dof {self.dof}"]
        gc = self.grid_check
        for k in self.params:
            unit = FIELDS[k][0]
            u = f" {unit}" if unit and unit != "-" else ""
            b = " (at bound)" if self.at_bounds.get(k) else ""
            grid = (f", grid ± {gc['errors'][k]:.2g} ({100 * gc['rel_errors'][k]:.2f} %)" if gc else "")
            lines.append(f"  {k:>15s} = {self.values[k]:.6g}{u} ± {self.std_errors[k]:.2g} "
                         f"({100 * self.rel_std_errors[k]:.2f} %) statistical{grid}{b}   [start {self.initial[k]:.6g}]")
        if gc:
            lines.append(f"  grid error: the change of each value when the fit is repeated on {gc['cells']} instead of "
                         f"{gc['cells_fit']} cells")
        elif self.grid_check_note:
            lines.append(f"  grid error not estimated: {self.grid_check_note}")
        lines.extend(f"  warning: {w}" for w in self.warnings)
        return "\n".join(lines)

    def __repr__(self) -> str:
        vals = ", ".join(f"{k}={self.values[k]:.6g}" for k in self.params)
        return (f"FitResult({vals}; loss {self.loss:.4g}, residual std {self.residual_scale()}, "
                f"{'converged' if self.converged else 'not converged'}, {len(self.warnings)} warning(s); "
                ".summary() for the report)")

    def to_dict(self) -> dict:
        """JSON-safe summary (what ``ehl-jax fit`` writes to fit.json)."""
        return {
            "params": list(self.params),
            "values": self.values,
            "initial": self.initial,
            "std_errors": self.std_errors,
            "rel_std_errors": self.rel_std_errors,
            "grid_check": self.grid_check,
            "grid_check_note": self.grid_check_note,
            "warnings": list(self.warnings),
            "covariance_fit_coordinates": self.covariance.tolist(),
            "correlation": self.correlation.tolist(),
            "fit_coordinates": dict(self.coordinates),
            "loss": self.loss,
            "loss_history": self.loss_history.tolist(),
            "residual_std": self.sigma,
            "residual_scaling": self.error_mode,
            "dof": self.dof,
            "iterations": self.iterations,
            "evaluations": self.evaluations,
            "converged": self.converged,
            "message": self.message,
            "at_bounds": self.at_bounds,
            "method": self.method,
            "seconds": self.seconds,
            "datasets": [
                {"name": d.name, "kind": d.kind, "source": d.source, "weight": d.weight, "points": len(d),
                 **({"speed_m_s": d.speed.tolist()} if d.kind == "stribeck" else {"time_s": d.time.tolist(),
                                                                                  "speed_m_s": d.speed.tolist()}),
                 "mu_data": d.mu.tolist(), "mu_model": m.tolist(), "mu_initial": m0.tolist(),
                 "residual": r.tolist()}
                for d, m, m0, r in zip(self.datasets, self.model, self.initial_model, self.residuals)
            ],
        }

    # -- the models on a dense grid ----------------------------------------------------------------------------
    def curves(self, points: int = 60) -> list[dict | None]:
        """Per data set, the fitted and the starting model on a dense grid: {"x", "fitted", "start", "kind"} with x
        the speeds (m/s, ``points`` log-spaced over the data's range; 60 shares the compiled program of
        ``ehl-jax stribeck``) of a Stribeck table or the times (s, the transient's own steps) of a time series.
        None for a data set whose dense solve does not converge (a figure then falls back to the data points)."""
        if points in self._curves:
            return self._curves[points]
        if self.context is None:
            raise ValueError("FitResult.curves: this result carries no model context (it was not made by ej.fit)")
        out = []
        for d in self.datasets:
            try:
                fitted = _dense(self.case, d, points, self.context)
                start = _dense(self.context["start"], d, points, self.context)
                out.append({"kind": d.kind, "x": fitted[0], "fitted": fitted[1], "start": start[1]})
            except EhlError:  # a figure must not fail on an extra dense solve
                out.append(None)
        self._curves[points] = out
        return out


def _dense(case, d, points, ctx):
    """(x, μ) of one data set's model on a dense grid (see :meth:`FitResult.curves`)."""
    from ..solvers.steady import stribeck

    case = case.replace(name="")
    if d.kind == "stribeck":
        v = np.geomspace(float(np.min(d.speed)), float(np.max(d.speed)), points)
        r = stribeck(case, v, numerics=ctx["numerics"], tables=ctx["tables"])
        mu = np.asarray(r.mu, dtype=float)
    else:
        from ..solvers.transient import transient

        opts = {k: v for k, v in (ctx.get("transient_options") or {}).items() if k not in ("time_grid", "length_scale")}
        r = transient(case, d.kinematics(), float(d.time[-1]), numerics=ctx["numerics"], tables=ctx["tables"],
                      error_check=False, progress=False, **opts)
        v, mu = np.asarray(r.t, dtype=float), np.asarray(r.mu, dtype=float)
    if not np.all(np.isfinite(mu)):
        raise ConvergenceError("non-finite dense model")
    return v, mu


# -- quality -----------------------------------------------------------------------------------------------------
def verdicts(res: FitResult) -> list[str]:
    """The warnings a tribologist needs before using the fitted values (empty for a good fit)."""
    out = []
    if not res.converged:
        out.append(f"the fit did not converge ({res.message}); the values are the last iterate")
    limit = POOR_FIT.get(res.error_mode, POOR_FIT["relative"])
    level = res.sigma
    if res.error_mode == "absolute":
        level = res.sigma / max(np.mean(np.concatenate([np.abs(d.mu) for d in res.datasets])), 1e-300)
    if level > limit:
        what = {"relative": f"{100 * limit:g} % of mu", "sigma": f"{limit:g} data sigma",
                "absolute": f"{100 * limit:g} % of the mean |mu|"}[res.error_mode]
        out.append(f"poor fit: residual std {res.residual_scale()} (above {what}); the model with these fields "
                   "does not follow the data within their scatter — look at the figure, check the data's units and "
                   "the fixed fields, or fit more fields; the standard errors assume a good fit")
    bound = [k for k in res.params if res.at_bounds.get(k)]
    if bound:
        out.append(f"{', '.join(bound)} at a bound: the optimum may lie outside; widen the bounds")
    gc = res.grid_check
    if gc:
        big = [k for k in res.params if gc["rel_errors"][k] > res.rel_std_errors[k]]
        if big:
            parts = ", ".join(f"{k} {100 * gc['rel_errors'][k]:.2g} % vs {100 * res.rel_std_errors[k]:.2g} %"
                              for k in big)
            out.append(f"grid error above the statistical error ({parts}): the error bars understate the "
                       f"uncertainty; fit on a finer grid (numerics=ej.Numerics(n_cells={gc['cells']}) or more, "
                       "--cells)")
    return out


def issue(res: FitResult) -> None:
    """Issue the verdicts as one :class:`FitWarning` (nothing for a good fit)."""
    if res.warnings:
        warnings.warn("ehl_jax.fit: " + "; ".join(res.warnings), FitWarning, stacklevel=3)
