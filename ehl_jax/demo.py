"""Demo: the seed's §3 results for its two surfaces (``python -m ehl_jax.demo --out out``; ``make demo``).

Writes into ``--out`` (default ``out/``), in the same formats as the ``ehl-jax`` command line:

* ``tables.csv``, ``tables.png`` — contact law and flow/friction factors of the ``default`` preset (seed Fig. 4);
* ``stribeck.csv`` (preset ``default``, h_rms = 1 µm), ``stribeck_seed-3um.csv`` (h_rms = 3 µm) and
  ``stribeck.png`` with both overlaid (seed Fig. 5), 60 log-spaced speeds from 1e-7 to 10 m/s;
* ``transient.csv``, ``fields.npz``, ``transient.png`` — the seed's Fig. 9 sinus run (preset ``fig9-sinus-1um``:
  h_rms = 1 µm, v = 1 m/s sin(2π·1 Hz t), two periods from the rough-Hertz state);
* ``case.json`` — parameters of both cases, numerics, command, version, files; written last.

The demo is a list of steps (:data:`STEPS`), each ``step(ctx: DemoContext)`` computing its results and then
writing its files into ``ctx.out`` and appending their names to ``ctx.files``; a new step is added by appending
to :data:`STEPS`.
"""

from __future__ import annotations

import sys
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from . import cli, io
from .errors import ParameterError

PROG = "ehl-jax demo"
MAIN_CASE = "default"
COMPARE_CASES = ("seed-3um",)


@dataclass
class DemoContext:
    """What the steps share: output directory, the main and compared cases, speeds (m/s), numerics, progress
    printer, files written so far and ``record`` (extra entries for case.json, one per step)."""

    out: Path
    case: object
    compare: list
    speeds: np.ndarray
    numerics: object
    say: cli.Progress
    files: list[str] = field(default_factory=list)
    record: dict = field(default_factory=dict)


def step_tables(ctx: DemoContext) -> None:
    """tables.csv / tables.png for the default preset."""
    case = ctx.case
    rows = cli.compute_table_rows(case, 200, ctx.say)
    ctx.files += cli.write_table_outputs(ctx.out, case, rows, ctx.say)
    ctx.record["tables"] = {"case": case.name, "gap_over_hrms": [0.05, 20.0], "points": 200}


def step_stribeck(ctx: DemoContext) -> None:
    """Stribeck curves of default (1 µm) and seed-3um (3 µm): stribeck.csv, stribeck_seed-3um.csv, stribeck.png."""
    cases = [ctx.case, *ctx.compare]
    results = cli.compute_stribeck(cases, ctx.speeds, ctx.numerics, ctx.say)
    ctx.files += cli.write_stribeck_outputs(ctx.out, cases, results, ctx.say)
    ctx.record["stribeck"] = {"cases": [c.name for c in cases], "speeds_m_s": ctx.speeds.tolist()}


TRANSIENT_PRESET = "fig9-sinus-1um"


def step_transient(ctx: DemoContext) -> None:
    """The seed's Fig. 9 sinus run (h_rms = 1 µm, 1 m/s, 1 Hz, two periods from the rough-Hertz state):
    transient.csv, fields.npz, transient.png."""
    case, kin, t_end, _, _ = cli.resolve_transient(TRANSIENT_PRESET, None, None)
    result = cli.compute_transient(case, kin, t_end, ctx.numerics, ctx.say, progress=not ctx.say.quiet)
    ctx.files += cli.write_transient_outputs(ctx.out, case, result, ctx.say)
    ctx.record.update({k: {**v, "preset": TRANSIENT_PRESET, "case": case.name}
                       for k, v in cli.transient_record(result, t_end, "cn", 1.0).items()})


#: (name, step) in the order they run. Append new steps here.
STEPS: list[tuple[str, Callable[[DemoContext], None]]] = [
    ("tables", step_tables),
    ("stribeck", step_stribeck),
    ("transient", step_transient),
]


def run(out: str | Path = "out", speeds: str = cli.DEFAULT_SPEEDS, cells: int | None = None,
        steps: Sequence[str] | None = None, quiet: bool = False, command: Sequence[str] | None = None) -> list[str]:
    """Run the demo steps (all, or those named in ``steps``) into ``out``; returns the files written."""
    say = cli.Progress(quiet, PROG)
    known = [name for name, _ in STEPS]
    chosen = known if not steps else list(steps)
    unknown = [s for s in chosen if s not in known]
    if unknown:
        raise ParameterError("--steps", ",".join(unknown), "", f"comma-separated names from {known}")
    sp = cli.parse_speeds(speeds)
    cli._check_cells(cells)
    out = cli._out_dir(str(out))
    ctx = DemoContext(out=out, case=cli.load_case(MAIN_CASE), compare=[cli.load_case(s) for s in COMPARE_CASES],
                      speeds=sp, numerics=cli._numerics(cells), say=say)
    cli._start_outputs(out)
    t0 = time.perf_counter()
    for name, step in STEPS:
        if name in chosen:
            say(f"step {name} ...")
            step(ctx)
    ctx.files.append("case.json")
    io.write_case_json(out / "case.json", ctx.case, command=command, numerics=ctx.numerics, compare=ctx.compare,
                       files=ctx.files, extra={"demo": {"steps": chosen, **ctx.record}})
    say(f"done in {time.perf_counter() - t0:.0f} s")
    print(f"demo files in {out.resolve()}:")  # the result: stdout, also with quiet
    for f in ctx.files:
        print(f"  {out / f}")
    return ctx.files


def main(argv: Sequence[str] | None = None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    p = cli._Parser(prog="python -m ehl_jax.demo", description=__doc__.split("\n")[0])
    p.add_argument("--out", default="out", metavar="DIR", help="output directory (default out)")
    p.add_argument("--speeds", default=cli.DEFAULT_SPEEDS, metavar="LO:HI:N",
                   help=f"log-spaced speeds in m/s (default {cli.DEFAULT_SPEEDS})")
    p.add_argument("--cells", type=int, default=None, metavar="N",
                   help=f"grid cells (default {cli._numerics(None).n_cells})")
    p.add_argument("--steps", default=None, metavar="A,B",
                   help=f"run only these steps (default all: {','.join(n for n, _ in STEPS)})")
    p.add_argument("-q", "--quiet", action="store_true", help="no progress messages")
    try:
        args = p.parse_args(argv)
    except cli._UsageError as e:
        cli.error(f"{e} (see '{p.prog} --help')", PROG)
        return cli.EXIT_INPUT
    except SystemExit as e:  # --help
        return e.code if isinstance(e.code, int) else cli.EXIT_OK
    steps = None if args.steps is None else [s.strip() for s in args.steps.split(",") if s.strip()]
    command = ["python", "-m", "ehl_jax.demo", *argv]

    def go() -> int:
        run(args.out, args.speeds, args.cells, steps, args.quiet, command)
        return cli.EXIT_OK

    return cli.run_guarded(go, PROG)


if __name__ == "__main__":
    sys.exit(main())
