"""``ehl-jax design``: gradient-based design from a TOML specification (:mod:`ehl_jax.fitting.design_spec`).

Usage::

    ehl-jax design DESIGN.toml --out DIR [--cells N] [--max-iter N] [--method slsqp|penalty]

Writes ``DIR/design.json`` (the report of :class:`~ehl_jax.fitting.design.DesignResult`: values, objective and what
it measures, where the friction peak sits, feasibility and active constraints, the curves), ``DIR/design.png``
(μ and minimum gap against speed, start dashed and design solid, with the constraints marked) and, last,
``DIR/case.json`` (the designed case).
"""

from __future__ import annotations

import argparse
import json

from ..errors import ParameterError

__all__ = ["configure", "run"]


def configure(p: argparse.ArgumentParser) -> None:
    p.add_argument("spec", metavar="DESIGN.toml", help="the design specification (see ehl_jax.fitting.design_spec)")
    p.add_argument("--out", required=True, metavar="DIR", help="output directory (created if needed)")
    p.add_argument("--cells", type=int, default=None, metavar="N", help="grid cells (overrides the spec's)")
    p.add_argument("--max-iter", type=int, default=None, metavar="N", help="iteration limit (overrides the spec's)")
    p.add_argument("--method", choices=("slsqp", "penalty"), default=None,
                   help="SLSQP with exact constraints or a quadratic penalty with L-BFGS-B (overrides the spec's)")


def run(args: argparse.Namespace) -> int:
    from .. import io
    from .._compile_clock import Stopwatch
    from ..fitting.design import optimize_design
    from ..fitting.design_spec import read_design_spec
    from ..line_contact.grid import Numerics
    from ..plotting import plot_design
    from . import _common as cli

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
