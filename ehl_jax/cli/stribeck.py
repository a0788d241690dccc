"""``ehl-jax stribeck``: steady friction against sliding speed for one or several cases (CSV + PNG)."""

from __future__ import annotations

import argparse
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from .. import io
from ..errors import ConvergenceError
from ..io import parse_speeds
from ._common import (
    DEFAULT_SPEEDS,
    EXIT_OK,
    MIN_CELLS,
    Progress,
    _check_cells,
    _numerics,
    _out_dir,
    _start_outputs,
    load_case,
    preload_plotting,
    prepare_tables,
)


def _solve_stribeck(case, speeds, numerics):
    """One Stribeck curve (an indirection so tests can substitute the solver).

    ``Case.name`` is a static pytree field, so every new name would re-trace and re-compile the jitted solver; the
    case is solved under a neutral name and the name put back into any error.
    """
    from ..solvers.steady import stribeck

    try:
        return stribeck(case.replace(name=""), speeds, numerics=numerics)
    except ConvergenceError as e:
        msg = str(e)
        msg = msg.replace("(case '')", f"(case {case.name!r})") if "(case '')" in msg else f"case {case.name!r}: {msg}"
        raise ConvergenceError(msg, **e.info) from e


def compute_stribeck(cases: Sequence, speeds: np.ndarray, numerics, say: Progress) -> list:
    """Stribeck curves of every case (all before anything is written). Raises ConvergenceError on failure,
    including non-finite output values."""
    from .._compile_clock import Stopwatch

    results = []
    note = " (a process's first curve builds the XLA programs first: tens of seconds on a cold cache)"
    for i, case in enumerate(cases):
        prepare_tables(case, say)
        say(
            f"Stribeck curve of {case.name!r}: {len(speeds)} speeds {speeds[0]:.3g} ... {speeds[-1]:.3g} m/s, "
            f"{numerics.n_cells} cells{note if i == 0 else ''} ..."
        )
        with Stopwatch("Stribeck curve", live=None if not say.quiet else False) as sw:
            r = _solve_stribeck(case, speeds, numerics)
        rows = io.stribeck_rows(r)
        for col, v in rows.items():
            if not np.all(np.isfinite(v)):
                k = int(np.flatnonzero(~np.isfinite(v))[0])
                raise ConvergenceError(
                    f"non-finite {col} at speed v = {float(rows['speed_m_s'][k]):.6g} m/s (case {case.name!r})",
                    speed=float(rows["speed_m_s"][k]),
                )
        say(f"  {sw.split()}")
        results.append(r)
    return results


def stribeck_file_names(cases: Sequence) -> list[str]:
    """``stribeck.csv`` for the first case, ``stribeck_<name>.csv`` for the others (made unique)."""
    names, seen = ["stribeck.csv"], {"stribeck.csv"}
    for c in cases[1:]:
        base = f"stribeck_{io.safe_name(c.name)}"
        name, k = f"{base}.csv", 2
        while name in seen:
            name, k = f"{base}_{k}.csv", k + 1
        seen.add(name)
        names.append(name)
    return names


def _labels(cases: Sequence) -> list[str]:
    labels, seen = [], {}
    for c in cases:
        n = seen.get(c.name, 0) + 1
        seen[c.name] = n
        labels.append(c.name if n == 1 else f"{c.name} ({n})")
    return labels


def write_stribeck_outputs(out: Path, cases: Sequence, results: Sequence, say: Progress) -> list[str]:
    """Write the Stribeck CSVs and ``stribeck.png`` (not case.json); returns the file names written."""
    from ..plotting import plot_stribeck

    files = []
    for name, r in zip(stribeck_file_names(cases), results):
        io.write_csv(out / name, io.STRIBECK_COLUMNS, io.stribeck_rows(r))
        files.append(name)
    plot_stribeck(list(zip(_labels(cases), results)), out / "stribeck.png")
    files.append("stribeck.png")
    say(f"wrote {', '.join(str(out / f) for f in files)}")
    return files


def _configure_stribeck(p: argparse.ArgumentParser) -> None:
    p.add_argument("case", metavar="PRESET|CASE.toml", help="a preset name (see 'ehl-jax presets') or a TOML file")
    p.add_argument("--out", required=True, metavar="DIR", help="output directory (created if needed)")
    p.add_argument("--speeds", default=DEFAULT_SPEEDS, metavar="LO:HI:N",
                   help=f"N log-spaced sliding speeds from LO to HI in m/s (default {DEFAULT_SPEEDS})")
    p.add_argument("--compare", action="extend", nargs="+", default=[], metavar="PRESET|CASE.toml",
                   help="further cases to solve and overlay (written to stribeck_<name>.csv)")
    p.add_argument("--cells", type=int, default=None, metavar="N",
                   help=f"grid cells (ehl_jax.Numerics(n_cells=N), at least {MIN_CELLS}; "
                        f"default {_numerics(None).n_cells})")


def cmd_stribeck(args: argparse.Namespace) -> int:
    """``ehl-jax stribeck``: stribeck.csv (and one CSV per compared case), stribeck.png, case.json last."""
    say = Progress(args.quiet)
    speeds = parse_speeds(args.speeds)
    _check_cells(args.cells)
    cases = [load_case(args.case), *(load_case(s) for s in args.compare)]
    out = _out_dir(args.out)
    num = _numerics(args.cells)
    preload_plotting()
    results = compute_stribeck(cases, speeds, num, say)
    _start_outputs(out)
    files = write_stribeck_outputs(out, cases, results, say)
    io.write_case_json(out / "case.json", cases[0], command=args.argv, numerics=num, compare=cases[1:],
                       files=[*files, "case.json"],
                       extra={"speeds": {"spec": args.speeds, "values_m_s": speeds.tolist()}})
    say(f"wrote {out / 'case.json'}")
    return EXIT_OK
