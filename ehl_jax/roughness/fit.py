"""A self-affine summary of a measured spectrum: H, q0, qr, q1, h_rms with uncertainties (spec §4).

The model is the seed's spectrum (:class:`~ehl_jax.roughness.SelfAffine`): C = C0 for q0 ≤ q < qr and
C0 (q/qr)^(−2(1+H)) up to q1. q0 and q1 are the measured spectrum's own range (set by scan size and pixel size).
(ln C0, ln qr, H) are fitted by least squares on ln C at the spectrum's points — which are log spaced, so every
decade weighs alike. The standard errors come from the Gauss–Newton covariance s²(JᵀJ)⁻¹ with s² the residual
variance; they treat the points as independent, which binned spectra nearly are. h_rms is the fitted model's
(2π∫qC dq)^½ with its error propagated; the measured spectrum's own h_rms is reported next to it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from ..errors import ParameterError
from .spectrum import SelfAffine, Tabulated


@dataclass(frozen=True)
class SelfAffineFit:
    """Result of :func:`fit_self_affine`. Units: q in rad/m, h_rms in m, H and rms slope dimensionless.

    ``stderr`` maps ``hurst``, ``qr``, ``h_rms`` (and ``C0``, m⁴) to one standard error; ``residual_rms`` is the
    rms of ln C_measured − ln C_model (≈ relative scatter); ``roll_off`` says whether a plateau was found
    (qr > q0); ``spectrum`` is the fitted :class:`SelfAffine`.
    """

    hurst: float
    q0: float
    qr: float
    q1: float
    h_rms: float
    C0: float
    stderr: dict = field(default_factory=dict)
    residual_rms: float = 0.0
    roll_off: bool = True
    measured_h_rms: float = 0.0
    measured_rms_slope: float = 0.0

    @property
    def spectrum(self) -> SelfAffine:
        return SelfAffine(self.h_rms, self.hurst, self.q0, self.qr, self.q1)

    def case_fields(self) -> dict:
        """``Case`` fields of the fitted shape: ``hurst``, ``q0``, ``qr``, ``q1``, ``h_rms``."""
        return dict(hurst=self.hurst, q0=self.q0, qr=self.qr, q1=self.q1, h_rms=self.h_rms)

    def summary(self) -> str:
        se = self.stderr
        rows = [
            f"H      = {self.hurst:.3f} ± {se.get('hurst', float('nan')):.3f}",
            f"q0     = {self.q0:.4g} rad/m (the scan size: 2π/q0 = {2 * math.pi / self.q0:.3g} m)",
            (f"qr     = {self.qr:.4g} ± {se.get('qr', float('nan')):.2g} rad/m" if self.roll_off
             else "qr     = q0 (no roll-off inside the scan)"),
            f"q1     = {self.q1:.4g} rad/m (the pixel limit: 2π/q1 = {2 * math.pi / self.q1:.3g} m)",
            f"h_rms  = {self.h_rms:.4g} ± {se.get('h_rms', float('nan')):.2g} m (measured spectrum: "
            f"{self.measured_h_rms:.4g} m)",
            f"rms slope {self.spectrum.rms_slope:.4g} (measured spectrum: {self.measured_rms_slope:.4g})",
            f"scatter of ln C about the fit: {self.residual_rms:.3f}",
        ]
        return "\n".join(rows)


def _model(lq, lq0, p):
    lC0, lqr, H = p
    return lC0 - 2.0 * (1.0 + H) * np.maximum(lq - lqr, 0.0)


def fit_self_affine(psd: Tabulated, q_min: float | None = None, q_max: float | None = None) -> SelfAffineFit:
    """Fit the self-affine spectrum with roll-off to a tabulated (measured) spectrum; see the module docstring.

    ``q_min``/``q_max`` (rad/m) restrict the fitted range (default: the whole spectrum), e.g. to leave out an
    instrument-limited tail. Needs ≥ 5 points; H is kept in (0, 1] and qr in [q0, q1).
    """
    from scipy.optimize import least_squares

    sel = np.ones(psd.q.size, bool)
    if q_min is not None:
        sel &= psd.q >= q_min
    if q_max is not None:
        sel &= psd.q <= q_max
    q, C = psd.q[sel], psd.C_values[sel]
    ok = C > 0
    q, C = q[ok], C[ok]
    if q.size < 5:
        raise ParameterError("psd", f"{q.size} points", "", ">= 5 points with C > 0 in the fitted range")
    lq, lC = np.log(q), np.log(C)
    lq0, lq1 = float(lq[0]), float(lq[-1])
    lo = np.array([-np.inf, lq0, 1e-3])
    hi = np.array([np.inf, lq1 - 1e-6, 1.0])

    def res(p):
        return _model(lq, lq0, p) - lC

    best = None
    # the kink makes the cost multi-modal in ln qr: start from several roll-off positions
    for lqr in np.linspace(lq0, lq0 + 0.8 * (lq1 - lq0), 9):
        above = lq >= lqr
        if np.count_nonzero(above) >= 2:
            slope = np.polyfit(lq[above], lC[above], 1)[0]
            H0 = float(np.clip(-slope / 2 - 1, 0.05, 0.95))
        else:
            H0 = 0.8
        lC00 = float(np.mean(lC[~above])) if np.any(~above) else float(lC[0])
        p0 = np.clip(np.array([lC00, lqr + 1e-9, H0]), lo + 1e-9, hi - 1e-9)
        r = least_squares(res, p0, bounds=(lo, hi), method="trf", x_scale=np.array([1.0, 1.0, 0.1]))
        if best is None or r.cost < best.cost:
            best = r
    p = best.x
    n, k = q.size, 3
    dof = max(n - k, 1)
    s2 = 2.0 * best.cost / dof
    J = best.jac
    try:
        cov = s2 * np.linalg.pinv(J.T @ J)
    except np.linalg.LinAlgError:
        cov = np.full((3, 3), np.nan)
    lC0, lqr, H = (float(v) for v in p)
    q0, q1 = float(q[0]), float(q[-1])
    qr = max(math.exp(lqr), q0)
    roll_off = qr > q0 * (1 + 1e-6)
    if not roll_off:
        qr = q0
    C0 = math.exp(lC0)

    def h_of(pp):
        a, b, c = pp
        qr_ = min(max(math.exp(b), q0), q1 * (1 - 1e-9))
        s = SelfAffine(1.0, float(np.clip(c, 1e-3, 1.0)), q0, qr_, q1)
        return math.sqrt(math.exp(a) / s.C0)  # C0 ∝ h_rms²

    h = h_of(p)
    g = np.zeros(3)
    for i, d in enumerate((1e-6, 1e-6, 1e-6)):
        e = np.zeros(3)
        e[i] = d
        g[i] = (h_of(p + e) - h_of(p - e)) / (2 * d)
    stderr = {
        "hurst": math.sqrt(max(cov[2, 2], 0.0)),
        "qr": qr * math.sqrt(max(cov[1, 1], 0.0)) if roll_off else 0.0,
        "C0": C0 * math.sqrt(max(cov[0, 0], 0.0)),
        "h_rms": math.sqrt(max(float(g @ cov @ g), 0.0)),
    }
    fitted = psd.cut(q0, q1) if (q0 > psd.q_min or q1 < psd.q_max) else psd  # the measured range fitted
    return SelfAffineFit(
        hurst=H, q0=q0, qr=qr, q1=q1, h_rms=h, C0=C0, stderr=stderr,
        residual_rms=float(np.sqrt(np.mean(res(p) ** 2))), roll_off=roll_off,
        measured_h_rms=fitted.h_rms, measured_rms_slope=fitted.rms_slope,
    )
