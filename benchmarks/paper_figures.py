"""Figures of every seed transient preset (spec §10.2: Figs. 7, 8, 9, 10, 11, 12, 16) into ``out/``.

Each preset is run once, writing what ``ehl-jax transient PRESET --out out/PRESET`` writes (``transient.csv``,
``fields.npz``, ``transient.png``, ``case.json`` and, for the accelerate–decelerate presets of Figs. 10–12,
``transient_stribeck.png``: μ and min gap against log|v| over the steady Stribeck curve with arrows
for the time direction); then one combined figure per seed figure, as the seed overlays its curves:

* ``fig13.png``, ``fig14.png`` (seed §4.1, the reciprocating rig of Vladescu et al.): μ and min gap against the
  stroke angle of the second period for f = 2 and 3 Hz, and for w = 1000 and 3000 N/m;
* ``fig18a.png``, ``fig18b.png`` (seed §4.2, the IFAS rig): μ and v against time for three maximum speeds and
  two loads, roughness on the moving steel or on the fixed o-ring (the seed's solid and dashed curves);
* ``fig7.png`` (2 ms and 50 ms ramps; time from the start of the second ramp, as the seed shifts its red curve),
  ``fig8.png`` (3 µm and 1 µm), ``fig9.png`` (both surfaces), ``fig16.png``: the five panels against time;
* ``fig10.png``, ``fig11.png``: μ and min gap against log|v| for a = 0.02, 0.1, 0.5 m/s² over the steady
  Stribeck curve (the seed's a = 0); ``fig12.png``: μ against log|v| in four panels (R = 2.5 mm / 2.5 cm, σ_f = 10 / 1 MPa);
  ``fig12alt.png``: the same with the labelled alternative spectrum of the ``ifas-alt-*`` presets, where the
  σ_f = 1 MPa peak of the seed appears (the printed spectrum gives none).

The steady curve of each case (``ehl_jax.cli._steady_overlay``: the Stribeck curve, or a quasi-steady run where
that fails) is computed once and shared. A summary
(files, steps, wall times) goes to ``out/figures.json``.

Usage: ``python benchmarks/paper_figures.py [--out out] [--cells N] [--only fig9 fig10 ...]``
(default: every figure on the library's default grid, ``ej.Numerics().n_cells`` cells). On the 2-core CPU of
this project the whole set takes tens of minutes.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time
from pathlib import Path
from types import SimpleNamespace

sys.path.insert(0, os.path.dirname(__file__))

import numpy as np

import ehl_jax as ej
from ehl_jax import cli, io
from ehl_jax import transient_presets as tp
from ehl_jax.plotting import (
    _arrows,
    _figure,
    _save,
    plot_stroke_angle,
    plot_transient,
    plot_transient_stribeck,
)

GROUPS = {
    "fig7": ["fig7-ramp-2ms", "fig7-ramp-50ms"],
    "fig8": ["fig8-3um", "fig8-1um"],
    "fig9": ["fig9-sinus-1um", "fig9-sinus-3um"],
    "fig10": ["fig10-a0.02", "fig10-a0.1", "fig10-a0.5"],
    "fig11": ["fig11-a0.02", "fig11-a0.1", "fig11-a0.5"],
    "fig12": ["fig12-R2.5mm-sf10", "fig12-R2.5cm-sf10", "fig12-R2.5mm-sf1", "fig12-R2.5cm-sf1"],
    # the same runs with the labelled alternative spectrum (seed §3 shape; docs/design_decisions.md, Fig. 12)
    "fig12alt": ["fig12alt-R2.5mm-sf10", "fig12alt-R2.5cm-sf10", "fig12alt-R2.5mm-sf1", "fig12alt-R2.5cm-sf1"],
    "fig16": ["fig16-fzj"],
    # seed §4.1, Figs. 13–14: the reciprocating rig of Vladescu et al., against the stroke angle
    "fig13": ["vladescu-2Hz", "vladescu-3Hz"],
    "fig14": ["vladescu-3Hz", "vladescu-3Hz-3000Nm"],
    # seed §4.2, Fig. 18: the IFAS rig ramps, roughness on the moving (solid) or fixed (dashed) surface
    "fig18a": [f"ifas-rig-31N-v{v}{tag}" for v in ("0.05", "0.1", "0.2") for tag in ("", "-fixed")],
    "fig18b": [f"ifas-rig-{n}-v0.1{tag}" for n in ("31N", "62N") for tag in ("", "-fixed")],
}


def _shifted(r, t_ref):
    """The time series of a result with t measured from t_ref (for the seed's aligned ramp figures)."""
    return SimpleNamespace(t=np.asarray(r.t) - t_ref, speed=r.speed, mu=r.mu, mu_contact=r.mu_contact,
                           solid_load_ratio=r.solid_load_ratio, contact_area_ratio=r.contact_area_ratio,
                           min_gap=r.min_gap)


class Runner:
    def __init__(self, out: Path, num, quiet: bool):
        self.out, self.num = out, num
        self.say = cli.Progress(quiet)
        self.results, self.overlays, self.summary = {}, {}, {}

    def overlay(self, preset):
        key = preset.case
        if key not in self.overlays:
            t0 = time.perf_counter()
            self.overlays[key] = cli._steady_overlay(preset.load_case(), preset.kinematics, self.num, self.say,
                                                     preset.overlay)
            self.summary.setdefault("overlays", {})[key] = {"mode": preset.overlay,
                                                             "wall_s": time.perf_counter() - t0}
        return self.overlays[key]

    def run(self, name):
        if name in self.results:
            return self.results[name]
        p = tp.get(name)
        case = p.load_case()
        d = self.out / name
        d.mkdir(parents=True, exist_ok=True)
        t0 = time.perf_counter()
        r = cli.compute_transient(case, p.kinematics, p.t_end, self.num, self.say, window=p.window, progress=False)
        wall = time.perf_counter() - t0
        steady = self.overlay(p) if p.stribeck_overlay else None
        files = cli.write_transient_outputs(d, case, r, self.say, window=p.window, steady=steady)
        extra = cli.transient_record(r, p.t_end, "cn", 1.0)
        extra["transient"]["preset"] = name
        io.write_case_json(d / "case.json", case, command=["benchmarks/paper_figures.py", name], numerics=self.num,
                           files=[*files, "case.json"], extra=extra)
        self.summary[name] = {"steps": r.steps, "newton": r.newton_iterations, "repaired_steps": r.repaired_steps,
                              "wall_s": wall, "files": [f"{name}/{f}" for f in [*files, "case.json"]],
                              "error_estimate": r.error_estimate["mu_rel"] if r.error_estimate else None}
        self.results[name] = r
        return r


def fig_time(runner, group, names, labels, shift=None, window=None):
    rs = []
    for n, lab in zip(names, labels):
        r = runner.run(n)
        if shift is not None:
            r = _shifted(r, shift(tp.get(n)))
        rs.append((lab, r))
    path = runner.out / f"{group}.png"
    plot_transient(rs, path, window=window, title=f"seed {group}: " + ", ".join(labels))
    return path


def fig_accel(runner, group, names, labels):
    rs = [(lab, runner.run(n)) for n, lab in zip(names, labels)]
    steady = runner.overlay(tp.get(names[0]))
    path = runner.out / f"{group}.png"
    case = tp.get(names[0]).load_case()
    plot_transient_stribeck(rs, path, steady=steady, title=f"seed {group}: {case.name}, accelerate 0 -> 1 m/s -> 0")
    return path


def fig_stroke(runner, group, names, labels):
    rs = [(lab, runner.run(n), float(tp.get(n).kinematics.frequency)) for n, lab in zip(names, labels)]
    path = runner.out / f"{group}.png"
    plot_stroke_angle(rs, path, title=f"seed {group}: steel on fused silica, R = 4 cm, stroke 2.86 cm")
    return path


def fig12(runner, group="fig12"):
    names = GROUPS[group]
    titles = ["(a) R = 2.5 mm, $\\sigma_f$ = 10 MPa", "(b) R = 2.5 cm, $\\sigma_f$ = 10 MPa",
              "(c) R = 2.5 mm, $\\sigma_f$ = 1 MPa", "(d) R = 2.5 cm, $\\sigma_f$ = 1 MPa"]
    fig = _figure(figsize=(11, 8.5))
    axes = fig.subplots(2, 2).ravel()
    for ax, name, ttl in zip(axes, names, titles):
        p = tp.get(name)
        r = runner.run(name)
        s = runner.overlay(p)
        if s is not None:
            ax.plot(np.log10(np.abs(np.asarray(s.speed))), np.asarray(s.mu), color="k", lw=3,
                    label=getattr(s, "label", "steady (Stribeck)"))
        v = np.abs(np.asarray(r.speed))
        mu = np.asarray(r.mu)
        k = int(np.argmax(v))
        x = np.where(v > 0, np.log10(np.where(v > 0, v, 1.0)), np.nan)
        for part, ls, lab in ((slice(0, k + 1), "-", "accelerating"), (slice(k, None), "--", "decelerating")):
            ax.plot(x[part], mu[part], color="C0", ls=ls, label=f"a = {float(p.kinematics.acceleration):g} m/s$^2$"
                                                                    f" ({lab})")
            _arrows(ax, x[part], mu[part], "C0")
        ax.set_title(ttl, fontsize="medium")
        ax.set_xlabel(r"$\log_{10}|v|$ (m/s)")
        ax.set_ylabel(r"$\mu$")
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize="x-small")
    spec = " (alternative spectrum: seed §3 shape, h_rms = 2.4 um)" if group == "fig12alt" else ""
    fig.suptitle(f"seed fig12{spec}: friction against log|v|, accelerate 0 -> 1 m/s -> 0")
    fig.tight_layout()
    path = runner.out / f"{group}.png"
    _save(fig, path)
    return path


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--out", default="out")
    ap.add_argument("--cells", type=int, default=None, help="grid cells (default: the library default)")
    ap.add_argument("--only", nargs="+", choices=list(GROUPS), default=list(GROUPS))
    ap.add_argument("-q", "--quiet", action="store_true")
    args = ap.parse_args(argv)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    num = ej.Numerics() if args.cells is None else ej.Numerics(n_cells=args.cells)
    runner = Runner(out, num, args.quiet)
    t_all = time.perf_counter()
    made = []
    def ramp_start(p):  # the second ramp (seed Figs. 7, 8)
        return float(p.kinematics.t3)

    for g in args.only:
        t0 = time.perf_counter()
        names = GROUPS[g]
        if g == "fig7":
            path = fig_time(runner, g, names, ["t0 = 2 ms", "t0 = 50 ms"], shift=ramp_start, window=(-0.05, 0.3))
        elif g == "fig8":
            path = fig_time(runner, g, names, ["h_rms = 3 um", "h_rms = 1 um"], shift=ramp_start,
                            window=(-0.05, 0.5))
        elif g == "fig9":
            path = fig_time(runner, g, names, ["h_rms = 1 um", "h_rms = 3 um"])
        elif g == "fig16":
            path = fig_time(runner, g, names, ["fzj"])
        elif g == "fig13":
            path = fig_stroke(runner, g, names, ["f = 2 Hz", "f = 3 Hz"])
        elif g == "fig14":
            path = fig_stroke(runner, g, names, ["w = 1000 N/m", "w = 3000 N/m"])
        elif g in ("fig18a", "fig18b"):
            labels = [n.replace("ifas-rig-", "").replace("-fixed", ", rough o-ring").replace("-v", ", v_max ")
                      + ("" if n.endswith("-fixed") else ", rough steel") for n in names]
            path = fig_time(runner, g, names, labels)
        elif g in ("fig10", "fig11"):
            path = fig_accel(runner, g, names, [f"a = {float(tp.get(n).kinematics.acceleration):g} m/s^2"
                                                for n in names])
        else:
            path = fig12(runner, g)
        made.append(path.name)
        runner.summary.setdefault("figures", {})[g] = {"file": path.name, "wall_s": time.perf_counter() - t0}
        print(f"{g}: {path}", flush=True)
    runner.summary["cells"] = num.n_cells
    runner.summary["wall_s"] = time.perf_counter() - t_all
    (out / "figures.json").write_text(json.dumps(runner.summary, indent=1, default=float))
    files = sorted(str(p.relative_to(out)) for p in out.rglob("*") if p.is_file())
    print(f"files in {out}:", *files, sep="\n  ")


if __name__ == "__main__":
    main()
