"""The independent numerical reference for the smooth soft-EHL line contact (numpy/scipy; not the JAX simulator):
a Hertz-scaled Newton solver continued in the speed parameter λ (:func:`solve_dimless`) and its SI wrapper
(:func:`solve_smooth_line_contact`). Conventions and the film formulas it is checked against:
:mod:`ehl_jax.reference.soft_ehl`."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy import optimize

from ._ehl_groups import RIGID_H_PER_LAMBDA, literature_groups
from .hertz import log_kernel_integral
from .rigid import K_REYNOLDS

__all__ = ["DimlessSolution", "SmoothEHLSolution", "make_grid", "solve_dimless", "solve_smooth_line_contact"]

# Dimensionless (Hertz) variables: X = x/a, P = p/p_H, H = h R/a² (a, p_H the Hertz half-width and peak pressure
# for the same R, w, E*). The equations are then
#
#     film:      H(X) = H0 + X²/2 − (1/π) ∫ P(S) ln|X − S| dS          (plane strain, E* = E/(1−ν²))
#     Reynolds:  dP/dX = λ (H − H*)/H³  for X_in < X < X_c,  P = 0 elsewhere
#     load:      ∫ P dX = π/2
#     outlet:    P(X_c) = 0 with H(X_c) = H*   (Reynolds / Swift–Stieber: p = dp/dx = 0 at the rupture)
#
# with the single speed parameter λ = 12 η u_m R²/(a³ p_H) = (3π²/2) η u_m R E*/w², u_m = v/2 (flat sliding at v,
# cylinder still: J = u_m h*). The first-order (flux) form of the Reynolds equation is integrated by the midpoint
# rule on a non-uniform grid; the pressure is piecewise constant on dual cells in the elastic integral (exact cell
# integrals of the log kernel). Unknowns: nodal P, H0 and H*; Newton's method with a dense Jacobian, continued in λ
# from a rigid (Martin) start. Cost O(N³) per Newton step; N ≈ 500–2000.


def _stretch(x0, L, n, d):
    """n points from x0 towards L with geometric growth, first step d, last point exactly at L."""
    D = abs(L - x0)
    if n * d >= D:
        steps = np.full(n, D / n)
    else:
        q = optimize.brentq(lambda q: d * (q**n - 1.0) / (q - 1.0) - D, 1.0 + 1e-12, 10.0)
        steps = d * q ** np.arange(n)
    return x0 + math.copysign(1.0, L - x0) * np.cumsum(steps)


def make_grid(lam, n_core=601, n_in=140, n_out=60, elastic=True):
    """Grid for speed parameter λ: clustered core around the contact edges X = ±1, stretched far field.

    The core is symmetric about X = 0 (odd n_core puts a node at 0). The inlet reaches
    X_in = −max(30, 100 ℓ), ℓ = (2 H_guess)^{1/2}: the far-inlet truncation error of the load is ≈ 2.45/(X_in/ℓ)² < 3e-4.
    """
    H_guess = max(RIGID_H_PER_LAMBDA * lam, 0.45 * lam**0.6) if elastic else RIGID_H_PER_LAMBDA * lam
    ell = math.sqrt(2.0 * H_guess)
    c = max(1.3, 4.0 * ell) if not elastic else max(1.3, 3.0 * ell)
    n_core = int(n_core) | 1
    # density: clustered near ±1 (inlet/outlet layers of width ~ λ^{2/5}) in the soft regime
    s = np.linspace(-c, c, 20001)
    rho = np.ones_like(s)
    if elastic and lam < 1.0:
        wid = 2.0 * lam**0.4
        amp = min(12.0, 0.5 / wid)
        rho += amp * (np.exp(-(((s + 1.0) / wid) ** 2)) + np.exp(-(((s - 1.0) / wid) ** 2)))
        rho = 0.5 * (rho + rho[::-1])
    cum = np.concatenate([[0.0], np.cumsum(0.5 * (rho[1:] + rho[:-1]) * np.diff(s))])
    cum /= cum[-1]
    core = np.interp(np.linspace(0.0, 1.0, n_core), cum, s)
    core[n_core // 2] = 0.0
    core = 0.5 * (core - core[::-1])
    d_l = core[1] - core[0]
    d_r = core[-1] - core[-2]
    L_in = -max(30.0, 100.0 * ell)
    L_out = max(4.0, 4.0 * ell)
    left = _stretch(-c, L_in, n_in, d_l)[::-1]
    right = _stretch(c, L_out, n_out, d_r)
    return np.concatenate([left, core, right])


class _Problem:
    def __init__(self, X, elastic=True):
        self.X = X
        N = len(X)
        self.N = N
        e = np.empty(N + 1)
        e[1:-1] = 0.5 * (X[1:] + X[:-1])
        e[0], e[-1] = X[0], X[-1]
        self.edges = e
        self.dcell = np.diff(e)
        if elastic:
            self.A = -log_kernel_integral(X[:, None], e[None, :-1], e[None, 1:]) / math.pi
        else:
            self.A = np.zeros((N, N))
        self.Af = 0.5 * (self.A[1:] + self.A[:-1])
        self.dXf = np.diff(X)
        self.xf = 0.5 * (X[1:] + X[:-1])

    def film(self, P, H0):
        return H0 + 0.5 * self.X**2 + self.A @ P

    def residual(self, P, H0, Hs, lam, jac=False):
        N = self.N
        H = self.film(P, H0)
        Hf = 0.5 * (H[1:] + H[:-1])
        g = (Hf - Hs) / Hf**3
        Qn = np.concatenate([[0.0], np.cumsum(self.dXf * lam * g)])
        s = Hf - Hs
        idx = np.nonzero((s[:-1] < 0.0) & (s[1:] >= 0.0))[0]
        if len(idx) == 0:
            ic = N - 1
            Qc = Qn[-1]
            xc = self.X[-1]
        else:
            k = idx[-1]
            xc = self.xf[k] + (self.xf[k + 1] - self.xf[k]) * (-s[k]) / (s[k + 1] - s[k])
            ic = k + 1
            gk1 = np.interp(self.X[k + 1], self.xf[k:k + 2], g[k:k + 2])
            Qc = Qn[k + 1] + 0.5 * (xc - self.X[k + 1]) * lam * gk1
        mask = np.arange(N) <= ic
        F = np.concatenate([P - np.where(mask, Qn, 0.0), [self.dcell @ P - 0.5 * math.pi, Qc]])
        if not jac:
            return F, H, xc
        gp = (3.0 * Hs - 2.0 * Hf) / Hf**4
        Wf = self.dXf * lam * gp
        dQn = np.vstack([np.zeros((1, N)), np.cumsum(Wf[:, None] * self.Af, axis=0)])
        dQ0 = np.concatenate([[0.0], np.cumsum(Wf)])
        dQs = np.concatenate([[0.0], np.cumsum(-self.dXf * lam / Hf**3)])
        J = np.zeros((N + 2, N + 2))
        J[:N, :N] = np.eye(N) - np.where(mask[:, None], dQn, 0.0)
        J[:N, N] = -np.where(mask, dQ0, 0.0)
        J[:N, N + 1] = -np.where(mask, dQs, 0.0)
        J[N, :N] = self.dcell
        kk = min(ic, N - 1)
        J[N + 1, :N] = dQn[kk]
        J[N + 1, N] = dQ0[kk]
        J[N + 1, N + 1] = dQs[kk]
        return F, H, xc, J

    def newton(self, lam, P, H0, Hs, tol=1e-10, maxit=40):
        N = self.N
        err = np.inf
        for it in range(maxit):
            F, _H, _xc, J = self.residual(P, H0, Hs, lam, jac=True)
            err = np.abs(F).max()
            if not np.isfinite(err):
                break
            if err < tol:
                return P, H0, Hs, it, err, True
            d = np.linalg.solve(J, -F)
            al = 1.0
            while True:
                Pn, H0n, Hsn = P + al * d[:N], H0 + al * d[N], Hs + al * d[N + 1]
                if (self.film(Pn, H0n).min() > 0.0 and Hsn > 0.0) or al < 1e-3:
                    break
                al *= 0.5
            P, H0, Hs = Pn, H0n, Hsn
        return P, H0, Hs, maxit, err, False


def _martin_start(pr, lam):
    X = pr.X
    H0 = RIGID_H_PER_LAMBDA * lam
    Hs = K_REYNOLDS * H0
    Hr = H0 + 0.5 * X**2
    dP = lam * (Hr - Hs) / Hr**3
    P = np.concatenate([[0.0], np.cumsum(0.5 * (dP[1:] + dP[:-1]) * np.diff(X))])
    P = np.where(X < math.sqrt(2.0 * (Hs - H0)), np.clip(P, 0.0, None), 0.0)
    P *= 0.5 * math.pi / (pr.dcell @ P)
    H0 = H0 - np.interp(0.0, X, pr.A @ P)
    return P, H0, Hs


@dataclass
class DimlessSolution:
    """Hertz-scaled steady solution: X, P, H (arrays); H0 (film constant), H_c = H(0), H_min, X_min, H_star
    (flux thickness, J = u_m h*), X_c (rupture), lam, newton iterations of the last step, residual."""

    X: np.ndarray
    P: np.ndarray
    H: np.ndarray
    H0: float
    H_c: float
    H_min: float
    X_min: float
    H_star: float
    X_c: float
    lam: float
    iterations: int
    residual: float


def _pack(pr, P, H0, Hs, lam, it, err):
    _F, H, xc = pr.residual(P, H0, Hs, lam)
    X = pr.X
    i = int(np.argmin(H))
    Hm, Xm = H[i], X[i]
    if 0 < i < len(X) - 1:  # vertex of the parabola through the three nodes around the discrete minimum
        c = np.polyfit(X[i - 1:i + 2], H[i - 1:i + 2], 2)
        if c[0] > 0:
            Xm = -c[1] / (2.0 * c[0])
            Hm = float(np.polyval(c, Xm))
    return DimlessSolution(X=X, P=P, H=H, H0=float(H0), H_c=float(np.interp(0.0, X, H)), H_min=float(Hm),
                           X_min=float(Xm), H_star=float(Hs), X_c=float(xc), lam=float(lam), iterations=int(it),
                           residual=float(err))


def solve_dimless(lam, n_core=601, n_in=140, n_out=60, elastic=True, lam_start=3.0, factor=1.5, tol=1e-10):
    """Solve the Hertz-scaled problem for speed parameter λ (see module docstring). Returns DimlessSolution.

    λ ≥ lam_start (or ``elastic=False``): Newton from the rigid Martin solution. Smaller λ: continuation
    λ_k = lam_start/factor^k down to λ, each step on its own grid, the previous pressure interpolated.
    Raises RuntimeError if Newton fails even after step halving.
    """
    lam = float(lam)
    if lam <= 0:
        raise ValueError("lam must be > 0")
    lam0 = lam if (lam >= lam_start or not elastic) else lam_start
    X = make_grid(lam0, n_core, n_in, n_out, elastic)
    pr = _Problem(X, elastic)
    P, H0, Hs = _martin_start(pr, lam0)
    P, H0, Hs, it, err, ok = pr.newton(lam0, P, H0, Hs, tol)
    if not ok:
        raise RuntimeError(f"smooth-EHL reference: Newton failed at lam={lam0:g} (residual {err:.2e})")
    cur = lam0
    while cur > lam * (1 + 1e-12):
        f = factor
        while True:
            nxt = max(cur / f, lam)
            Xn = make_grid(nxt, n_core, n_in, n_out, elastic)
            prn = _Problem(Xn, elastic)
            Pn = np.interp(Xn, pr.X, P, left=0.0, right=0.0)
            Pn *= 0.5 * math.pi / (prn.dcell @ Pn)
            Hc_old = np.interp(0.0, pr.X, pr.film(P, H0))
            H0n = Hc_old - np.interp(0.0, Xn, 0.5 * Xn**2 + prn.A @ Pn)
            res = prn.newton(nxt, Pn, H0n, Hs, tol)
            if res[5]:
                break
            f = math.sqrt(f)
            if f < 1.01:
                raise RuntimeError(f"smooth-EHL reference: continuation failed near lam={nxt:g}")
        P, H0, Hs, it, err, _ = res
        pr, cur = prn, nxt
    return _pack(pr, P, H0, Hs, cur, it, err)


# ---------------------------------------------------------------------------------------------------------------
# independent numerical reference solver (numpy/scipy; not the JAX simulator)


@dataclass
class SmoothEHLSolution:
    """Steady smooth-EHL solution in SI units.

    x [m], p [Pa], h [m] on the solver grid; h_c = h(0), h_min and x_min (outlet constriction), h_star (flux
    thickness; volume flux J = u_m h*, u_m = v/2), x_c (film rupture, Reynolds BC), lam (λ), a, p_H (Hertz), and the
    Hertz-scaled ``dimless`` solution. Profiles are for v > 0 (flat moving towards +x, inlet at x < 0); for v < 0
    mirror x → −x.
    """

    x: np.ndarray
    p: np.ndarray
    h: np.ndarray
    h_c: float
    h_min: float
    x_min: float
    h_star: float
    x_c: float
    lam: float
    a: float
    p_H: float
    dimless: DimlessSolution


def solve_smooth_line_contact(R, w, E_star, eta, v, n_core=601, elastic=True):
    """Solve the steady smooth isoviscous EHL line contact numerically (reference; numpy, seconds to a minute).

    Same physics as the package's smooth limit: gap h = h0 + x²/(2R) − (2/(πE*)) ∫ p ln|x − s| ds, Reynolds with
    Couette flux v h/2 (u_m = v/2) and p = p′ = 0 at the rupture, ∫ p dx = w. ``elastic=False`` gives the rigid
    (Martin) solution as a check. Cost grows as λ decreases (continuation from λ = 3); n_core = 601 gives ~1e-3
    relative accuracy on h_c for λ ≥ 1e-3 (use 1201+ below). Returns :class:`SmoothEHLSolution`.
    """
    g = literature_groups(R, w, E_star, eta, v)
    sol = solve_dimless(g["lam"], n_core=n_core, elastic=elastic)
    a, pH, hs = g["a"], g["p_H"], g["h_scale"]
    sgn = 1.0 if v >= 0 else -1.0
    x, p, h = sol.X * a, np.maximum(sol.P, 0.0) * pH, sol.H * hs
    if sgn < 0:  # mirror: inlet on the +x side
        x, p, h = -x[::-1], p[::-1], h[::-1]
    return SmoothEHLSolution(x=x, p=p, h=h, h_c=sol.H_c * hs, h_min=sol.H_min * hs, x_min=sgn * sol.X_min * a,
                             h_star=sol.H_star * hs, x_c=sgn * sol.X_c * a, lam=sol.lam, a=a, p_H=pH, dimless=sol)
