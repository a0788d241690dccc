"""Output files of the command line and the demo: CSV tables, ``case.json``, all written atomically.

Every file is first written to a hidden temporary file in the target directory and then moved into place with
:func:`os.replace`, so a crash (or a failed solve) never leaves a partial file under the final name. The
``case.json`` manifest is written *last* by the command line (and an old one is removed before new data files are
written), so a directory with a ``case.json`` always holds a complete, consistent set of results.

Column sets are fixed (:data:`TABLE_COLUMNS`, :data:`STRIBECK_COLUMNS`); values are written with ``%.10g``.
PSD input files are read by :func:`ehl_jax.roughness.load_psd_csv` (re-exported here as :func:`read_psd_csv`).
"""

from __future__ import annotations

import contextlib
import dataclasses
import datetime as _dt
import functools
import json
import math
import os
import tempfile
from collections.abc import Mapping, Sequence
from pathlib import Path

import numpy as np

from .roughness import load_psd_csv as read_psd_csv

__all__ = [
    "FLOAT_FORMAT",
    "STRIBECK_COLUMNS",
    "TABLE_COLUMNS",
    "atomic_path",
    "atomic_write_text",
    "numerics_dict",
    "read_csv",
    "read_psd_csv",
    "safe_name",
    "stribeck_rows",
    "table_rows",
    "write_case_json",
    "write_csv",
]

FLOAT_FORMAT = "%.10g"

#: columns of ``tables.csv``: ū/h_rms, contact pressure (Pa), A/A0 and the five factors (dimensionless)
TABLE_COLUMNS = (
    "gap_over_hrms", "p_cont_Pa", "contact_area_ratio", "phi_p", "phi_s", "phi_f", "phi_fs", "phi_fp",
)
#: columns of ``stribeck*.csv`` (SI units)
STRIBECK_COLUMNS = (
    "speed_m_s", "mu", "mu_contact", "mu_fluid", "solid_load_ratio", "contact_area_ratio", "min_gap_m",
    "central_gap_m",
)
#: StribeckResult attribute of each Stribeck column
_STRIBECK_SOURCE = {
    "speed_m_s": "speed", "mu": "mu", "mu_contact": "mu_contact", "mu_fluid": "mu_fluid",
    "solid_load_ratio": "solid_load_ratio", "contact_area_ratio": "contact_area_ratio", "min_gap_m": "min_gap",
    "central_gap_m": "central_gap",
}
#: CaseTables method of each table column (after gap_over_hrms)
_TABLE_SOURCE = {
    "p_cont_Pa": "p_cont", "contact_area_ratio": "contact_area_ratio", "phi_p": "phi_p", "phi_s": "phi_s",
    "phi_f": "phi_f", "phi_fs": "phi_fs", "phi_fp": "phi_fp",
}


# -- atomic writes ------------------------------------------------------------------------------------------------
@contextlib.contextmanager
def atomic_path(path: str | Path):
    """Context manager yielding a temporary path next to ``path``, moved onto ``path`` only on success.

    The directory is created if needed; on any error the temporary file is removed and ``path`` is untouched.
    For writers that take a file name (e.g. ``matplotlib``'s ``savefig``)::

        with atomic_path("out/fig.png") as tmp:
            fig.savefig(tmp, format="png")
    """
    p = Path(path)
    p.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=p.parent, prefix=f".{p.name}.", suffix=".tmp")
    os.close(fd)
    try:
        yield Path(tmp)
        os.chmod(tmp, 0o666 & ~_umask())  # mkstemp makes 0600 files; give the usual permissions
        os.replace(tmp, p)
    except BaseException:
        try:
            os.unlink(tmp)
        except FileNotFoundError:
            pass
        raise


def _umask() -> int:
    mask = os.umask(0o022)
    os.umask(mask)
    return mask


def atomic_write_text(path: str | Path, text: str) -> Path:
    """Write ``text`` (UTF-8) to ``path`` atomically (temporary file, fsync, :func:`os.replace`)."""
    with atomic_path(path) as tmp, open(tmp, "w", encoding="utf-8", newline="") as fh:
        fh.write(text)
        fh.flush()
        os.fsync(fh.fileno())
    return Path(path)


# -- CSV ----------------------------------------------------------------------------------------------------------
def write_csv(path: str | Path, columns: Sequence[str], data: Mapping[str, object]) -> Path:
    """Write a CSV with exactly ``columns`` as the header line, then one row per entry, ``%.10g`` each.

    ``data`` maps every column name to a 1-D array; all must have the same length. Extra keys are an error (so a
    misspelt column cannot silently drop out).
    """
    columns = tuple(columns)
    missing = [c for c in columns if c not in data]
    extra = [k for k in data if k not in columns]
    if missing or extra:
        raise ValueError(f"write_csv({Path(path).name}): missing columns {missing}, unexpected columns {extra}")
    cols = [np.atleast_1d(np.asarray(data[c], dtype=float)) + 0.0 for c in columns]  # + 0.0: no "-0" in the file
    for c, a in zip(columns, cols):
        if a.ndim != 1:
            raise ValueError(f"write_csv({Path(path).name}): column {c!r} is not 1-D (shape {a.shape})")
    n = {a.shape[0] for a in cols}
    if len(n) > 1:
        lens = {c: a.shape[0] for c, a in zip(columns, cols)}
        raise ValueError(f"write_csv({Path(path).name}): columns have different lengths {lens}")
    lines = [",".join(columns)]
    for row in zip(*cols):
        lines.append(",".join(FLOAT_FORMAT % v for v in row))
    return atomic_write_text(path, "\n".join(lines) + "\n")


def read_csv(path: str | Path) -> tuple[list[str], np.ndarray]:
    """Read a CSV written by :func:`write_csv`: (header, 2-D float array of shape (rows, columns))."""
    path = Path(path)
    with path.open(encoding="utf-8") as fh:
        header = fh.readline().rstrip("\n").split(",")
        rows = [[float(v) for v in line.split(",")] for line in fh if line.strip()]
    return header, np.array(rows, dtype=float).reshape(len(rows), len(header))


# -- rows of the output tables ------------------------------------------------------------------------------------
def table_rows(case, points: int = 200, lo: float = 0.05, hi: float = 20.0, case_tables=None) -> dict:
    """The contact law and factors of ``case`` on a log grid of ū/h_rms in [lo, hi] (columns of TABLE_COLUMNS).

    Builds (or loads from the disk cache) the case's tables unless ``case_tables`` (a CaseTables) is given.
    """
    import jax
    import jax.numpy as jnp

    from .tabulate import tables

    if int(points) != points or points < 2:
        from .errors import ParameterError

        raise ParameterError("points", points, "", "an integer >= 2")
    if not (0 < lo < hi and math.isfinite(hi)):
        from .errors import ParameterError

        raise ParameterError("gap range", f"{lo}:{hi}", "h_rms", "0 < LO < HI")
    ct = case_tables if case_tables is not None else tables(case)
    s = np.geomspace(lo, hi, int(points))
    gap = jnp.asarray(s * float(case.h_rms))
    # one compiled program for all columns (column by column, eager evaluation compiles ~50 small kernels); the
    # case name is a static field, so it is blanked to share that program across cases of one spectral shape
    anon = type(ct)(ct.tab, ct.case.replace(name=""))
    cols = jax.device_get(_table_columns()(anon, gap))
    rows = {"gap_over_hrms": s}
    rows.update({col: np.asarray(cols[col], dtype=float) for col in _TABLE_SOURCE})
    return rows


@functools.cache
def _table_columns():
    import jax

    def columns(ct, gap):
        fac = ct.factors(gap)  # the five factors in one evaluation
        return {col: fac[meth] if meth in fac else getattr(ct, meth)(gap) for col, meth in _TABLE_SOURCE.items()}

    return jax.jit(columns)


def stribeck_rows(result) -> dict:
    """The per-speed scalars of a StribeckResult as the columns of STRIBECK_COLUMNS (numpy, SI units)."""
    return {col: np.asarray(getattr(result, attr), dtype=float) for col, attr in _STRIBECK_SOURCE.items()}


def safe_name(name: str) -> str:
    """A file-name-safe version of a case name (letters, digits, '.', '_', '-'; others become '_')."""
    out = "".join(ch if (ch.isascii() and (ch.isalnum() or ch in "._-")) else "_" for ch in str(name))
    out = out.lstrip(".")
    return out or "case"


# -- case.json ----------------------------------------------------------------------------------------------------
def numerics_dict(numerics) -> dict | None:
    """The fields of a :class:`~ehl_jax.Numerics` (or any dataclass) as a plain dict; None passes through."""
    if numerics is None:
        return None
    if dataclasses.is_dataclass(numerics):
        return {f.name: _plain(getattr(numerics, f.name)) for f in dataclasses.fields(numerics)}
    if isinstance(numerics, Mapping):
        return {str(k): _plain(v) for k, v in numerics.items()}
    raise TypeError(f"numerics must be a Numerics, a dataclass or a mapping, not {type(numerics).__name__}")


def _plain(v):
    """JSON-safe plain value (numpy/JAX scalars and arrays to Python; non-finite floats to strings)."""
    if isinstance(v, Mapping):
        return {str(k): _plain(x) for k, x in v.items()}
    if isinstance(v, (list, tuple)):
        return [_plain(x) for x in v]
    if isinstance(v, (str, bool)) or v is None:
        return v
    if isinstance(v, Path):
        return str(v)
    try:
        a = np.asarray(v)
    except Exception:  # noqa: BLE001 - anything else is recorded as its text
        return str(v)
    if a.dtype.kind in "biuf":
        if a.ndim == 0:
            x = a.item()
            if isinstance(x, float) and not math.isfinite(x):
                return str(x)
            return x
        return [_plain(x) for x in a.tolist()]
    return str(v)


def write_case_json(
    path: str | Path,
    case,
    *,
    command: Sequence[str] | str | None = None,
    numerics=None,
    compare: Sequence | None = None,
    files: Sequence[str] | None = None,
    extra: Mapping | None = None,
) -> Path:
    """Write ``case.json``: every parameter of ``case`` (``Case.to_dict()``), the ehl_jax version, the command,
    the numerics settings (if given), the compared cases (if any), the files written and a UTC timestamp."""
    from . import __version__

    doc = {
        "ehl_jax_version": __version__,
        "timestamp": _dt.datetime.now(_dt.UTC).isoformat(timespec="seconds"),
        "command": command if isinstance(command, str) or command is None else list(command),
        "case": _plain(case.to_dict()),
    }
    if compare:
        doc["compare"] = [_plain(c.to_dict()) for c in compare]
    if numerics is not None:
        doc["numerics"] = numerics_dict(numerics)
    if files is not None:
        doc["files"] = [str(f) for f in files]
    if extra:
        doc.update(_plain(dict(extra)))
    return atomic_write_text(path, json.dumps(doc, indent=2, ensure_ascii=False) + "\n")


def parse_speeds(spec: str, name: str = "--speeds") -> np.ndarray:
    """``LO:HI:N`` → N log-spaced speeds from LO to HI (m/s). Needs 0 < LO < HI (finite) and an integer N ≥ 2."""
    from .errors import ParameterError

    valid = "LO:HI:N with 0 < LO < HI in m/s and an integer N >= 2 (log spaced), e.g. 1e-7:10:60"

    def bad(hint: str):
        return ParameterError(name, spec, "", valid, hint)

    parts = str(spec).split(":")
    if len(parts) != 3:
        raise bad(f"expected three ':'-separated fields, got {len(parts)}")
    try:
        lo, hi = float(parts[0]), float(parts[1])
    except ValueError:
        raise bad("LO and HI must be numbers") from None
    try:
        n = int(parts[2])
    except ValueError:
        raise bad("N must be an integer") from None
    if not (math.isfinite(lo) and math.isfinite(hi)):
        raise bad("LO and HI must be finite")
    if lo <= 0 or hi <= 0:
        raise bad("log spacing needs positive speeds")
    if lo >= hi:
        raise bad("LO must be smaller than HI")
    if n < 2:
        raise bad("N must be at least 2")
    return np.geomspace(lo, hi, n)
