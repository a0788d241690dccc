"""Shared pieces of the command line: messages, exit codes, argument parsing, case loading, output folders."""

from __future__ import annotations

import argparse
import sys
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

from ..errors import ConvergenceError, EhlError, InputFileError, ParameterError

PROG = "ehl-jax"
DEFAULT_SPEEDS = "1e-7:10:60"
MIN_CELLS = 10

EXIT_OK, EXIT_OS, EXIT_INPUT, EXIT_CONVERGENCE, EXIT_INTERRUPT = 0, 1, 2, 3, 130


def preload_plotting() -> None:
    """Import the plotting module (matplotlib: ~0.5 s of Python) in a background thread while the command loads
    and runs its XLA programs (C++, without the GIL): on two cores the import is off the critical path. The
    command's own ``from ..plotting import ...`` waits for it (the import lock)."""
    import importlib
    import threading

    threading.Thread(target=importlib.import_module, args=("ehl_jax.plotting",), name="ehl_jax-import-plotting",
                     daemon=True).start()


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
    from ..case import Case
    from ..presets import PRESETS

    if spec not in PRESETS and not spec.endswith(".toml") and not Path(spec).exists():
        raise InputFileError(
            f"unknown case {spec!r}: not a preset ({', '.join(PRESETS)}) and not a file; "
            "give a preset name (see 'ehl-jax presets') or a path to a .toml case file"
        )
    import warnings

    from ..roughness import ResolutionWarning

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
    from ..line_contact.grid import Numerics

    return Numerics() if cells is None else Numerics(n_cells=int(cells))


def _start_outputs(out: Path) -> None:
    """Create ``out`` and remove an old ``case.json`` (the completion marker) before new files are written."""
    out.mkdir(parents=True, exist_ok=True)
    (out / "case.json").unlink(missing_ok=True)


# -- computations shared with the demo ----------------------------------------------------------------------------
def _build_tables(case):
    """Build (or load from the disk cache) the tables of the case's spectral shape; a CaseTables."""
    from ..tabulate import tables

    return tables(case)


def prepare_tables(case, say: Progress):
    """Tables of ``case`` with a progress message (built in N s, or loaded from the cache)."""
    from ..tabulate import LAST_BUILD_SECONDS  # tells a fresh build from a cache hit

    t0 = time.perf_counter()
    before = dict(LAST_BUILD_SECONDS)
    say(f"tables for case {case.name!r} (h_rms = {float(case.h_rms):.3g} m) ...")
    ct = _build_tables(case)
    how = "built" if LAST_BUILD_SECONDS != before else "ready (cached)"
    say(f"  tables {how} in {time.perf_counter() - t0:.1f} s")
    return ct
