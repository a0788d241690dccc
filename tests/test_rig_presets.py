"""The seed's experimental systems as runnable presets (issue 16 §3; seed §4.1): the reciprocating rig of
Vladescu et al. (steel cylinder R = 4 cm on fused silica, stroke 2.86 cm), with the seed's qualitative statements
about its data as tests. The statements are checked on the model's own periodic state (second period)."""

import numpy as np
import pytest

import ehl_jax as ej
from ehl_jax import transient_presets as tp
from ehl_jax.plotting import stroke_angle


def _run(name):
    p = tp.get(name)
    r = ej.transient(p.load_case(), p.kinematics, p.t_end)
    ang, last = stroke_angle(r, float(p.kinematics.frequency))
    order = np.argsort(ang[last])
    return ang[last][order], np.asarray(r.mu)[last][order], np.asarray(r.min_gap)[last][order]


def test_vladescu_presets_are_the_seed_rig():
    """Stroke 2.86 cm: V = π f d; E* of steel on silica from (E, ν) = (210 GPa, 0.29), (73 GPa, 0.17)."""
    e_star = 1.0 / ((1 - 0.29**2) / 210e9 + (1 - 0.17**2) / 73e9)
    for name, f, w in (("vladescu-2Hz", 2.0, 1000.0), ("vladescu-3Hz", 3.0, 1000.0),
                       ("vladescu-3Hz-3000Nm", 3.0, 3000.0)):
        p = tp.get(name)
        c = p.load_case()
        assert float(p.kinematics.amplitude) == pytest.approx(np.pi * f * 0.0286, rel=1e-12)
        assert float(p.kinematics.frequency) == f and p.t_end == pytest.approx(2.0 / f)
        assert float(c.e_star) == pytest.approx(e_star, rel=1e-3)
        assert float(c.load) == w and float(c.radius) == 0.04 and float(c.viscosity) == 0.062
        assert float(c.h_rms) == 18e-9 and p.stroke_angle


@pytest.mark.slow
def test_vladescu_rig_statements():
    """Seed §4.1 on the model: the separation minimum lies just right of the 180° turn-around (within 20°); at a
    given angle after the reversal μ exceeds μ at the mirror angle before it (the film is still being squeezed out:
    the seed's "friction peak just after reversal … larger … due to the longer squeeze-out time"); 3 Hz gives a
    thicker film than 2 Hz, and 3000 N/m a thinner one than 1000 N/m, over the whole period."""
    a2, mu2, g2 = _run("vladescu-2Hz")
    a3, mu3, g3 = _run("vladescu-3Hz")
    aw, muw, gw = _run("vladescu-3Hz-3000Nm")
    grid = np.linspace(5.0, 355.0, 71)
    for a, mu, g in ((a2, mu2, g2), (a3, mu3, g3), (aw, muw, gw)):
        half = (a > 90.0) & (a < 270.0)
        a_min = a[half][np.argmin(g[half])]
        assert 180.0 < a_min < 200.0, a_min
        for d in (5.0, 10.0, 20.0):
            after, before = np.interp(180.0 + d, a, mu), np.interp(180.0 - d, a, mu)
            assert after > before, (d, after, before)
    G2, G3, GW = (np.interp(grid, a, g) for a, g in ((a2, g2), (a3, g3), (aw, gw)))
    assert np.all(G3 > G2) and np.all(GW < G3)
    M2, M3, MW = (np.interp(grid, a, m) for a, m in ((a2, mu2), (a3, mu3), (aw, muw)))
    print(f"mean mu over the period: 2 Hz {M2.mean():.5f}, 3 Hz {M3.mean():.5f}, 3 Hz 3000 N/m {MW.mean():.5f}; "
          f"min gap: {G2.min() * 1e9:.1f}, {G3.min() * 1e9:.1f}, {GW.min() * 1e9:.1f} nm")


@pytest.mark.slow
def test_ifas_rig_roughness_placement_changes_the_friction():
    """Seed §4.2: roughness on the moving steel cylinder (the experiment) against roughness on the fixed o-ring
    (the seed's §2 theory) gives different friction during the ramp (F_N = 31 N, 0 → 0.1 m/s → 0 at 0.1 m/s²):
    measured at t = 0.2 s μ 0.544 (moving) against 0.700 (fixed) and a thicker film (1.40 against 1.07 µm), the
    fluid carried in the moving valleys (φ_s > 0). Both runs finish from the rough-Hertz state with finite values."""
    out = {}
    for name in ("ifas-rig-31N-v0.1", "ifas-rig-31N-v0.1-fixed"):
        p = tp.get(name)
        r = ej.transient(p.load_case(), p.kinematics, p.t_end)
        t, mu, g = (np.asarray(a) for a in (r.t, r.mu, r.min_gap))
        assert np.all(np.isfinite(mu)) and np.all(np.isfinite(g)) and t[-1] == pytest.approx(p.t_end)
        out[name] = (t, mu, g)
    (tm, mm, gm), (tf, mf, gf) = out.values()
    at = np.linspace(0.1, 1.9, 19)
    Mm, Mf = np.interp(at, tm, mm), np.interp(at, tf, mf)
    assert np.max(np.abs(Mm / Mf - 1.0)) > 0.15
    assert np.interp(0.2, tm, mm) < 0.85 * np.interp(0.2, tf, mf)
    assert np.interp(0.2, tm, gm) > 1.2 * np.interp(0.2, tf, gf)
