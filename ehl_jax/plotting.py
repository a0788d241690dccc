"""Figures of the command line and the demo (matplotlib, Agg backend: no display needed).

* :func:`plot_tables` — the contact law and the flow/friction factors against ū/h_rms (like the seed's Fig. 4);
* :func:`plot_stribeck` — friction coefficient, contact area, minimum gap and solid load against log10 v for one
  or several cases (like the seed's Fig. 5);
* :func:`plot_transient` — the seed's five panels (v, μ, solid load, contact area, minimum gap) against time
  (Figs. 7–9); :func:`plot_transient_stribeck` — μ and minimum gap against log|v| for accelerate–decelerate runs
  over the steady Stribeck curve, with arrows for the time direction (Figs. 10–12).

Figures are drawn on a :class:`matplotlib.figure.Figure` with the Agg canvas, without ``pyplot``: no display is
needed and the global matplotlib backend (e.g. a notebook's) is left alone. They are written atomically (see :func:`ehl_jax.io.atomic_path`); the format follows the file suffix.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from pathlib import Path

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
from matplotlib.ticker import LogFormatter

from .io import atomic_path

__all__ = ["plot_stribeck", "plot_tables", "plot_transient", "plot_transient_stribeck"]


def _positive(a) -> np.ndarray:
    """Values for a log axis: non-positive or non-finite entries become NaN (gaps in the line, not clipped drops)."""
    a = np.asarray(a, dtype=float)
    return np.where(np.isfinite(a) & (a > 0), a, np.nan)


_SUPERSCRIPT = str.maketrans("-0123456789", "⁻⁰¹²³⁴⁵⁶⁷⁸⁹")


class _PlainLogFormatter(LogFormatter):
    """Log-axis tick labels as plain text, 10⁻² and 2×10⁻² (the default formatter writes mathtext, whose parser
    costs ~10 ms a label: about half a second of a figure)."""

    def _num_to_string(self, x, vmin, vmax):
        e = math.floor(math.log10(x) + 1e-9)
        c = x / 10.0**e
        power = "10" + str(e).translate(_SUPERSCRIPT)
        return power if abs(c - round(c)) < 1e-9 and round(c) == 1 else f"{c:.3g}×{power}"


def _plain_log_ticks(fig) -> None:
    for ax in fig.axes:
        for axis in (ax.xaxis, ax.yaxis):
            if axis.get_scale() == "log":
                axis.set_major_formatter(_PlainLogFormatter(labelOnlyBase=False))
                axis.set_minor_formatter(_PlainLogFormatter(labelOnlyBase=False, minor_thresholds=(2, 0.5)))


def _layout(fig) -> None:
    """Plain-text log ticks, then ``tight_layout`` (which measures the labels)."""
    _plain_log_ticks(fig)
    fig.tight_layout()


def _save(fig, path) -> Path:
    _plain_log_ticks(fig)
    path = Path(path)
    fmt = path.suffix.lstrip(".").lower() or "png"
    # every figure has its layout (fixed margins or tight_layout) before it is saved: a tight bounding box would
    # draw it a second time (0.3-0.5 s of the tables command's ~1 s figure)
    with atomic_path(path) as tmp:
        fig.savefig(tmp, format=fmt, dpi=150)
    return path


def _figure(**kw) -> Figure:
    fig = Figure(**kw)
    FigureCanvasAgg(fig)
    return fig


def plot_tables(table_rows: Mapping[str, object], path, e_star: float | None = None, title: str | None = None):
    """Two panels against ū/h_rms on log axes: (a) the contact law p_cont/E* (or p_cont in Pa if ``e_star`` is not
    given) and A/A0; (b) the factors φ_p, |φ_s|, φ_f, φ_fs, φ_fp.

    ``table_rows`` maps the columns of :data:`ehl_jax.io.TABLE_COLUMNS` to arrays (see
    :func:`ehl_jax.io.table_rows`). Returns the path written.
    """
    s = np.asarray(table_rows["gap_over_hrms"], dtype=float)
    fig = _figure(figsize=(11, 4.5))
    ax1, ax2 = fig.subplots(1, 2)

    p = np.asarray(table_rows["p_cont_Pa"], dtype=float)
    if e_star is not None:
        ax1.loglog(s, _positive(p / float(e_star)), color="C0", label="p_cont/E*")
    else:
        ax1.loglog(s, _positive(p), color="C0", label="p_cont (Pa)")
    ax1.loglog(s, _positive(table_rows["contact_area_ratio"]), color="C3", ls="--", label="A/A0")
    ax1.set_xlabel("ū/h_rms")
    ax1.set_ylabel("p_cont/E*,  A/A0" if e_star is not None else "p_cont (Pa),  A/A0")
    ax1.set_title("(a) contact law")
    _floor_log_axis(ax1, [p / float(e_star) if e_star else p, table_rows["contact_area_ratio"]])
    ax1.grid(True, which="both", alpha=0.3)
    ax1.legend()

    curves = [
        ("phi_p", "φ_p", lambda v: v),
        ("phi_s", "|φ_s|", np.abs),
        ("phi_f", "φ_f", lambda v: v),
        ("phi_fs", "φ_fs", lambda v: v),
        ("phi_fp", "φ_fp", lambda v: v),
    ]
    vals = []
    for i, (key, label, f) in enumerate(curves):
        v = f(np.asarray(table_rows[key], dtype=float))
        vals.append(v)
        ax2.loglog(s, _positive(v), color=f"C{i}", label=label)
    ax2.set_xlabel("ū/h_rms")
    ax2.set_ylabel("factor")
    ax2.set_title("(b) flow and friction factors")
    _floor_log_axis(ax2, vals)
    ax2.grid(True, which="both", alpha=0.3)
    ax2.legend()
    if title:
        fig.suptitle(title)
    # fixed margins instead of tight_layout, which would draw the figure once more to measure it (~0.4 s of the
    # tables command); the tick labels of these log axes have a bounded width
    fig.subplots_adjust(left=0.075, right=0.985, bottom=0.12, top=0.86 if title else 0.92, wspace=0.22)
    return _save(fig, path)


def _floor_log_axis(ax, arrays, decades: float = 12.0) -> None:
    """Keep a log y-axis readable: at most ``decades`` decades below the largest positive value (A/A0 and
    p_cont fall off like exp(−ū) and would otherwise stretch the axis to 1e-300)."""
    top = max((np.nanmax(_positive(a)) for a in arrays if np.any(np.isfinite(_positive(a)))), default=None)
    if top is None:
        return
    bottom = min(np.nanmin(_positive(a)) for a in arrays if np.any(np.isfinite(_positive(a))))
    ax.set_ylim(bottom=max(bottom, top * 10.0 ** (-decades)) / 2.0, top=top * 2.0)


#: lower end of the minimum-gap axis of :func:`plot_transient_stribeck` (µm): in percolated full contact the mean
#: gap falls to ~1e-60 m, which would stretch a log axis over 50 decades
GAP_PLOT_FLOOR_UM = 1e-4
#: the minimum-gap axis label of every figure (the CSV column min_gap_m: the smallest mean separation ū over x)
GAP_LABEL = "minimum gap min_x ū (µm)"
GAP_FLOOR_NOTE = f"values below {GAP_PLOT_FLOOR_UM:g} µm drawn at {GAP_PLOT_FLOOR_UM:g} µm"


def _speed_axis(speed) -> tuple[np.ndarray, str]:
    v = np.asarray(speed, dtype=float)
    if np.all(v > 0):
        return np.log10(v), "log₁₀ v (m/s)"
    return v, "v (m/s)"


def plot_stribeck(results: Sequence[tuple[str, object]], path, title: str | None = None):
    """Four panels against log10 of the sliding speed, every case overlaid in its own colour:
    (a) μ (full) with its contact part μ_contact (dashed, same colour), (b) contact area ratio,
    (c) minimum gap (µm, log axis), (d) solid load ratio.

    ``results`` is a list of (label, :class:`~ehl_jax.StribeckResult`) pairs (anything with the attributes
    ``speed, mu, mu_contact, contact_area_ratio, min_gap, solid_load_ratio`` works). Returns the path written.
    """
    results = list(results)
    if not results:
        raise ValueError("plot_stribeck: no results to plot")
    fig = _figure(figsize=(11, 8))
    axes = fig.subplots(2, 2, sharex=True)
    (ax_mu, ax_area), (ax_gap, ax_load) = axes
    xlabel = None
    for i, (label, r) in enumerate(results):
        c = f"C{i}"
        x, xlabel = _speed_axis(r.speed)
        ax_mu.plot(x, np.asarray(r.mu, dtype=float), color=c, label=f"{label}")
        ax_mu.plot(x, np.asarray(r.mu_contact, dtype=float), color=c, ls="--", label=f"{label} (contact)")
        ax_area.plot(x, np.asarray(r.contact_area_ratio, dtype=float), color=c, label=label)
        ax_gap.semilogy(x, _positive(np.asarray(r.min_gap, dtype=float) * 1e6), color=c, label=label)
        ax_load.plot(x, np.asarray(r.solid_load_ratio, dtype=float), color=c, label=label)
    ax_mu.set_ylabel("friction coefficient μ")
    ax_mu.set_title("(a) μ (dashed: contact part)")
    ax_area.set_ylabel("contact area ratio")
    ax_area.set_title("(b) contact area")
    ax_gap.set_ylabel(GAP_LABEL)
    ax_gap.set_title("(c) minimum gap")
    ax_load.set_ylabel("solid load ratio")
    ax_load.set_title("(d) solid load")
    for ax in axes.flat:
        ax.grid(True, which="both", alpha=0.3)
    for ax in axes[1]:
        ax.set_xlabel(xlabel)
    ax_mu.legend(fontsize="small")
    if len(results) > 1:
        ax_area.legend(fontsize="small")
    if title:
        fig.suptitle(title)
    fig.subplots_adjust(left=0.08, right=0.98, bottom=0.07, top=0.92 if title else 0.95, wspace=0.22, hspace=0.25)  # fixed margins: see plot_tables
    return _save(fig, path)


# -- transient runs -------------------------------------------------------------------------------------------------
def _in_window(t, window):
    t = np.asarray(t, dtype=float)
    if window is None:
        return np.ones(t.shape, bool)
    lo, hi = window
    return (t >= lo) & (t <= hi)


def plot_transient(results: Sequence[tuple[str, object]], path, window=None, title: str | None = None):
    """The seed's five panels against time (Figs. 7–9): (a) sliding speed v, (b) μ (dashed: contact part; with a
    spring drive also the flat's speed and the spring force over the load, dotted),
    (c) solid load ratio, (d) contact area ratio, (e) minimum gap (µm, log axis); every run in its own colour.

    ``results``: (label, :class:`~ehl_jax.solvers.transient.TransientResult`) pairs (anything with ``t, speed, mu,
    mu_contact, solid_load_ratio, contact_area_ratio, min_gap`` works); ``window``: (t_lo, t_hi) in s to show.
    Returns the path written.
    """
    results = list(results)
    if not results:
        raise ValueError("plot_transient: no results to plot")
    fig = _figure(figsize=(9, 12))
    axes = fig.subplots(5, 1, sharex=True)
    for i, (label, r) in enumerate(results):
        c = f"C{i}"
        m = _in_window(r.t, window)
        t = np.asarray(r.t, dtype=float)[m]
        driven = getattr(getattr(r, "case", None), "drive", "prescribed") == "spring"
        axes[0].plot(t, np.asarray(r.speed, dtype=float)[m], color=c, label=f"{label} (drive)" if driven else label)
        axes[1].plot(t, np.asarray(r.mu, dtype=float)[m], color=c, label=label)
        if driven:  # spring drive: the flat's own speed, and the spring force the arm measures
            axes[0].plot(t, np.asarray(r.sliding_speed, dtype=float)[m], color=c, ls=":", label=f"{label} (flat)")
            axes[1].plot(t, np.abs(np.asarray(r.mu_drive, dtype=float)[m]), color=c, ls=":", lw=1.2,
                         label=f"{label} (spring force / load)")
        axes[1].plot(t, np.asarray(r.mu_contact, dtype=float)[m], color=c, ls="--", lw=0.9,
                     label=f"{label} (contact)")
        axes[2].plot(t, np.asarray(r.solid_load_ratio, dtype=float)[m], color=c, label=label)
        axes[3].plot(t, np.asarray(r.contact_area_ratio, dtype=float)[m], color=c, label=label)
        axes[4].semilogy(t, np.maximum(np.asarray(r.min_gap, dtype=float)[m] * 1e6, GAP_PLOT_FLOOR_UM), color=c,
                         label=label)
    labels = [("(a) sliding speed", "v (m/s)"), ("(b) friction coefficient (dashed: contact part)", "μ"),
              ("(c) load carried by solid contact", "solid load ratio"), ("(d) relative contact area",
                                                                         "contact area ratio"),
              (f"(e) minimum gap ({GAP_FLOOR_NOTE})", GAP_LABEL)]
    for ax, (ttl, yl) in zip(axes, labels):
        ax.set_title(ttl, fontsize="medium", loc="left")
        ax.set_ylabel(yl)
        ax.grid(True, which="both", alpha=0.3)
    axes[-1].set_xlabel("time t (s)")
    axes[1].legend(fontsize="small")
    if any(getattr(getattr(r, "case", None), "drive", "prescribed") == "spring" for _, r in results):
        axes[0].legend(fontsize="small")  # the drive's speed and the flat's
    if title:
        fig.suptitle(title)
    # fixed margins, as in plot_tables: tight_layout would draw the five panels once more (~0.25 s)
    fig.subplots_adjust(left=0.11, right=0.97, bottom=0.045, top=0.95 if title else 0.97, hspace=0.3)
    return _save(fig, path)


def stroke_angle(result, frequency: float, periods: float = 1.0):
    """(angle in degrees, mask) of the last ``periods`` periods of a reciprocating run, v = V sin(2π f t): the
    stroke angle 360°·f·t mod 360 (0°: start of the forward stroke, 180°: reversal)."""
    t = np.asarray(result.t)
    last = t >= t[-1] - periods / frequency - 1e-12
    return (360.0 * frequency * t) % 360.0, last


def plot_stroke_angle(results: Sequence[tuple[str, object, float]], path, title: str | None = None):
    """μ and minimum gap against the stroke angle of the last period, one curve per (label, result, frequency):
    the seed's Figs. 13–14 (rig data of Vladescu et al.)."""
    fig = _figure(figsize=(7.5, 7))
    ax1, ax2 = fig.subplots(2, 1, sharex=True)
    for i, (label, r, f) in enumerate(results):
        ang, last = stroke_angle(r, f)
        order = np.argsort(ang[last])
        a = ang[last][order]
        ax1.plot(a, np.asarray(r.mu)[last][order], color=f"C{i}", label=label)
        ax2.plot(a, 1e9 * np.asarray(r.min_gap)[last][order], color=f"C{i}", label=label)
    for ax in (ax1, ax2):
        ax.axvline(180.0, color="k", lw=0.8, ls=":")
        ax.grid(True, alpha=0.3)
    ax1.set_ylabel("μ")
    ax2.set_ylabel("min gap (nm)")
    ax2.set_xlabel("stroke angle (deg)")
    ax2.set_xlim(0, 360)
    ax1.legend(fontsize="small")
    if title:
        fig.suptitle(title)
    fig.subplots_adjust(left=0.12, right=0.97, bottom=0.08, top=0.92 if title else 0.95, hspace=0.2)  # fixed margins: see plot_tables
    return _save(fig, path)


def _arrows(ax, x, y, color, n=4):
    """Arrows along the curve (x, y) in the direction of increasing index (time), spread evenly in x."""
    ok = np.flatnonzero(np.isfinite(x) & np.isfinite(y))
    if ok.size < 4:
        return
    xs = x[ok]
    for target in np.linspace(xs.min(), xs.max(), n + 2)[1:-1]:
        k = int(np.argmin(np.abs(xs - target)))
        if k >= ok.size - 1:
            k = ok.size - 2
        i, j = ok[k], ok[k + 1]
        if (x[i], y[i]) == (x[j], y[j]):
            continue
        ax.annotate("", xy=(x[j], y[j]), xytext=(x[i], y[i]),
                    arrowprops=dict(arrowstyle="-|>", color=color, lw=1.2, mutation_scale=16))


def plot_transient_stribeck(results: Sequence[tuple[str, object]], path, steady=None, title: str | None = None):
    """Accelerate–decelerate runs against log10|v| (the seed's Figs. 10–12): (a) μ, (b) minimum gap (µm, log
    axis); acceleration solid, deceleration dashed, arrows in the time direction, and the steady Stribeck curve
    (``steady``, a :class:`~ehl_jax.StribeckResult`) as a thick black line. Points at v = 0 are left out."""
    results = list(results)
    fig = _figure(figsize=(11, 4.8))
    ax_mu, ax_gap = fig.subplots(1, 2)
    if steady is not None:
        sv = np.abs(np.asarray(steady.speed, dtype=float))
        lab = getattr(steady, "label", "steady (Stribeck)")  # a quasi-steady stand-in carries its own label
        ax_mu.plot(np.log10(sv), np.asarray(steady.mu, dtype=float), color="k", lw=3, label=lab)
        ax_gap.semilogy(np.log10(sv), np.maximum(np.asarray(steady.min_gap, dtype=float) * 1e6, GAP_PLOT_FLOOR_UM),
                        color="k", lw=3, label=lab)
    for i, (label, r) in enumerate(results):
        c = f"C{i}"
        v = np.abs(np.asarray(r.speed, dtype=float))
        mu = np.asarray(r.mu, dtype=float)
        g = np.maximum(np.asarray(r.min_gap, dtype=float) * 1e6, GAP_PLOT_FLOOR_UM)  # percolated: ū ~ 1e-60 m
        k_peak = int(np.argmax(v))
        x = np.where(v > 0, np.log10(np.where(v > 0, v, 1.0)), np.nan)
        for part, ls, suffix in ((slice(0, k_peak + 1), "-", "accelerating"), (slice(k_peak, None), "--",
                                                                                  "decelerating")):
            ax_mu.plot(x[part], mu[part], color=c, ls=ls, label=f"{label} ({suffix})")
            ax_gap.semilogy(x[part], _positive(g[part]), color=c, ls=ls, label=f"{label} ({suffix})")
            _arrows(ax_mu, x[part], mu[part], c)
            _arrows(ax_gap, x[part], np.where(g[part] > 0, g[part], np.nan), c)
    ax_mu.set_xlabel("log₁₀|v| (m/s)")
    ax_mu.set_ylabel("friction coefficient μ")
    ax_mu.set_title("(a) friction; arrows: time direction")
    ax_gap.set_xlabel("log₁₀|v| (m/s)")
    ax_gap.set_ylabel(GAP_LABEL)
    ax_gap.set_title(f"(b) minimum gap ({GAP_FLOOR_NOTE})", fontsize="medium")
    for ax in (ax_mu, ax_gap):
        ax.grid(True, which="both", alpha=0.3)
    ax_mu.legend(fontsize="small")
    if title:
        fig.suptitle(title)
    _layout(fig)
    return _save(fig, path)


def plot_psd(psd, path, fit=None, title: str | None = None):
    """C(q) (m⁴) against q (rad/m) on log-log axes: the measured spectrum, the self-affine fit (``fit``, a
    :class:`~ehl_jax.roughness.SelfAffineFit`) and its cut-offs q0, qr, q1 marked. Returns the path written."""
    fig = _figure(figsize=(6.5, 4.5))
    ax = fig.subplots()
    ax.loglog(psd.q, _positive(psd.C_values), "o", ms=3, color="C0", label="measured")
    if fit is not None:
        q = np.geomspace(fit.q0, fit.q1, 400)
        ax.loglog(q, _positive(fit.spectrum.C(q)), "-", color="C3",
                  label=f"self-affine fit: H = {fit.hurst:.2f} ± {fit.stderr.get('hurst', np.nan):.2f}")
        for name, qv in (("q0", fit.q0), ("qr", fit.qr), ("q1", fit.q1)):
            if name == "qr" and not fit.roll_off:
                continue
            ax.axvline(qv, color="0.5", lw=0.8, ls="--")
            ax.annotate(name, (qv, 1.0), xycoords=("data", "axes fraction"), xytext=(3, -12),
                        textcoords="offset points", fontsize=8, color="0.3")
    ax.set_xlabel("q (rad/m)")
    ax.set_ylabel("C(q) (m⁴)")
    ax.set_title(title or f"h_rms = {psd.h_rms:.3g} m, rms slope {psd.rms_slope:.3g}")
    ax.grid(True, which="both", alpha=0.25)
    ax.legend(fontsize=8)
    _layout(fig)
    return _save(fig, path)


def plot_sweep_map(ds, path, x: str | None = None, y: str | None = None, speed: float = 1.0):
    """Maps against two swept parameters of a factorial sweep (``ej.sweep`` dataset): for a Stribeck sweep the
    boundary μ (at the lowest speed), the peak μ and the minimum gap at ``speed`` (m/s, log-interpolated); for a
    transient sweep the peak μ, the time-mean μ and the smallest minimum gap. Failed cases are blank. Other swept
    parameters are held at their first value (named in the title). Returns the path written."""
    import json

    meta = json.loads(ds.attrs["ehl_jax_sweep"])
    params = meta["params"]
    if not meta.get("grid") or len(params) < 2:
        from .errors import ParameterError

        raise ParameterError("sweep", ", ".join(params), "", "a factorial grid over at least two parameters")
    x = x or params[0]
    y = y or params[1]
    ok = ds.status == 1
    from .sweeps import as_grid

    g = as_grid(ds.where(ok))
    held = {p: float(g[p].values[0]) for p in params if p not in (x, y)}
    if held:
        g = g.sel(held)
    if "speed" in g.dims:
        sp = g["speed"].values
        lv = np.log(np.abs(sp))
        i = int(np.clip(np.searchsorted(lv, np.log(speed)), 1, sp.size - 1))
        w = (np.log(speed) - lv[i - 1]) / (lv[i] - lv[i - 1])
        gap = np.exp((1 - w) * np.log(g["min_gap"].isel(speed=i - 1)) + w * np.log(g["min_gap"].isel(speed=i)))
        panels = [("boundary μ (lowest speed)", g["mu"].isel(speed=0)), ("peak μ", g["mu"].max("speed")),
                  (f"min gap at {speed:g} m/s (m)", gap)]
    else:
        panels = [("peak μ", g["mu"].max("time")), ("mean μ", g["mu"].mean("time")),
                  ("smallest min gap (m)", g["min_gap"].min("time"))]
    fig = _figure(figsize=(15, 4.3))
    axes = fig.subplots(1, 3)
    for ax, (label, da) in zip(axes, panels):
        da = da.transpose(y, x)
        xs, ys = da[x].values, da[y].values
        m = ax.pcolormesh(xs, ys, da.values, shading="nearest")
        fig.colorbar(m, ax=ax, label=label)
        ax.set_xlabel(x)
        ax.set_ylabel(y)
        if np.all(xs > 0) and xs.max() / xs.min() > 20:
            ax.set_xscale("log")
        if np.all(ys > 0) and ys.max() / ys.min() > 20:
            ax.set_yscale("log")
    n_fail = int((ds.status == 2).sum())
    fig.suptitle(f"{meta['task']['kind']} sweep of {meta['n_cases']} cases" + (f", {n_fail} failed" if n_fail else "")
                 + ("; " + ", ".join(f"{k} = {v:g}" for k, v in held.items()) if held else ""))
    return _save(fig, path)


# -- fits and designs ----------------------------------------------------------------------------------------------
def plot_fit(result, path, title: str | None = None, dense: bool = True):
    """One panel per data set (data as points; the fitted model as a line and the starting model dashed, both on a
    dense grid of speeds or times (:meth:`~ehl_jax.fitting.result.FitResult.curves`), so peaks and minima between
    the data points show; Stribeck tables against log10 v, time series against t) and a panel of the loss history
    with the values, their statistical and grid errors. ``dense=False`` (or a dense solve that fails) joins the
    model values at the data points instead. Returns the path written."""
    n = len(result.datasets)
    curves = result.curves() if dense and result.context is not None else [None] * n
    fig = _figure(figsize=(5.0 * (n + 1), 4.2))
    axes = fig.subplots(1, n + 1, squeeze=False)[0]
    for ax, d, m, m0, cv in zip(axes, result.datasets, result.model, result.initial_model, curves):
        if d.kind == "timeseries":
            x, xlabel, to_x = d.time, "time t (s)", (lambda t: t)
        else:
            x, xlabel, to_x = np.log10(d.speed), "log₁₀ v (m/s)", np.log10
        ax.plot(x, d.mu, "o", ms=3.5, color="k", label=f"data ({d.name})", zorder=3)
        if cv is not None:
            xd = to_x(np.asarray(cv["x"]))
            ax.plot(xd, cv["fitted"], "-", color="C0", label="fitted model")
            ax.plot(xd, cv["start"], "--", color="C1", label="start")
        else:
            ax.plot(x, m, "-", color="C0", label="fitted model (at the data points)")
            ax.plot(x, m0, "--", color="C1", label="start (at the data points)")
        ax.set_xlabel(xlabel)
        ax.set_ylabel("friction coefficient μ")
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize="small")
        ax.set_title(f"{d.name} (weight {d.weight:g})")
    ax = axes[-1]
    h = np.asarray(result.loss_history, dtype=float)
    ax.semilogy(np.arange(h.size), h, "o-", color="C2")
    ax.set_xlabel("iteration")
    ax.set_ylabel("loss Σr²")
    ax.set_title("loss history")
    ax.grid(True, which="both", alpha=0.3)
    gc = getattr(result, "grid_check", None)
    txt = "\n".join(f"{k} = {result.values[k]:.4g} ± {result.std_errors[k]:.2g}"
                     + (f" (grid ± {gc['errors'][k]:.2g})" if gc else "") for k in result.params)
    txt += f"\nresidual std {result.residual_scale()}"
    if result.warnings:
        txt += f"\n{len(result.warnings)} warning(s): see the summary"
    ax.text(0.97, 0.97, txt, transform=ax.transAxes, ha="right", va="top", fontsize="small",
            bbox=dict(boxstyle="round", fc="white", alpha=0.8))
    if title:
        fig.suptitle(title)
    _layout(fig)
    return _save(fig, Path(path))


def plot_design(result, path, title: str | None = None):
    """μ and minimum gap against log10 v, start dashed and design solid, the friction peak of each marked and every
    constraint drawn at its speed (a triangle pointing to the allowed side). Returns the path written."""
    fig = _figure(figsize=(11, 4.4))
    ax_mu, ax_gap = fig.subplots(1, 2)
    x = np.log10(np.asarray(result.speeds, dtype=float))
    for cv, ls, lab, initial in ((result.curves_initial, "--", "start", True), (result.curves, "-", "design", False)):
        c = "C1" if initial else "C0"
        ax_mu.plot(x, np.asarray(cv["mu"]), ls, color=c, label=lab)
        ax_gap.semilogy(x, np.maximum(np.asarray(cv["min_gap"]) * 1e6, 1e-6), ls, color=c, label=lab)
        p = result.peak(initial=initial)
        ax_mu.plot(np.log10(p["speed"]), p["mu"], "o", color=c, ms=6,
                   label=f"{lab} peak {p['mu']:.3g} ({p['regime']})")
    for con in result.constraints:
        if con["quantity"] not in ("mu", "min_gap"):
            continue  # the figure shows mu and the gap; other constraints are in the summary
        ax, scale = (ax_gap, 1e6) if con["quantity"] == "min_gap" else (ax_mu, 1.0)
        state = "active" if con["active"] else ("ok" if con["satisfied"] else "violated")
        ax.plot(np.log10(con["speed"]), con["limit"] * scale, "^" if con["op"] == ">=" else "v", color="k", ms=8,
                label=f"{con['constraint']} ({state})")
    ax_mu.set_ylabel("friction coefficient μ")
    ax_gap.set_ylabel(GAP_LABEL)
    for ax in (ax_mu, ax_gap):
        ax.set_xlabel("log₁₀ v (m/s)")
        ax.grid(True, which="both", alpha=0.3)
        ax.legend(fontsize="small")
    vals = ", ".join(f"{k} {result.initial[k]:.3g} -> {result.values[k]:.3g}" for k in result.params)
    fig.suptitle(title or f"design: {vals}", fontsize="medium")
    _layout(fig)
    return _save(fig, Path(path))
