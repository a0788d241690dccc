"""``ehl-jax design``: gradient-based design from a TOML specification.

Usage::

    ehl-jax design DESIGN.toml --out DIR [--cells N] [--max-iter N] [--method slsqp|penalty]

The specification (SI units; paths relative to the file)::

    case = "default"                      # a preset or a case TOML: the start of the design
    params = ["radius", "h_rms"]          # the design variables (positive numeric Case fields)
    speeds = "1e-4:3:20"                  # the operating range: LO:HI:N log spaced (m/s), or a list
    objective = "peak_mu"                 # or "mean_mu", or "breakloose" (needs [ramp])
    method = "slsqp"                      # or "penalty"
    max_iter = 30
    cells = 160                           # grid cells (default: ehl_jax.Numerics())
    [start]                               # optional: start values that replace the case's
    radius = 2e-3
    [bounds]                              # required for every param: [lo, hi]
    radius = [1e-3, 8e-3]
    h_rms = [0.3e-6, 3e-6]
    [[constraints]]                       # any number: quantity at a speed, ">=" or "<=" a limit
    quantity = "min_gap"                  # one of mu, min_gap, solid_load_ratio, mu_contact, contact_area_ratio
    speed = 1.0
    op = ">="
    limit = 25e-6
    [ramp]                                # for objective = "breakloose": a start-up from rest
    kinematics = "piecewise:times=0;0.05,speeds=0;0.1"
    t_end = 0.25

Writes ``DIR/design.json`` (the report of :class:`~ehl_jax.fitting.design.DesignResult`: values, objective and what
it measures, where the friction peak sits, feasibility and active constraints, the curves), ``DIR/design.png``
(μ and minimum gap against speed, start dashed and design solid, with the constraints marked) and, last,
``DIR/case.json`` (the designed case).
"""

from __future__ import annotations

import argparse
import json
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..errors import InputFileError, ParameterError

__all__ = ["DesignSpec", "configure", "plot_design", "read_design_spec", "run"]

TOP_KEYS = ("case", "params", "speeds", "objective", "method", "max_iter", "cells", "sharpness", "start", "bounds",
            "constraints", "ramp")
CONSTRAINT_KEYS = ("quantity", "speed", "op", "limit")


@dataclass(frozen=True)
class DesignSpec:
    """A parsed design specification (see the module docstring)."""

    case: object
    params: tuple
    speeds: np.ndarray
    bounds: dict
    constraints: list
    objective: str
    method: str
    max_iter: int
    cells: int | None
    sharpness: float
    ramp: dict | None


def read_design_spec(path) -> DesignSpec:
    """Read a design TOML; every error names the file and the key."""
    from ..case import Case, read_toml
    from ..io import parse_speeds
    from ..kinematics import parse_kinematics
    from ..presets import PRESETS
    from .design import Constraint
    from .fit import check_params

    path = Path(path)
    data = read_toml(path, "design")
    unknown = [k for k in data if k not in TOP_KEYS]
    if unknown:
        raise InputFileError(f"{path}: unknown key {unknown[0]!r}; valid keys: {', '.join(TOP_KEYS)}")

    def need(key, kind, what):
        if key not in data:
            raise InputFileError(f"{path}: missing key {key!r} ({what})")
        if not isinstance(data[key], kind):
            raise InputFileError(f"{path}: {key} must be {what}, got {data[key]!r}")
        return data[key]

    spec = data.get("case", "default")
    if not isinstance(spec, str):
        raise InputFileError(f"{path}: case must be a preset name or a case file name, got {spec!r}")
    if spec not in PRESETS:
        p = Path(spec)
        spec = str(p if p.is_absolute() else path.parent / p)
    case = Case.from_spec(spec)
    start = data.get("start", {})
    if not isinstance(start, dict):
        raise InputFileError(f"{path}: [start] must be a table of field = value")
    if start:
        try:
            case = case.replace(**{k: float(v) for k, v in start.items()})
        except (TypeError, ValueError) as e:
            raise InputFileError(f"{path}: [start]: {e}") from None
    params = check_params([str(p) for p in need("params", list, "a list of field names, e.g. [\"radius\"]")])
    sp = need("speeds", (str, list), "LO:HI:N or a list of speeds in m/s")
    try:
        speeds = parse_speeds(sp) if isinstance(sp, str) else np.asarray(sp, dtype=float)
    except (TypeError, ValueError) as e:
        raise InputFileError(f"{path}: speeds: {e}") from None
    raw = need("bounds", dict, "a table name = [lo, hi] for every param")
    bounds = {}
    for k in params:
        b = raw.get(k)
        if not (isinstance(b, list) and len(b) == 2 and all(isinstance(x, (int, float)) for x in b)):
            raise InputFileError(f"{path}: bounds.{k} must be [lo, hi] in SI units, got {b!r}")
        bounds[k] = (float(b[0]), float(b[1]))
    extra = [k for k in raw if k not in params]
    if extra:
        raise InputFileError(f"{path}: bounds.{extra[0]} is not a design param ({', '.join(params)})")
    cons = []
    for i, c in enumerate(data.get("constraints", [])):
        if not isinstance(c, dict) or set(c) != set(CONSTRAINT_KEYS):
            raise InputFileError(f"{path}: constraints[{i}] needs exactly the keys {', '.join(CONSTRAINT_KEYS)}")
        try:
            cons.append(Constraint(str(c["quantity"]), float(c["speed"]), str(c["op"]), float(c["limit"])))
        except ParameterError as e:
            raise InputFileError(f"{path}: constraints[{i}]: {e}") from None
    objective = str(data.get("objective", "peak_mu"))
    if objective not in ("peak_mu", "mean_mu", "breakloose"):
        raise InputFileError(f"{path}: objective must be 'peak_mu', 'mean_mu' or 'breakloose', got {objective!r}")
    ramp = None
    if objective == "breakloose" or "ramp" in data:
        r = data.get("ramp")
        if not isinstance(r, dict) or "kinematics" not in r:
            raise InputFileError(f"{path}: [ramp] with kinematics (and t_end) is needed for objective 'breakloose'")
        kin = parse_kinematics(str(r["kinematics"]))
        t_end = r.get("t_end")
        if t_end is None:
            natural = kin.natural_end()
            if natural is None:
                raise InputFileError(f"{path}: ramp.t_end is needed for {type(kin).__name__} kinematics")
            t_end = natural[0]
        ramp = {"kinematics": kin, "t_end": float(t_end)}
    method = str(data.get("method", "slsqp"))
    max_iter = data.get("max_iter", 30)
    cells = data.get("cells")
    for key, v in (("max_iter", max_iter), ("cells", cells)):
        if v is not None and (isinstance(v, bool) or not isinstance(v, int) or v < 1):
            raise InputFileError(f"{path}: {key} must be a positive integer, got {v!r}")
    sharp = data.get("sharpness", 32.0)
    if isinstance(sharp, bool) or not isinstance(sharp, (int, float)) or not sharp > 1:
        raise InputFileError(f"{path}: sharpness must be a number > 1, got {sharp!r}")
    return DesignSpec(case=case, params=params, speeds=speeds, bounds=bounds, constraints=cons,
                      objective=objective, method=method, max_iter=int(max_iter), cells=cells, sharpness=float(sharp),
                      ramp=ramp)


def configure(p: argparse.ArgumentParser) -> None:
    p.add_argument("spec", metavar="DESIGN.toml", help="the design specification (see 'ehl-jax design --help' and "
                                                       "ehl_jax.fitting.design_command)")
    p.add_argument("--out", required=True, metavar="DIR", help="output directory (created if needed)")
    p.add_argument("--cells", type=int, default=None, metavar="N", help="grid cells (overrides the spec's)")
    p.add_argument("--max-iter", type=int, default=None, metavar="N", help="iteration limit (overrides the spec's)")
    p.add_argument("--method", choices=("slsqp", "penalty"), default=None,
                   help="SLSQP with exact constraints or a quadratic penalty with L-BFGS-B (overrides the spec's)")


def run(args: argparse.Namespace) -> int:
    from .. import cli, io
    from .._compile_clock import Stopwatch
    from ..line_contact.grid import Numerics
    from .design import optimize_design

    say = cli.Progress(args.quiet)
    spec = read_design_spec(args.spec)
    cells = args.cells if args.cells is not None else spec.cells
    if cells is not None and cells < cli.MIN_CELLS:
        raise ParameterError("--cells", cells, "", f"an integer >= {cli.MIN_CELLS}")
    if args.max_iter is not None and args.max_iter < 1:
        raise ParameterError("--max-iter", args.max_iter, "", "an integer >= 1")
    out = cli._out_dir(args.out)
    num = Numerics() if cells is None else Numerics(n_cells=int(cells))
    tab = cli.prepare_tables(spec.case, say)
    say(f"design of {', '.join(spec.params)} for case {spec.case.name!r}: objective {spec.objective}, "
        f"{len(spec.constraints)} constraint(s), {spec.speeds.size} speeds, {num.n_cells} cells (a process's first "
        "evaluation builds the XLA programs: a minute or more on a cold cache) ...")
    with Stopwatch("design", live=False) as sw:
        res = optimize_design(spec.case, spec.speeds, spec.params, bounds=spec.bounds, constraints=spec.constraints,
                              objective=spec.objective, sharpness=spec.sharpness, numerics=num, tables=tab,
                              method=args.method or spec.method, max_iter=args.max_iter or spec.max_iter,
                              ramp=spec.ramp, progress=not args.quiet)
    say(f"  {sw.split()}")
    for line in res.summary().splitlines():
        say(line)
    cli._start_outputs(out)
    doc = {"command": args.argv, "spec": str(args.spec), "start_case": spec.case.to_dict(),
           "designed_case": res.case.to_dict(), "numerics": io.numerics_dict(num), "summary": res.summary(),
           **res.to_dict()}
    io.atomic_write_text(out / "design.json", json.dumps(io._plain(doc), indent=2, ensure_ascii=False) + "\n")
    plot_design(res, out / "design.png")
    files = ["design.json", "design.png", "case.json"]
    io.write_case_json(out / "case.json", res.case, command=args.argv, numerics=num, files=files,
                       extra={"design": {"params": list(spec.params), "values": res.values,
                                         "feasible": res.feasible, "spec": str(args.spec)}})
    say(f"wrote {', '.join(str(out / f) for f in files)}")
    return 0


def plot_design(result, path, title: str | None = None):
    """μ and minimum gap against log10 v, start dashed and design solid, the friction peak of each marked and every
    constraint drawn at its speed (a triangle pointing to the allowed side). Returns the path written."""
    from ..plotting import GAP_LABEL, _figure, _save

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
    ax_mu.set_ylabel(r"friction coefficient $\mu$")
    ax_gap.set_ylabel(GAP_LABEL)
    for ax in (ax_mu, ax_gap):
        ax.set_xlabel(r"$\log_{10}\, v$ (m/s)")
        ax.grid(True, which="both", alpha=0.3)
        ax.legend(fontsize="small")
    vals = ", ".join(f"{k} {result.initial[k]:.3g} -> {result.values[k]:.3g}" for k in result.params)
    fig.suptitle(title or f"design: {vals}", fontsize="medium")
    fig.tight_layout()
    return _save(fig, Path(path))
