"""The ``ehl-jax`` command line.

Usage::

    ehl-jax presets  [NAME [--toml]]
    ehl-jax tables   PRESET|CASE.toml --out DIR [--points N]
    ehl-jax stribeck PRESET|CASE.toml --out DIR [--speeds LO:HI:N] [--compare PRESET|CASE.toml ...] [--cells N]
    ehl-jax transient PRESET|CASE.toml --out DIR [--kinematics SPEC] [--t-end T] [--method M] [--dt-scale S]
    ehl-jax fit      DATA.csv [...] --case PRESET|CASE.toml --fit tau_contact,h_rms --out DIR (ehl_jax.fitting.command)
    ehl-jax design   DESIGN.toml --out DIR [--cells N] [--max-iter N] [--method M] (ehl_jax.fitting.design_command)
    ehl-jax psd      TOPOGRAPHY [...] --out DIR [--unit U --size LX,LY] [--extend-q1 Q1 --hurst H]
    ehl-jax sweep    SPEC.toml --out STORE.zarr [--scheduler ADDRESS] [--resume]
    ehl-jax sweep-plot STORE.zarr [--x P --y P --speed V --out PNG]

``tables`` writes ``DIR/tables.csv`` (columns :data:`ehl_jax.io.TABLE_COLUMNS`), ``DIR/tables.png`` and
``DIR/case.json``; ``stribeck`` writes ``DIR/stribeck.csv`` (columns :data:`ehl_jax.io.STRIBECK_COLUMNS`) for the
main case, ``DIR/stribeck_<name>.csv`` for each compared case, ``DIR/stribeck.png`` (all cases overlaid) and
``DIR/case.json``; ``psd`` writes ``DIR/psd.csv`` (q [rad/m], C [m^4]), ``DIR/psd.png`` (C(q) with the self-affine
fit and its cut-offs) and ``DIR/psd.json`` (the fit, last). Everything is computed before anything is written; every file is written atomically and
``case.json`` last (an old one is removed first), so a directory with a ``case.json`` holds a complete set.
``transient`` writes ``DIR/transient.csv`` (columns :data:`TRANSIENT_COLUMNS`), ``DIR/fields.npz`` (field
snapshots), ``DIR/transient.png`` (v, μ, solid load, contact area, min gap against t) and, for accelerate–decelerate
kinematics, ``DIR/transient_stribeck.png`` (μ and min gap against log|v| over the steady Stribeck curve, or a
quasi-steady run where the steady solver does not converge — the IFAS presets).

Exit status: 0 success; 2 bad input (unknown preset, bad case file, invalid parameter, bad option), reported on one
line as ``ehl-jax: error: <message>``; 3 a solve did not converge (one line, nothing written); 1 a file-system
error (one line); 130 interrupted. Progress messages go to stderr (``-q`` silences them).

Adding a subcommand: write ``configure(parser)`` (adds the arguments) and ``run(args) -> int``, and add a
:class:`Command` to :data:`COMMANDS` (``transient`` and ``fit`` are meant to go there). Raise
:class:`~ehl_jax.EhlError`/``ValueError`` for bad input and :class:`~ehl_jax.ConvergenceError` for failed solves;
:func:`main` turns them into the messages and exit codes above.
"""

from __future__ import annotations

import argparse
import math
import sys
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from . import io
from .errors import ConvergenceError, EhlError, InputFileError, ParameterError
from .io import parse_speeds  # noqa: F401 - part of the CLI's interface

PROG = "ehl-jax"
DEFAULT_SPEEDS = "1e-7:10:60"
MIN_CELLS = 10

EXIT_OK, EXIT_OS, EXIT_INPUT, EXIT_CONVERGENCE, EXIT_INTERRUPT = 0, 1, 2, 3, 130


# -- messages -----------------------------------------------------------------------------------------------------
def _one_line(msg: object) -> str:
    return " ".join(str(msg).split()) or type(msg).__name__


def error(msg: object, prog: str = PROG) -> None:
    """Print ``<prog>: error: <msg>`` on one line to stderr."""
    print(f"{prog}: error: {_one_line(msg)}", file=sys.stderr, flush=True)


class Progress:
    """Progress messages to stderr (``<prog>: ...``); silent when ``quiet``."""

    def __init__(self, quiet: bool = False, prog: str = PROG):
        self.quiet, self.prog = quiet, prog

    def __call__(self, msg: str) -> None:
        if not self.quiet:
            print(f"{self.prog}: {msg}", file=sys.stderr, flush=True)


def run_guarded(fn: Callable[[], int], prog: str = PROG) -> int:
    """Run ``fn`` and map errors to one-line messages and exit codes (see the module docstring)."""
    try:
        return int(fn() or 0)
    except ConvergenceError as e:
        error(e, prog)
        return EXIT_CONVERGENCE
    except (EhlError, ValueError) as e:
        error(e, prog)
        return EXIT_INPUT
    except OSError as e:
        error(e, prog)
        return EXIT_OS
    except KeyboardInterrupt:
        error("interrupted", prog)
        return EXIT_INTERRUPT


# -- argument parsing ---------------------------------------------------------------------------------------------
class _UsageError(Exception):
    def __init__(self, message: str, parser: argparse.ArgumentParser):
        super().__init__(message)
        self.parser = parser


class _Parser(argparse.ArgumentParser):
    """ArgumentParser whose errors are raised (and reported by :func:`main` on one line), not printed + exited."""

    def error(self, message):
        raise _UsageError(message, self)


@dataclass(frozen=True)
class Command:
    """A subcommand: one-line help, ``configure(parser)`` adding its arguments, ``run(args) -> exit status``."""

    help: str
    configure: Callable[[argparse.ArgumentParser], None]
    run: Callable[[argparse.Namespace], int]


def _check_cells(n: int | None) -> None:
    if n is not None and n < MIN_CELLS:
        raise ParameterError("--cells", n, "", f"an integer >= {MIN_CELLS}")


def load_case(spec: str):
    """A :class:`~ehl_jax.Case` from a preset name or a TOML file; errors in a file name the file."""
    from .case import Case
    from .presets import PRESETS

    if spec not in PRESETS and not spec.endswith(".toml") and not Path(spec).exists():
        raise InputFileError(
            f"unknown case {spec!r}: not a preset ({', '.join(PRESETS)}) and not a file; "
            "give a preset name (see 'ehl-jax presets') or a path to a .toml case file"
        )
    import warnings

    from .roughness import ResolutionWarning

    try:
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always", ResolutionWarning)
            case = Case.from_spec(spec)
        for w in caught:  # one line on stderr instead of a Python warning with a source line
            if issubclass(w.category, ResolutionWarning):
                print(f"{PROG}: note: {spec}: {w.message}", file=sys.stderr)
            else:
                warnings.warn_explicit(w.message, w.category, w.filename, w.lineno)
        return case
    except ParameterError as e:
        if spec in PRESETS or not Path(spec).exists():
            raise
        raise InputFileError(f"{spec}: {e}") from e
    except OSError as e:
        raise InputFileError(f"{spec}: cannot read case file: {e.strerror or e}") from e


def _out_dir(path: str) -> Path:
    out = Path(path)
    if out.exists() and not out.is_dir():
        raise InputFileError(f"--out {path}: exists and is not a directory")
    return out


def _numerics(cells: int | None):
    from .line_contact.grid import Numerics

    return Numerics() if cells is None else Numerics(n_cells=int(cells))


def _start_outputs(out: Path) -> None:
    """Create ``out`` and remove an old ``case.json`` (the completion marker) before new files are written."""
    out.mkdir(parents=True, exist_ok=True)
    (out / "case.json").unlink(missing_ok=True)


# -- computations shared with the demo ----------------------------------------------------------------------------
def _build_tables(case):
    """Build (or load from the disk cache) the tables of the case's spectral shape; a CaseTables."""
    from .tabulate import tables

    return tables(case)


def _solve_stribeck(case, speeds, numerics):
    """One Stribeck curve (an indirection so tests can substitute the solver).

    ``Case.name`` is a static pytree field, so every new name would re-trace and re-compile the jitted solver
    (~15-20 s each on 2 cores); the case is solved under a neutral name and the name put back into any error.
    """
    from .solvers.steady import stribeck

    try:
        return stribeck(case.replace(name=""), speeds, numerics=numerics)
    except ConvergenceError as e:
        msg = str(e)
        msg = msg.replace("(case '')", f"(case {case.name!r})") if "(case '')" in msg else f"case {case.name!r}: {msg}"
        raise ConvergenceError(msg, **e.info) from e


def prepare_tables(case, say: Progress):
    """Tables of ``case`` with a progress message (built in N s, or loaded from the cache)."""
    try:
        from .tabulate import LAST_BUILD_SECONDS  # internal: tells a fresh build from a cache hit
    except ImportError:
        LAST_BUILD_SECONDS = None

    t0 = time.perf_counter()
    before = None if LAST_BUILD_SECONDS is None else dict(LAST_BUILD_SECONDS)
    say(f"tables for case {case.name!r} (h_rms = {float(case.h_rms):.3g} m) ...")
    ct = _build_tables(case)
    how = "ready" if before is None else ("built" if LAST_BUILD_SECONDS != before else "ready (cached)")
    say(f"  tables {how} in {time.perf_counter() - t0:.1f} s")
    return ct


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


def compute_stribeck(cases: Sequence, speeds: np.ndarray, numerics, say: Progress) -> list:
    """Stribeck curves of every case (all before anything is written). Raises ConvergenceError on failure,
    including non-finite output values."""
    from ._compile_clock import Stopwatch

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
    from .plotting import plot_stribeck

    files = []
    for name, r in zip(stribeck_file_names(cases), results):
        io.write_csv(out / name, io.STRIBECK_COLUMNS, io.stribeck_rows(r))
        files.append(name)
    plot_stribeck(list(zip(_labels(cases), results)), out / "stribeck.png")
    files.append("stribeck.png")
    say(f"wrote {', '.join(str(out / f) for f in files)}")
    return files


def write_table_outputs(out: Path, case, rows: dict, say: Progress) -> list[str]:
    """Write ``tables.csv`` and ``tables.png`` (not case.json); returns the file names written."""
    from .plotting import plot_tables

    io.write_csv(out / "tables.csv", io.TABLE_COLUMNS, rows)
    plot_tables(rows, out / "tables.png", e_star=float(case.e_star), title=f"case {case.name!r}")
    files = ["tables.csv", "tables.png"]
    say(f"wrote {', '.join(str(out / f) for f in files)}")
    return files


# -- subcommands --------------------------------------------------------------------------------------------------
def _configure_presets(p: argparse.ArgumentParser) -> None:
    p.add_argument("name", nargs="?", default=None, metavar="NAME",
                   help="a case or transient preset: print its full description and values (default: list all)")
    p.add_argument("--toml", action="store_true",
                   help="with NAME: print the case as a TOML case file to copy and edit (ehl-jax ... CASE.toml)")


#: the columns of the case-preset table: (header, field, scale to the shown unit)
_PRESET_COLUMNS = (("R mm", "radius", 1e3), ("w N/m", "load", 1.0), ("E MPa", "youngs_modulus", 1e-6),
                   ("eta Pa s", "viscosity", 1.0), ("tau1 MPa", "tau_contact", 1e-6), ("h_rms um", "h_rms", 1e6),
                   ("H", "hurst", 1.0))


def _table(rows: list[list[str]], header: list[str]) -> str:
    widths = [max(len(str(r[i])) for r in [header, *rows]) for i in range(len(header))]
    fmt = "  ".join(f"{{:<{w}}}" for w in widths)
    return "\n".join(line.rstrip() for line in [fmt.format(*header), fmt.format(*("-" * w for w in widths)),
                                                 *(fmt.format(*r) for r in rows)])


def _first_sentence(text: str) -> str:
    import re

    first = re.split(r"(?<!Fig)(?<!Figs)\. ", text)[0].rstrip(".")
    return first if len(first) <= 64 else first[:63].rstrip(" ,;") + "…"


def cmd_presets(args: argparse.Namespace) -> int:
    from .case import Case
    from .presets import PRESETS
    from .transient_presets import PRESETS as TRANSIENT

    if args.name is None:
        if args.toml:
            raise ParameterError("--toml", True, "", "with a preset NAME ('ehl-jax presets NAME --toml')")
        rows = [[name, p.title or _first_sentence(p.description),
                 *(f"{float(p.fields[f]) * k:g}" for _, f, k in _PRESET_COLUMNS)] for name, p in PRESETS.items()]
        print("case presets (ehl-jax tables|stribeck NAME ...):")
        print(_table(rows, ["name", "summary", *(h for h, _, _ in _PRESET_COLUMNS)]))
        rows = [[name, p.case, p.kinematics.describe(), f"{p.t_end:g}", _first_sentence(p.description)]
                for name, p in TRANSIENT.items()]
        print("\ntransient presets (ehl-jax transient NAME ...):")
        print(_table(rows, ["name", "case", "kinematics", "t_end s", "summary"]))
        print("\n'ehl-jax presets NAME' prints one in full; '--toml' prints a case preset as an editable TOML file.")
        return EXIT_OK
    if args.name in PRESETS:
        case, desc, extra = Case.preset(args.name), PRESETS[args.name].description, ""
    elif args.name in TRANSIENT:
        tp = TRANSIENT[args.name]
        case, desc = tp.load_case(), tp.description
        extra = (f"kinematics: {tp.kinematics.describe()}\nt_end: {tp.t_end:g} s"
                 + (f"\nwindow shown: {tp.window[0]:g} ... {tp.window[1]:g} s" if tp.window else "")
                 + f"\ncase preset: {tp.case}" + (f" with {tp.case_overrides}" if tp.case_overrides else ""))
    else:
        raise ParameterError("preset", args.name, "", f"one of {', '.join([*PRESETS, *TRANSIENT])}")
    if args.toml:
        import textwrap

        head = (f"ehl-jax case file from preset {args.name!r} (SI units); edit it and run e.g. 'ehl-jax stribeck "
                f"THIS.toml --out DIR'.\n{desc}")
        print(case.to_toml(header="\n".join(textwrap.fill(part, 110) for part in head.split("\n"))), end="")
        return EXIT_OK
    print(f"{args.name}: {desc}")
    if extra:
        print(extra)
    print()
    print(case.to_toml(), end="")
    return EXIT_OK


def _configure_tables(p: argparse.ArgumentParser) -> None:
    p.add_argument("case", metavar="PRESET|CASE.toml", help="a preset name (see 'ehl-jax presets') or a TOML file")
    p.add_argument("--out", required=True, metavar="DIR", help="output directory (created if needed)")
    p.add_argument("--points", type=int, default=200, metavar="N",
                   help="number of rows, log spaced in gap/h_rms from 0.05 to 20 (default 200)")


def cmd_tables(args: argparse.Namespace) -> int:
    say = Progress(args.quiet)
    if args.points < 2:
        raise ParameterError("--points", args.points, "", "an integer >= 2")
    case = load_case(args.case)
    out = _out_dir(args.out)
    rows = compute_table_rows(case, args.points, say)
    _start_outputs(out)
    files = write_table_outputs(out, case, rows, say)
    io.write_case_json(out / "case.json", case, command=args.argv, files=[*files, "case.json"],
                       extra={"tables": {"gap_over_hrms": [0.05, 20.0], "points": args.points}})
    say(f"wrote {out / 'case.json'}")
    return EXIT_OK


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
    say = Progress(args.quiet)
    speeds = parse_speeds(args.speeds)
    _check_cells(args.cells)
    cases = [load_case(args.case), *(load_case(s) for s in args.compare)]
    out = _out_dir(args.out)
    num = _numerics(args.cells)
    results = compute_stribeck(cases, speeds, num, say)
    _start_outputs(out)
    files = write_stribeck_outputs(out, cases, results, say)
    io.write_case_json(out / "case.json", cases[0], command=args.argv, numerics=num, compare=cases[1:],
                       files=[*files, "case.json"],
                       extra={"speeds": {"spec": args.speeds, "values_m_s": speeds.tolist()}})
    say(f"wrote {out / 'case.json'}")
    return EXIT_OK


# -- transient ----------------------------------------------------------------------------------------------------
#: columns of ``transient.csv`` (SI units)
TRANSIENT_COLUMNS = (
    "time_s", "speed_m_s", "mu", "mu_contact", "mu_fluid", "solid_load_ratio", "contact_area_ratio", "min_gap_m",
)
_TRANSIENT_SOURCE = {
    "time_s": "t", "speed_m_s": "speed", "mu": "mu", "mu_contact": "mu_contact", "mu_fluid": "mu_fluid",
    "solid_load_ratio": "solid_load_ratio", "contact_area_ratio": "contact_area_ratio", "min_gap_m": "min_gap",
}
DEFAULT_SNAPSHOTS = 8


def transient_rows(result) -> dict:
    """The time series of a TransientResult as the columns of TRANSIENT_COLUMNS (numpy, SI units)."""
    return {col: np.asarray(getattr(result, attr), dtype=float) for col, attr in _TRANSIENT_SOURCE.items()}


def resolve_transient(spec: str, kinematics: str | None, t_end: float | None):
    """(case, kinematics, t_end, preset or None, note) from a transient preset name (``ehl-jax presets`` lists them)
    or a case (preset name or TOML) plus ``--kinematics`` and ``--t-end``. Without ``--t-end`` the end is the
    preset's, or the natural end of the kinematics (:meth:`~ehl_jax.kinematics.Kinematics.natural_end`: two periods
    of a sinus, the end of the second ramp, back at rest); ``note`` says which (None when ``--t-end`` is given)."""
    from . import transient_presets as tp
    from .kinematics import parse_kinematics

    preset = tp.PRESETS.get(spec)
    if preset is not None:
        case = preset.load_case()
        kin = parse_kinematics(kinematics) if kinematics else preset.kinematics
    else:
        case = load_case(spec)
        if not kinematics:
            raise ParameterError("--kinematics", None, "", "a SPEC like 'sinus:amplitude=1,frequency=1' (needed "
                                 f"unless the case is a transient preset: {', '.join(tp.PRESETS)})")
        kin = parse_kinematics(kinematics)
    note = None
    if t_end is not None:
        te = t_end
    elif preset is not None and not kinematics:
        te, note = preset.t_end, f"t_end = {preset.t_end:g} s (the preset's)"
    else:
        natural = kin.natural_end()
        if natural is None:
            raise ParameterError("--t-end", None, "s", "a time > 0",
                                 f"{type(kin).__name__} kinematics have no natural end; give --t-end")
        te, why = natural
        note = f"t_end = {te:g} s: {why} (--t-end not given)"
    if not (math.isfinite(float(te)) and float(te) > 0):
        raise ParameterError("--t-end", te, "s", "a finite time > 0")
    return case, kin, float(te), preset, note


def compute_transient(case, kin, t_end, numerics, say: Progress, method: str = "cn", dt_scale: float = 1.0,
                      snapshots=None, window=None, progress: bool = True):
    """Run one transient (tables first); ConvergenceError on failure or non-finite output."""
    from .solvers.transient import transient

    prepare_tables(case, say)
    lo, hi = window or (0.0, t_end)
    snaps = np.linspace(lo, hi, DEFAULT_SNAPSHOTS) if snapshots is None else np.asarray(snapshots, dtype=float)
    from ._compile_clock import Stopwatch

    say(f"transient of {case.name!r}: {kin.describe()}, t_end = {t_end:g} s, {numerics.n_cells} cells, method "
        f"{method} (a process's first run builds the XLA programs first: tens of seconds on a cold cache) ...")
    with Stopwatch("transient", live=False) as sw:  # its progress bar follows the simulated time
        r = transient(case, kin, t_end, numerics=numerics, method=method, dt_scale=dt_scale, snapshots=snaps,
                      progress=progress)
    for col, v in transient_rows(r).items():
        if not np.all(np.isfinite(v)):
            k = int(np.flatnonzero(~np.isfinite(v))[0])
            raise ConvergenceError(f"non-finite {col} at t = {r.t[k]:.6g} s (case {case.name!r})", time=float(r.t[k]))
    err = r.error_estimate
    say(f"  {sw.split()}; {r.steps} steps, {r.newton_iterations} Newton iterations"
        + (f", estimated time error of mu {100 * err['mu_rel']:.2g} % of max|mu|" if err else ""))
    return r


#: acceleration of the quasi-steady overlay run, per m/s of v_max (m/s²): a run 0 → v_max in 10⁴ s
QUASI_STEADY_ACCELERATION = 1e-4


class QuasiSteadyCurve:
    """The accelerating half of a very slow accelerate run (a = QUASI_STEADY_ACCELERATION·v_max) as a stand-in for
    the steady Stribeck curve where the steady solver does not converge (``speed``, ``mu``, ``min_gap``, ``label``)."""

    def __init__(self, result, acceleration):
        k = int(np.argmax(np.abs(np.asarray(result.speed))))
        keep = slice(1, k + 1)
        self.speed = np.asarray(result.speed, dtype=float)[keep]
        self.mu = np.asarray(result.mu, dtype=float)[keep]
        self.min_gap = np.asarray(result.min_gap, dtype=float)[keep]
        self.acceleration = float(acceleration)
        self.label = f"quasi-steady (a = {acceleration:.2g} m/s$^2$)"


def quasi_steady_curve(case, kin, numerics, say: Progress):
    """:class:`QuasiSteadyCurve` for an accelerate–decelerate run ``kin`` (same v_max, hence the same fixed grid)."""
    from .kinematics import AccelDecel
    from .solvers.transient import transient

    vmax = abs(float(np.asarray(kin.v_max)))
    a = QUASI_STEADY_ACCELERATION * vmax
    say(f"quasi-steady curve for the overlay: accelerate to {vmax:g} m/s at a = {a:.2g} m/s^2 ...")
    r = transient(case, AccelDecel(a, vmax), vmax / a, numerics=numerics, error_check=False, progress=False)
    return QuasiSteadyCurve(r, a)


def _steady_overlay(case, kin, numerics, say: Progress, mode: str = "steady"):
    """Steady Stribeck curve over the speed range of an accelerate–decelerate run; where the steady solver fails
    (or ``mode`` is "quasi-steady") a quasi-steady run (:func:`quasi_steady_curve`); None if that fails too."""
    if mode == "steady":
        vmax = abs(float(np.asarray(kin.v_max)))
        speeds = np.geomspace(vmax * 1e-5, vmax, 26)
        say(f"steady Stribeck curve for the overlay: {speeds.size} speeds {speeds[0]:.3g} ... {speeds[-1]:.3g} m/s ...")
        try:
            return _solve_stribeck(case, speeds, numerics)
        except ConvergenceError as e:
            say(f"warning: steady overlay failed ({_one_line(e)}); using a quasi-steady run instead")
    try:
        return quasi_steady_curve(case, kin, numerics, say)
    except ConvergenceError as e:
        say(f"warning: steady overlay skipped ({_one_line(e)})")
        return None


def write_transient_outputs(out: Path, case, result, say: Progress, window=None, steady=None,
                            prefix: str = "transient") -> list[str]:
    """Write ``<prefix>.csv``, ``fields.npz`` (``fields_<prefix>.npz`` unless the prefix is 'transient'),
    ``<prefix>.png`` and, with ``steady``, ``<prefix>_stribeck.png``; returns the file names written."""
    from .plotting import plot_transient, plot_transient_stribeck

    csv, png = f"{prefix}.csv", f"{prefix}.png"
    npz = "fields.npz" if prefix == "transient" else f"fields_{prefix}.npz"
    io.write_csv(out / csv, TRANSIENT_COLUMNS, transient_rows(result))
    snap = result.snapshots
    arrays = {k: np.asarray(v, dtype=float) for k, v in snap.items()}
    arrays["snapshot_t"] = arrays.pop("t")
    arrays.update(t=np.asarray(result.t), speed=np.asarray(result.speed), iterations=np.asarray(result.iterations))
    with io.atomic_path(out / npz) as tmp, open(tmp, "wb") as fh:
        np.savez(fh, **arrays)
    title = f"case {case.name!r}: {result.kinematics.describe()}"
    plot_transient([(case.name, result)], out / png, window=window, title=title)
    files = [csv, npz, png]
    if steady is not None:
        plot_transient_stribeck([(case.name, result)], out / f"{prefix}_stribeck.png", steady=steady, title=title)
        files.append(f"{prefix}_stribeck.png")
    say(f"wrote {', '.join(str(out / f) for f in files)}")
    return files


def transient_record(result, t_end, method, dt_scale) -> dict:
    """The run summary for case.json."""
    return {"transient": {
        "kinematics": result.kinematics.describe(), "t_end_s": t_end, "method": method, "dt_scale": dt_scale,
        "steps": result.steps, "newton_iterations": result.newton_iterations, "repaired_steps": result.repaired_steps,
        "error_estimate": result.error_estimate, "length_scale_m": result.ell, "wall_time_s": result.wall_time,
        "snapshot_times_s": np.asarray(result.snapshots["t"]).tolist(),
    }}


def _configure_transient(p: argparse.ArgumentParser) -> None:
    p.add_argument("case", metavar="PRESET|CASE.toml",
                   help="a transient preset (fig7-ramp-2ms, fig9-sinus-1um, ...; see 'ehl-jax presets'), a case "
                        "preset or a TOML file (then --kinematics and --t-end are needed)")
    p.add_argument("--out", required=True, metavar="DIR", help="output directory (created if needed)")
    p.add_argument("--kinematics", default=None, metavar="SPEC",
                   help="v(t): sinus:amplitude=1,frequency=1 | multiramp:v_max=1,t0=0.1,t1=2.1,t2=2.1,t3=12.1 | "
                        "acceldecel:acceleration=0.1,v_max=1 | constant:speed=0.1 | piecewise:times=0;1,speeds=0;1")
    p.add_argument("--t-end", type=float, default=None, metavar="T", help="end time in s")
    p.add_argument("--method", default="cn", choices=("cn", "euler", "bdf2"),
                   help="time discretisation: cn (Crank-Nicolson, default), euler (implicit), bdf2")
    p.add_argument("--dt-scale", type=float, default=1.0, metavar="S",
                   help="accuracy knob: scales every time step (default 1; 0.5 halves them)")
    p.add_argument("--cells", type=int, default=None, metavar="N",
                   help=f"grid cells (at least {MIN_CELLS}; default {_numerics(None).n_cells})")


def cmd_transient(args: argparse.Namespace) -> int:
    say = Progress(args.quiet)
    _check_cells(args.cells)
    if not (math.isfinite(args.dt_scale) and args.dt_scale > 0):
        raise ParameterError("--dt-scale", args.dt_scale, "", "a finite number > 0")
    case, kin, t_end, preset, note = resolve_transient(args.case, args.kinematics, args.t_end)
    if note:
        say(note)
    out = _out_dir(args.out)
    num = _numerics(args.cells)
    window = preset.window if (preset is not None and args.t_end is None and not args.kinematics) else None
    result = compute_transient(case, kin, t_end, num, say, method=args.method, dt_scale=args.dt_scale,
                               window=window, progress=not args.quiet)
    from .kinematics import AccelDecel

    mode = preset.overlay if (preset is not None and kin is preset.kinematics) else "steady"
    steady = _steady_overlay(case, kin, num, say, mode) if isinstance(kin, AccelDecel) else None
    _start_outputs(out)
    files = write_transient_outputs(out, case, result, say, window=window, steady=steady)
    extra = transient_record(result, t_end, args.method, args.dt_scale)
    if preset is not None:
        extra["transient"]["preset"] = args.case
    io.write_case_json(out / "case.json", case, command=args.argv, numerics=num, files=[*files, "case.json"],
                       extra=extra)
    say(f"wrote {out / 'case.json'}")
    return EXIT_OK


#: subcommand name → Command. Add ``transient`` and ``fit`` here.
COMMANDS: dict[str, Command] = {
    "presets": Command("list the named parameter sets (name: description)", _configure_presets, cmd_presets),
    "tables": Command("contact law and flow/friction factors against gap/h_rms (CSV + PNG)", _configure_tables,
                      cmd_tables),
    "stribeck": Command("steady friction against sliding speed, optionally for several cases (CSV + PNG)",
                        _configure_stribeck, cmd_stribeck),
    "transient": Command("friction, contact and film against time for sliding kinematics v(t) (CSV + NPZ + PNG)",
                         _configure_transient, cmd_transient),
}


# -- psd ------------------------------------------------------------------------------------------------------------
def _configure_psd(p: argparse.ArgumentParser) -> None:
    p.add_argument("files", nargs="+", metavar="FILE",
                   help="topography file(s) of one surface (stitched if several), or a psd.csv (q [rad/m], C [m^4])")
    p.add_argument("--out", required=True, metavar="DIR", help="output directory (created if needed)")
    p.add_argument("--unit", default=None, help="height/length unit when the file gives none (m, mm, um, nm)")
    p.add_argument("--size", default=None, metavar="LX[,LY]",
                   help="physical size in --unit when the file gives none")
    p.add_argument("--extend-q1", type=float, default=None, metavar="Q1",
                   help="extend the spectrum with a self-affine tail up to Q1 rad/m")
    p.add_argument("--hurst", type=float, default=None, help="Hurst exponent of that tail (default: top-decade fit)")


def cmd_psd(args: argparse.Namespace) -> int:
    import json
    import warnings

    from .plotting import plot_psd
    from .roughness import ResolutionWarning, fit_self_affine, from_topography, load_psd_csv
    from .roughness.measured import resolution_note
    from .roughness.spectrum import write_psd_csv

    say = Progress(args.quiet)
    out = _out_dir(args.out)
    opts = {}
    if args.unit is not None:
        opts["unit"] = args.unit
    if args.size is not None:
        try:
            opts["physical_sizes"] = tuple(float(x) for x in args.size.split(","))
        except ValueError:
            raise ParameterError("--size", args.size, args.unit or "", "LX or LX,LY (numbers)") from None
    files = [Path(f) for f in args.files]
    if len(files) == 1 and files[0].suffix.lower() == ".csv":
        psd = load_psd_csv(files[0])
    else:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", ResolutionWarning)
            psd = from_topography(files if len(files) > 1 else files[0], **opts)
        say(resolution_note(psd))
    if args.extend_q1 is not None:
        psd = psd.extend(args.extend_q1, hurst=args.hurst)
    fit = fit_self_affine(psd)
    out.mkdir(parents=True, exist_ok=True)
    (out / "psd.json").unlink(missing_ok=True)
    write_psd_csv(out / "psd.csv", psd)
    plot_psd(psd, out / "psd.png", fit=fit, title=", ".join(f.name for f in files))
    record = dict(command=args.argv, files=[str(f) for f in files], h_rms_m=psd.h_rms, rms_slope=psd.rms_slope,
                  q_min=psd.q_min, q_max=psd.q_max, self_affine=fit.case_fields(), stderr=fit.stderr,
                  residual_rms=fit.residual_rms, roll_off=fit.roll_off)
    with io.atomic_path(out / "psd.json") as tmp:
        Path(tmp).write_text(json.dumps(record, indent=2))
    print(fit.summary())
    say(f"wrote {out / 'psd.csv'}, {out / 'psd.png'}, {out / 'psd.json'}")
    return EXIT_OK


COMMANDS["psd"] = Command("power spectrum of measured topography file(s), with a self-affine fit (CSV + PNG + JSON)",
                          _configure_psd, cmd_psd)


# -- sweep ----------------------------------------------------------------------------------------------------------
def _configure_sweep(p: argparse.ArgumentParser) -> None:
    p.add_argument("spec", metavar="SPEC.toml", help="the sweep: base case, [grid] or cases, [task] (see "
                   "ehl_jax.sweeps.spec)")
    p.add_argument("--out", required=True, metavar="STORE.zarr", help="Zarr store written chunk by chunk")
    p.add_argument("--scheduler", default=None, metavar="ADDRESS", help="a Dask scheduler (tcp://host:8786)")
    p.add_argument("--resume", action="store_true", help="continue an interrupted sweep in STORE.zarr")
    p.add_argument("--overwrite", action="store_true", help="replace an existing STORE.zarr")


def cmd_sweep(args: argparse.Namespace) -> int:
    from .sweeps import FAILED, sweep
    from .sweeps.spec import read_spec

    say = Progress(args.quiet)
    spec = read_spec(args.spec)
    ds = sweep(spec.base, grid=spec.grid, cases=spec.cases, task=spec.task, store=args.out, resume=args.resume,
               overwrite=args.overwrite, batch=spec.batch, chunk=spec.chunk, scheduler=args.scheduler, progress=not args.quiet)
    failed = int((ds.status.values == FAILED).sum())
    say(f"wrote {args.out}: {ds.sizes['case']} cases, {failed} failed"
        + (f" (first: case {int(np.argmax(ds.status.values == FAILED))}: "
           f"{ds.error.values[np.argmax(ds.status.values == FAILED)]})" if failed else ""))
    return EXIT_OK


def _configure_sweep_plot(p: argparse.ArgumentParser) -> None:
    p.add_argument("store", metavar="STORE.zarr")
    p.add_argument("--x", default=None, help="swept parameter on the x axis (default: the first)")
    p.add_argument("--y", default=None, help="swept parameter on the y axis (default: the second)")
    p.add_argument("--speed", type=float, default=1.0, help="speed (m/s) of the min-gap map (default 1)")
    p.add_argument("--out", default=None, metavar="PNG", help="figure path (default: STORE.zarr/../sweep.png)")


def cmd_sweep_plot(args: argparse.Namespace) -> int:
    from .plotting import plot_sweep_map
    from .sweeps import open_sweep

    say = Progress(args.quiet)
    ds = open_sweep(args.store)
    out = Path(args.out) if args.out else Path(args.store).with_suffix(".png")
    plot_sweep_map(ds, out, x=args.x, y=args.y, speed=args.speed)
    say(f"wrote {out}")
    return EXIT_OK


COMMANDS["sweep"] = Command("one task (Stribeck curve, transient) over a parameter grid, to a Zarr store",
                            _configure_sweep, cmd_sweep)
COMMANDS["sweep-plot"] = Command("maps of boundary mu, peak mu and min gap against two swept parameters (PNG)",
                                 _configure_sweep_plot, cmd_sweep_plot)


# -- fit (implemented in ehl_jax.fitting.command) ------------------------------------------------------------------
def _configure_fit(p: argparse.ArgumentParser) -> None:
    from .fitting.command import configure

    configure(p)


def cmd_fit(args: argparse.Namespace) -> int:
    from .fitting.command import run

    return run(args)


COMMANDS["fit"] = Command("fit case parameters (e.g. tau_contact, h_rms) to rig data (fit.json + fit.png)",
                          _configure_fit, cmd_fit)


# -- design (implemented in ehl_jax.fitting.design_command) --------------------------------------------------------
def _configure_design(p: argparse.ArgumentParser) -> None:
    from .fitting.design_command import configure

    configure(p)


def cmd_design(args: argparse.Namespace) -> int:
    from .fitting.design_command import run

    return run(args)


COMMANDS["design"] = Command("gradient-based design of case fields under constraints from a TOML spec "
                             "(design.json + design.png)", _configure_design, cmd_design)


def build_parser(prog: str = PROG) -> argparse.ArgumentParser:
    from . import __version__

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


def main(argv: Sequence[str] | None = None) -> int:
    """Run the command line with ``argv`` (default ``sys.argv[1:]``); returns the exit status."""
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


if __name__ == "__main__":
    sys.exit(main())
