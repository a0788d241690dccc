"""Dimensionless groups of the smooth line contact, shared by the soft-EHL film formulas
(:mod:`ehl_jax.reference.soft_ehl`) and the numerical reference solver (:mod:`ehl_jax.reference.soft_ehl_solver`):
the literature's (U, W), Moes' (U_Σ, M), the Hertz scales and the speed parameter λ. Conventions: see
:mod:`ehl_jax.reference.soft_ehl`."""

from __future__ import annotations

import math

from .hertz import hertz_half_width, hertz_peak_pressure
from .rigid import C_REYNOLDS


# ---------------------------------------------------------------------------------------------------------------
# groups and conversions
def literature_groups(R, w, E_star, eta, v):
    """Dimensionless groups in all conventions used here, as a dict.

    ``U_spec`` = η|v|/(E*R), ``W_spec`` = w/(E*R) (physics-spec §11); ``u_m`` = |v|/2; ``E_prime`` = 2E*;
    ``U`` = η u_m/(E′R), ``W`` = w/(E′R) (Dowson/Hamrock); ``U_sum`` = η|v|/(E′R) (Moes U_Σ, u_s = v);
    ``M`` = W U_Σ^{−1/2} (Moes load parameter, isoviscous: L = 0); ``lam`` = λ (Hertz-scaled speed);
    ``a``, ``p_H`` (Hertz); ``h_scale`` = a²/R (film thickness unit of the Hertz-scaled problem).
    """
    vv = abs(float(v))
    Ep = 2.0 * E_star
    um = 0.5 * vv
    U = eta * um / (Ep * R)
    W = w / (Ep * R)
    Us = eta * vv / (Ep * R)
    a = hertz_half_width(R, w, E_star)
    return {
        "U_spec": eta * vv / (E_star * R),
        "W_spec": w / (E_star * R),
        "u_m": um,
        "E_prime": Ep,
        "U": U,
        "W": W,
        "U_sum": Us,
        "M": W / math.sqrt(Us) if Us > 0 else math.inf,
        "lam": speed_parameter(R, w, E_star, eta, v),
        "a": a,
        "p_H": hertz_peak_pressure(R, w, E_star),
        "h_scale": a * a / R,
    }


def speed_parameter(R, w, E_star, eta, v):
    """λ = 12 η u_m R²/(a³ p_H) = (3π²/2) η u_m R E*/w², u_m = |v|/2 (dimensionless).

    Hertz-scaled Reynolds equation: d/dX(H³ dP/dX) = λ dH/dX with X = x/a, P = p/p_H, H = hR/a².
    """
    return 1.5 * math.pi**2 * eta * (0.5 * abs(float(v))) * R * E_star / w**2


#: rigid (Martin, Reynolds BC) central film in Hertz units: H0 = C_R · 2/(12π) · λ
RIGID_H_PER_LAMBDA = C_REYNOLDS * 2.0 / (12.0 * math.pi)
