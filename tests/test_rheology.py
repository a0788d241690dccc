"""Lubricant rheology (issue 16 §1): shear-thinning and pressure-dependent viscosity (seed eq. 12, spec §8.3).

Independent references: the closed forms of plane Couette flow (power law τ = Kγ̇ⁿ, Eyring τ = τ0 asinh(η0γ̇/τ0)),
the Newtonian limit, the large-gap limit of the P(u) average, the exact rigid-piezoviscous (Barus) line contact by
the reduced pressure, and finite-difference gradients.
"""

import math

import jax
import jax.numpy as jnp
import numpy as np
import pytest

import ehl_jax as ej
from ehl_jax import rheology
from ehl_jax.errors import ParameterError
from ehl_jax.reference import rigid
from ehl_jax.tabulate import CaseTables, table_for

DEFAULT = ej.Case.preset("default")


# -- the viscosity laws -----------------------------------------------------------------------------------------
def test_plane_couette_closed_forms():
    """τ = η(γ̇)γ̇ against the textbook forms of each law."""
    g = np.geomspace(1e-2, 1e8, 41)
    eta0, lam, n = 0.1, 1e-3, 0.4
    pl = DEFAULT.replace(rheology="power-law", relaxation_time=lam, flow_index=n)
    K = eta0 * lam ** (n - 1.0)  # consistency, Pa sⁿ
    tau = np.asarray(rheology.shear_stress(pl, g))
    hi = g >= 1.0 / lam
    np.testing.assert_allclose(tau[hi], K * g[hi] ** n, rtol=1e-13)
    np.testing.assert_allclose(tau[~hi], eta0 * g[~hi], rtol=1e-13)  # the Newtonian plateau below 1/λ
    tau0 = 2e5
    ey = DEFAULT.replace(rheology="eyring", eyring_stress=tau0)
    np.testing.assert_allclose(np.asarray(rheology.shear_stress(ey, g)), tau0 * np.arcsinh(eta0 * g / tau0),
                               rtol=1e-12)
    cy = DEFAULT.replace(rheology="carreau-yasuda", relaxation_time=lam, flow_index=n, yasuda_a=2.0,
                         viscosity_inf=1e-3)
    eta = np.asarray(rheology.shear_viscosity(cy, g))
    np.testing.assert_allclose(eta, 1e-3 + (eta0 - 1e-3) * (1.0 + (lam * g) ** 2) ** ((n - 1.0) / 2.0), rtol=1e-13)
    assert eta[0] == pytest.approx(eta0, rel=1e-9)  # low-shear plateau
    cr = DEFAULT.replace(rheology="cross", relaxation_time=lam, flow_index=n)
    assert float(rheology.shear_viscosity(cr, 1.0 / lam)) == pytest.approx(0.5 * eta0, rel=1e-14)
    # high shear: the power law of index n for both thinning laws
    for c in (cy.replace(viscosity_inf=0.0), cr):
        e1, e2 = (float(rheology.shear_viscosity(c, x)) for x in (1e9, 1e10))
        assert math.log(e2 / e1) / math.log(10.0) == pytest.approx(n - 1.0, abs=2e-3)
    # every law is differentiable at rest (the squeeze film at v = 0): finite derivatives in every parameter
    for c in (pl, ey, cy, cr):
        grads = jax.grad(lambda cc: rheology.shear_viscosity(cc, 0.0))(c)
        assert all(np.isfinite(float(getattr(grads, k))) for k in ("viscosity", "relaxation_time", "flow_index",
                                                                     "eyring_stress", "viscosity_inf"))


def test_pressure_laws():
    """Barus e^{αp}; Roelands' slope at p = 0 is its α* = z(ln η0 + 9.67)/p_r, and its growth is slower than
    Barus' with the same α* at high pressure (the reason the Roelands law exists)."""
    b = DEFAULT.replace(piezoviscosity="barus", pressure_viscosity=2e-8)
    assert float(rheology.pressure_factor(b, 5e8)) == pytest.approx(math.exp(10.0), rel=1e-14)
    assert float(rheology.pressure_factor(b, -1e6)) == 1.0  # cavitated (p < 0 counts as 0)
    r = DEFAULT.replace(piezoviscosity="roelands", viscosity=0.05, roelands_z=0.65)
    a_star = float(rheology.roelands_alpha(r))
    assert a_star == pytest.approx(0.65 * (math.log(0.05) + 9.67) / 1.96e8, rel=1e-14)
    slope = float(jax.grad(lambda p: jnp.log(rheology.pressure_factor(r, p)))(1.0))
    assert slope == pytest.approx(a_star, rel=1e-6)
    assert float(rheology.pressure_factor(r, 1e9)) < math.exp(a_star * 1e9)
    assert float(rheology.viscosity(r, 0.0, 1e8)) == pytest.approx(0.05 * float(rheology.pressure_factor(r, 1e8)))


def test_rheology_fields_are_validated():
    """A chosen law's parameters must be set and in range; the message names field, value, unit and range."""
    with pytest.raises(ParameterError, match="eyring_stress = 0.0 Pa.*'eyring'"):
        DEFAULT.replace(rheology="eyring")
    with pytest.raises(ParameterError, match="relaxation_time"):
        DEFAULT.replace(rheology="carreau-yasuda")
    with pytest.raises(ParameterError, match=r"viscosity_inf = 0.5 Pa s.*\[0, 0.1\)"):
        DEFAULT.replace(rheology="cross", relaxation_time=1e-3, viscosity_inf=0.5)
    with pytest.raises(ParameterError, match="flow_index"):
        DEFAULT.replace(rheology="power-law", relaxation_time=1e-3, flow_index=-0.2)
    with pytest.raises(ParameterError, match=r"flow_index = 1.0; valid range: \(0, 1\)"):
        DEFAULT.replace(rheology="cross", relaxation_time=1e-3)  # the Cross exponent 1 − n must be > 0
    with pytest.raises(ParameterError, match="rheology"):
        DEFAULT.replace(rheology="bingham")
    # the unused fields of the Newtonian default are not checked, and a case file round-trips the new fields
    c = DEFAULT.replace(rheology="carreau-yasuda", relaxation_time=2e-4, flow_index=0.6,
                        piezoviscosity="roelands", roelands_z=0.7)
    import tomllib

    back = ej.Case.from_dict(tomllib.loads(c.to_toml()))
    assert back == c.replace(name=back.name)


# -- the P(u) average of seed eq. 12 ----------------------------------------------------------------------------
def _ratio(case, s, v):
    ct = CaseTables(table_for(case), case)
    lp = ct.tab.log_pi_of_s_fn(jnp.asarray(s))
    return np.asarray(ct.viscosity_ratio_of(lp, v)), ct


def test_phi_f_average_limits():
    """ρ = φ_f(ū, v)/φ_f(ū) of a shear-thinning fluid: 1 in the Newtonian limit (λ → 0) at every gap; between
    η_s(v/u_c)/η0 and 1 (thinning); and at large gaps the plane-Couette value η_s(v/ū)/η0 (P(u) narrows around ū),
    within O((h_rms/ū)²)."""
    s = np.concatenate([np.linspace(0.2, 6.0, 30), [8.0, 12.0, 20.0, 50.0, 200.0]])
    v = 0.3
    newt = DEFAULT.replace(rheology="carreau-yasuda", relaxation_time=1e-14, flow_index=0.5)
    rho, _ = _ratio(newt, s, v)
    np.testing.assert_allclose(rho, 1.0, atol=1e-12)
    lam = 3e-6  # onset at γ̇ = 3.3e5 1/s: v/ū = 0.3/(s µm) is in the thinning range
    for kind, extra in (("carreau-yasuda", {}), ("cross", {}), ("power-law", {})):
        case = DEFAULT.replace(rheology=kind, relaxation_time=lam, flow_index=0.5, **extra)
        rho, ct = _ratio(case, s, v)
        h = float(case.h_rms)
        eta_cut = float(rheology.shear_viscosity(case, v / float(case.cutoff_gap))) / 0.1
        assert np.all(rho <= 1.0 + 1e-12) and np.all(rho >= eta_cut - 1e-12), kind
        plane = np.asarray(rheology.shear_viscosity(case, v / (s * h))) / 0.1
        big = s >= 6.0
        rel = np.abs(rho[big] / plane[big] - 1.0)
        assert np.all(rel <= 3.0 / s[big] ** 2), (kind, rel, 3.0 / s[big] ** 2)
        # thinner gaps shear faster: ρ falls as ū closes (monotone in s over the film range)
        assert np.all(np.diff(rho[s >= 1.0]) >= -1e-9), kind


def test_eyring_couette_stress_of_a_thick_film():
    """The whole Couette stress of the model, f η0 ρ φ_f v/ū, tends to the Eyring plane-Couette closed form
    τ0 asinh(η0 v/(τ0 ū)) as ū/h_rms grows (φ_f → 1, ρ → η(v/ū)/η0), within 3 (h_rms/ū)²."""
    tau0 = 500.0  # Pa: η0 v/ū = 1–8 kPa, two to sixteen times τ0
    case = DEFAULT.replace(rheology="eyring", eyring_stress=tau0)
    v = 0.5
    s = np.array([6.0, 10.0, 20.0, 50.0])
    rho, ct = _ratio(case, s, v)
    lp = ct.tab.log_pi_of_s_fn(jnp.asarray(s))
    phi_f = np.asarray(ct.factors_of(lp)["phi_f"])
    gap = s * float(case.h_rms)
    tau_model = 0.1 * rho * phi_f * v / gap
    tau_exact = tau0 * np.arcsinh(0.1 * v / (tau0 * gap))
    assert np.all(tau_exact < 0.1 * v / gap * 0.75)  # well into the Eyring regime
    assert np.all(np.abs(tau_model / tau_exact - 1.0) <= 3.0 / s**2)


# -- full solves --------------------------------------------------------------------------------------------------
RIGID = ej.Case(radius=0.01, load=100.0, youngs_modulus=1e12, poisson_ratio=0.0, viscosity=0.1, tau_contact=0.0,
                h_rms=1e-9)


def test_rigid_piezoviscous_barus_film():
    """Stiff smooth cylinder, Barus viscosity with α q_max ≈ 0.5: the film against the exact rigid-piezoviscous
    line contact (reduced pressure, :func:`ehl_jax.reference.rigid.rigid_piezoviscous_min_film`) with the solver's
    own finite inlet. The piezoviscous film is 15 % thicker than Martin's, so the comparison is not an isoviscous
    one passing by tolerance."""
    from ehl_jax.line_contact.model import Model

    alpha = 5e-6  # 1/Pa: with p ~ 0.1 MPa this gives α q_max ≈ 0.5 (the soft analogue of 2e-8 at GPa)
    case = RIGID.replace(piezoviscosity="barus", pressure_viscosity=alpha)
    v = 1.0  # below ~0.4 m/s α q_max > 1: no rigid solution (the film needs elasticity there)
    h0 = float(ej.steady(case, v).min_gap)
    x_in = float(Model.build(CaseTables(table_for(case), case), v, ej.Numerics()).grid.faces[0])
    h_ref = rigid.rigid_piezoviscous_min_film(case.radius, case.load, case.viscosity, v, alpha, x_in=x_in)
    h_iso = rigid.rigid_min_film(case.radius, case.load, case.viscosity, v, "reynolds", x_in=x_in)
    assert h_ref / h_iso > 1.1
    assert h0 == pytest.approx(h_ref, rel=5e-3)


@pytest.mark.slow
def test_newtonian_limit_of_full_solves():
    """Carreau–Yasuda with λ → 0 and Barus with α → 0 reproduce the Newtonian steady state (μ, h_min) to 1e-9."""
    base = ej.steady(DEFAULT, 0.01)
    for kw in (dict(rheology="carreau-yasuda", relaxation_time=1e-14, flow_index=0.5),
               dict(piezoviscosity="barus", pressure_viscosity=1e-20)):
        st = ej.steady(DEFAULT.replace(**kw), 0.01)
        for k in ("mu", "mu_fluid", "min_gap", "solid_load_ratio"):
            assert float(getattr(st, k)) == pytest.approx(float(getattr(base, k)), rel=1e-9), (kw, k)


@pytest.mark.slow
def test_eyring_gradient_matches_finite_differences():
    """∂μ/∂τ0 (Eyring) and ∂μ/∂λ (Carreau) of a steady mixed-lubrication state: implicit gradients against
    central differences."""
    for case, field in ((DEFAULT.replace(rheology="eyring", eyring_stress=2e4), "eyring_stress"),
                        (DEFAULT.replace(rheology="carreau-yasuda", relaxation_time=3e-5, flow_index=0.5),
                         "relaxation_time")):
        v = 0.02

        def mu(c):
            return ej.steady(c, v).mu

        g = ej.grad(mu, case, (field,))[field]
        x = float(getattr(case, field))
        d = 1e-4 * x
        fd = (float(mu(case.replace(**{field: x + d}))) - float(mu(case.replace(**{field: x - d})))) / (2 * d)
        assert float(g) == pytest.approx(fd, rel=1e-4), field


@pytest.mark.slow
def test_shear_thinning_flattens_the_phi_f_peak():
    """Seed §3.1: "if the fluid exhibits shear thinning the [φ_f] effect … may be absent". seed-3um, 36 speeds
    1e-7 … 10 m/s: the Newtonian mixed-regime peak stands at about 3× the boundary plateau; a Carreau fluid
    (n = 0.3) whose critical rate 1/λ lies below v/u_c (~5e7 1/s at the peak) lowers it, the more the lower 1/λ.
    With 1/λ = 1e6 1/s, above the bulk film's v/ū (~2e4 1/s), the full-film friction is that of the Newtonian
    fluid; with 1/λ = 1e4 1/s the peak is gone (< 15 % above the plateau) and the bulk film thins as well."""
    speeds = np.geomspace(1e-7, 10, 36)
    c3 = ej.Case.preset("seed-3um")

    def peak_ratio(case):  # the highest interior local maximum of μ(v) over the boundary plateau μ(1e-7 m/s)
        mu = np.asarray(ej.stribeck(case, speeds).mu)
        i = np.flatnonzero((mu[1:-1] > mu[:-2]) & (mu[1:-1] > mu[2:])) + 1
        return (mu[i].max() if i.size else mu[0]) / mu[0], mu

    newt, mu_n = peak_ratio(c3)
    mid, mu_m = peak_ratio(c3.replace(rheology="carreau-yasuda", relaxation_time=1e-6, flow_index=0.3))
    low, _ = peak_ratio(c3.replace(rheology="carreau-yasuda", relaxation_time=1e-4, flow_index=0.3))
    print(f"peak/plateau: Newtonian {newt:.3f}, Carreau 1/λ = 1e6 1/s {mid:.3f}, 1/λ = 1e4 1/s {low:.3f}")
    assert newt > 2.5
    assert mid < 0.6 * newt
    assert low < 1.15
    assert mu_m[-1] == pytest.approx(mu_n[-1], rel=0.05)  # 10 m/s full film: the bulk is Newtonian at 1/λ = 1e6


@pytest.mark.slow
def test_fit_recovers_the_eyring_stress():
    """ej.fit with params=("eyring_stress",): synthetic Stribeck data of τ0 = 20 kPa (8 speeds, 1e-3 … 0.3 m/s),
    start at 40 kPa: recovered to 1e-6; and an Eyring transient (sinus) finishes with finite friction."""
    c = DEFAULT.replace(rheology="eyring", eyring_stress=2e4)
    speeds = np.geomspace(1e-3, 0.3, 8)
    data = ej.StribeckData(speed=speeds, mu=np.asarray(ej.stribeck(c, speeds).mu))
    res = ej.fit(c.replace(eyring_stress=4e4), data, params=("eyring_stress",), progress=False, grid_check=False)
    assert res.values["eyring_stress"] == pytest.approx(2e4, rel=1e-6)
    r = ej.transient(c, ej.Sinus(0.05, 1.0), 1.0)
    assert np.all(np.isfinite(np.asarray(r.mu))) and float(np.max(r.mu)) > 0.05
