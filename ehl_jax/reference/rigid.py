"""Rigid cylinder on a sliding flat, isoviscous Newtonian fluid, line contact (Martin 1916 problem).

Package conventions
-------------------
The cylinder (radius R) is still and the smooth flat slides at velocity ``v`` (m/s, sign = direction along +x).
The Couette flux is v·h/2, i.e. the mean entrainment speed of the lubrication literature is

    u_m = (u_1 + u_2)/2 = v/2 .

Every function here takes the package's ``v``; the literature constants are quoted for u_m. Speeds are signed: for
v < 0 the inlet is on the +x side and every profile is the mirror image x → −x. No elasticity enters (the result
does not depend on E*). SI units throughout: R, h0, x in m; η in Pa·s; v in m/s; w in N/m; p in Pa; forces per unit
length in N/m.

Problem and closed-form solution (derived here; cf. Martin, Engineering 102, 119 (1916); Hamrock, Schmid &
Jacobson, *Fundamentals of Fluid Film Lubrication*, 2nd ed. 2004, ch. 8 "rigid cylinder near a plane")
---------------------------------------------------------------------------------------------------------------
Gap (parabolic approximation) h(x) = h0 + x²/(2R). Steady Reynolds equation with flux J = u_m h*:

    d/dx (h³ dp/dx) = 12 η u_m dh/dx    ⇔    dp/dx = 12 η u_m (h − h*)/h³ .

With x = ℓ tan θ, ℓ = (2 R h0)^{1/2}, h = h0 sec²θ, dx = ℓ sec²θ dθ:

    p(θ) = (12 η u_m / h0) (2R/h0)^{1/2} [ G2(θ) − k G4(θ) ] ,    k = h*/h0,

where G2(θ) = ∫_{θ_in}^{θ} cos²φ dφ and G4(θ) = ∫_{θ_in}^{θ} cos⁴φ dφ (θ_in = −π/2 for a fully flooded inlet):
∫cos² = θ/2 + sin2θ/4, ∫cos⁴ = 3θ/8 + sin2θ/4 + sin4θ/32.

* **Reynolds / Swift–Stieber** outlet (p = dp/dx = 0 at the film rupture x_c > 0): then h(x_c) = h*, i.e.
  k = sec²θ_c, and θ_c solves G2(θ_c) − sec²θ_c G4(θ_c) = 0. Fully flooded: θ_c = 0.443554334…,
  tan θ_c = 0.475129920…, k = 1.225748441…
* **Half-Sommerfeld**: full-Sommerfeld antisymmetric solution (p = 0 at ±∞ gives k = ∫h⁻² / ∫h⁻³ = 4/3) with the
  negative half (x > 0) set to zero.

Load (integration by parts, x dx = R dh, exact for the parabolic gap):
w = −∫ x p′ dx = 12 η u_m R [F(h_in) − F(h_end)], F(h) = −1/h + h*/(2h²), h_end = h* (Reynolds) or h0 (half-S.).
Fully flooded (h_in → ∞):

    Reynolds:        w = 6 η u_m R / h* = C_R η u_m R / h0,   C_R = 6 cos²θ_c = 4.894968494…
    half-Sommerfeld: w = 4 η u_m R / h0,                      C_HS = 4 (exactly)
    ratio C_R / C_HS = 1.223742123…  (the "≈ 22 % more load" of physics-spec §16.5).

In the package's speed:  h0 = C η (v/2) R / w, i.e. h0 = 2.447484 η v R / w (Reynolds), 2 η v R / w (half-S.).
Martin's classical "h0 = 4.9 η U R / w" is the same statement with U = u_m (often quoted as 2.45 η u_s R/w with
u_s = u1 + u2). The constants are recomputed at import (brentq on the closed form) and independently by adaptive
quadrature of the Reynolds equation in x (:func:`martin_constants_quadrature`).

Friction on the sliding flat (shear stress at the lower wall, physics-spec eq. 9–10):
τ(x) = −η v / h − (h/2) dp/dx. The Couette part needs a film-content model where p = 0 (cavity):
``cavity="full"`` (gap filled with fluid everywhere: the package's non-mass-conserving truncation),
``"streamers"`` (Jakobsson–Floberg–Olsson picture: film fraction h*/h behind the rupture) or ``"none"``.
Fully flooded, infinite domain, ``cavity="full"``: F_Couette = −η v π (2R/h0)^{1/2};
Poiseuille part −6 η u_m (2R/h0)^{1/2} × [π/6] (half-S.) or × [(θ_c + π/2) − sec²θ_c (θ_c/2 + sin2θ_c/4 + π/4)]
(Reynolds).
"""

from __future__ import annotations

import math

import numpy as np
from scipy import integrate, optimize

__all__ = [
    "C_HALF_SOMMERFELD",
    "C_REYNOLDS",
    "K_REYNOLDS",
    "RATIO_REYNOLDS_HALF_SOMMERFELD",
    "TAN_THETA_C",
    "THETA_C",
    "martin_constants",
    "martin_constants_quadrature",
    "mean_speed",
    "rigid_flux",
    "rigid_friction",
    "rigid_load",
    "rigid_max_pressure",
    "rigid_min_film",
    "rigid_outlet",
    "rigid_piezoviscous_load",
    "rigid_piezoviscous_min_film",
    "rigid_pressure",
]

_BCS = ("reynolds", "half-sommerfeld")


def mean_speed(v):
    """Mean entrainment speed u_m = v/2 for a flat sliding at v under a still cylinder [m/s]."""
    return 0.5 * np.asarray(v, dtype=float) if np.ndim(v) else 0.5 * float(v)


# ---------------------------------------------------------------------------------------------------------------
# θ-space antiderivatives
def _I2(t):
    return 0.5 * t + 0.25 * np.sin(2.0 * t)


def _I4(t):
    return 0.375 * t + 0.25 * np.sin(2.0 * t) + np.sin(4.0 * t) / 32.0


def _series_or_direct(phi, direct, coef):
    """Evaluate ∫_0^φ sin^{2m}ψ dψ: Taylor series (odd powers, coefficients coef) for small φ, else direct."""
    phi = np.asarray(phi, dtype=float)
    small = np.abs(phi) < 0.3
    ps = np.where(small, phi, 0.0)
    ser = np.zeros_like(ps)
    for n, c in coef:
        ser = ser + c * ps ** (2 * n + 1)
    return np.where(small, ser, direct(phi))


def _sin2_coef():
    # φ/2 − sin(2φ)/4 = Σ_{n≥1} −(−1)^n 2^{2n+1} / (4 (2n+1)!) φ^{2n+1}
    return [(n, -((-1) ** n) * 2.0 ** (2 * n + 1) / (4.0 * math.factorial(2 * n + 1))) for n in range(1, 12)]


def _sin4_coef():
    # 3φ/8 − sin(2φ)/4 + sin(4φ)/32 = Σ_{n≥2} (−1)^n [4^{2n+1}/32 − 2^{2n+1}/4] / (2n+1)! φ^{2n+1}
    return [(n, ((-1) ** n) * (4.0 ** (2 * n + 1) / 32.0 - 2.0 ** (2 * n + 1) / 4.0) / math.factorial(2 * n + 1))
            for n in range(2, 13)]


_C2S, _C4S = _sin2_coef(), _sin4_coef()


def _dI(th, th_in):
    """(∫_{θin}^{θ} cos², ∫_{θin}^{θ} cos⁴), cancellation-free for θ_in = −π/2 (far upstream)."""
    if th_in == -0.5 * math.pi:
        phi = np.asarray(th, dtype=float) + 0.5 * math.pi  # cos(θ) = sin(φ)
        d2 = _series_or_direct(phi, lambda f: 0.5 * f - 0.25 * np.sin(2 * f), _C2S)
        d4 = _series_or_direct(phi, lambda f: 0.375 * f - 0.25 * np.sin(2 * f) + np.sin(4 * f) / 32.0, _C4S)
        return d2, d4
    return _I2(th) - _I2(th_in), _I4(th) - _I4(th_in)


def _theta_c(theta_in=-0.5 * math.pi):
    """Swift–Stieber rupture angle: [I2]_{θin}^{θc} − sec²θc [I4]_{θin}^{θc} = 0, θc ∈ (0, π/2)."""

    def f(t):
        return (_I2(t) - _I2(theta_in)) * math.cos(t) ** 2 - (_I4(t) - _I4(theta_in))

    return optimize.brentq(f, 1e-14, 0.5 * math.pi - 1e-14, xtol=1e-16, rtol=4 * np.finfo(float).eps, maxiter=500)


#: rupture angle θ_c (x_c = tan θ_c · (2 R h0)^{1/2}) of the fully flooded Reynolds/Swift–Stieber solution [rad]
THETA_C: float = _theta_c()
#: tan θ_c = x_c / (2 R h0)^{1/2} ≈ 0.4751
TAN_THETA_C: float = math.tan(THETA_C)
#: h*/h0 = sec²θ_c ≈ 1.2257 (film thickness at rupture and at the pressure peak, over the minimum)
K_REYNOLDS: float = 1.0 + TAN_THETA_C**2
#: w = C η u_m R / h0, Reynolds/Swift–Stieber outlet: C = 6 cos²θ_c ≈ 4.894968
C_REYNOLDS: float = 6.0 / K_REYNOLDS
#: w = C η u_m R / h0, half-Sommerfeld truncation: C = 4 exactly
C_HALF_SOMMERFELD: float = 4.0
#: load ratio Reynolds / half-Sommerfeld at equal h0 ≈ 1.2237
RATIO_REYNOLDS_HALF_SOMMERFELD: float = C_REYNOLDS / C_HALF_SOMMERFELD


def martin_constants():
    """Fully flooded rigid-cylinder constants (closed form + brentq), as a dict.

    Keys: ``theta_c``, ``tan_theta_c``, ``k_reynolds`` (h*/h0), ``C_reynolds``, ``C_half_sommerfeld``, ``ratio``,
    and the same constants in the package's speed v (``C_reynolds_v`` = C_R/2 with w = C_v η v R / h0).
    """
    return {
        "theta_c": THETA_C,
        "tan_theta_c": TAN_THETA_C,
        "k_reynolds": K_REYNOLDS,
        "C_reynolds": C_REYNOLDS,
        "C_half_sommerfeld": C_HALF_SOMMERFELD,
        "ratio": RATIO_REYNOLDS_HALF_SOMMERFELD,
        "C_reynolds_v": 0.5 * C_REYNOLDS,
        "C_half_sommerfeld_v": 0.5 * C_HALF_SOMMERFELD,
    }


def martin_constants_quadrature(epsabs=1e-13, epsrel=1e-13):
    """Recompute C_R, C_HS, tan θ_c by adaptive quadrature in the physical variable (independent check).

    Dimensionless gap H = h/h0 = 1 + X², X = x/(2Rh0)^{1/2}, so dp/dx = (12 η u_m/h0²)(H − K)/H³, K = h*/h0.
    Reynolds: K solves ∫_{−∞}^{X_c} (H − K)/H³ dX = 0 with X_c = (K − 1)^{1/2} (p = p′ = 0 at X_c).
    Half-Sommerfeld: K solves ∫_{−∞}^{∞} (H − K)/H³ dX = 0; the load is that of the X < 0 half.
    Load w = −∫ x p′ dx = (24 η u_m R/h0) · (−∫ X (H − K)/H³ dX), hence C = 24 · (−∫ X (H − K)/H³ dX).
    Uses scipy.integrate.quad and brentq only (no θ substitution). Returns a dict with ``tan_theta_c``,
    ``k_reynolds``, ``k_half_sommerfeld``, ``C_reynolds``, ``C_half_sommerfeld``, ``ratio``.
    """

    def H(X):
        return 1.0 + X * X

    def mass(K, Xc):
        return integrate.quad(lambda X: (H(X) - K) / H(X) ** 3, -np.inf, Xc, epsabs=epsabs, epsrel=epsrel, limit=400)[0]

    K_r = optimize.brentq(lambda K: mass(K, math.sqrt(K - 1.0)), 1.0 + 1e-9, 2.0, xtol=1e-15)
    Xc = math.sqrt(K_r - 1.0)

    def load(K, X_end):
        return -integrate.quad(lambda X: X * (H(X) - K) / H(X) ** 3, -np.inf, X_end, epsabs=epsabs, epsrel=epsrel,
                               limit=400)[0]

    C_r = 24.0 * load(K_r, Xc)
    K_hs = optimize.brentq(lambda K: mass(K, np.inf), 1.0 + 1e-9, 2.0, xtol=1e-15)
    C_hs = 24.0 * load(K_hs, 0.0)
    return {"tan_theta_c": Xc, "k_reynolds": K_r, "k_half_sommerfeld": K_hs, "C_reynolds": C_r,
            "C_half_sommerfeld": C_hs, "ratio": C_r / C_hs}


# ---------------------------------------------------------------------------------------------------------------
def _check_bc(bc):
    bc = bc.lower().replace("_", "-")
    if bc in ("swift-stieber", "reynolds-bc"):
        bc = "reynolds"
    if bc in ("half-sommerfeld", "gumbel", "hs"):
        bc = "half-sommerfeld"
    if bc not in _BCS:
        raise ValueError(f"bc must be one of {_BCS}, got {bc!r}")
    return bc


def _state(h0, R, bc, x_in):
    """(θ_in, θ_end, k): inlet angle, end of the pressurised zone, h*/h0, for inlet at x_in (<0, or None = −∞).

    Half-Sommerfeld with a finite inlet uses the symmetric domain [x_in, −x_in] (p = 0 at both ends).
    """
    bc = _check_bc(bc)
    ell = math.sqrt(2.0 * R * h0)
    th_in = -0.5 * math.pi if x_in is None or not np.isfinite(x_in) else math.atan(-abs(x_in) / ell)
    if bc == "reynolds":
        th_c = THETA_C if th_in == -0.5 * math.pi else _theta_c(th_in)
        return th_in, th_c, 1.0 / math.cos(th_c) ** 2
    a2 = _I2(-th_in) - _I2(th_in)
    a4 = _I4(-th_in) - _I4(th_in)
    return th_in, 0.0, a2 / a4


def rigid_load(h0, R, eta, v, bc="reynolds", x_in=None):
    """Load per unit length w(h0) carried by the film [N/m].

    Fully flooded (x_in = None): w = C η u_m R / h0 with u_m = |v|/2, C = C_REYNOLDS ≈ 4.894968 (``bc="reynolds"``,
    Swift–Stieber) or C_HALF_SOMMERFELD = 4 (``bc="half-sommerfeld"``). With a finite inlet meniscus at distance
    |x_in| upstream: w = 12 η u_m R [F(h_in) − F(h_end)], F(h) = −1/h + h*/(2h²) (exact for the parabolic gap).
    """
    bc = _check_bc(bc)
    um = 0.5 * abs(float(v))
    if x_in is None:
        C = C_REYNOLDS if bc == "reynolds" else C_HALF_SOMMERFELD
        return C * eta * um * R / h0
    _th_in, _th_end, k = _state(h0, R, bc, x_in)
    hs = k * h0
    h_in = h0 + x_in**2 / (2.0 * R)
    h_end = hs if bc == "reynolds" else h0

    def F(h):
        return -1.0 / h + hs / (2.0 * h * h)

    return 12.0 * eta * um * R * (F(h_in) - F(h_end))


def rigid_min_film(R, w, eta, v, bc="reynolds", x_in=None):
    """Minimum film thickness h0 for a given load w [m] (inverse of :func:`rigid_load`).

    Fully flooded: h0 = C η u_m R / w = (C/2) η v R / w; Reynolds: h0 = 2.447484 η |v| R / w (Martin:
    h0 = 4.9 η u_m R / w); half-Sommerfeld: h0 = 2 η |v| R / w. With finite x_in the root is found by brentq.
    """
    bc = _check_bc(bc)
    um = 0.5 * abs(float(v))
    C = C_REYNOLDS if bc == "reynolds" else C_HALF_SOMMERFELD
    h_ff = C * eta * um * R / w
    if x_in is None:
        return h_ff
    return optimize.brentq(lambda h: rigid_load(h, R, eta, v, bc, x_in) - w, 1e-6 * h_ff, h_ff, xtol=1e-18,
                           rtol=1e-14)


def rigid_pressure(x, h0, R, eta, v, bc="reynolds", x_in=None):
    """Film pressure p(x) [Pa] for minimum gap h0 (cylinder axis at x = 0, flat sliding at v).

    p = (12 η u_m / h0)(2R/h0)^{1/2} [G2(θ) − k G4(θ)], θ = arctan(s x/(2Rh0)^{1/2}), s = sign(v), inside the
    pressurised zone θ_in < θ < θ_end; 0 elsewhere (Reynolds: θ_end = θ_c, k = sec²θ_c; half-Sommerfeld: θ_end = 0,
    k = 4/3 fully flooded). For v = 0 the pressure is zero.
    """
    x = np.asarray(x, dtype=float)
    if v == 0:
        return np.zeros_like(x)
    s = 1.0 if v > 0 else -1.0
    um = 0.5 * abs(float(v))
    th_in, th_end, k = _state(h0, R, bc, x_in)
    th = np.arctan(s * x / math.sqrt(2.0 * R * h0))
    d2, d4 = _dI(th, th_in)
    G = d2 - k * d4
    p = 12.0 * eta * um / h0 * math.sqrt(2.0 * R / h0) * G
    return np.where((th > th_in) & (th < th_end), np.maximum(p, 0.0), 0.0)


def rigid_max_pressure(h0, R, eta, v, bc="reynolds", x_in=None):
    """Peak pressure and its position, (p_max [Pa], x_max [m]); p_max is where h = h* on the inlet side.

    Fully flooded Reynolds: x_max = −tan θ_c (2Rh0)^{1/2}; half-Sommerfeld: x_max = −(2Rh0/3)^{1/2}. Signs for
    v > 0 (mirrored for v < 0).
    """
    _th_in, _th_end, k = _state(h0, R, bc, x_in)
    th_m = -math.acos(math.sqrt(1.0 / k))
    s = 1.0 if v >= 0 else -1.0
    xm = s * math.tan(th_m) * math.sqrt(2.0 * R * h0)
    return float(rigid_pressure(xm, h0, R, eta, v, bc, x_in)), xm


def rigid_outlet(h0, R, bc="reynolds", x_in=None, v=1.0):
    """Position where the film pressure ends (rupture/cavitation front) [m], for v > 0 (mirrored for v < 0).

    Reynolds: x_c = tan θ_c (2 R h0)^{1/2} ≈ 0.4751 (2 R h0)^{1/2} (fully flooded); half-Sommerfeld: 0.
    """
    _, th_end, _ = _state(h0, R, bc, x_in)
    s = 1.0 if v >= 0 else -1.0
    return s * math.tan(th_end) * math.sqrt(2.0 * R * h0)


def rigid_flux(h0, v, bc="reynolds", R=None, x_in=None):
    """Volume flux per unit length through the pressurised film, J = u_m h* [m²/s] (signed with v).

    h* = K_REYNOLDS h0 (Reynolds) or 4h0/3 (half-Sommerfeld, inlet side; that truncation is not mass-conserving).
    R is only needed with a finite x_in.
    """
    if x_in is None:
        k = K_REYNOLDS if _check_bc(bc) == "reynolds" else 4.0 / 3.0
    else:
        k = _state(h0, R, bc, x_in)[2]
    return 0.5 * float(v) * k * h0


def rigid_friction(h0, R, eta, v, bc="reynolds", cavity="full", x_in=None, x_out=None):
    """Shear force per unit length on the sliding flat, F_x = ∫ τ dx with τ = −η v/h − (h/2) dp/dx [N/m].

    Returns a dict with ``couette`` (−η v ∫ c(x)/h dx), ``poiseuille`` (−∫ (h/2) p′ dx), ``total``, and ``mu``
    = |total|/w(h0) (w from :func:`rigid_load` with the same bc and x_in). F_x opposes the motion (F_x < 0 for
    v > 0). The Couette integral runs over [x_in, x_out] (defaults −∞, +∞; with a finite x_in and no x_out the
    domain is taken symmetric, x_out = −x_in); c(x) = 1 in the pressurised film and, in the cavity beyond the
    pressure end, c = 1 (``cavity="full"``, the package's truncation with a filled gap), c = h*/h (``"streamers"``)
    or c = 0 (``"none"``). Upstream of the pressure zone the film is full. Closed forms in θ = arctan(x/(2Rh0)^{1/2}):
    ∫dx/h = (2R/h0)^{1/2} Δθ, ∫h*/h² dx = k (2R/h0)^{1/2} ΔG2, ∫(h/2)p′dx = 6ηu_m (2R/h0)^{1/2}[Δθ − k ΔG2].
    """
    if cavity not in ("full", "streamers", "none"):
        raise ValueError("cavity must be 'full', 'streamers' or 'none'")
    if v == 0:
        return {"couette": 0.0, "poiseuille": 0.0, "total": 0.0, "mu": 0.0}
    s = 1.0 if v > 0 else -1.0
    um = 0.5 * abs(float(v))
    th_in, th_end, k = _state(h0, R, bc, x_in)
    sq = math.sqrt(2.0 * R / h0)
    ell = math.sqrt(2.0 * R * h0)
    if x_out is None:
        th_out = 0.5 * math.pi if x_in is None else -th_in
    else:
        th_out = math.atan(abs(x_out) / ell)
    th_lo = th_in  # the film is full from the inlet (meniscus) on
    # pressurised film [th_in, th_end] + cavity [th_end, th_out]
    c_film = th_end - th_lo
    if cavity == "full":
        c_cav = th_out - th_end
    elif cavity == "streamers":
        c_cav = k * (_I2(th_out) - _I2(th_end))
    else:
        c_cav = 0.0
    couette = -s * eta * abs(float(v)) * sq * (c_film + max(c_cav, 0.0))
    pois = -s * 6.0 * eta * um * sq * ((th_end - th_in) - k * (_I2(th_end) - _I2(th_in)))
    total = couette + pois
    w = rigid_load(h0, R, eta, v, bc, x_in)
    return {"couette": couette, "poiseuille": pois, "total": total, "mu": abs(total) / w}


# ---------------------------------------------------------------------------------------------------------------
# rigid-piezoviscous (Barus) line contact by the reduced pressure
def rigid_piezoviscous_load(h0, R, eta, v, alpha, x_in=None):
    """Load per unit length w(h0) [N/m] with the Barus viscosity η0 e^{αp} (α in 1/Pa), Reynolds outlet.

    The reduced pressure q = (1 − e^{−αp})/α has e^{−αp} dp/dx = dq/dx, so the steady Reynolds equation
    d/dx(h³/(12η0 e^{αp}) dp/dx) = u_m dh/dx becomes the isoviscous one for q, with the same conditions
    (q = 0 ⇔ p = 0, q′ = 0 ⇔ p′ = 0): q(x) is :func:`rigid_pressure` and p = −ln(1 − αq)/α (the classical
    rigid-piezoviscous reduction; finite while α q_max < 1, which is checked). w = ∫p dx by adaptive quadrature
    in θ = arctan(x/(2Rh0)^{1/2}). α → 0 recovers :func:`rigid_load`.
    """
    alpha = float(alpha)
    th_in, th_end, k = _state(h0, R, "reynolds", x_in)
    ell = math.sqrt(2.0 * R * h0)
    scale = 12.0 * eta * 0.5 * abs(float(v)) / h0 * math.sqrt(2.0 * R / h0)
    q_max = rigid_max_pressure(h0, R, eta, v, "reynolds", x_in)[0]
    if alpha * q_max >= 1.0:
        raise ValueError(f"alpha*q_max = {alpha * q_max:.3g} >= 1: the Barus film pressure is unbounded at this h0")

    def p_of(th):
        d2, d4 = _dI(np.asarray(th), th_in)
        q = max(float(scale * (d2 - k * d4)), 0.0)
        return q if alpha == 0.0 else -math.log1p(-alpha * q) / alpha

    val, _ = integrate.quad(lambda th: p_of(th) * ell / math.cos(th) ** 2, th_in, th_end, epsabs=0.0, epsrel=1e-12,
                            limit=200)
    return val


def rigid_piezoviscous_min_film(R, w, eta, v, alpha, x_in=None):
    """Minimum film h0 [m] at load w (N/m) with the Barus viscosity (inverse of :func:`rigid_piezoviscous_load`;
    thicker than the isoviscous film, which brackets it from below)."""
    h_iso = rigid_min_film(R, w, eta, v, "reynolds", x_in)
    lo = h_iso
    hi = 2.0 * h_iso
    while True:
        try:
            if rigid_piezoviscous_load(hi, R, eta, v, alpha, x_in) < w:
                break
        except ValueError:
            pass
        hi *= 2.0
    while True:  # the lower end must have a bounded pressure
        try:
            rigid_piezoviscous_load(lo, R, eta, v, alpha, x_in)
            break
        except ValueError:
            lo = 0.5 * (lo + hi)
    return optimize.brentq(lambda h: rigid_piezoviscous_load(h, R, eta, v, alpha, x_in) - w, lo, hi, xtol=1e-18,
                           rtol=1e-12)
