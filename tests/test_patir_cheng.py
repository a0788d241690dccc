"""Patir–Cheng and Tripp closed forms (spec §7.1, §7.5, §8.2): reference values, jit/grad, and the EMT cross-check."""

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from scipy.interpolate import PchipInterpolator

from ehl_jax.factors import patir_cheng as pc
from ehl_jax.factors import tripp
from ehl_jax.factors.separation import GapGrid
from ehl_jax.roughness import SelfAffine
from ehl_jax.tabulate.compute import TableGrid, compute_table

GAMMAS = (1 / 9, 1 / 6, 1 / 3, 1.0, 3.0, 6.0, 9.0)


# ---------------------------------------------------------------- spec §7.6 Patir–Cheng numbers (3 digits)
def test_values_H4():
    # spec §7.6: H = 4: φ_x = 0.904, Φ_s = 0.415, φ_fp = 0.90, φ_fs = 0.116, φ_f = 1.07; H = 2.17: φ_x = 0.733
    assert float(pc.pressure_flow_factor(4.0)) == pytest.approx(0.904, abs=5e-4)
    assert float(pc.shear_flow_factor_magnitude(4.0)) == pytest.approx(0.415, abs=5e-4)
    assert float(pc.friction_factor_fp(4.0)) == pytest.approx(0.90, abs=5e-3)
    assert float(pc.friction_factor_fs(4.0)) == pytest.approx(0.116, abs=5e-4)
    assert float(pc.friction_factor_f(4.0)) == pytest.approx(1.07, abs=5e-3)
    assert float(pc.pressure_flow_factor(2.17)) == pytest.approx(0.733, abs=5e-4)


def test_signs_and_limits():
    H = jnp.linspace(0.6, 40.0, 200)
    assert jnp.all(pc.shear_flow_factor(H) <= 0) and jnp.all(pc.shear_flow_factor(H, placement="moving") >= 0)
    assert float(pc.friction_factor_f(40.0)) == 1.0
    assert float(pc.friction_factor_fs(7.5)) == 0.0
    # polynomial-density φ_f is continuous at z = H/3 = 1 (both branches give 35/32·16/15)
    assert float(pc.friction_factor_f(3.0 - 1e-9)) == pytest.approx(35 / 32 * 16 / 15, rel=1e-7)
    assert float(pc.friction_factor_f(3.0 + 1e-9)) == pytest.approx(35 / 32 * 16 / 15, rel=1e-7)
    # γ_P > 1 branch of φ_x is 1 + C H^−r (> 1: roughness ridges along the flow enhance pressure flow)
    assert float(pc.pressure_flow_factor(2.0, 3.0)) == pytest.approx(1 + 0.225 * 2.0**-1.5, rel=1e-12)
    with pytest.raises(ValueError):
        pc.pressure_flow_factor(2.0, 2.0)


@pytest.mark.parametrize("gamma_p", GAMMAS)
def test_jit_grad_finite(gamma_p):
    H = jnp.linspace(0.5, 30.0, 301)
    fns = [
        lambda h: pc.pressure_flow_factor(h, gamma_p),
        lambda h: pc.shear_flow_factor(h, gamma_p),
        lambda h: pc.friction_factor_fs(h, gamma_p),
        lambda h: tripp.pressure_flow_factor(h, gamma_p),
        lambda h: tripp.shear_flow_factor(h, gamma_p),
    ]
    if gamma_p == 1.0:  # the γ_P-independent forms once
        fns += [
            pc.friction_factor_fp,
            pc.friction_factor_f,
            tripp.friction_factor_fp,
            tripp.friction_factor_fs,
            tripp.friction_factor_f,
        ]
    for f in fns:
        v = jax.jit(f)(H)
        g = jax.vmap(jax.grad(f))(H)
        assert v.dtype == jnp.float64
        assert jnp.all(jnp.isfinite(v)) and jnp.all(jnp.isfinite(g))
        # gradient agrees with a central difference away from branch switches
        h0 = 2.3
        fd = (f(h0 + 1e-6) - f(h0 - 1e-6)) / 2e-6
        assert float(jax.grad(f)(h0)) == pytest.approx(float(fd), rel=1e-6, abs=1e-9)


def test_tripp_isotropic_forms():
    # spec §7.1: γ_P = 1 gives 1 − 1.5/H² and 1.5/H
    for H in (2.0, 5.0, 10.0):
        assert float(tripp.pressure_flow_factor(H)) == pytest.approx(1 - 1.5 / H**2, rel=1e-14)
        assert float(tripp.shear_flow_factor_magnitude(H)) == pytest.approx(1.5 / H, rel=1e-14)
        assert float(tripp.shear_flow_factor(H)) == pytest.approx(-1.5 / H, rel=1e-14)


def test_patir_cheng_approaches_tripp_for_phi_p():
    # both are Gaussian-roughness results: PC's φ_x fit approaches the second-order form at large H (≤ 1.5 % from 5)
    for H in (5.0, 6.0, 8.0):
        assert float(pc.pressure_flow_factor(H)) == pytest.approx(
            float(tripp.pressure_flow_factor(H)), rel=0.015
        )


# ---------------------------------------------------------------- EMT against Patir–Cheng (spec §7.5 cross-check)
@pytest.fixture(scope="module")
def table():
    """The EMT table of the §6 P(u) as printed: the form of the spec's §7.6/§8.2 numbers quoted below."""
    return compute_table(SelfAffine(1e-6, 0.8, 1e4, 3e5, 3e9), 0.42, grid=TableGrid(gap=GapGrid(variance="persson")))


@pytest.fixture(scope="module")
def table_default():
    return compute_table(SelfAffine(1e-6, 0.8, 1e4, 3e5, 3e9), 0.42)


def _at(T, key, s):
    lp = np.interp(-np.asarray(s, dtype=float), -T["s"], T["log_pi"])
    return PchipInterpolator(T["log_pi"], T[key], axis=0)(lp)


def test_emt_vs_patir_cheng_phi_p(table):
    """EMT φ_p against PC φ_x: within 5 % for 4 ≤ ū/h ≤ 10; 5.5 % at ū/h = 3 (the spec's own §7.6 value
    at 2.78, 0.866, is 6.9 % above PC there). Below ū/h ≈ 3 EMT is larger (elastic flattening, spec §7.6)."""
    H = np.array([4.0, 5.0, 6.0, 8.0, 10.0])
    np.testing.assert_allclose(_at(table, "phi_p", H), np.asarray(pc.pressure_flow_factor(H)), rtol=0.05)
    assert float(_at(table, "phi_p", 3.0)) == pytest.approx(float(pc.pressure_flow_factor(3.0)), rel=0.06)
    H = np.array([1.0, 1.5, 2.0])
    assert np.all(_at(table, "phi_p", H) > np.asarray(pc.pressure_flow_factor(H)))


def test_emt_vs_patir_cheng_phi_s(table):
    """|φ_s| (EMT, stationary roughness) against PC Φ_s: within 7 % for 3 ≤ ū/h ≤ 4 (−6.7 % at 3, +3.6 % at 4).

    Beyond, PC's fit decays like e^{−H/4} (H > 5) while every perturbative result decays like 1/H (Tripp 1.5/H,
    EMT 1.5(1 + α⁻²)/H): the EMT/PC ratio grows to 1.12 at H = 5, 1.22 at 6 and 1.55 at 8, and even Tripp is 23 %
    above PC at H = 8. The requested 5 % agreement at all ū/h ≥ 3 is therefore not attainable for |φ_s|; this
    test pins the measured behaviour.
    """
    H = np.array([3.0, 3.5, 4.0])
    emt = -_at(table, "phi_s", H)
    np.testing.assert_allclose(emt, np.asarray(pc.shear_flow_factor_magnitude(H)), rtol=0.07)
    for H, lo, hi in ((4.5, 1.05, 1.11), (5.0, 1.08, 1.16), (6.0, 1.17, 1.27), (8.0, 1.45, 1.65)):
        r = float(-_at(table, "phi_s", H) / pc.shear_flow_factor_magnitude(H))
        assert lo < r < hi, (H, r)
    assert float(tripp.shear_flow_factor_magnitude(8.0) / pc.shear_flow_factor_magnitude(8.0)) > 1.2
    # sign convention: both negative for roughness on the stationary surface
    assert np.all(_at(table, "phi_s", H) < 0) and float(pc.shear_flow_factor(4.0)) < 0


def test_emt_vs_patir_cheng_friction(table):
    # spec §8.2 at H = 4: φ_fp EMT 0.893 vs PC 0.90, φ_fs EMT 0.126 vs PC 0.116 (our EMT values within 1 %)
    assert float(_at(table, "phi_fp", 4.02)) == pytest.approx(0.893, rel=0.01)
    assert float(_at(table, "phi_fs", 4.02)) == pytest.approx(0.126, rel=0.01)
    assert float(_at(table, "phi_fp", 4.0)) == pytest.approx(float(pc.friction_factor_fp(4.0)), rel=0.01)
    assert float(_at(table, "phi_fs", 4.0)) == pytest.approx(float(pc.friction_factor_fs(4.0)), rel=0.1)


def test_default_emt_vs_patir_cheng_and_tripp(table_default):
    """The default (variance-bounded) P(u): φ_p within 4 % of PC for 4 ≤ ū/h ≤ 10 (larger at ū/h ≤ 3: elastic
    flattening); |φ_s| follows Tripp's 1.5 h/ū from ū/h = 6 (within 3 %), which lies below PC's fit at ū/h ≤ 6
    (EMT: 17 % at ū/h = 4) and above it beyond ū/h ≈ 6.5 (PC decays like e^{−H/4})."""
    T = table_default
    H = np.array([4.0, 5.0, 6.0, 8.0, 10.0])
    np.testing.assert_allclose(_at(T, "phi_p", H), np.asarray(pc.pressure_flow_factor(H)), rtol=0.04)
    H = np.array([6.0, 8.0, 10.0])
    np.testing.assert_allclose(-_at(T, "phi_s", H), np.asarray(tripp.shear_flow_factor_magnitude(H)), rtol=0.03)
    r4 = float(-_at(T, "phi_s", 4.0) / pc.shear_flow_factor_magnitude(4.0))
    r8 = float(-_at(T, "phi_s", 8.0) / pc.shear_flow_factor_magnitude(8.0))
    assert 0.78 < r4 < 0.88 and 1.15 < r8 < 1.3
