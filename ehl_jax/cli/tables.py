"""``ehl-jax tables``: the contact law and the flow and friction factors against gap/h_rms (CSV + PNG)."""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

from .. import io
from ..errors import ParameterError
from ._common import (
    EXIT_OK,
    Progress,
    _out_dir,
    _start_outputs,
    load_case,
    preload_plotting,
    prepare_tables,
)


def compute_table_rows(case, points: int, say: Progress) -> dict:
    """The rows of ``tables.csv`` for ``case`` (see :func:`ehl_jax.io.table_rows`)."""
    if points < 2:
        raise ParameterError("--points", points, "", "an integer >= 2")
    ct = prepare_tables(case, say)
    rows = io.table_rows(case, points=points, case_tables=ct)
    bad = [k for k, v in rows.items() if not np.all(np.isfinite(v))]
    if bad:
        say(f"warning: non-finite values in table columns {bad}")
    return rows


def write_table_outputs(out: Path, case, rows: dict, say: Progress) -> list[str]:
    """Write ``tables.csv`` and ``tables.png`` (not case.json); returns the file names written."""
    from ..plotting import plot_tables

    io.write_csv(out / "tables.csv", io.TABLE_COLUMNS, rows)
    plot_tables(rows, out / "tables.png", e_star=float(case.e_star), title=f"case {case.name!r}")
    files = ["tables.csv", "tables.png"]
    say(f"wrote {', '.join(str(out / f) for f in files)}")
    return files


def _configure_tables(p: argparse.ArgumentParser) -> None:
    p.add_argument("case", metavar="PRESET|CASE.toml", help="a preset name (see 'ehl-jax presets') or a TOML file")
    p.add_argument("--out", required=True, metavar="DIR", help="output directory (created if needed)")
    p.add_argument("--points", type=int, default=200, metavar="N",
                   help="number of rows, log spaced in gap/h_rms from 0.05 to 20 (default 200)")


def cmd_tables(args: argparse.Namespace) -> int:
    """``ehl-jax tables``: tables.csv, tables.png and case.json (last) of a case."""
    say = Progress(args.quiet)
    if args.points < 2:
        raise ParameterError("--points", args.points, "", "an integer >= 2")
    case = load_case(args.case)
    out = _out_dir(args.out)
    preload_plotting()
    rows = compute_table_rows(case, args.points, say)
    _start_outputs(out)
    files = write_table_outputs(out, case, rows, say)
    io.write_case_json(out / "case.json", case, command=args.argv, files=[*files, "case.json"],
                       extra={"tables": {"gap_over_hrms": [0.05, 20.0], "points": args.points}})
    say(f"wrote {out / 'case.json'}")
    return EXIT_OK
