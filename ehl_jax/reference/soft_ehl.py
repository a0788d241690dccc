"""Smooth soft-EHL line contact: isoviscous–elastic ("IE", soft-EHL) film thickness references.

Elastic cylinder (radius R, E* = E/(1−ν²)) on a rigid smooth flat that slides at v (cylinder still), Newtonian
isoviscous fluid η, load per unit length w, plane strain, fully flooded, Reynolds (Swift–Stieber) outlet.

Conventions (read this first)
-----------------------------
Every public function takes the package's (R, w, E_star, eta, v) in SI units (m, N/m, Pa, Pa·s, m/s); only |v|
matters for film thicknesses. The literature writes film formulas with

* the mean entrainment speed u_m = (u1 + u2)/2, here u_m = v/2 (the Couette flux is v·h/2), or the sum speed
  u_s = u1 + u2 = v (Moes/Venner);
* the reduced modulus E′ with 2/E′ = Σ(1 − ν_i²)/E_i, here E′ = 2E* (rigid flat);
* U = η u_m/(E′R), W = w/(E′R) ("literature" groups, Dowson/Hamrock), U_Σ = η u_s/(E′R) (Moes).

The package spec (physics-spec §11) instead uses U_spec = ηv/(E*R), W_spec = w/(E*R). For a law
h/R = C U^{0.6} W^{−0.2}:  C_lit = 2 C_spec  (since U_lit = U_spec/4 and W_lit = W_spec/2), and in Moes' form
H = (h/R) U_Σ^{−1/2} = C_M M^{−1/5} with M = W U_Σ^{−1/2}:  C_M = C_lit · 2^{−0.6}.

The natural variable of the smooth problem is the Hertz-scaled speed

    λ = 12 η u_m R²/(a³ p_H) = (3π²/2) η u_m R E*/w² = (3π²/4) U_spec/W_spec² = (3π²/8) M^{−2},

with a, p_H the Hertz half-width and peak pressure; film thicknesses scale as h = H a²/R = (4/π) W_spec R · H(λ).
λ → 0 is the soft-EHL (IE) limit, λ → ∞ the rigid-isoviscous (Martin) limit, H → (C_R/(6π)) λ = 0.25968 λ.
The seed's main case (R = 4 mm, w = 100 N/m, E* = 4 MPa, η = 0.1 Pa·s, v = 1 m/s) has λ = 1.18: it is *not*
in the IE asymptotic regime; use :func:`film_thickness_reference` there, not a power law.

What was computed here (verified by an independent numerical solution, :func:`solve_smooth_line_contact`)
--------------------------------------------------------------------------------------------------------
Steady smooth EHL solved in Hertz units (first-order Reynolds flux form with p = p′ = 0 at the rupture, log-kernel
elasticity, load balance; Newton, dense Jacobian; continuation in λ). Grid convergence 1201 vs 2401 core nodes
(1e-5 ≤ λ ≤ 1.8): < 4e-5 relative on h_c and h*, < 2e-4 on h_min. Rigid limit reproduces Martin (C_R = 4.894968) to < 1e-3.
Fitting H/λ^{3/5} = K∞ + c1 λ^{2/5} + c2 λ^{4/5} for 1e-5 ≤ λ ≤ 1e-2 gives the IE asymptote

    central  h_c   = K_c  λ^{3/5} a²/R,   K_c   = 0.4458  (c1 ≈ 0.109)
    minimum  h_min = K_m  λ^{3/5} a²/R,   K_m   = 0.3549  (c1 ≈ 0.075)

(flux thickness h* → h_c). Exponents: h ∝ λ^{0.6} (local slope 0.6011 at λ = 1e-5), i.e.
h/R ∝ U^{0.6} W^{−0.2} in any of the conventions above, h ∝ R^{0.6} η^{0.6} |v|^{0.6} w^{−0.2} E*^{−0.4}.
Prefactors:

    convention                                      central   minimum
    spec        (U = η|v|/(E*R), W = w/(E*R))        1.886     1.502
    literature  (U = η u_m/(E′R), W = w/(E′R))       3.773     3.004
    Moes        (U_Σ = η u_s/(E′R), W = w/(E′R))     2.489     1.982

The asymptote is approached slowly (relative correction ≈ 0.24 λ^{0.4} on h_c): the true h_c is above it by
+1.6 % at λ = 1e-3, +6.4 % at λ = 0.03, +21 % at λ = 1 (h_min: +1.3 %, +5.4 %, +25 %). h_min/h_c → 0.796.

Literature formulas (status of verification)
--------------------------------------------
The full texts of Herrebrugh (1968), Hooke & O'Donoghue (1972), Hooke (1977), Moes (1992) and Hamrock &
Jacobson (1984) could **not** be retrieved with the search tools available for this work (only abstracts and
page heads). The constants below are recalled from secondary literature and are **unverified** against the
original sources; each is compared with the computed asymptote instead (see :data:`LITERATURE`):

* Moes (1992) / Venner (1991) line-contact central film, isoviscous asymptotes: H_EI = 2.621 M^{−1/5},
  H_RI = 3 M^{−1} (H = (h/R) U_Σ^{−1/2}, M = W U_Σ^{−1/2}), blended as H = (H_RI^{7/3} + H_EI^{7/3})^{3/7}.
  H_EI is 5 % above the computed λ → 0 asymptote (2.489); the blend is within ±4 % of the computed curve for
  1e-4 ≤ λ ≤ 1 (M ≈ 190–1.9; +4.6 % at λ = 1e-4, −3 % at λ = 0.1, +0.4 % at λ = 1), plausible for a fit to
  numerical solutions at finite M. H_RI = 3/M does *not* match the exact rigid result in the same variables,
  H = 2.447/M (Martin, Reynolds BC; 2/M for half-Sommerfeld), and the blend is +22 % off at λ = 10: either the
  recalled coefficient or its definition of H is off — do not use it for λ ≳ 3.
* Hamrock (Fundamentals of Fluid Film Lubrication), rectangular conjunctions, isoviscous-elastic minimum film,
  recalled as h_min/R = 3.01 U^{0.6} W^{−0.2} (literature convention). Agrees with the computed asymptote 3.004
  to 0.2 %, but the source text was not seen.
* Herrebrugh (1968), J. Lubr. Technol. 90, 262–270, and Hooke (1977) J. Mech. Eng. Sci. 19, 149 (and Hooke &
  O'Donoghue 1972, J. Mech. Eng. Sci. 14, 34): neither prefactors nor exponents could be retrieved; not
  implemented (entries with ``coefficient=None`` in :data:`LITERATURE`).
* physics-spec §11: "h ∝ R U^{0.6} W^{−0.2}, prefactor ≈ 1.4 (spec convention)" as a plausibility estimate. The
  computed asymptotic prefactors are 1.50 (minimum) and 1.89 (central); at the seed's λ = 1.18 the smooth steady
  film is h_min ≈ 15.9 µm, h_c ≈ 19.1 µm (C_spec ≈ 1.91 and 2.29).
"""

from __future__ import annotations

import math

import numpy as np
from scipy import interpolate

from ._ehl_groups import RIGID_H_PER_LAMBDA, literature_groups, speed_parameter
from .rigid import K_REYNOLDS
from .soft_ehl_solver import DimlessSolution, SmoothEHLSolution, solve_dimless, solve_smooth_line_contact

__all__ = [
    "C_IE",
    "K_C_IE",
    "K_MIN_IE",
    "LITERATURE",
    "REFERENCE_TABLE",
    "RIGID_H_PER_LAMBDA",
    "DimlessSolution",
    "SmoothEHLSolution",
    "film_thickness_ie",
    "film_thickness_reference",
    "hamrock_ie_min_film",
    "ie_power_law",
    "literature_groups",
    "moes_central_film",
    "solve_dimless",
    "solve_smooth_line_contact",
    "speed_parameter",
]


# ---------------------------------------------------------------------------------------------------------------
# reference table (computed with solve_dimless, n_core = 1201, 1401 nodes; Newton residual < 1e-10)
#: rows (λ, H_c, H_min, H_star, X_c, X_min) in Hertz units (H = hR/a², X = x/a); λ = 10^{k/4}, k = −20…12
REFERENCE_TABLE = np.array([
    (1.000000e-05, 4.469023709e-04, 3.556194496e-04, 4.469017938e-04, 1.001604, 0.998250),
    (1.778279e-05, 6.316751053e-04, 5.026343782e-04, 6.316736921e-04, 1.002010, 0.997786),
    (3.162278e-05, 8.929850839e-04, 7.105074468e-04, 8.929816292e-04, 1.002517, 0.997197),
    (5.623413e-05, 1.262650590e-03, 1.004502819e-03, 1.262642159e-03, 1.003146, 0.996442),
    (1.000000e-04, 1.785803200e-03, 1.420435371e-03, 1.785782658e-03, 1.003925, 0.995479),
    (1.778279e-04, 2.526542459e-03, 2.009160344e-03, 2.526492482e-03, 1.004887, 0.994235),
    (3.162278e-04, 3.576018870e-03, 2.842901489e-03, 3.575897444e-03, 1.006071, 0.992640),
    (5.623413e-04, 5.064080074e-03, 4.024404795e-03, 5.063785324e-03, 1.007520, 0.990572),
    (1.000000e-03, 7.176111765e-03, 5.700197678e-03, 7.175396545e-03, 1.009279, 0.987882),
    (1.778279e-03, 1.017753894e-02, 8.079630017e-03, 1.017580263e-02, 1.011402, 0.984364),
    (3.162278e-03, 1.444974936e-02, 1.146278470e-02, 1.444552768e-02, 1.013936, 0.979749),
    (5.623413e-03, 2.054328488e-02, 1.628137417e-02, 2.053299124e-02, 1.016929, 0.973650),
    (1.000000e-02, 2.925760146e-02, 2.315976185e-02, 2.923240338e-02, 1.020407, 0.965533),
    (1.778279e-02, 4.176253116e-02, 3.300605496e-02, 4.170062591e-02, 1.024379, 0.954685),
    (3.162278e-02, 5.978680669e-02, 4.715172510e-02, 5.963450050e-02, 1.028791, 0.940099),
    (5.623413e-02, 8.590592736e-02, 6.756766285e-02, 8.554270264e-02, 1.033548, 0.920400),
    (1.000000e-01, 1.240311917e-01, 9.720801430e-02, 1.231689036e-01, 1.038461, 0.893716),
    (1.778279e-01, 1.803096401e-01, 1.405812356e-01, 1.781717197e-01, 1.043272, 0.857622),
    (3.162278e-01, 2.627902476e-01, 2.044809437e-01, 2.588414113e-01, 1.047510, 0.809375),
    (5.623413e-01, 3.791382095e-01, 2.993155841e-01, 3.774252296e-01, 1.051218, 0.746988),
    (1.000000e+00, 5.407352970e-01, 4.439392931e-01, 5.564832330e-01, 1.058511, 0.670388),
    (1.778279e+00, 7.752372328e-01, 6.743394577e-01, 8.400081022e-01, 1.079926, 0.582202),
    (3.162278e+00, 1.146449239e+00, 1.057261315e+00, 1.309969392e+00, 1.132226, 0.488298),
    (5.623413e+00, 1.781717759e+00, 1.714101971e+00, 2.115375838e+00, 1.236997, 0.396390),
    (1.000000e+01, 2.908279117e+00, 2.862736339e+00, 3.523441717e+00, 1.418725, 0.313262),
    (1.778279e+01, 4.919597399e+00, 4.891201882e+00, 6.009890343e+00, 1.704187, 0.242754),
    (3.162278e+01, 8.505885882e+00, 8.488969221e+00, 1.041988261e+01, 2.124445, 0.185673),
    (5.623413e+01, 1.489074444e+01, 1.488092110e+01, 1.825483817e+01, 2.718455, 0.140856),
    (1.000000e+02, 2.624969524e+01, 2.624407142e+01, 3.218324210e+01, 3.537619, 0.106333),
    (1.778279e+02, 4.645206399e+01, 4.644886966e+01, 5.694930733e+01, 4.651207, 0.080043),
    (3.162278e+02, 8.237927037e+01, 8.237746399e+01, 1.009888382e+02, 6.152466, 0.060152),
    (5.623413e+02, 1.462688906e+02, 1.462678715e+02, 1.793026051e+02, 8.166901, 0.045164),
    (1.000000e+03, 2.598830614e+02, 2.598824874e+02, 3.185658928e+02, 10.862426, 0.033891),
])

#: IE (soft-EHL, λ → 0) asymptote H = K λ^{3/5}: central film (computed here, ±2e-4)
K_C_IE = 0.4458
#: IE asymptote of the minimum film (outlet constriction), H_min = K λ^{3/5} (computed here, ±3e-4)
K_MIN_IE = 0.3549
#: first correction H/λ^{3/5} ≈ K + c1 λ^{2/5} (fit 1e-5 ≤ λ ≤ 1e-2)
_C1 = {"central": 0.1086, "min": 0.0746}
_C2 = {"central": 0.0263, "min": 0.0130}
_SPEC_FACTOR = (4.0 / math.pi) * (0.75 * math.pi**2) ** 0.6  # C_spec = factor · K

#: prefactors C of h/R = C U^{0.6} W^{−0.2} for the computed IE asymptote, per convention and film
C_IE = {
    "spec": {"central": _SPEC_FACTOR * K_C_IE, "min": _SPEC_FACTOR * K_MIN_IE},
    "literature": {"central": 2.0 * _SPEC_FACTOR * K_C_IE, "min": 2.0 * _SPEC_FACTOR * K_MIN_IE},
    "moes": {"central": 2.0 ** 0.4 * _SPEC_FACTOR * K_C_IE, "min": 2.0 ** 0.4 * _SPEC_FACTOR * K_MIN_IE},
}

#: literature IE formulas: coefficient (or None), convention, film, source, verification status
LITERATURE = {
    "computed_ie_asymptote": {
        "C_literature": {"central": C_IE["literature"]["central"], "min": C_IE["literature"]["min"]},
        "source": "this module: numerical solution extrapolated to λ → 0",
        "verified": True,
        "accuracy": "±0.1 % (asymptote); the finite-λ curve is in REFERENCE_TABLE",
    },
    "moes_1992_EI_central": {
        "coefficient": 2.621, "form": "H = C M^{-1/5}, H = (h/R) U_Σ^{-1/2}, M = W U_Σ^{-1/2}, U_Σ = η u_s/(E′R)",
        "C_literature": 2.621 * 2.0**0.6,
        "source": "Moes, Wear 159, 57 (1992); Venner, PhD thesis Twente (1991) — recalled, full text not retrieved",
        "verified": False,
        "check": "5 % above the computed asymptote (2.489); EI branch within 5 % of the computed curve for "
                 "1e-4 ≤ λ ≤ 0.1; RI–EI blend within ±4 % for 1e-4 ≤ λ ≤ 1, +22 % at λ = 10",
    },
    "moes_1992_RI_central": {
        "coefficient": 3.0, "form": "H = C M^{-1}",
        "source": "Moes (1992) — recalled, full text not retrieved",
        "verified": False,
        "check": "inconsistent with the exact rigid value 2.447 (Martin, Reynolds BC) in the same variables",
    },
    "hamrock_rectangular_IE_min": {
        "coefficient": 3.01, "form": "h_min/R = C U^{0.6} W^{-0.2}, U = η u_m/(E′R), W = w/(E′R)",
        "C_literature": 3.01,
        "source": "Hamrock, Fundamentals of Fluid Film Lubrication (1994), rectangular conjunctions — recalled",
        "verified": False,
        "check": "0.2 % from the computed asymptote 3.004",
    },
    "herrebrugh_1968": {
        "coefficient": None,
        "source": "Herrebrugh, ASME J. Lubr. Technol. 90, 262 (1968) — not retrieved",
        "verified": False,
        "check": "prefactor and exponents not retrieved",
    },
    "hooke_1977": {
        "coefficient": None,
        "source": "Hooke, J. Mech. Eng. Sci. 19, 149 (1977); Hooke & O'Donoghue, ibid. 14, 34 (1972) — not retrieved",
        "verified": False,
        "check": "prefactor unknown here",
    },
    "physics_spec_estimate": {
        "C_spec": 1.4,
        "source": "physics-spec §11 (plausibility estimate from the seed's min ū ≈ 12 µm, rough, transient)",
        "verified": False,
        "check": "computed: 1.50 (min, λ → 0), 1.91 (min, smooth steady, λ = 1.18)",
    },
}


def ie_power_law(R, w, E_star, eta, v, C, convention="literature"):
    """h = C R U^{0.6} W^{−0.2} in the named convention [m].

    convention: ``"literature"`` (U = η u_m/(E′R), W = w/(E′R), u_m = |v|/2, E′ = 2E*), ``"spec"``
    (U = η|v|/(E*R), W = w/(E*R)) or ``"moes"`` (h/R = C U_Σ^{0.6} W^{−0.2}, U_Σ = η|v|/(E′R)).
    """
    g = literature_groups(R, w, E_star, eta, v)
    if convention == "literature":
        U, W = g["U"], g["W"]
    elif convention == "spec":
        U, W = g["U_spec"], g["W_spec"]
    elif convention == "moes":
        U, W = g["U_sum"], g["W"]
    else:
        raise ValueError("convention must be 'literature', 'spec' or 'moes'")
    return C * R * U**0.6 * W**-0.2


def film_thickness_ie(R, w, E_star, eta, v, film="central", corrected=False):
    """IE (soft-EHL) asymptotic film thickness computed here, h = K λ^{3/5} a²/R [m].

    Equivalent to h/R = C U^{0.6} W^{−0.2} with C = :data:`C_IE` (central 3.773, minimum 3.004 in the literature
    convention; 1.886 / 1.502 in the spec convention). ``corrected=True`` adds the fitted finite-λ correction
    K → K + c1 λ^{0.4} + c2 λ^{0.8} (fit for λ ≤ 1e-2: error < 1e-4 there, −0.1 % at λ = 0.1, −0.3 % at λ = 1,
    −13 % at λ = 10; use :func:`film_thickness_reference` for λ ≳ 1). The uncorrected asymptote underestimates
    h_c by 1.5 % at λ = 1e-3, 6 % at λ = 0.03, 18 % at λ = 1 (h_min: 1.3 %, 5 %, 20 %).
    """
    key = {"central": "central", "c": "central", "min": "min", "minimum": "min"}[film]
    K = K_C_IE if key == "central" else K_MIN_IE
    g = literature_groups(R, w, E_star, eta, v)
    lam = g["lam"]
    if corrected:
        K = K + _C1[key] * lam**0.4 + _C2[key] * lam**0.8
    return K * lam**0.6 * g["h_scale"]


_LOG_LAM = np.log(REFERENCE_TABLE[:, 0])
_SPL = {
    name: interpolate.CubicSpline(_LOG_LAM, np.log(REFERENCE_TABLE[:, col] / REFERENCE_TABLE[:, 0] ** 0.6))
    for name, col in (("central", 1), ("min", 2), ("star", 3))
}


def _H_reference(lam, key):
    lam = float(lam)
    lo, hi = REFERENCE_TABLE[0, 0], REFERENCE_TABLE[-1, 0]
    if lam < lo:
        k = "central" if key == "star" else key
        K = (K_C_IE if k == "central" else K_MIN_IE) + _C1[k] * lam**0.4 + _C2[k] * lam**0.8
        return K * lam**0.6
    if lam > hi:
        rigid = RIGID_H_PER_LAMBDA * lam * (K_REYNOLDS if key == "star" else 1.0)
        col = {"central": 1, "min": 2, "star": 3}[key]
        return rigid * (REFERENCE_TABLE[-1, col] / (RIGID_H_PER_LAMBDA * hi * (K_REYNOLDS if key == "star" else 1.0))
                        ) ** (hi / lam)
    return math.exp(float(_SPL[key](math.log(lam)))) * lam**0.6


def film_thickness_reference(R, w, E_star, eta, v):
    """Smooth steady EHL film thickness for any λ, from the tabulated numerical solution [m].

    Returns a dict: ``h_c`` (central, x = 0), ``h_min`` (outlet constriction), ``h_star`` (flux thickness,
    J = u_m h*, u_m = |v|/2), ``lam``, ``regime`` ("IE" for λ < 0.01, "rigid" for λ > 100, else "transition").
    Cubic-spline interpolation of log(H/λ^{0.6}) in log λ over 1e-5 ≤ λ ≤ 1e3 (interpolation error < 1e-4);
    below: corrected IE asymptote; above: rigid Martin limit with the table's residual elastic correction.
    Discretisation error of the table: < 4e-5 (h_c, h_star), < 2e-4 (h_min) relative.
    """
    g = literature_groups(R, w, E_star, eta, v)
    lam = g["lam"]
    hs = g["h_scale"]
    regime = "IE" if lam < 1e-2 else ("rigid" if lam > 1e2 else "transition")
    return {"h_c": _H_reference(lam, "central") * hs, "h_min": _H_reference(lam, "min") * hs,
            "h_star": _H_reference(lam, "star") * hs, "lam": lam, "regime": regime}


def moes_central_film(R, w, E_star, eta, v, asymptote="blend"):
    """Moes/Venner isoviscous line-contact central film as recalled (UNVERIFIED, see :data:`LITERATURE`) [m].

    H = (h/R) U_Σ^{−1/2}, M = W U_Σ^{−1/2}, U_Σ = η|v|/(E′R) (u_s = u1 + u2 = v), W = w/(E′R), E′ = 2E*.
    asymptote: ``"EI"`` (H = 2.621 M^{−1/5}), ``"RI"`` (H = 3 M^{−1}) or ``"blend"``
    (H = (H_RI^{7/3} + H_EI^{7/3})^{3/7}). Only the EI branch is consistent with the computed solution (±5 %).
    """
    g = literature_groups(R, w, E_star, eta, v)
    M = g["M"]
    H_EI = 2.621 * M ** -0.2
    H_RI = 3.0 / M
    H = {"EI": H_EI, "RI": H_RI, "blend": (H_RI ** (7 / 3) + H_EI ** (7 / 3)) ** (3 / 7)}[asymptote]
    return H * R * math.sqrt(g["U_sum"])


def hamrock_ie_min_film(R, w, E_star, eta, v):
    """Rectangular-conjunction IE minimum film as recalled from Hamrock (UNVERIFIED), h_min = 3.01 R U^0.6 W^−0.2.

    Literature convention U = η u_m/(E′R), W = w/(E′R), u_m = |v|/2, E′ = 2E*. Agrees with the computed
    asymptote (3.004) to 0.2 %.
    """
    return ie_power_law(R, w, E_star, eta, v, 3.01, "literature")
