"""``ehl-jax fit``: fit case parameters to rig data from the command line.

Usage::

    ehl-jax fit DATA.csv [DATA2.csv ...] --case PRESET|CASE.toml --fit tau_contact,h_rms --out DIR
                [--weights 1,0.5] [--bounds tau_contact=1e5:1e8 ...] [--cells N] [--max-iter N]
                [--method lm|optax] [--error auto|relative|absolute|sigma]

Writes ``DIR/fit.json`` (fitted values, standard errors, covariance, loss history, data, model and residuals per
data set), ``DIR/fit.png`` (data against the fitted and the starting model for each data set, plus the loss
history) and, last, ``DIR/case.json`` (the fitted case). Exit codes as for every subcommand (see
:mod:`ehl_jax.cli`).
"""

from __future__ import annotations

import argparse
import json
import math

from ..errors import ParameterError

__all__ = ["configure", "run"]


def configure(p: argparse.ArgumentParser) -> None:
    p.add_argument("data", nargs="+", metavar="DATA.csv",
                   help="rig data: a Stribeck table ('speed [m/s], mu [-]') or a time series ('time [s], speed "
                        "[m/s], mu [-]'); units in the header (see ehl_jax.fitting.data)")
    p.add_argument("--case", required=True, metavar="PRESET|CASE.toml",
                   help="the starting case: a preset name (see 'ehl-jax presets') or a TOML file")
    p.add_argument("--fit", default="tau_contact,h_rms", metavar="NAMES",
                   help="comma-separated fields to fit (default tau_contact,h_rms)")
    p.add_argument("--out", required=True, metavar="DIR", help="output directory (created if needed)")
    p.add_argument("--weights", default=None, metavar="W1,W2,...", help="one weight per data file (default 1)")
    p.add_argument("--bounds", action="append", default=[], metavar="NAME=LO:HI",
                   help="bounds of a fitted field in SI units (repeatable; default start/1000 ... start*1000)")
    p.add_argument("--cells", type=int, default=None, metavar="N", help="grid cells (default: ehl_jax.Numerics())")
    p.add_argument("--max-iter", type=int, default=None, metavar="N", help="iteration limit (lm: 40, optax: 300)")
    p.add_argument("--method", choices=("lm", "optax"), default="lm", help="Levenberg-Marquardt (default) or optax")
    p.add_argument("--error", choices=("auto", "relative", "absolute", "sigma"), default="auto",
                   help="residual scaling (default: the data's sigma column if any, else relative)")


def _parse_bounds(specs) -> dict:
    out = {}
    for spec in specs:
        name, sep, rng = spec.partition("=")
        parts = rng.split(":")
        try:
            if not sep or len(parts) != 2:
                raise ValueError
            lo, hi = float(parts[0]), float(parts[1])
        except ValueError:
            raise ParameterError("--bounds", spec, "", "NAME=LO:HI with numbers in SI units") from None
        if not (math.isfinite(lo) and math.isfinite(hi) and lo < hi):
            raise ParameterError("--bounds", spec, "", "finite LO < HI")
        out[name.strip()] = (lo, hi)
    return out


def run(args: argparse.Namespace) -> int:
    from .. import io
    from ..fitting.data import load_rig_data
    from ..fitting.fit import check_params, fit
    from ..fitting.result import FitWarning
    from ..line_contact.grid import Numerics
    from ..plotting import plot_fit
    from . import _common as cli

    say = cli.Progress(args.quiet)
    params = check_params([s.strip() for s in args.fit.split(",") if s.strip()])
    if args.cells is not None and args.cells < cli.MIN_CELLS:
        raise ParameterError("--cells", args.cells, "", f"an integer >= {cli.MIN_CELLS}")
    if args.max_iter is not None and args.max_iter < 1:
        raise ParameterError("--max-iter", args.max_iter, "", "an integer >= 1")
    weights = None
    if args.weights is not None:
        try:
            weights = [float(w) for w in args.weights.split(",")]
        except ValueError:
            raise ParameterError("--weights", args.weights, "", "comma-separated numbers > 0") from None
        if len(weights) != len(args.data) or not all(math.isfinite(w) and w > 0 for w in weights):
            raise ParameterError("--weights", args.weights, "", f"{len(args.data)} numbers > 0 (one per file)")
    bounds = _parse_bounds(args.bounds)
    case = cli.load_case(args.case)
    datasets = [load_rig_data(p) for p in args.data]
    out = cli._out_dir(args.out)
    num = Numerics() if args.cells is None else Numerics(n_cells=int(args.cells))
    cli.prepare_tables(case, say)
    say(f"fitting {', '.join(params)} of case {case.name!r} to {', '.join(d.name for d in datasets)} "
        "(a process's first evaluation builds the XLA programs: a minute or more on a cold cache)")
    import warnings

    with warnings.catch_warnings():
        warnings.simplefilter("ignore", FitWarning)  # the summary below lists them
        res = fit(case, datasets, params, bounds=bounds or None, weights=weights, numerics=num, error=args.error,
                  method=args.method, max_iter=args.max_iter, progress=not args.quiet, log=say)
    for line in res.summary().splitlines():
        say(line)
    out.mkdir(parents=True, exist_ok=True)
    (out / "case.json").unlink(missing_ok=True)
    doc = {"command": args.argv, "start_case": case.to_dict(), "fitted_case": res.case.to_dict(),
           "numerics": io.numerics_dict(num), **res.to_dict()}
    io.atomic_write_text(out / "fit.json", json.dumps(io._plain(doc), indent=2, ensure_ascii=False) + "\n")
    plot_fit(res, out / "fit.png")
    files = ["fit.json", "fit.png", "case.json"]
    io.write_case_json(out / "case.json", res.case, command=args.argv, numerics=num, files=files,
                       extra={"fit": {"params": list(params), "values": res.values, "std_errors": res.std_errors,
                                      "data": [str(p) for p in args.data]}})
    say(f"wrote {', '.join(str(out / f) for f in files)}")
    return 0
