"""The ``ehl-jax`` command line.

Usage::

    ehl-jax presets  [NAME [--toml]]
    ehl-jax tables   PRESET|CASE.toml --out DIR [--points N]
    ehl-jax stribeck PRESET|CASE.toml --out DIR [--speeds LO:HI:N] [--compare PRESET|CASE.toml ...] [--cells N]
    ehl-jax transient PRESET|CASE.toml --out DIR [--kinematics SPEC] [--t-end T] [--method M] [--dt-scale S]
    ehl-jax fit      DATA.csv [...] --case PRESET|CASE.toml --fit tau_contact,h_rms --out DIR
    ehl-jax design   DESIGN.toml --out DIR [--cells N] [--max-iter N] [--method M]
    ehl-jax psd      TOPOGRAPHY [...] --out DIR [--unit U --size LX,LY] [--extend-q1 Q1 --hurst H]
    ehl-jax sweep    SPEC.toml --out STORE.zarr [--scheduler ADDRESS] [--resume]
    ehl-jax sweep-plot STORE.zarr [--x P --y P --speed V --out PNG]

``tables`` writes ``DIR/tables.csv`` (columns :data:`ehl_jax.io.TABLE_COLUMNS`), ``DIR/tables.png`` and
``DIR/case.json``; ``stribeck`` writes ``DIR/stribeck.csv`` (columns :data:`ehl_jax.io.STRIBECK_COLUMNS`) for the
main case, ``DIR/stribeck_<name>.csv`` for each compared case, ``DIR/stribeck.png`` (all cases overlaid) and
``DIR/case.json``; ``psd`` writes ``DIR/psd.csv`` (q [rad/m], C [m^4]), ``DIR/psd.png`` (C(q) with the self-affine
fit and its cut-offs) and ``DIR/psd.json`` (the fit, last). Everything is computed before anything is written; every file is written atomically and
``case.json`` last (an old one is removed first), so a directory with a ``case.json`` holds a complete set.
``transient`` writes ``DIR/transient.csv`` (columns :data:`TRANSIENT_COLUMNS`, and :data:`DRIVE_COLUMNS` for a
case with a spring drive), ``DIR/fields.npz`` (field
snapshots), ``DIR/transient.png`` (v, μ, solid load, contact area, min gap against t) and, for accelerate–decelerate
kinematics, ``DIR/transient_stribeck.png`` (μ and min gap against log|v| over the steady Stribeck curve, or a
quasi-steady run where the steady solver does not converge — the IFAS presets).

Exit status: 0 success; 2 bad input (unknown preset, bad case file, invalid parameter, bad option), reported on one
line as ``ehl-jax: error: <message>``; 3 a solve did not converge (one line, nothing written); 1 a file-system
error (one line); 130 interrupted. Progress messages go to stderr (``-q`` silences them).

One module per subcommand (``ehl_jax/cli/<command>.py``), shared pieces in :mod:`ehl_jax.cli._common`. Adding a
subcommand: a module with ``configure(parser)`` (adds the arguments) and ``run(args) -> int``, and a
:class:`Command` in :data:`COMMANDS`. Raise
:class:`~ehl_jax.EhlError`/``ValueError`` for bad input and :class:`~ehl_jax.ConvergenceError` for failed solves;
:func:`main` turns them into the messages and exit codes above.
"""


from __future__ import annotations

import argparse
import os
import sys
from collections.abc import Sequence

from ..io import parse_speeds  # noqa: F401 - part of the CLI's interface
from . import design as _design
from . import fit as _fit
from ._common import (  # noqa: F401 - the CLI's interface (the demo and scripts use these)
    DEFAULT_SPEEDS,
    EXIT_CONVERGENCE,
    EXIT_INPUT,
    EXIT_INTERRUPT,
    EXIT_OK,
    EXIT_OS,
    MIN_CELLS,
    PROG,
    Command,
    Progress,
    _check_cells,
    _numerics,
    _out_dir,
    _Parser,
    _start_outputs,
    _UsageError,
    error,
    load_case,
    prepare_tables,
    run_guarded,
)
from .presets import _configure_presets, cmd_presets
from .psd import _configure_psd, cmd_psd
from .stribeck import (  # noqa: F401
    _configure_stribeck,
    _solve_stribeck,
    cmd_stribeck,
    compute_stribeck,
    stribeck_file_names,
    write_stribeck_outputs,
)
from .sweep import _configure_sweep, _configure_sweep_plot, cmd_sweep, cmd_sweep_plot
from .tables import _configure_tables, cmd_tables, compute_table_rows, write_table_outputs  # noqa: F401
from .transient import (  # noqa: F401
    DEFAULT_SNAPSHOTS,
    DRIVE_COLUMNS,
    QUASI_STEADY_ACCELERATION,
    TRANSIENT_COLUMNS,
    QuasiSteadyCurve,
    _configure_transient,
    _steady_overlay,
    cmd_transient,
    compute_transient,
    quasi_steady_curve,
    resolve_transient,
    transient_columns,
    transient_record,
    transient_rows,
    write_transient_outputs,
)

#: subcommand name → Command
COMMANDS: dict[str, Command] = {
    "presets": Command("the named parameter sets: two tables, one preset in full, or as a TOML case file",
                       _configure_presets, cmd_presets),
    "tables": Command("contact law and flow/friction factors against gap/h_rms (CSV + PNG)", _configure_tables,
                      cmd_tables),
    "stribeck": Command("steady friction against sliding speed, optionally for several cases (CSV + PNG)",
                        _configure_stribeck, cmd_stribeck),
    "transient": Command("friction, contact and film against time for sliding kinematics v(t) (CSV + NPZ + PNG)",
                         _configure_transient, cmd_transient),
    "psd": Command("power spectrum of measured topography file(s), with a self-affine fit (CSV + PNG + JSON)",
                   _configure_psd, cmd_psd),
    "sweep": Command("one task (Stribeck curve, transient) over a parameter grid, to a Zarr store",
                     _configure_sweep, cmd_sweep),
    "sweep-plot": Command("maps of boundary mu, peak mu and min gap against two swept parameters (PNG)",
                          _configure_sweep_plot, cmd_sweep_plot),
    "fit": Command("fit case parameters (e.g. tau_contact, h_rms) to rig data (fit.json + fit.png)",
                   _fit.configure, _fit.run),
    "design": Command("gradient-based design of case fields under constraints from a TOML spec "
                      "(design.json + design.png)", _design.configure, _design.run),
}


def build_parser(prog: str = PROG) -> argparse.ArgumentParser:
    """The argument parser of every subcommand in :data:`COMMANDS`."""
    from .. import __version__

    parser = _Parser(prog=prog, description="Mean-field elastohydrodynamics of rough soft line contacts.")
    parser.add_argument("--version", action="version", version=f"%(prog)s {__version__}")
    parser.add_argument("-q", "--quiet", action="store_true", help="no progress messages on stderr")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", required=True, parser_class=_Parser)
    for name, cmd in COMMANDS.items():
        p = sub.add_parser(name, help=cmd.help, description=cmd.help)
        p.add_argument("-q", "--quiet", action="store_true", default=argparse.SUPPRESS,
                       help="no progress messages on stderr")
        cmd.configure(p)
    return parser


def _one_blas_thread() -> None:
    """The program's process runs the solvers' small LUs only: scipy's OpenBLAS (the LAPACK behind jax's CPU LU) is
    loaded with one thread, so :func:`~ehl_jax.solvers.transient.single_thread_blas` needs no threadpoolctl scan of
    the process's shared libraries (~0.25 s of each command). Only before scipy is loaded, and never over the
    user's own ``OPENBLAS_NUM_THREADS``."""
    if "OPENBLAS_NUM_THREADS" not in os.environ and not any(m == "scipy" or m.startswith("scipy.")
                                                            for m in sys.modules):
        os.environ["OPENBLAS_NUM_THREADS"] = "1"


def main(argv: Sequence[str] | None = None) -> int:
    """Run the command line with ``argv`` (default ``sys.argv[1:]``: run as the program, whose BLAS then has one
    thread, :func:`_one_blas_thread`); returns the exit status."""
    if argv is None:
        _one_blas_thread()
    argv = list(sys.argv[1:] if argv is None else argv)
    parser = build_parser()
    try:
        args = parser.parse_args(argv)
    except _UsageError as e:
        error(f"{e} (see '{e.parser.prog} --help')")
        return EXIT_INPUT
    except SystemExit as e:  # --help, --version
        return e.code if isinstance(e.code, int) else EXIT_OK
    args.argv = [PROG, *argv]
    return run_guarded(lambda: COMMANDS[args.command].run(args))
