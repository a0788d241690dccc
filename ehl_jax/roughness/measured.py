"""Measured surfaces: a topography file (through SurfaceTopography) to an isotropic spectrum C(q).

Conventions (Persson, as in :mod:`ehl_jax.roughness.spectrum`): q in rad/m; the isotropic 2-D spectrum C(q) in m⁴
with h_rms² = 2π∫q C dq; the 1-D spectrum of a profile C₁(q) in m³ with h_rms² = 2∫₀^∞ C₁ dq. SurfaceTopography's
spectra carry no (2π)⁻² (2-D) or (2π)⁻¹ (1-D) factor: C = C_ST/(2π)², C₁ = C₁_ST/(2π).

* **Areal topographies** (interferometer, AFM): the radially averaged 2-D spectrum, log-binned.
* **Line scans** (stylus): the 1-D spectrum, made isotropic 2-D by the inverse Abel transform
  C(q) = −(1/π) ∫₀^∞ C₁′(q cosh t) dt (:func:`profile_to_isotropic`). Assumption: the surface is isotropic, so one
  direction's profile holds the statistics of all. Above the profile's q_max, C₁ is continued with the slope of its
  top decade.
* **Several measurements** of one surface (magnifications) are stitched (:func:`stitch`): on a common log grid, C is
  the geometric mean of the spectra whose own range covers q.

The lowest wavenumber of a measured spectrum is 2π/L (L the scan size) and its largest is set by the pixel size,
not by the surface: the rms slope (contact law, friction factor) depends on q1; see :meth:`Tabulated.extend`,
:meth:`Tabulated.cut` and :class:`ResolutionWarning`. The integrals over a spectrum recover the topography's own
mean-square height within a few % when the surface rolls off inside the scan (q_r ≥ 4·2π/L); without a roll-off
the modes at q ≈ 2π/L, which a continuous q integral from 2π/L up does not represent, carry most of the height.
"""

from __future__ import annotations

import math
import warnings
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from ..errors import InputFileError, ParameterError
from .spectrum import Tabulated, tail_hurst

#: fewest points a usable measured spectrum has
MIN_POINTS = 5
#: spectral power below this fraction of the peak is round-off of the heights, not roughness
ROUND_OFF = 1e-30


class ResolutionWarning(UserWarning):
    """A measured spectrum's q1 is the instrument's pixel limit, and the model's rms slope depends on it."""


def _read(path: Path, reader_options: dict):
    try:
        import SurfaceTopography as ST  # noqa: N813
    except ImportError:
        raise ImportError(
            "reading measured topographies needs the optional extra: pip install 'ehl-jax[topography]' "
            "(SurfaceTopography is not installed)"
        ) from None
    if not path.exists():
        raise InputFileError(f"{path}: topography file not found")
    try:
        topo = ST.read_topography(str(path), **reader_options)
    except Exception as e:  # noqa: BLE001 - the reader raises many kinds; all mean "cannot read this file"
        text = f"{type(e).__name__}: {e}".strip().splitlines()[0][:200]
        if "physical" in text.lower() or "size" in text.lower():
            raise InputFileError(
                f"{path}: the file gives no physical size; pass physical_sizes=(Lx, Ly) and unit='um' "
                f"(TOML: topography_options = {{ physical_sizes = [...], unit = \"um\" }}) [{text}]"
            ) from None
        raise InputFileError(f"{path}: cannot read as a topography (unknown or damaged format) [{text}]") from None
    try:
        sizes = topo.physical_sizes
    except Exception:  # noqa: BLE001
        sizes = None
    if sizes is None or any(s is None or not np.isfinite(s) or s <= 0 for s in np.atleast_1d(sizes)):
        raise InputFileError(
            f"{path}: the file gives no physical size; pass physical_sizes=(Lx, Ly) and unit='um' "
            f"(TOML: topography_options = {{ physical_sizes = [...], unit = \"um\" }})"
        )
    unit = getattr(topo, "unit", None)
    if not unit:
        raise InputFileError(f"{path}: the file gives no length unit; pass unit='um' (or 'nm', 'mm', 'm')")
    try:
        topo = topo.to_unit("m")
    except Exception as e:  # noqa: BLE001
        raise InputFileError(f"{path}: cannot convert the length unit {unit!r} to m [{type(e).__name__}: {e}]") from None
    h = np.asarray(topo.heights())
    finite = h[np.isfinite(h)]
    if finite.size == 0 or np.ptp(finite) == 0.0:
        raise InputFileError(f"{path}: all heights are equal (or missing): the surface has no roughness")
    return topo


def _clean(path, q, C, what: str) -> tuple[np.ndarray, np.ndarray]:
    q, C = np.asarray(q, dtype=float), np.asarray(C, dtype=float)
    ok = np.isfinite(q) & np.isfinite(C) & (q > 0) & (C > 0)
    if np.any(ok):
        # below the float64 round-off of the heights (power ratio 1e-30) a spectrum carries no information
        ok &= C > ROUND_OFF * np.max(C[ok])
    q, C = q[ok], C[ok]
    if q.size < MIN_POINTS:
        raise InputFileError(f"{path}: the {what} spectrum has {q.size} usable points (needs >= {MIN_POINTS}); "
                             "the scan is too small or too coarse")
    order = np.argsort(q)
    q, C = q[order], C[order]
    keep = np.concatenate([[True], np.diff(q) > 0])
    return q[keep], C[keep]


def _smooth_log(lq, lc, width: float):
    """ln C₁ smoothed by a Gaussian of ``width`` (in ln q) with a local linear fit (keeps power laws exact)."""
    if width <= 0:
        return lc
    out = np.empty_like(lc)
    for i, x in enumerate(lq):
        w = np.exp(-0.5 * ((lq - x) / width) ** 2)
        A = np.stack([np.ones_like(lq), lq - x], axis=1) * np.sqrt(w)[:, None]
        out[i] = np.linalg.lstsq(A, lc * np.sqrt(w), rcond=None)[0][0]
    return out


def profile_to_isotropic(q, C1, smooth_decades: float = 0.15, tail_decades: float = 1.0,
                         t_points: int = 4000) -> Tabulated:
    """The isotropic 2-D spectrum C(q) (m⁴) of a 1-D profile spectrum C₁(q) (m³, h_rms² = 2∫C₁ dq), q in rad/m.

    Inverse Abel transform C(q) = −(1/π) ∫₀^∞ C₁′(q cosh t) dt, with C₁ interpolated as a power law between the
    given points and continued above q_max with the slope of the top ``tail_decades``. For a power law
    C₁ ∝ q^(−1−2H) this is C = C₁/q · Γ(1+H)/(√π Γ(H+½)) exactly. Assumes an isotropic surface. Source: the
    inverse of C₁(q_x) = ∫C(√(q_x² + q_y²)) dq_y (spec §4's definition of C integrated over q_y; units m³ → m⁴). The transform
    differentiates C₁, so the scatter of a measured profile spectrum is first smoothed in log-log by a local linear
    fit over ``smooth_decades`` (a Gaussian of that standard deviation; 0 switches it off; power laws are kept).
    """
    q, C1 = np.asarray(q, dtype=float), np.asarray(C1, dtype=float)
    lq = np.log(q)
    lc = _smooth_log(lq, np.log(C1), smooth_decades * math.log(10.0))
    sel = q >= q[-1] / 10.0**tail_decades
    if np.count_nonzero(sel) < 3:
        sel = np.arange(q.size) >= q.size - 3
    s_tail = min(float(np.polyfit(lq[sel], lc[sel], 1)[0]), -1.0 - 1e-3)  # a decaying tail (H > 0)
    slopes = np.diff(lc) / np.diff(lq)

    def dC1(k):
        """C₁′(k) of the power-law interpolant (and its tail), m²."""
        lk = np.log(k)
        i = np.clip(np.searchsorted(lq, lk) - 1, 0, q.size - 2)
        inside = lk <= lq[-1]
        s = np.where(inside, slopes[i], s_tail)
        lC = np.where(inside, lc[i] + slopes[i] * (lk - lq[i]), lc[-1] + s_tail * (lk - lq[-1]))
        return s * np.exp(lC) / k

    # t up to where the tail has decayed by 1e-12 relative: C₁′(q cosh t) ~ e^{(s−1)t}
    t_max = np.arccosh(q[-1] / q) + 12.0 * math.log(10.0) / (1.0 - s_tail)
    u = np.linspace(0.0, 1.0, t_points)
    t = t_max[:, None] * u[None, :]
    f = dC1(q[:, None] * np.cosh(t))
    C = -np.trapezoid(f, t, axis=1) / math.pi
    return Tabulated(q, np.maximum(C, 0.0))


def stitch(spectra: Sequence[Tabulated]) -> Tabulated:
    """One spectrum from several measurements of the same surface (different scan sizes or magnifications).

    On the union of the spectra's points, C(q) is the geometric mean of the spectra whose own range
    [q_min, q_max] contains q: each measurement is used only where it resolved the surface, and where one alone
    covers q the result is that measurement. Spectra whose ranges leave a gap cannot be stitched.
    """
    spectra = list(spectra)
    if not spectra:
        raise ParameterError("spectra", "[]", "", "one or more Tabulated spectra")
    if len(spectra) == 1:
        return spectra[0]
    spans = sorted((p.q_min, p.q_max) for p in spectra)
    reach = spans[0][1]
    for lo, hi in spans[1:]:
        if lo > reach:
            raise ParameterError("spectra", f"ranges {spans}", "rad/m",
                                 f"overlapping or touching q ranges (a gap between {reach:g} and {lo:g} rad/m)")
        reach = max(reach, hi)
    q = np.unique(np.concatenate([p.q for p in spectra]))
    q = q[np.concatenate([[True], np.diff(np.log(q)) > 1e-9])]
    logs = np.zeros_like(q)
    count = np.zeros_like(q)
    for p in spectra:
        inside = (q >= p.q_min) & (q <= p.q_max)
        c = p.C(np.clip(q, p.q_min, p.q_max))
        use = inside & (c > 0)
        logs[use] += np.log(c[use])
        count[use] += 1
    keep = count > 0
    return Tabulated(q[keep], np.exp(logs[keep] / count[keep]))


def from_topography(path: str | Path | Sequence[str | Path], *, reliable: bool = True,
                    points_per_decade: int = 10, warn: bool = True, **reader_options) -> Tabulated:
    """The isotropic spectrum C(q) (m⁴, q in rad/m; h_rms² = 2π∫qC dq) of measured topography file(s).

    ``path``: one file SurfaceTopography reads (NetCDF, x3p, sur, opd, di, ibw, plain-text matrix …) or a list of
    files of one surface, stitched by :func:`stitch`. Areal data give the radially averaged 2-D spectrum; a line
    scan gives the 1-D spectrum converted by :func:`profile_to_isotropic`. ``reliable`` keeps only the range the
    instrument resolves (SurfaceTopography's reliability cut-off, where the file says); ``reader_options`` go to
    ``SurfaceTopography.read_topography`` (``physical_sizes``, ``unit``, ``height_scale_factor``, ``channel_index``
    …). Heights are converted to metres. Raises :class:`~ehl_jax.InputFileError` naming the file for a missing or
    unreadable file, no physical size, an unknown unit, a flat surface or fewer than 5 spectral points. Warns
    (:class:`ResolutionWarning`) that q1 is the pixel limit, with the rms slope it implies.
    """
    if isinstance(path, (list, tuple)):
        parts = [from_topography(p, reliable=reliable, points_per_decade=points_per_decade, warn=False,
                                 **reader_options) for p in path]
        psd = stitch(parts)
    else:
        path = Path(path)
        topo = _read(path, reader_options)
        try:
            if topo.dim == 2:
                q, C = topo.power_spectrum_from_area(collocation="log", nb_points_per_decade=points_per_decade,
                                                     reliable=reliable)
                q, C = _clean(path, q, C, "areal")
                psd = Tabulated(q, C / (2.0 * math.pi) ** 2)
            else:
                q, C1 = topo.power_spectrum_from_profile(collocation="log", nb_points_per_decade=points_per_decade,
                                                         reliable=reliable)
                q, C1 = _clean(path, q, C1, "profile")
                psd = profile_to_isotropic(q, C1 / (2.0 * math.pi))
        except InputFileError:
            raise
        except Exception as e:  # noqa: BLE001
            raise InputFileError(f"{path}: cannot compute a power spectrum [{type(e).__name__}: {e}]") from None
    if warn:
        warnings.warn(resolution_note(psd), ResolutionWarning, stacklevel=2)
    return psd


def resolution_note(psd: Tabulated) -> str:
    """One sentence on where a measured spectrum stops and what that does to the model."""
    return (
        f"measured spectrum stops at q1 = {psd.q_max:.3g} rad/m (λ = {2 * math.pi / psd.q_max:.3g} m), set by the "
        f"pixel size, not by the surface; its rms slope {psd.rms_slope:.3g} sets the contact law's stiffness and "
        f"the friction factor, and grows if the surface is rough below that scale (top-decade Hurst exponent "
        f"{tail_hurst(psd):.2f}): extend it with psd.extend(q1=..., hurst=...) or cut it with psd.cut(q_max=...)"
    )
