"""Seed Fig. 12 (§3.4): "σ_f = 1 MPa turns the friction plateau into a peak at the start of ramping".

The IFAS presets keep the spectrum printed in the seed's Fig. 10 caption (q0 = qr = 311 1/m, rms slope 0.017): the
contact centre percolates (A/A0 → 1), the boundary μ is ≈ 20 at σ_f = 10 MPa, and σ_f = 1 MPa only scales that
plateau by 1/10 — no peak (tests/test_transient.py::test_fig12_boundary_stress_scales_the_plateau_only). The
``ifas-alt-*`` presets replace only the spectrum, by the seed §3 shape (q0 = 1e4, qr = 3e5, q1 = 3e9 1/m, H = 0.8)
at the printed h_rms = 2.4 µm (rms slope 6.7): boundary μ ≈ 0.6 at 10 MPa, and the seed's finding appears — with
σ_f = 1 MPa the shear of the thin fluid-filled regions (φ_f η v/ū) outweighs the contact shear and μ(v) has a peak,
fluid dominated, while with σ_f = 10 MPa it stays a plateau. See docs/design_decisions.md, "Fig. 12: the σ_f = 1 MPa
peak", for the numbers.
"""

import numpy as np
import pytest

import ehl_jax as ej
from ehl_jax.transient_presets import get

NUM = ej.Numerics(n_cells=80)
SPEEDS = np.logspace(-5, 0, 16)
#: the cheap test's curve (8 speeds, 80 cells)
SPEEDS8 = np.geomspace(1e-4, 0.3, 8)
V_PLATEAU = 1e-4  # m/s: the low-speed (boundary) plateau is read here


def _summary(v, mu, mc, mf):
    """(plateau μ at V_PLATEAU, max μ, speed of the max, μ_contact and μ_fluid there)."""
    v, mu, mc, mf = (np.asarray(a, dtype=float) for a in (v, mu, mc, mf))
    k = int(np.argmax(mu))
    return float(np.interp(V_PLATEAU, v, mu)), float(mu[k]), float(v[k]), float(mc[k]), float(mf[k])


def test_fig12_alt_presets_change_only_the_spectrum():
    for r in ("2.5mm", "2.5cm"):
        for sf in ("10", "1"):
            printed, alt = ej.Case.preset(f"ifas-R{r}-sf{sf}"), ej.Case.preset(f"ifas-alt-R{r}-sf{sf}")
            diff = {k for k in ej.case.FIELDS if getattr(printed, k) != getattr(alt, k)}
            assert diff == {"q0", "qr", "q1"}, diff
            assert (alt.q0, alt.qr, alt.q1, alt.hurst, alt.h_rms) == (1e4, 3e5, 3e9, 0.8, 2.4e-6)
            assert alt.spectrum().rms_slope == pytest.approx(6.70, rel=2e-3)
            p = get(f"fig12alt-R{r}-sf{sf}")
            assert p.case == f"ifas-alt-R{r}-sf{sf}" and p.kinematics == ej.AccelDecel(0.1, 1.0) and p.t_end == 20.0


def test_fig12_alt_steady_curve_has_a_fluid_peak_at_1mpa_only():
    """Cheap (steady, 80 cells, R = 2.5 mm): the mechanism. σ_f enters only the contact shear, so both curves share
    the film; at 1 MPa the fluid part (thin-film shear φ_f η v/ū) at the end of the boundary regime is several times
    the low-speed plateau, at 10 MPa the contact plateau outweighs it.
    Measured on this test's 8 speeds, 80 cells: plateau 0.0598 (1 MPa) / 0.595 (10 MPa); 1 MPa max 0.276 at
    0.096 m/s (x 4.6), mu_fluid 0.225 vs mu_contact 0.051; 10 MPa max 0.738 (x 1.24, contact 0.513, fluid 0.225).
    Finer grids (31 speeds, 160 / 320 cells): 1 MPa max 0.162 / 0.139 at 0.15 m/s (x 2.7 / 2.3), mu_fluid 0.143 /
    0.123 vs mu_contact 0.018 / 0.015; 10 MPa max/plateau 1.001 / 1.001 (the 80-cell bump is the coarse grid's late
    film onset). At R = 2.5 cm the steady 1 MPa curve has no peak (x 1.05 / 1.03 on 160 / 320 cells): there the
    peak is a squeeze-in effect (slow tests below).
    Cost: ~140 s alone on the loaded 2-core CPU (~100 s CPU), nearly all of it the JIT compile of the 80-cell
    march; the second curve reuses it (0.3 s)."""
    out = {}
    for sf in ("10", "1"):
        s = ej.stribeck(ej.Case.preset(f"ifas-alt-R2.5mm-sf{sf}"), SPEEDS8, numerics=NUM)
        assert np.all(np.isfinite(np.asarray(s.mu)))
        out[sf] = _summary(SPEEDS8, s.mu, s.mu_contact, s.mu_fluid)
    print(out)
    p10, m10, _, mc10, mf10 = out["10"]
    p1, m1, v1, mc1, mf1 = out["1"]
    assert 0.55 < p10 < 0.65 and p1 == pytest.approx(0.1 * p10, rel=0.02), out
    assert m10 / p10 < 1.35 and mc10 > mf10, out  # plateau: contact dominated
    assert m1 / p1 > 1.8 and mf1 > 3 * mc1 and 0.05 < v1 < 0.5, out  # peak: fluid dominated


# -- the transient finding (slow) -------------------------------------------------------------------------------------
_RUNS: dict = {}


def _accelerating(preset_name, num=NUM):
    """The accelerating branch (0 → 1 m/s at a = 0.1 m/s², t = 0 … 10 s) of a Fig. 12 transient preset from the
    rough-Hertz state: (v, μ, μ_contact, μ_fluid) at t > 0 (cached)."""
    key = (preset_name, num.n_cells)
    if key not in _RUNS:
        p = get(preset_name)
        t_peak = float(p.kinematics.t_peak)
        r = ej.transient(p.load_case(), p.kinematics, t_peak, numerics=num, error_check=False)
        _RUNS[key] = tuple(np.asarray(a, dtype=float)[1:] for a in (r.speed, r.mu, r.mu_contact, r.mu_fluid))
    return _RUNS[key]


@pytest.mark.slow
@pytest.mark.parametrize("radius", ["2.5mm", "2.5cm"])
def test_fig12_alt_1mpa_gives_a_fluid_peak_at_the_start_of_ramping(radius):
    """Seed Fig. 12c, d vs a, b (alternative spectrum, a = 0.1 m/s²): with σ_f = 10 MPa μ(v) on acceleration is a
    plateau (max/plateau ≈ 1, contact shear), with σ_f = 1 MPa a peak early in the ramp, several times the
    low-speed plateau and fluid dominated (thin-film shear; min gap ≈ 1–3 µm = 0.6–1.2 h_rms with φ_f ≫ 1).
    Measured (80 / 160 / 320 cells; the test runs 80):
      R = 2.5 mm, 1 MPa: plateau 0.0598; max 0.322 / 0.163 / 0.140 at v = 0.17 / 0.16 / 0.16 m/s (x 5.4 / 2.7 / 2.3),
        mu_fluid 0.288 / 0.146 / 0.126 vs mu_contact 0.035 / 0.017 / 0.014 at the max;
      R = 2.5 mm, 10 MPa: plateau 0.596; max / plateau 1.25 / 1.009 / 1.007 (the 80-cell bump is the coarse grid's
        late film onset, contact dominated: mu_contact 0.52 vs mu_fluid 0.23);
      R = 2.5 cm, 1 MPa: plateau 0.0600; max 0.133 / 0.107 / 0.104 at v = 0.034 / 0.025 / 0.024 m/s
        (x 2.2 / 1.8 / 1.7), mu_fluid 0.086 / 0.062 / 0.059 vs mu_contact 0.047 / 0.045 / 0.045;
      R = 2.5 cm, 10 MPa: plateau 0.596; max / plateau 1.03 / 1.015 / 1.012.
    Thresholds: 1 MPa max/plateau > 1.5 and mu_fluid > mu_contact at the max, v_max < 0.3 m/s (the first 30 % of
    the ramp); 10 MPa max/plateau < 1.35 with mu_contact > mu_fluid at the max."""
    p10, m10, v10, mc10, mf10 = _summary(*_accelerating(f"fig12alt-R{radius}-sf10"))
    p1, m1, v1, mc1, mf1 = _summary(*_accelerating(f"fig12alt-R{radius}-sf1"))
    print(radius, "10 MPa", (p10, m10, v10, mc10, mf10), "1 MPa", (p1, m1, v1, mc1, mf1))
    assert 0.55 < p10 < 0.65 and p1 == pytest.approx(0.1 * p10, rel=0.02)
    assert m10 / p10 < 1.35 and mc10 > mf10
    assert m1 / p1 > 1.5 and mf1 > mc1 and v1 < 0.3


@pytest.mark.slow
def test_fig12_alt_large_radius_peak_is_squeeze_in():
    """R = 2.5 cm, σ_f = 1 MPa, on 160 cells (80 are too coarse here: their steady curve has a spurious bump,
    max/plateau 1.58, from a late film onset): the steady curve has (almost) no peak — max/plateau 1.05 / 1.03 on
    160 / 320 cells — so the transient peak is the squeeze-in of the seed's explanation: the film forms late, the
    contact stays loaded (solid load 0.96 at 0.01 m/s vs 0.66 steady, 160 cells) while v, and the shear of the thin
    fluid-filled gaps, grows. Measured transient max / steady max: 1.70 / 1.69 on 160 / 320 cells; and the peak
    grows with the acceleration (160 cells, max/plateau 1.33 / 1.78 / 2.74 at a = 0.02 / 0.1 / 0.5 m/s²)."""
    num = ej.Numerics(n_cells=160)
    v, mu, mc, mf = _accelerating("fig12alt-R2.5cm-sf1", num)
    s = ej.stribeck(ej.Case.preset("ifas-alt-R2.5cm-sf1"), SPEEDS, numerics=num)
    ps, ms = _summary(SPEEDS, s.mu, s.mu_contact, s.mu_fluid)[:2]
    print("steady", ps, ms, "transient", float(np.max(mu)))
    assert ms / ps < 1.25
    assert float(np.max(mu)) > 1.4 * ms


@pytest.mark.slow
def test_fig12_printed_spectrum_shows_no_peak():
    """The printed-spectrum preset (fig12-R2.5mm-sf1, q0 = 311 1/m): percolated centre, A/A0 → 1, so the boundary
    plateau μ ≈ τ1·(contact width)/w ≈ 2.07 at 1 MPa is the maximum of the accelerating branch, contact dominated
    (measured on 80 cells: max / plateau 1.008, mu_fluid 2e-4 at the max)."""
    p, m, v, mc, mf = _summary(*_accelerating("fig12-R2.5mm-sf1"))
    print("printed", (p, m, v, mc, mf))
    assert 1.8 < p < 2.3 and m / p < 1.1 and mc > 10 * mf
