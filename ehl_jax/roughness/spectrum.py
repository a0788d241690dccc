"""Isotropic surface-roughness power spectra C(q) (spec §4).

Conventions (Persson):

* wavenumbers q in rad/m (q = 2π/λ);
* C(q) = (2π)⁻² ∫ d²x ⟨h(x)h(0)⟩ exp(−i q·x), in m⁴, isotropic;
* h_rms² = 2π ∫_{q0}^{q1} q C(q) dq  and  rms slope ξ² = 2π ∫_{q0}^{q1} q³ C(q) dq;
* all q integrals run from the lowest to the highest wavenumber of the spectrum; no roughness exists outside.

A spectrum is split into its *shape* (C normalised to h_rms = 1 m) and h_rms: multiplying C by λ² multiplies h_rms
by λ and leaves the flow factors unchanged as functions of ū/h_rms (spec §4 "Scaling"). The tables are built per
shape; h_rms enters the solvers through exact scaling laws, so its gradients are exact.
"""

from __future__ import annotations

import csv
import hashlib
import math
import re
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..errors import InputFileError, ParameterError, check_positive, check_range


def _power_segment_integral(qa, qb, Ca, Cb, k):
    """∫_{qa}^{qb} q^k C(q) dq for C a power law between (qa, Ca) and (qb, Cb) (exact on log-log segments).

    Written relative to the segment's left end, Ca qa^(k+1) expm1(e ln(qb/qa))/e with e = s + k + 1 and s the
    local log-log slope, so no power of q is raised to s: a measured spectrum's steep or noisy segments (slopes of
    hundreds) neither overflow nor lose the e → 0 limit (Ca qa^(k+1) ln(qb/qa)).
    """
    qa, qb, Ca, Cb = map(np.asarray, (qa, qb, Ca, Cb))
    pos = (Ca > 0) & (Cb > 0)
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        lr = np.log(qb / qa)
        s = np.log(np.where(pos, Cb, 1.0) / np.where(pos, Ca, 1.0)) / lr  # local log-log slope
        e = s + k + 1.0
        x = e * lr  # = ln(Cb qb^(k+1) / (Ca qa^(k+1)))
        small = np.abs(x) < 1e-8
        factor = np.where(small, lr * (1.0 + 0.5 * x), np.expm1(x) / np.where(small, 1.0, e))
        val = Ca * qa ** (k + 1.0) * factor
    return np.where(pos, val, 0.0)


@dataclass(frozen=True)
class SelfAffine:
    """Self-affine spectrum with roll-off (spec §4).

    C(q) = C0 for q0 ≤ q < qr;  C0 (q/qr)^(−2(1+H)) for qr ≤ q ≤ q1;  0 otherwise.

    Parameters
    ----------
    h_rms : rms roughness amplitude, m (> 0).
    hurst : Hurst exponent H = 3 − D_f, in (0, 1].
    q0, qr, q1 : low cut-off, roll-off and high cut-off wavenumbers, rad/m, with 0 < q0 ≤ qr < q1
        (qr = q0 means no roll-off).
    """

    h_rms: float
    hurst: float
    q0: float
    qr: float
    q1: float

    def __post_init__(self):
        validate_self_affine(self.h_rms, self.hurst, self.q0, self.qr, self.q1)

    # -- closed forms ---------------------------------------------------------------------------------------
    @property
    def C0(self) -> float:
        """Plateau value C0 in m⁴ from h_rms (spec §4, closed form)."""
        H, q0, qr, q1 = self.hurst, self.q0, self.qr, self.q1
        return self.h_rms**2 / (math.pi * ((qr**2 - q0**2) + (qr**2 / H) * (1.0 - (qr / q1) ** (2 * H))))

    def C(self, q):
        """C(q) in m⁴ (numpy or JAX arrays); zero outside [q0, q1]."""
        import jax.numpy as jnp

        xp = jnp if not isinstance(q, (np.ndarray, float, int)) else np
        q = xp.asarray(q)
        H = self.hurst
        inside = (q >= self.q0) & (q <= self.q1)
        plateau = q < self.qr
        val = xp.where(plateau, self.C0, self.C0 * (xp.maximum(q, self.qr) / self.qr) ** (-2 * (1 + H)))
        return xp.where(inside, val, 0.0)

    @property
    def breakpoints(self) -> tuple[float, ...]:
        """Wavenumbers (rad/m) where C(q) changes form."""
        return (self.q0, self.qr, self.q1) if self.qr > self.q0 else (self.q0, self.q1)

    @property
    def q_min(self) -> float:
        return self.q0

    @property
    def q_max(self) -> float:
        return self.q1

    def moment(self, k: float, q_lo: float | None = None, q_hi: float | None = None) -> float:
        """∫ q^k C(q) dq over [q_lo, q_hi] ∩ [q0, q1], closed form; unit m^(5+k)."""
        q_lo = self.q0 if q_lo is None else max(q_lo, self.q0)
        q_hi = self.q1 if q_hi is None else min(q_hi, self.q1)
        if q_hi <= q_lo:
            return 0.0
        total = 0.0
        # plateau part
        a, b = q_lo, min(q_hi, self.qr)
        if b > a:
            total += self.C0 * (b ** (k + 1) - a ** (k + 1)) / (k + 1)
        a, b = max(q_lo, self.qr), q_hi
        if b > a:
            e = k + 1 - 2 * (1 + self.hurst)
            coef = self.C0 * self.qr ** (2 * (1 + self.hurst))
            total += coef * (np.log(b / a) if abs(e) < 1e-14 else (b**e - a**e) / e)
        return float(total)

    @property
    def rms_slope(self) -> float:
        """ξ = (2π ∫ q³ C dq)^½, dimensionless."""
        return math.sqrt(2 * math.pi * self.moment(3))

    def h_rms_from_C(self) -> float:
        """h_rms recomputed from C by 2π∫qC dq (checks the C0 closed form), m."""
        return math.sqrt(2 * math.pi * self.moment(1))

    def scaled(self, factor: float) -> "SelfAffine":
        """Spectrum λ²C (h_rms multiplied by λ)."""
        return SelfAffine(self.h_rms * factor, self.hurst, self.q0, self.qr, self.q1)

    def shape_key(self) -> str:
        """Hashable description of the shape (independent of h_rms), for the table cache."""
        return f"selfaffine:H={self.hurst!r}:q0={self.q0!r}:qr={self.qr!r}:q1={self.q1!r}"

    def tabulate(self, n: int = 400) -> "Tabulated":
        """The same spectrum as a Tabulated one (log grid including the breakpoints)."""
        bps = self.breakpoints
        qs = [np.geomspace(bps[i], bps[i + 1], max(3, n // (len(bps) - 1))) for i in range(len(bps) - 1)]
        q = np.unique(np.concatenate(qs))
        # step the plateau/power law transition just inside the interval so the table is continuous
        return Tabulated(q, self.C(q))


def validate_self_affine(h_rms, hurst, q0, qr, q1) -> None:
    """Check the self-affine parameters; raise ParameterError naming the culprit."""
    check_positive("h_rms", h_rms, "m")
    check_range("hurst", hurst, "-", 0.0, 1.0, lo_open=True, hi_open=False)
    check_positive("q0", q0, "rad/m")
    check_positive("qr", qr, "rad/m")
    check_positive("q1", q1, "rad/m")
    if not q0 <= qr:
        raise ParameterError("q0", q0, "rad/m", f"q0 <= qr = {qr:g} rad/m (qr = q0 means no roll-off)")
    if not qr < q1:
        raise ParameterError("qr", qr, "rad/m", f"qr < q1 = {q1:g} rad/m")


@dataclass(frozen=True, eq=False)
class Tabulated:
    """A user-given isotropic spectrum C(q), interpolated as a power law between the given points.

    Persson's convention: h_rms² = 2π∫qC dq, ξ² = 2π∫q³C dq over [q[0], q[-1]].

    Parameters
    ----------
    q : wavenumbers in rad/m (q = 2π/λ), strictly increasing, > 0.
    C : C(q) in m⁴, ≥ 0.  Zero outside [q[0], q[-1]].
    """

    q: np.ndarray
    C_values: np.ndarray

    def __post_init__(self):
        q = np.asarray(self.q, dtype=float)
        C = np.asarray(self.C_values, dtype=float)
        if q.ndim != 1 or C.shape != q.shape or q.size < 2:
            raise ParameterError("psd", f"q{q.shape}, C{C.shape}", "rad/m, m^4", "two 1-D arrays of equal length >= 2")
        if not np.all(np.isfinite(q)) or np.any(q <= 0):
            bad = q[~(np.isfinite(q) & (q > 0))][0]
            raise ParameterError("psd q", float(bad), "rad/m", "finite and > 0")
        if np.any(np.diff(q) <= 0):
            i = int(np.argmax(np.diff(q) <= 0))
            raise ParameterError("psd q", float(q[i + 1]), "rad/m", f"strictly increasing (after q = {q[i]:g})")
        if not np.all(np.isfinite(C)) or np.any(C < 0):
            bad = C[~(np.isfinite(C) & (C >= 0))][0]
            raise ParameterError("psd C", float(bad), "m^4", "finite and >= 0")
        if not np.any(C > 0):
            raise ParameterError("psd C", 0.0, "m^4", "not identically zero")
        object.__setattr__(self, "q", q)
        object.__setattr__(self, "C_values", C)

    def C(self, q):
        """C(q) in m⁴: log-log interpolation, zero outside the tabulated range."""
        qq = np.asarray(q, dtype=float)
        lc = np.log(np.maximum(self.C_values, 1e-300))
        val = np.exp(np.interp(np.log(qq), np.log(self.q), lc))
        return np.where((qq >= self.q[0]) & (qq <= self.q[-1]) & (val > 1e-299), val, 0.0)

    @property
    def breakpoints(self) -> tuple[float, ...]:
        return tuple(self.q)

    @property
    def q_min(self) -> float:
        return float(self.q[0])

    @property
    def q_max(self) -> float:
        return float(self.q[-1])

    def moment(self, k: float, q_lo: float | None = None, q_hi: float | None = None) -> float:
        """∫ q^k C(q) dq over [q_lo, q_hi], exact for the power-law interpolant; unit m^(5+k)."""
        q = self.q
        lo = q[0] if q_lo is None else max(q_lo, q[0])
        hi = q[-1] if q_hi is None else min(q_hi, q[-1])
        if hi <= lo:
            return 0.0
        inner = q[(q > lo) & (q < hi)]
        nodes = np.concatenate([[lo], inner, [hi]])
        Cn = self.C(nodes)
        return float(np.sum(_power_segment_integral(nodes[:-1], nodes[1:], Cn[:-1], Cn[1:], k)))

    @property
    def h_rms(self) -> float:
        """h_rms = (2π∫qC dq)^½, m."""
        return math.sqrt(2 * math.pi * self.moment(1))

    @property
    def rms_slope(self) -> float:
        """rms slope ξ = (2π∫q³C dq)^½ over the tabulated range, dimensionless."""
        return math.sqrt(2 * math.pi * self.moment(3))

    def scaled(self, factor: float) -> "Tabulated":
        """Spectrum λ²C (h_rms multiplied by λ)."""
        return Tabulated(self.q, self.C_values * factor**2)

    def extend(self, q1: float, hurst: float | None = None, points_per_decade: int = 10) -> "Tabulated":
        """The spectrum with a self-affine tail C(q_max)(q/q_max)^(−2(1+H)) from q_max up to ``q1`` (rad/m).

        ``hurst`` (–, in (0, 1]) defaults to the slope of the spectrum's top decade (:func:`tail_hurst`). A
        measurement stops at its pixel size, not where the surface stops; the rms slope, and with it the contact
        law and the friction factor, grow with q1 (see :meth:`rms_slope`).
        """
        check_positive("q1", q1, "rad/m")
        if not q1 > self.q_max:
            raise ParameterError("q1", q1, "rad/m", f"> the spectrum's q_max = {self.q_max:g} rad/m")
        H = tail_hurst(self) if hurst is None else hurst
        check_range("hurst", H, "-", 0.0, 1.0, lo_open=True, hi_open=False)
        n = max(2, int(math.ceil(points_per_decade * math.log10(q1 / self.q_max))) + 1)
        qt = np.geomspace(self.q_max, q1, n)[1:]
        Ct = self.C_values[-1] * (qt / self.q_max) ** (-2.0 * (1.0 + H))
        return Tabulated(np.concatenate([self.q, qt]), np.concatenate([self.C_values, Ct]))

    def cut(self, q_min: float | None = None, q_max: float | None = None) -> "Tabulated":
        """The spectrum restricted to [q_min, q_max] (rad/m; ends interpolated as power laws)."""
        lo = self.q_min if q_min is None else float(q_min)
        hi = self.q_max if q_max is None else float(q_max)
        if not (self.q_min <= lo < hi <= self.q_max):
            raise ParameterError("q_min, q_max", f"{lo:g}, {hi:g}", "rad/m",
                                 f"q_min < q_max inside the spectrum's range [{self.q_min:g}, {self.q_max:g}] rad/m")
        inner = self.q[(self.q > lo) & (self.q < hi)]
        q = np.concatenate([[lo], inner, [hi]])
        return Tabulated(q, self.C(q))

    def shape_key(self) -> str:
        shape = self.C_values / self.h_rms**2
        h = hashlib.sha1(np.concatenate([self.q, shape]).tobytes()).hexdigest()[:16]
        return f"tabulated:{h}"


def tail_hurst(psd: Tabulated, decades: float = 1.0) -> float:
    """Hurst exponent (–) from the least-squares log-log slope s of C over the top ``decades`` of the spectrum:
    H = −s/2 − 1, clipped to [0.05, 1] (a measured tail is noisy)."""
    sel = psd.q >= psd.q_max / 10.0**decades
    if np.count_nonzero(sel) < 3:
        sel = np.arange(psd.q.size) >= psd.q.size - 3
    x, y = np.log(psd.q[sel]), np.log(np.maximum(psd.C_values[sel], 1e-300))
    slope = float(np.polyfit(x, y, 1)[0])
    return float(np.clip(-slope / 2.0 - 1.0, 0.05, 1.0))


#: header units of a PSD file → factor to SI (q in rad/m, C in m⁴); "1/m" means rad/m (q = 2π/λ)
PSD_UNITS = {
    "q": {"rad/m": 1.0, "1/m": 1.0, "m^-1": 1.0, "rad/mm": 1e3, "1/mm": 1e3, "mm^-1": 1e3, "rad/um": 1e6,
          "1/um": 1e6, "um^-1": 1e6, "1/µm": 1e6, "rad/µm": 1e6, "1/nm": 1e9, "rad/nm": 1e9, "nm^-1": 1e9},
    "C": {"m^4": 1.0, "m4": 1.0, "mm^4": 1e-12, "um^4": 1e-24, "µm^4": 1e-24, "nm^4": 1e-36},
}


def _header_unit(path, cell: str, col: int, qty: str) -> float:
    """Factor to SI of a header cell like ``q [1/m]``; a cell without brackets is taken as SI."""
    m = re.search(r"\[([^\[\]]*)\]", cell)
    if m is None:
        return 1.0
    unit = m.group(1).strip().replace(" ", "").replace("μ", "µ")
    table = PSD_UNITS[qty]
    key = unit if unit in table else unit.lower()
    if key not in table:
        raise InputFileError(f"{path}: header column {col} ({cell.strip()!r}): unit {unit!r} is not a "
                             f"{'wavenumber' if qty == 'q' else 'PSD'} unit; use one of {', '.join(table)}")
    return table[key]


def load_psd_csv(path: str | Path) -> Tabulated:
    """Read a two-column CSV of q and C(q) (Persson's convention: h_rms² = 2π∫qC dq).

    The first line may be a header; a header cell may give units in brackets, ``q [1/m], C [m^4]`` (q in rad/m,
    also 1/mm, 1/um, 1/nm; C in m^4, also mm^4, um^4, nm^4); without a header or brackets SI is assumed. Errors
    give the file, line and column; fewer than 5 rows or an all-zero C are errors.
    """
    path = Path(path)
    if not path.exists():
        raise InputFileError(f"{path}: PSD file not found")
    qs, Cs = [], []
    fq = fC = 1.0
    with path.open(newline="") as fh:
        for lineno, row in enumerate(csv.reader(fh), start=1):
            if not row or row[0].strip().startswith("#"):
                continue
            if len(row) < 2:
                raise InputFileError(f"{path}:{lineno}: expected two columns (q in rad/m, C in m^4), got {len(row)}")
            try:
                q, C = float(row[0]), float(row[1])
            except ValueError:
                if not qs:
                    fq, fC = _header_unit(path, row[0], 1, "q"), _header_unit(path, row[1], 2, "C")
                    continue  # header
                col = 1 if not _is_float(row[0]) else 2
                raise InputFileError(
                    f"{path}:{lineno}: column {col} is not a number: {row[col - 1]!r}"
                ) from None
            if not (math.isfinite(q) and math.isfinite(C)):
                raise InputFileError(f"{path}:{lineno}: non-finite value in row {row!r}")
            qs.append(q * fq)
            Cs.append(C * fC)
    if len(qs) < 5:
        raise InputFileError(f"{path}: needs at least 5 data rows of q (rad/m), C (m^4); found {len(qs)}")
    try:
        return Tabulated(np.array(qs), np.array(Cs))
    except ParameterError as e:
        raise InputFileError(f"{path}: {e}") from None


def write_psd_csv(path: str | Path, psd: Tabulated) -> None:
    """Write a spectrum as ``q [rad/m], C [m^4]`` CSV (readable by :func:`load_psd_csv`)."""
    rows = "".join(f"{q:.10e},{c:.10e}\n" for q, c in zip(psd.q, psd.C_values))
    Path(path).write_text("q [rad/m],C [m^4]\n" + rows)


def _is_float(s: str) -> bool:
    try:
        float(s)
        return True
    except ValueError:
        return False
