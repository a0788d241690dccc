"""The optimisers of ``ehl_jax.fit`` on the bounded, log-parametrised least-squares problem: projected
Levenberg–Marquardt (the default) and first-order descent with an optax optimiser; and the fit's progress bar.

Each optimiser is a small immutable configuration object (an ``equinox.Module``, in the manner of optimistix's
solvers): ``ej.fit(..., method=ej.LevenbergMarquardt(max_iter=20))`` or
``method=ej.OptaxDescent(optimizer=optax.adam(0.02), max_iter=500)``. The strings ``"lm"`` and ``"optax"`` are shorthands
for the defaults (with ``fit``'s ``max_iter``, ``xtol``, ``ftol`` and ``optimizer`` arguments).
"""

from __future__ import annotations

from typing import Any

import equinox as eqx
import jax.numpy as jnp
import numpy as np

from ..errors import ParameterError


class _Optimizer(eqx.Module):
    """Stopping limits shared by the optimisers: at most ``max_iter`` iterations; stop when the step in the fit
    coordinates is below ``xtol`` or the relative loss change below ``ftol``."""

    max_iter: int = 40
    xtol: float = 1e-6
    ftol: float = 1e-9

    def __check_init__(self):
        if not (isinstance(self.max_iter, (int, np.integer)) and self.max_iter >= 1):
            raise ParameterError("max_iter", self.max_iter, "", "an integer >= 1")
        for name in ("xtol", "ftol"):
            v = getattr(self, name)
            if not (np.isfinite(float(v)) and float(v) >= 0):
                raise ParameterError(name, v, "", "a finite number >= 0")


class LevenbergMarquardt(_Optimizer):
    """Projected Levenberg–Marquardt with Marquardt scaling and Nielsen's damping update, on the residuals and
    their Jacobian (forward-mode through the implicit solves); ``max_iter`` 40 by default."""

    name = "lm"

    def run(self, prob, z, r, J, models, lo, hi, history, bar):
        return _levenberg_marquardt(prob, z, r, J, models, lo, hi, self.max_iter, self.xtol, self.ftol, history,
                                    bar)


class OptaxDescent(_Optimizer):
    """First-order descent with an optax optimiser (``optimizer``; default ``optax.adam(0.05)``) on Σr² in the fit
    coordinates, projected onto the bounds; ``max_iter`` 300 by default."""

    max_iter: int = 300
    optimizer: Any = None
    name = "optax"

    def run(self, prob, z, r, J, models, lo, hi, history, bar):
        return _optax(prob, z, r, J, models, lo, hi, self.max_iter, self.xtol, self.ftol, history, bar,
                      self.optimizer)


def as_optimizer(method, max_iter, xtol, ftol, optimizer):
    """The optimiser object of ``fit(method=...)``: an optimiser object as given, or the one a shorthand names."""
    if isinstance(method, _Optimizer):
        return method
    if method == "lm":
        return LevenbergMarquardt(max_iter=int(max_iter if max_iter is not None else 40), xtol=xtol, ftol=ftol)
    if method == "optax":
        return OptaxDescent(optimizer=optimizer, max_iter=int(max_iter if max_iter is not None else 300), xtol=xtol,
                            ftol=ftol)
    raise ParameterError("method", method, "", "'lm', 'optax', ej.LevenbergMarquardt(...) or ej.OptaxDescent(...)")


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
