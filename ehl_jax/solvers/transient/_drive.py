"""Rig compliance (``Case.drive = "spring"``): the sliding flat is pulled through a spring by the prescribed motion.

The seed attributes the start of its measured ramps to the "lateral deformation dynamics of the instrumented
measurement arm" (seed §4.2). With a spring drive the kinematics of a run are the motion of the drive x_d(t)
(v_d = dx_d/dt), and the flat, of mass m per unit contact length, slides at its own speed v, a state of the run:

    m dv/dt = k s − F(v, film),    ds/dt = v_d(t) − v,

with s = x_d − x the stretch of the spring (k per unit contact length, N/m²) and F = −∫τ̄ dx the friction force
per unit length on the flat (seed eqs. 8–12 at the speed v). m = 0 makes the first equation the quasi-static force
balance k s = F (a massless arm). The spring force over the load, k s/w, is what an instrumented arm measures:
``mu_drive`` of the result; ``sliding_speed`` is v. Both equations are discretised with the same θ-scheme (θ, BDF2
coefficients, start-up and repair steps) as the film and solved in one Newton system with it, the state
y = [film (2N+1), v/V, k s/w] (V = 1 m/s). Its Jacobian is the film's bordered by two rows and one column
(∂film/∂v); the linear solves eliminate the two border unknowns with the film's own factorisation (one extra
film solve per factorisation and a 2×2 Schur complement), so implicit differentiation and the discrete adjoint of
the transient engines carry over unchanged: k, m and v_c are differentiable Case fields (``ej.fit``).

Coulomb's contact friction τ1·A/A0·sgn(v) is set-valued at v = 0 (stick). Here sgn(v) is regularised as
v/(v² + v_c²)^½ (``Case.creep_speed`` v_c, default 1 µm/s): a sticking flat creeps at |v| < v_c while the spring
loads it, and breaks loose when k s exceeds the static contact friction τ1∫A/A0 dx plus the fluid's share. This
is a modelling choice [D], not the seed's; results below v ≈ 10 v_c depend on v_c. Everything else of the film
model (flow and friction factors, rheology, cavitation) is the prescribed-kinematics model at the speed v.

Sources: the spring–mass–friction oscillator is the standard model of stick-slip in a compliant tribometer
(Rabinowicz, *Friction and Wear of Materials*; Persson, *Sliding Friction*, on stick-slip); its coupling to the
film model is derived here [D]. Checked against the closed-form oscillator, the energy balance and the limit
k → ∞ (tests/test_drive.py).
"""

from __future__ import annotations

import math

import jax
import jax.numpy as jnp

from ... import _config  # noqa: F401
from ...friction import observables
from ...line_contact.model import Model, Transient
from ..newton import newton_solve

#: the speed unit of the state's v entry, m/s
V_SCALE = 1.0
#: steps per period 2π(m/k)^½ of the spring–mass oscillation at most (the a-priori largest step of a driven run)
STEPS_PER_PERIOD = 16
#: entries of the drive appended to the film state, the gap vector and the outflow vector
N_DRIVE = 2


def cap_dt_max(case, dt_max, t_end: float, n_min: int):
    """The largest step of a run (s): ``dt_max`` (default t_end/n_min), with a spring drive of mass m > 0 at most
    1/STEPS_PER_PERIOD of the period 2π(m/k)^½, so that a breakloose, which excites the oscillator, is resolved
    (Crank–Nicolson does not damp an unresolved oscillation). Traced fields (inside jax.jit) leave it as it is."""
    if case.drive != "spring":
        return dt_max
    try:
        cap = float(oscillator_step(case))
    except (TypeError, jax.errors.ConcretizationTypeError):
        return dt_max
    if not math.isfinite(cap):  # massless
        return dt_max
    return min(float(dt_max) if dt_max is not None else t_end / n_min, cap)


def oscillator_step(case):
    """2π(m/k)^½/STEPS_PER_PERIOD (s; +inf for a massless drive), traceable (the compiled march's largest step)."""
    m, k = jnp.asarray(case.drive_mass, jnp.float64), jnp.asarray(case.drive_stiffness, jnp.float64)
    return jnp.where(m > 0.0, 2.0 * jnp.pi * jnp.sqrt(jnp.maximum(m, 0.0) / k) / STEPS_PER_PERIOD, jnp.inf)


def is_driven(model: Model, y) -> bool:
    """Whether the state ``y`` carries the drive's two entries (static: from the shape)."""
    return y.shape[0] == 2 * model.n + 1 + N_DRIVE


def film_part(model: Model, y):
    return y[: 2 * model.n + 1]


def sliding_speed(model: Model, y):
    """v (m/s) of a driven state."""
    return V_SCALE * y[2 * model.n + 1]


def direction(case, v):
    """The regularised sgn(v) of the contact friction, v/(v² + v_c²)^½."""
    return v / jnp.sqrt(v * v + case.creep_speed**2)


def force_ratio(model: Model, y_film, v):
    """Friction force per unit length on the flat over the load, F/w = −∫τ̄ dx / w, signed with v (–)."""
    return observables(model, y_film, v, direction=direction(model.ct.case, v))["force_ratio"]


def film_transient(model: Model, tr: Transient) -> Transient:
    """The film's part of an augmented step (the gap and outflow vectors carry the drive's entries last)."""
    n = model.n
    return Transient(gap_prev=tr.gap_prev[:n], out_prev=tr.out_prev[:n], dt=tr.dt, theta=tr.theta)


def augment(model: Model, y_film, v):
    """A driven state from a film state at sliding speed v (m/s), the spring in equilibrium: k s = F."""
    return jnp.concatenate([y_film, jnp.stack([v / V_SCALE, force_ratio(model, y_film, v)])])


def rates(model: Model, y, v_drive, fw):
    """The drive's entries of the gap and outflow vectors: (v/V, k s/w) and their rates
    ((k s − F)/w, (v_d − v)/V) (the right-hand sides of the two equations, scaled); ``fw`` = F/w of the state
    (:func:`force_ratio`)."""
    v, sig = sliding_speed(model, y), y[2 * model.n + 2]
    return jnp.stack([v / V_SCALE, sig]), jnp.stack([sig - fw, (v_drive - v) / V_SCALE])


def residual(model: Model, y, v_drive, tr: Transient):
    """Film residual at the sliding speed, then the two drive rows (scaled: force over load; speed over V)."""
    c, n = model.ct.case, model.n
    yf, v = film_part(model, y), sliding_speed(model, y)
    Yv, sig = y[2 * n + 1], y[2 * n + 2]
    r_film = model.residual(yf, v, film_transient(model, tr))
    fw = force_ratio(model, yf, v)
    th, dt, w = tr.theta, tr.dt, c.load
    gb, ob = tr.gap_prev[n:], tr.out_prev[n:]
    r_v = (c.drive_mass * V_SCALE / w) * (Yv - gb[0]) / dt - th * (sig - fw) - (1.0 - th) * ob[0]
    r_s = (w / (c.drive_stiffness * V_SCALE)) * (sig - gb[1]) / dt - th * (v_drive - v) / V_SCALE - (1.0 - th) * ob[1]
    return jnp.concatenate([r_film, jnp.stack([r_v, r_s])])


def linear_solver(model: Model, v_drive, tr: Transient):
    """``(factor, solve)`` for the bordered Jacobian [[J, a, 0], [θ cᵀ, d11, −θ], [0, θ, d22]]: J the film
    Jacobian (its own structured factorisation), a = V ∂film/∂v, c = ∂(F/w)/∂y_film; the border unknowns are
    eliminated through the 2×2 Schur complement. Linear in the right-hand side (JAX transposes it for the
    adjoint)."""
    c, n = model.ct.case, model.n
    trf = film_transient(model, tr)
    th, dt, w = tr.theta, tr.dt, c.load
    _, fsolve = model.linear_solver(jnp.zeros(()), trf)  # the film's solve applies its factors: no v of its own

    def factor(y):
        yf, v = film_part(model, y), sliding_speed(model, y)
        ffac, _ = model.linear_solver(v, trf)
        f = ffac(yf)
        _, a = jax.jvp(lambda vv: model.residual(yf, vv, trf), (v,), (jnp.ones_like(v),))
        Ja = fsolve(f, V_SCALE * a)
        crow = jax.grad(lambda yy: force_ratio(model, yy, v))(yf)
        _, dfv = jax.jvp(lambda vv: force_ratio(model, yf, vv), (v,), (jnp.ones_like(v),))
        s00 = (c.drive_mass * V_SCALE / w) / dt + th * V_SCALE * dfv - th * jnp.dot(crow, Ja)
        s01, s10, s11 = -th, th, w / (c.drive_stiffness * V_SCALE * dt)
        return dict(f=f, Ja=Ja, c=th * crow, s=jnp.stack([s00, s01, s10, s11]))

    def solve(F, b):
        nf = 2 * n + 1
        x0 = fsolve(F["f"], b[:nf])
        e0, e1 = b[nf] - jnp.dot(F["c"], x0), b[nf + 1]
        s00, s01, s10, s11 = F["s"]
        det = s00 * s11 - s01 * s10
        z0 = (s11 * e0 - s01 * e1) / det
        z1 = (s00 * e1 - s10 * e0) / det
        return jnp.concatenate([x0 - F["Ja"] * z0, jnp.stack([z0, z1])])

    return factor, solve


def _residual_args(y, args):
    model, v, tr = args
    return residual(model, y, v, tr)


def _weights(y, args):
    model = args[0]
    return jnp.concatenate([model.test_weights(film_part(model, y)), jnp.ones(N_DRIVE)])


def _linsolve(args):
    model, v, tr = args
    return linear_solver(model, v, tr)


def solve_step(model: Model, v_drive, guess, tr: Transient, factors=None, use_factors=None):
    """Newton solve of one driven step (film + drive), differentiable by the implicit function theorem;
    ``factors``: as in :func:`~ehl_jax.solvers.steady.solve_state`."""
    num = model.num
    return newton_solve(_residual_args, guess, (model, v_drive, tr), tol=num.tol, max_iter=num.max_iter,
                        max_dlog=num.max_dlog, n_log=num.n_cells, linsolve=_linsolve, weights=_weights,
                        factors=factors, use_factors=use_factors)
