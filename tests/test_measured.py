"""Measured surfaces: topography file → spectrum → Case → tables → Stribeck curve (issue 19).

Independent references: SurfaceTopography's own statistics of the synthetic surface (rms height from the area,
rms gradient), closed forms of the power-law segment integral and of the Abel transform of a power law, exact
recovery of a noise-free self-affine spectrum by the fit, and the self-affine Case of the same shape.
"""

from __future__ import annotations

import math
import warnings

import numpy as np
import pytest
from scipy.special import gamma

import ehl_jax as ej
from ehl_jax.errors import InputFileError
from ehl_jax.roughness import (
    ResolutionWarning,
    SelfAffine,
    Tabulated,
    fit_self_affine,
    from_topography,
    load_psd_csv,
    profile_to_isotropic,
    stitch,
)
from ehl_jax.roughness.spectrum import _power_segment_integral

ST = pytest.importorskip("SurfaceTopography")
from SurfaceTopography.Generation import fourier_synthesis  # noqa: E402


def _surface(tmp_path, name, n, L, H, rms, long_cutoff, short_px, seed):
    np.random.seed(seed)
    t = fourier_synthesis((n, n), (L, L), H, rms_height=rms, unit="m", long_cutoff=long_cutoff,
                          short_cutoff=None if short_px is None else short_px * L / n)
    f = tmp_path / f"{name}.nc"
    t.to_netcdf(str(f))
    return t, f


def _read(f, **kw):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", ResolutionWarning)
        return from_topography(f, **kw)


def test_segment_integral_is_stable_for_any_slope():
    """Relative form: a slope of −396 near q = 1e6 (a measured spectrum's drop) neither overflows nor gives NaN."""
    qa, qb, Ca = 1.0e6, 1.05e6, 1e-30
    for s in (-396.0, -3.6, -1e-10, 0.0, 2.0, 150.0):
        Cb = Ca * (qb / qa) ** s
        for k in (1.0, 3.0):
            e = s + k + 1.0
            exact = Ca * qa ** (k + 1) * (((qb / qa) ** e - 1.0) / e if abs(e) > 1e-14 else math.log(qb / qa))
            got = float(_power_segment_integral(np.array([qa]), np.array([qb]), np.array([Ca]), np.array([Cb]), k)[0])
            assert math.isfinite(got) and got == pytest.approx(exact, rel=1e-10), (s, k)


@pytest.mark.parametrize("n, L, H, rms, long_cutoff, short_px, seed", [
    (512, 1e-3, 0.8, 1e-6, 0.25e-3, 16, 0),   # polished, 1 mm scan
    (256, 1e-4, 0.5, 50e-9, 20e-6, 8, 1),     # AFM-like, 100 µm scan
    (256, 2e-3, 0.3, 2e-6, 0.5e-3, 8, 2),     # ground, 2 mm scan
])
def test_areal_topography_gives_its_own_rms_height_and_slope(tmp_path, n, L, H, rms, long_cutoff, short_px, seed):
    """h_rms and rms slope of the spectrum within 5 % of the topography's own (rms_height_from_area,
    rms_gradient); surfaces that roll off inside the scan (the module docstring says why that matters)."""
    t, f = _surface(tmp_path, "s", n, L, H, rms, long_cutoff, short_px, seed)
    with pytest.warns(ResolutionWarning, match="pixel size"):
        psd = from_topography(f)
    assert np.all(np.isfinite(psd.C_values)) and math.isfinite(psd.h_rms)
    assert psd.h_rms == pytest.approx(t.rms_height_from_area(), rel=0.05)
    assert psd.rms_slope == pytest.approx(t.rms_gradient(), rel=0.05)
    assert psd.q_min == pytest.approx(2 * math.pi / L, rel=1e-6)


def test_surface_without_roll_off_and_steep_tail_is_finite(tmp_path):
    """The issue's surface (no cut-offs, H = 0.8, 0.98 µm): finite spectrum, no NaN from the steep end, and the
    Persson normalisation (h_rms below the topography's, never 2π above it: the box modes are not in the q
    integral)."""
    t, f = _surface(tmp_path, "raw", 256, 1e-3, 0.8, 0.98e-6, None, None, 3)
    psd = _read(f)
    h_topo = t.rms_height_from_area()
    assert math.isfinite(psd.h_rms) and 0.5 * h_topo < psd.h_rms < 1.05 * h_topo
    case = ej.Case.preset("default").with_psd(psd)
    assert case.h_rms == pytest.approx(psd.h_rms)


def test_abel_transform_of_a_power_law_is_exact():
    for H in (0.3, 0.7, 1.0):
        q = np.geomspace(1e4, 1e7, 40)
        C1 = 1e-20 * (q / 1e4) ** (-1.0 - 2.0 * H)
        ref = C1 / q * gamma(1 + H) / (math.sqrt(math.pi) * gamma(H + 0.5))
        got = profile_to_isotropic(q, C1).C_values
        np.testing.assert_allclose(got, ref, rtol=1e-6)


def test_profiles_of_an_isotropic_surface_give_its_areal_spectrum():
    """Row-averaged profile spectrum → isotropic 2-D spectrum vs the areal one of the same surface: h_rms within
    5 %, rms slope within 10 % (measured on three seeds: h within 1.3 %, slope 4–7 % low; the smoothing of the
    differentiated C₁ and the tail continuation above the rows' Nyquist q set that bias)."""
    np.random.seed(0)
    t = fourier_synthesis((256, 256), (1e-3, 1e-3), 0.8, rms_height=1e-6, unit="m", long_cutoff=0.25e-3)
    q, C = t.power_spectrum_from_area(collocation="log")
    ok = np.isfinite(C) & (C > 0)
    areal = Tabulated(np.asarray(q)[ok], np.asarray(C)[ok] / (2 * math.pi) ** 2)
    q1, C1 = t.power_spectrum_from_profile(collocation="log")
    ok = np.isfinite(C1) & (C1 > 0)
    iso = profile_to_isotropic(np.asarray(q1)[ok], np.asarray(C1)[ok] / (2 * math.pi))
    hi = min(areal.q_max, iso.q_max)
    assert iso.cut(q_max=hi).h_rms == pytest.approx(areal.cut(q_max=hi).h_rms, rel=0.05)
    assert iso.cut(q_max=hi).rms_slope == pytest.approx(areal.cut(q_max=hi).rms_slope, rel=0.10)


def test_line_scan_file_goes_through_the_profile_path(tmp_path):
    np.random.seed(4)
    ls = fourier_synthesis((4096,), (2e-3,), 0.8, rms_height=1e-6, unit="m", long_cutoff=0.2e-3)
    f = tmp_path / "line.nc"
    ls.to_netcdf(str(f))
    psd = _read(f)
    assert np.all(np.isfinite(psd.C_values)) and psd.q.size >= 5
    # an isotropic surface has the profile's rms height; one profile's spectrum scatters, hence 30 %
    assert psd.h_rms == pytest.approx(ls.rms_height_from_profile(), rel=0.3)


def test_stitched_scans_keep_each_in_its_range(tmp_path):
    t, f = _surface(tmp_path, "big", 256, 2e-3, 0.8, 1e-6, 0.5e-3, 8, 5)
    big = _read(f)
    exact = SelfAffine(1e-6, 0.8, big.q_min, 2 * math.pi / 0.5e-3, 4 * big.q_max).tabulate(300)
    hi_part = exact.cut(q_min=big.q_max / 3)
    s = stitch([big, hi_part])
    assert s.q_min == pytest.approx(big.q_min) and s.q_max == pytest.approx(hi_part.q_max)
    q_only_hi = np.geomspace(big.q_max * 1.1, hi_part.q_max * 0.9, 5)
    np.testing.assert_allclose(s.C(q_only_hi), hi_part.C(q_only_hi), rtol=1e-6)
    q_only_lo = np.geomspace(big.q_min * 1.5, big.q_max / 5, 5)
    np.testing.assert_allclose(s.C(q_only_lo), big.C(q_only_lo), rtol=1e-6)
    q_both = np.geomspace(hi_part.q_min * 1.1, big.q_max * 0.9, 3)
    np.testing.assert_allclose(s.C(q_both), np.sqrt(big.C(q_both) * hi_part.C(q_both)), rtol=0.05)
    with pytest.raises(ej.ParameterError, match="gap"):
        stitch([exact.cut(q_max=exact.q_max / 100), exact.cut(q_min=exact.q_max / 10)])


def test_fit_self_affine_recovers_an_exact_spectrum_and_reports_errors():
    s = SelfAffine(0.7e-6, 0.65, 2e3, 4e4, 3e7)
    fit = fit_self_affine(s.tabulate(300))
    assert fit.hurst == pytest.approx(0.65, rel=1e-4)
    assert fit.qr == pytest.approx(4e4, rel=1e-3)
    assert fit.h_rms == pytest.approx(0.7e-6, rel=1e-3)
    assert fit.roll_off and fit.residual_rms < 1e-3
    rng = np.random.default_rng(0)
    tab = s.tabulate(60)
    noisy = Tabulated(tab.q, tab.C_values * np.exp(0.3 * rng.standard_normal(tab.q.size)))
    fn = fit_self_affine(noisy)
    assert abs(fn.hurst - 0.65) < 4 * fn.stderr["hurst"] and fn.stderr["hurst"] < 0.1
    assert abs(fn.h_rms - 0.7e-6) < 4 * fn.stderr["h_rms"]
    assert "H" in fn.summary() and "rms slope" in fn.summary()


def test_extend_and_cut():
    s = SelfAffine(1e-6, 0.8, 1e4, 1e5, 1e7)
    tab = s.tabulate(200)
    ext = tab.cut(q_max=1e6).extend(1e7, hurst=0.8)
    assert ext.rms_slope == pytest.approx(s.rms_slope, rel=1e-3)
    assert ext.h_rms == pytest.approx(s.h_rms, rel=1e-4)
    assert tab.cut(q_max=1e6).rms_slope < 0.8 * s.rms_slope
    with pytest.raises(ej.ParameterError, match="q1"):
        tab.extend(1e6)


def test_bad_files_give_one_line_naming_the_file(tmp_path):
    with pytest.raises(InputFileError, match="not found"):
        _read(tmp_path / "missing.nc")
    junk = tmp_path / "junk.nc"
    junk.write_text("this is not a topography file\n")
    with pytest.raises(InputFileError, match="junk.nc: cannot read"):
        _read(junk)
    flat = tmp_path / "flat.txt"
    flat.write_text("\n".join(" ".join("1.0" for _ in range(32)) for _ in range(32)))
    with pytest.raises(InputFileError, match="flat.txt"):
        _read(flat, physical_sizes=(1e-3, 1e-3), unit="m")
    nosize = tmp_path / "nosize.txt"
    rng = np.random.default_rng(0)
    nosize.write_text("\n".join(" ".join(f"{v:.4e}" for v in row) for row in rng.standard_normal((32, 32))))
    with pytest.raises(InputFileError, match="nosize.txt: .*physical size"):
        _read(nosize)
    few = tmp_path / "few.csv"
    few.write_text("q [1/m],C [m^4]\n1e4,1e-20\n2e4,1e-21\n")
    with pytest.raises(InputFileError, match="few.csv: needs at least 5"):
        load_psd_csv(few)
    bad_unit = tmp_path / "unit.csv"
    bad_unit.write_text("q [1/furlong],C [m^4]\n" + "\n".join(f"{10**i},{10.0**-i}" for i in range(1, 7)))
    with pytest.raises(InputFileError, match="unit.csv: header column 1.*furlong"):
        load_psd_csv(bad_unit)


def test_psd_csv_units_in_the_header(tmp_path):
    s = SelfAffine(1e-6, 0.8, 1e4, 1e5, 1e8).tabulate(50)
    f = tmp_path / "um.csv"
    f.write_text("q [1/um],C [um^4]\n" + "\n".join(f"{float(q) * 1e-6!r},{float(c) * 1e24!r}" for q, c in zip(s.q, s.C_values)))
    t = load_psd_csv(f)
    np.testing.assert_allclose(t.q, s.q, rtol=1e-12)
    assert t.h_rms == pytest.approx(1e-6, rel=1e-6)


@pytest.mark.slow
def test_toml_topography_to_a_stribeck_curve_like_the_self_affine_case(tmp_path):
    """Topography file named in a case file → tables → Stribeck curve, against the self-affine Case of the same
    H, q0, qr, q1 (from :func:`fit_self_affine`) and h_rms. Runs with the slow tests: its march needs the
    pseudo-transient repair at 0.16 m/s, whose programs compile for this test alone (115–130 s of the default
    suite's budget); the default suite keeps reading, stitching and fitting measured spectra. The measured spectrum scatters about the self-affine one (rms slopes within 5 %), so
    the curves agree within 8 % in μ (measured: 5.4 % at most, in the mixed regime where μ falls steeply) and 10 %
    in the minimum gap above the boundary regime."""
    L, n, lc = 1e-3, 512, 0.25e-3
    t, f = _surface(tmp_path, "surf", n, L, 0.8, 1e-6, lc, 4, 0)
    toml = tmp_path / "case.toml"
    toml.write_text('preset = "default"\ntopography = "surf.nc"\n')
    with pytest.warns(ResolutionWarning):
        measured = ej.Case.from_toml(toml)
    psd = measured.psd
    assert measured.h_rms == pytest.approx(psd.h_rms)
    fit = fit_self_affine(psd)  # the surface in the seed's terms; H and qr near the synthesis' 0.8 and 2π/lc
    assert abs(fit.hurst - 0.8) < 3 * fit.stderr["hurst"] and abs(fit.qr / (2 * math.pi / lc) - 1) < 0.3
    affine = ej.Case.preset("default").replace(**{**fit.case_fields(), "h_rms": psd.h_rms})
    assert psd.rms_slope == pytest.approx(affine.spectrum().rms_slope, rel=0.05)
    speeds = np.geomspace(1e-4, 1.0, 6)
    num = ej.Numerics(n_cells=80)  # the sweep and CLI tests' grid: their compiled programs serve this one too
    a = ej.stribeck(measured, speeds, numerics=num)
    b = ej.stribeck(affine, speeds, numerics=num)
    for r in (a, b):
        assert np.all(np.isfinite(np.asarray(r.mu))) and np.all(np.isfinite(np.asarray(r.min_gap)))
    np.testing.assert_allclose(np.asarray(a.mu), np.asarray(b.mu), rtol=0.08)
    # from the mixed regime up the film is set by the spectrum's bulk; at 1e-4 m/s (ū ≈ 0.06 h_rms) by the deep
    # tail of P(u), where the measured spectrum's scatter and the synthesis' cut-off weigh (measured: 28 %)
    np.testing.assert_allclose(np.asarray(a.min_gap)[1:], np.asarray(b.min_gap)[1:], rtol=0.10)
    np.testing.assert_allclose(np.asarray(a.min_gap)[0], np.asarray(b.min_gap)[0], rtol=0.4)
    # cut and extend from the case file
    toml.write_text('preset = "default"\ntopography = "surf.nc"\npsd_extend = { q1 = 1e8, hurst = 0.8 }\n')
    with pytest.warns(ResolutionWarning):
        ext = ej.Case.from_toml(toml)
    assert ext.psd.q_max == pytest.approx(1e8) and ext.psd.rms_slope > psd.rms_slope


def test_cli_psd_writes_csv_figure_and_fit(tmp_path):
    from ehl_jax.cli import main

    _, f = _surface(tmp_path, "surf", 256, 1e-3, 0.8, 1e-6, 0.25e-3, 8, 1)
    out = tmp_path / "out"
    assert main(["-q", "psd", str(f), "--out", str(out)]) == 0
    for name in ("psd.csv", "psd.png", "psd.json"):
        assert (out / name).stat().st_size > 0
    back = load_psd_csv(out / "psd.csv")
    assert back.h_rms == pytest.approx(_read(f).h_rms, rel=1e-8)
    assert main(["-q", "psd", str(tmp_path / "nope.nc"), "--out", str(out)]) == 2
