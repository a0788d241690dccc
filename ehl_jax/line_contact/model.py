"""One pure residual for the whole line-contact system (spec §9.3): gap (eq. 4) + Reynolds with cavitation
(eqs. 5–7) + load (eq. 2).

Unknowns y = [ln π_i (N), P_i = p_fluid,i/p_ref (N), u0/h_rms]. Using ln π (π = p_cont/(E*ξ)) for the mean gap
keeps ū > 0 and p_cont > 0 by construction and makes Newton well conditioned from full film (ū ≫ h_rms, where
ln π is linear in ū) to hard contact (where ū(π) is smooth while p_cont(ū) is stiff).

Scaled residuals (each dimensionless, tested in the max norm):
* gap: (ū_i − ū_elastic,i)/h_rms;
* Reynolds: φ(P_i, R_i) with R_i = (net outflow of cell i)/Q_i, Q_i = p_ref(G_{i−½} + G_{i+½}) + ½|v|ū*_i
  (+ Δx ū*_i/Δt in a time step), ū* = ū + δ h_rms, so R_i is an equivalent pressure error in units of
  p_ref = 2w/(πℓ), or a volume error relative to the cell's Couette flux and storage. φ is a smoothed NCP function (``Numerics.complementarity``:
  the smoothed minimum "chks", default, or Fischer–Burmeister "fb"): φ(a, b) = 0 ⇔ a ≥ 0, b ≥ 0, ab = ε²: p_fluid = 0 only where the
  film would otherwise lose fluid (diverging gap at the outlet), Reynolds/Swift–Stieber-type cavitation (spec §9.3);
  δ = ``Numerics.volume_floor`` (1e-6): inside a closed soft contact ū falls to 1e-20…1e-60 m (A/A0 → 1) and every
  term of the row is of that size; without the floor R_i there is a ratio of round-off-sized numbers, and the
  smoothed minimum switches such cells between the flooded and the cavitated branch at random (a single cavitated
  cell, gap 1e-32 m, inside a flooded closed zone). The film front invading such a contact then stalled Newton at
  steps of 1e-9 s. With the floor a closed cell's volume balance is measured against a film of δ h_rms: its R_i is
  small and it stays on the flooded branch unless its pressure falls to zero. Where ū ≫ δ h_rms the row is
  unchanged (relative change ≤ δ h_rms/ū), and the solution of φ = 0 itself changes only at the ε² level of the
  smoothing (P·R = ε²).
* load: (∫p0 dx − w)/w.
"""

from __future__ import annotations

import equinox as eqx
import jax
import jax.numpy as jnp

from .. import _config  # noqa: F401
from ..rheology import is_newtonian, viscosity
from .elasticity import ElasticOperators, elastic_gap, elastic_operators, influence_matrix
from .grid import Grid, Numerics, length_scale, make_grid
from .reynolds import face_fluxes, net_outflow

#: relative round-off allowance of the gap rows in the convergence test (:meth:`Model.test_weights`): of the local
#: gap, and of the elastic displacement scale 4w/(π²E*)
GAP_ROUNDOFF = 1e-4
DISPLACEMENT_ROUNDOFF = 1e-3


class Transient(eqx.Module):
    """Time-step data for the θ-method: ū^n, net outflow^n, Δt and θ (1 = implicit Euler, ½ = Crank–Nicolson)."""

    gap_prev: jax.Array
    out_prev: jax.Array
    dt: jax.Array
    theta: jax.Array


class Model(eqx.Module):
    """Case + tables + grid at one speed: everything the residual needs (a pytree; case leaves are traced)."""

    ct: object  # CaseTables
    grid: Grid
    M: jax.Array
    num: Numerics = eqx.field(static=True)
    ops: ElasticOperators | None = None  # K⁻¹ and its products, for the "elastic" linear solver

    @classmethod
    def build(cls, ct, speed_for_grid, num: Numerics, M=None, ops=None):
        """The model on the grid of ``speed_for_grid`` (m/s). ``M`` or ``ops`` (:class:`ElasticOperators`): the
        influence matrix (and the kernel inverse of the "elastic" solver), if already at hand — they depend on the
        grid only through x/ℓ, i.e. on ``num`` alone (:func:`unit_elastic_operators`); else built here."""
        grid = make_grid(length_scale(ct.case, speed_for_grid), num)
        if ops is None and M is None and num.linear_solver.kernel_inverse:
            ops = elastic_operators(grid)
        if ops is not None:
            return cls(ct=ct, grid=grid, M=ops.M, num=num, ops=ops)
        return cls(ct=ct, grid=grid, M=influence_matrix(grid) if M is None else M, num=num)

    @property
    def n(self) -> int:
        return self.num.n_cells

    @property
    def p_ref(self):
        """Pressure scale 2w/(πℓ), Pa: the Hertz peak for soft contacts, the hydrodynamic pressure for stiff ones."""
        return 2.0 * self.ct.case.load / (jnp.pi * self.grid.ell)

    def unpack(self, y):
        n = self.n
        return y[:n], y[n : 2 * n], y[2 * n]

    def fields(self, y, friction: bool = True) -> dict:
        """Physical fields of a state vector (SI units); ``friction=False``: without the friction factors (the
        fields of the residual)."""
        ct, num = self.ct, self.num
        lp, P, lu = self.unpack(y)
        h = ct.case.h_rms
        s = ct.tab.s_of_log_pi(lp)
        gap = h * s  # = ct.gap_of(lp)
        fac = ct.factors_of(lp, s, friction)
        p_f = P * self.p_ref
        return dict(
            lp=lp, gap=gap, p_cont=ct.p_cont_of(lp), p_fluid=p_f, u0=h * lu, factors=fac,
            K=gap**3 * fac["phi_p"] + num.phi_floor * h**3, S=gap + h * fac["phi_s"], area=ct.area_of(lp),
        )

    def fluxes(self, F: dict, v):
        """Face fluxes J (m²/s) and Poiseuille conductances G of the fields ``F`` at sliding speed v (m/s).

        A non-Newtonian or pressure-dependent lubricant enters the Poiseuille term through the effective viscosity
        of each cell, η(|v|/ū, p_fluid) (:mod:`ehl_jax.rheology`): the conductance ū³φ_p/(12η) at the mean Couette
        shear rate and the local pressure, the usual lubrication approximation (spec §8.3 [D]; the Poiseuille shear
        itself does not thin the fluid here). The Couette flux ½vS does not depend on the viscosity."""
        c = self.ct.case
        K = F["K"]
        if not is_newtonian(c):
            K = K * (c.viscosity / viscosity(c, v / F["gap"], F["p_fluid"]))
        return face_fluxes(F["p_fluid"], F["gap"], F["S"], K, v, self.grid, c.viscosity, self.num.couette)

    def outflow(self, F: dict, v):
        J, G = self.fluxes(F, v)
        return net_outflow(J), G

    def _reynolds_rows(self, lp, P, lu, v, tr):
        """Complementarity rows φ(P_i, R_i): local in (ln π, P) — row i touches cells i−b … i+b only."""
        y = jnp.concatenate([lp, P, lu[None]])
        F = self.fields(y, friction=False)
        out, G = self.outflow(F, v)
        film = F["gap"] + self.num.volume_floor * self.ct.case.h_rms  # the volume scale (module docstring)
        Q = self.p_ref * (G[:-1] + G[1:]) + 0.5 * jnp.abs(v) * film
        if tr is not None:
            out = self.grid.dx * (F["gap"] - tr.gap_prev) / tr.dt + tr.theta * out + (1.0 - tr.theta) * tr.out_prev
            Q = Q + self.grid.dx * film / tr.dt
        return self.num.complementarity(P, out / Q, self.num.fb_eps)

    def residual(self, y, v, tr: Transient | None = None):
        """Scaled residual vector (2N+1,) at sliding speed v (m/s); with ``tr`` the θ-method time step."""
        c = self.ct.case
        lp, P, lu = self.unpack(y)
        gap = self.ct.gap_of(lp)
        p0 = self.ct.p_cont_of(lp) + P * self.p_ref
        u0 = c.h_rms * lu  # u0 itself (not its log): in full contact u0 → 0 and ln u0 would be a singular unknown
        r_gap = (gap - elastic_gap(u0, p0, self.grid, self.M, c)) / c.h_rms
        r_rey = self._reynolds_rows(lp, P, lu, v, tr)
        r_load = (jnp.sum(p0 * self.grid.dx) - c.load) / c.load
        return jnp.concatenate([r_gap, r_rey, r_load[None]])

    def _blocks(self, y, v, tr):
        """The pieces of the Jacobian: gap-row diagonal dgap/h, ∂p_cont/∂ln π, the elastic factor k/h, the banded
        Reynolds block ∂R/∂ln π (dense array, half-bandwidth b) and the three diagonals of ∂R/∂P (Poiseuille flux
        couples only neighbouring cells; the Couette flux depends on ln π alone, and Q on ln π and, with a
        pressure-dependent viscosity, on P of the same neighbours)."""
        n, c = self.n, self.ct.case
        lp, P, lu = self.unpack(y)
        ones = jnp.ones_like(lp)
        _, dgap = jax.jvp(self.ct.gap_of, (lp,), (ones,))
        _, dpc = jax.jvp(self.ct.p_cont_of, (lp,), (ones,))
        h = c.h_rms
        k = 2.0 * self.grid.ell / (jnp.pi * c.e_star)
        idx = jnp.arange(n)

        def colour_cols(fun, x0, b):
            nc = 2 * b + 1
            seeds = (idx[None, :] % nc == jnp.arange(nc)[:, None]).astype(x0.dtype)
            # the JVP vmapped over the colour seeds: the primal rows are not batched, so they are evaluated once
            # (a jax.linearize first gives the same program and takes ~1.3x as long to trace)
            cols = jax.vmap(lambda s: jax.jvp(fun, (x0,), (s,))[1])(seeds)
            # diagonal o (J[i, i+o]) for o = −b … b, each of length n (entries past the ends are zero)
            return [jnp.where((idx + o >= 0) & (idx + o < n), cols[(idx + o) % nc, idx], 0.0) for o in range(-b, b + 1)]

        b = self.num.couette.half_bandwidth  # of ∂R/∂ln π
        dl = colour_cols(lambda a: self._reynolds_rows(a, P, lu, v, tr), lp, b)
        J_rl = jnp.zeros((n, n))
        for o, d in zip(range(-b, b + 1), dl):
            J_rl = J_rl + (jnp.diag(d[: n - o], o) if o >= 0 else jnp.diag(d[-o:], o))
        rp = colour_cols(lambda q: self._reynolds_rows(lp, q, lu, v, tr), P, 1)
        return dict(dg=dgap / h, dpc=dpc, kh=k / h, J_rl=J_rl, dl=dl, rp=rp)

    def jacobian(self, y, v, tr: Transient | None = None):
        """Dense Jacobian of :meth:`residual`, assembled from its structure: the elastic block is
        diag + (2ℓ/(πE*h)) M diag(∂p0/∂y); the Reynolds rows are banded in ln π (half-bandwidth 1, or 2 with
        second-order upwinding) and tridiagonal in P, obtained by colour-grouped forward-mode products; the load row
        and the u0 column are explicit. Equals ``jax.jacfwd(residual)`` (tested) at a fraction of the cost."""
        n, c = self.n, self.ct.case
        B = self._blocks(y, v, tr)
        lo, di, up = B["rp"]
        J_rp = jnp.diag(di) + jnp.diag(lo[1:], -1) + jnp.diag(up[:-1], 1)
        J_gl = jnp.diag(B["dg"]) + B["kh"] * self.M * B["dpc"][None, :]
        J_gp = (B["kh"] * self.p_ref) * self.M
        dx = self.grid.dx
        top = jnp.concatenate([J_gl, J_gp, -jnp.ones((n, 1))], axis=1)
        mid = jnp.concatenate([B["J_rl"], J_rp, jnp.zeros((n, 1))], axis=1)
        bot = jnp.concatenate([B["dpc"] * dx / c.load, self.p_ref * dx / c.load, jnp.zeros(1)])[None, :]
        return jnp.concatenate([top, mid, bot], axis=0)

    def linear_solver(self, v, tr: Transient | None = None):
        """``(factor, solve)`` for Newton's linear systems J(y)·d = b, by the scheme of ``Numerics.linear_solver``.

        :class:`~ehl_jax.line_contact.linear_solvers.ElasticLU` ("elastic", default): eliminate the total
        pressure through the gap rows. With M = K − 1 k0ᵀ (K the plain log-kernel matrix, invertible, its inverse
        built once per grid pattern) the gap rows
        D dl + (k/h) M q − du = b_g, q = ∂p_c/∂ln π · dl + p_ref dP, give q = (h/k) K⁻¹(b_g − D dl + dU) with
        dU = du + (k/h) k0ᵀ q; the Reynolds and load rows then leave an (N+1)² system in (dl, dU),
        (k/h) p_ref ∂R/∂ln π − (k/h) ∂R/∂P diag(∂p_c/∂ln π) − ∂R/∂P K⁻¹ D (the load row's ∂p_c terms cancel):
        one tridiagonal-times-dense product, banded updates and an (N+1)² LU; no inverse of ∂R/∂P is needed.
        :class:`~ehl_jax.line_contact.linear_solvers.SchurLU` ("schur"): eliminate the fluid pressure through
        the Reynolds rows, whose ∂R/∂P block is tridiagonal — dP = z − X·dln π with X = (∂R/∂P)⁻¹ ∂R/∂ln π, z = (∂R/∂P)⁻¹ b_R — leaving the (N+1)² system
        diag(dgap/h) + (k/h) (M diag(∂p_c/∂ln π) − p_ref Y ∂R/∂ln π) in (ln π, u0), Y = M (∂R/∂P)⁻¹: a tridiagonal
        solve with N right-hand sides (a Thomas sweep without pivoting: ∂R/∂P must be diagonally dominant), banded
        products and an (N+1)² LU. Same LU size as "elastic", a slower factorisation (benchmarks/stribeck.py).
        :class:`~ehl_jax.line_contact.linear_solvers.DenseLU` ("dense"): partial-pivoting LU of the whole
        Jacobian (the reference).
        """
        return self.num.linear_solver(self, v, tr)

    def test_weights(self, y):
        """Factors of |residual| in the convergence test (the Newton iterates do not depend on them): 1, except for
        the gap rows, h/(h + GAP_ROUNDOFF·ū + DISPLACEMENT_ROUNDOFF·D) with D = 4w/(π²E*) = (2ℓ/(πE*))·p_ref, the
        scale of the elastic displacement. The gap row (ū − ū_elastic)/h has a round-off floor of ~1e-16 of the
        terms it subtracts: of ū itself where the gap is 10⁶ h_rms (the far field of a smooth, stiff contact), and of
        the displacement (≈ 1e-13 D after the log-kernel sums) where the surfaces touch. Where either floor reaches
        the tolerance (h_rms of 1 nm under a 10 µm displacement), Newton would hunt for lucky round-off; the weights
        demand a gap accuracy of tol·(GAP_ROUNDOFF·ū + DISPLACEMENT_ROUNDOFF·D) (1e-13 ū, 1e-12 D) there instead,
        and change the test by < 2 % wherever ū ≲ 100 h_rms and D ≲ 10 h_rms."""
        c = self.ct.case
        h = c.h_rms
        D = 4.0 * c.load / (jnp.pi**2 * c.e_star)
        gap = self.ct.gap_of(y[: self.n])
        return jnp.concatenate([h / (h + GAP_ROUNDOFF * gap + DISPLACEMENT_ROUNDOFF * D), jnp.ones(self.n + 1)])

    def block_norms(self, r, y=None):
        """Max-norm of each residual block: gap, Reynolds, load (weighted as in the convergence test if y is
        given)."""
        n = self.n
        if y is not None:
            r = r * self.test_weights(y)
        return jnp.stack([jnp.max(jnp.abs(r[:n])), jnp.max(jnp.abs(r[n : 2 * n])), jnp.abs(r[2 * n])])

    # -- initial guesses --------------------------------------------------------------------------------------
    def cavitation_floor(self, y):
        """``y`` with its fluid pressures floored at zero: for an extrapolated guess (a time step's
        predictor). A cavitated cell's pressure is ~0 (P·R = ε²); extrapolated below zero it starts Newton on the
        wrong branch of the complementarity, and where a cavitation front sweeps the far field after a speed
        reversal (pressures of 1e-8…1e-5 p_ref) Newton then needs damped iterations to bring each cell back."""
        n = self.n
        return y.at[n : 2 * n].set(jnp.maximum(y[n : 2 * n], 0.0))

    def dry_guess(self):
        """Rough-Hertz start: Hertz pressure inside |x| < a, the Hertz gap outside (spec §2.3, §16 item 8)."""
        ct, c = self.ct, self.ct.case
        a = jnp.sqrt(4.0 * c.load * c.radius / (jnp.pi * c.e_star))
        pH = 2.0 * c.load / (jnp.pi * a)
        X = jnp.abs(self.grid.x) / a
        inside = X < 1.0
        p = pH * jnp.sqrt(jnp.clip(1.0 - X**2, 1e-6, 1.0))
        Xo = jnp.maximum(X, 1.0)
        # floored root: inside the Hertz zone (Xo = 1, masked below) √ has an infinite derivative, and reverse mode
        # would multiply it by the zero cotangent of the masked branch (0·∞ = NaN in ∂/∂E*, R, w)
        root = jnp.sqrt(jnp.maximum(Xo**2 - 1, 1e-30))
        g_out = (a**2 / (2 * c.radius)) * (Xo * root - jnp.log(Xo + root))
        g_c = ct.gap_of(jnp.log(pH / ct.pressure_scale))
        lp_in = jnp.log(p / ct.pressure_scale)
        lp_out = ct.tab.log_pi_of_s_fn((g_c + g_out) / c.h_rms)
        lp = jnp.where(inside, lp_in, jnp.minimum(lp_out, lp_in))
        lu = g_c / c.h_rms
        return jnp.concatenate([lp, jnp.zeros(self.n), lu[None]])

    def film_guess(self, h_c):
        """Full-film start with central film h_c (m): ū = h_c + the Hertz gap outside the Hertz zone (the
        undeformed x²/(2R) far out), and the load carried by the fluid as an elliptical pressure of half-width
        b = max(a, ½(2R h_c)^½) (the Hertz zone of a soft contact, the pressure zone of a rigid one)."""
        ct, c = self.ct, self.ct.case
        a = jnp.sqrt(4.0 * c.load * c.radius / (jnp.pi * c.e_star))
        b = jnp.maximum(a, 0.5 * jnp.sqrt(2.0 * c.radius * h_c))
        x = self.grid.x
        X = jnp.abs(x) / a
        Xo = jnp.maximum(X, 1.0)
        root = jnp.sqrt(jnp.maximum(Xo**2 - 1, 1e-30))
        gap = h_c + (a**2 / (2 * c.radius)) * (Xo * root - jnp.log(Xo + root))
        lp = ct.tab.log_pi_of_s_fn(gap / c.h_rms)
        Xb = x / b
        p = (2.0 * c.load / (jnp.pi * b)) * jnp.sqrt(jnp.clip(1.0 - Xb**2, 0.0, 1.0))
        # the discrete load of the ellipse, exactly w (coarse cells under a narrow zone): rescale
        p = p * c.load / jnp.maximum(jnp.sum(p * self.grid.dx), 1e-300)
        p_f = jnp.maximum(p - ct.p_cont_of(lp), 0.0)
        return jnp.concatenate([lp, p_f / self.p_ref, (h_c / c.h_rms)[None]])

    def remap(self, y_old, old: "Model"):
        """Map a state from another grid (continuation in speed): ln π and p_fluid interpolated in x; beyond the
        old domain the gap is extended by x²/(2R) and converted to ln π."""
        F = old.fields(y_old, friction=False)
        x_old, x = old.grid.x, self.grid.x
        R = self.ct.case.radius
        g = jnp.interp(x, x_old, F["gap"])
        edge_l, edge_r = x_old[0], x_old[-1]
        g = jnp.where(x < edge_l, F["gap"][0] + (x**2 - edge_l**2) / (2 * R), g)
        g = jnp.where(x > edge_r, F["gap"][-1] + (x**2 - edge_r**2) / (2 * R), g)
        P = jnp.interp(x, x_old, y_old[old.n : 2 * old.n], left=0.0, right=0.0) * (old.p_ref / self.p_ref)
        # ln π itself inside the old domain (exact where the grids coincide; the gap → ln π table inversion would
        # add its own ~1e-4 error to every warm start), from the extended gap outside
        inside = (x >= edge_l) & (x <= edge_r)
        lp = jnp.where(inside, jnp.interp(x, x_old, y_old[: old.n]),
                       self.ct.tab.log_pi_of_s_fn(g / self.ct.case.h_rms))
        return jnp.concatenate([lp, P, y_old[-1:]])
