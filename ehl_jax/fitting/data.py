"""Rig data: measured friction curves read from CSV files with units in the header.

File format (comma-, semicolon- or tab-separated; ``#`` starts a comment line, blank lines are skipped)::

    # any comment: rig, specimen, date ...
    speed [mm/s], mu [-]
    0.01, 0.142
    0.1,  0.139
    ...

The first non-comment line is the header: one ``name [unit]`` per column. Recognised columns (case-insensitive;
synonyms in brackets):

* ``time`` (t) — s, ms, us/µs, min, h;
* ``speed`` (velocity, v, sliding speed) — m/s, mm/s, um/s/µm/s, cm/s, m/min, km/h;
* ``mu`` (friction coefficient, cof, coefficient of friction) — ``-``, ``1`` or empty (dimensionless), ``%``;
* ``friction force`` (ff, f_f, tangential force) and ``normal force`` (fn, f_n, load) — N, mN, kN (μ = F_f/F_n);
* optional ``sigma`` (mu_err, mu error, uncertainty) — the standard uncertainty of μ, same units as μ;
* any other column is kept in :attr:`RigData.extra` (its unit is not checked).

A file with a ``time`` column is a **time series** (:class:`TimeSeriesData`: time must increase strictly; speed
may change sign); otherwise it is a **Stribeck table** (:class:`StribeckData`: speeds > 0, any order, sorted on
load). Friction comes from ``mu`` or from ``friction force`` and ``normal force`` together. Every value must be a
finite number. Everything is converted to SI (m/s, s, N, dimensionless μ).

Errors (:class:`~ehl_jax.InputFileError`) name the file, the line and the column, e.g.
``rig.csv: line 7, column 2 ('mu [-]'): 'n/a' is not a number``.
"""

from __future__ import annotations

import csv
import io as _io
import math
import re
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..errors import InputFileError

__all__ = ["COLUMNS", "UNITS", "RigData", "StribeckData", "TimeSeriesData", "load_rig_data", "parse_rig_csv"]

#: unit tables: quantity → {unit spelling (lower case): factor to SI}
UNITS: dict[str, dict[str, float]] = {
    "time": {"s": 1.0, "sec": 1.0, "ms": 1e-3, "us": 1e-6, "µs": 1e-6, "μs": 1e-6, "min": 60.0, "h": 3600.0},
    "speed": {"m/s": 1.0, "mm/s": 1e-3, "um/s": 1e-6, "µm/s": 1e-6, "μm/s": 1e-6, "cm/s": 1e-2, "m/min": 1.0 / 60.0,
              "mm/min": 1e-3 / 60.0, "km/h": 1.0 / 3.6, "nm/s": 1e-9},
    "force": {"n": 1.0, "mn": 1e-3, "kn": 1e3},
    "dimensionless": {"-": 1.0, "1": 1.0, "": 1.0, "%": 1e-2},
}
#: column role → (quantity, accepted names)
COLUMNS: dict[str, tuple[str, tuple[str, ...]]] = {
    "time": ("time", ("time", "t")),
    "speed": ("speed", ("speed", "velocity", "v", "sliding speed", "sliding velocity")),
    "mu": ("dimensionless", ("mu", "μ", "friction coefficient", "cof", "coefficient of friction", "friction")),
    "friction_force": ("force", ("friction force", "ff", "f_f", "tangential force", "ft", "f_t")),
    "normal_force": ("force", ("normal force", "fn", "f_n", "load", "normal load")),
    "sigma": ("dimensionless", ("sigma", "mu_err", "mu error", "mu_sigma", "uncertainty", "sigma_mu")),
}
_HEADER_RE = re.compile(r"^\s*(?P<name>[^\[\]]*?)\s*(?:\[(?P<unit>[^\[\]]*)\])?\s*$")


def _unit_key(u: str) -> str:
    return u.strip().lower().replace(" ", "")


def _role_of(name: str) -> str | None:
    n = " ".join(name.strip().lower().split())
    for role, (_, names) in COLUMNS.items():
        if n in names or n.replace("_", " ") in names:
            return role
    return None


@dataclass
class RigData:
    """Measured friction in SI units. ``mu`` (dimensionless) at ``speed`` (m/s); ``sigma``: the standard
    uncertainty of each μ (None: unknown — the fit then uses relative residuals, see :func:`ehl_jax.fit`);
    ``weight``: the weight of the whole data set in a joint fit; ``source``: where it came from."""

    speed: np.ndarray
    mu: np.ndarray
    sigma: np.ndarray | None = None
    weight: float = 1.0
    name: str = "data"
    source: str = ""
    extra: dict = field(default_factory=dict)
    units: dict = field(default_factory=dict)  # column → unit as written in the file

    kind = "rig"

    def __post_init__(self):
        self.speed = np.asarray(self.speed, dtype=float).ravel()
        self.mu = np.asarray(self.mu, dtype=float).ravel()
        if self.sigma is not None:
            self.sigma = np.asarray(self.sigma, dtype=float).ravel()
        n = self.speed.size
        if self.mu.size != n or (self.sigma is not None and self.sigma.size != n):
            raise InputFileError(f"{self.name}: speed, mu (and sigma) must have the same length")
        if n == 0:
            raise InputFileError(f"{self.name}: no data rows")
        for k in ("speed", "mu") + (("sigma",) if self.sigma is not None else ()):
            a = getattr(self, k)
            if not np.all(np.isfinite(a)):
                i = int(np.flatnonzero(~np.isfinite(a))[0])
                raise InputFileError(f"{self.name}: {k}[{i}] = {a[i]} is not finite")
        if self.sigma is not None and np.any(self.sigma <= 0):
            i = int(np.flatnonzero(self.sigma <= 0)[0])
            raise InputFileError(f"{self.name}: sigma[{i}] = {self.sigma[i]} must be > 0")
        if not (math.isfinite(float(self.weight)) and float(self.weight) > 0):
            raise InputFileError(f"{self.name}: weight = {self.weight} must be a finite number > 0")

    def __len__(self) -> int:
        return int(self.mu.size)

    def with_weight(self, weight: float):
        import dataclasses

        return dataclasses.replace(self, weight=float(weight))


@dataclass
class StribeckData(RigData):
    """A Stribeck table: steady friction ``mu`` against sliding speed ``speed`` (> 0, m/s), sorted by speed."""

    kind = "stribeck"

    def __post_init__(self):
        super().__post_init__()
        if np.any(self.speed <= 0):
            i = int(np.flatnonzero(self.speed <= 0)[0])
            raise InputFileError(f"{self.name}: speed[{i}] = {self.speed[i]} m/s; a Stribeck table needs speeds > 0")
        order = np.argsort(self.speed, kind="stable")
        self.speed, self.mu = self.speed[order], self.mu[order]
        if self.sigma is not None:
            self.sigma = self.sigma[order]
        self.extra = {k: np.asarray(v)[order] for k, v in self.extra.items()}


@dataclass
class TimeSeriesData(RigData):
    """A time series: ``time`` (s, strictly increasing), the sliding ``speed`` v(t) (m/s) and ``mu``(t)."""

    time: np.ndarray = None

    kind = "timeseries"

    def __post_init__(self):
        super().__post_init__()
        if self.time is None:
            raise InputFileError(f"{self.name}: a time series needs a time column")
        self.time = np.asarray(self.time, dtype=float).ravel()
        if self.time.size != self.speed.size:
            raise InputFileError(f"{self.name}: time and speed must have the same length")
        if not np.all(np.isfinite(self.time)):
            raise InputFileError(f"{self.name}: time values must be finite")
        d = np.diff(self.time)
        if np.any(d <= 0):
            i = int(np.flatnonzero(d <= 0)[0]) + 1
            raise InputFileError(f"{self.name}: time[{i}] = {self.time[i]} s is not after time[{i - 1}] = "
                                 f"{self.time[i - 1]} s; time must increase strictly")

    kinematics_tolerance: float = 1e-3

    def kinematics(self):
        """The measured speed as a piecewise-linear :class:`ehl_jax.kinematics.Piecewise` v(t) from rest at t = 0
        (a point (0, 0) is prepended when the series starts later). The samples are thinned to the corners of the
        curve (Ramer–Douglas–Peucker, tolerance ``kinematics_tolerance``·max|v|), so a sampled ramp becomes its
        few corners and the transient solver's time grid is not forced onto every sample."""
        from ..kinematics import Piecewise

        t, v = self.time, self.speed
        if t[0] > 0:
            t, v = np.concatenate([[0.0], t]), np.concatenate([[0.0], v])
        keep = _rdp(t, v, self.kinematics_tolerance * max(float(np.max(np.abs(v))), 1e-300))
        return Piecewise(tuple(float(x) for x in t[keep]), tuple(float(x) for x in v[keep]))


def _rdp(t: np.ndarray, v: np.ndarray, tol: float) -> np.ndarray:
    """Indices of the points kept by Ramer–Douglas–Peucker simplification (vertical distance ≤ tol)."""
    keep = np.zeros(t.size, bool)
    keep[0] = keep[-1] = True
    stack = [(0, t.size - 1)]
    while stack:
        a, b = stack.pop()
        if b - a < 2:
            continue
        seg = v[a] + (v[b] - v[a]) * (t[a + 1 : b] - t[a]) / (t[b] - t[a])
        d = np.abs(v[a + 1 : b] - seg)
        k = int(np.argmax(d))
        if d[k] > tol:
            m = a + 1 + k
            keep[m] = True
            stack += [(a, m), (m, b)]
    return np.flatnonzero(keep)


# -- parsing --------------------------------------------------------------------------------------------------
def _sniff_delimiter(line: str) -> str:
    for d in (",", ";", "\t"):
        if d in line:
            return d
    return ","


def parse_rig_csv(text: str, source: str = "data", name: str | None = None, weight: float = 1.0) -> RigData:
    """Parse the text of a rig-data CSV (see the module docstring); ``source`` names it in error messages."""
    lines = text.splitlines()
    header_idx = None
    for i, line in enumerate(lines):
        s = line.strip().lstrip("\ufeff")
        if s and not s.startswith("#"):
            header_idx = i
            break
    if header_idx is None:
        raise InputFileError(f"{source}: no header line (expected e.g. 'speed [m/s], mu [-]')")
    delim = _sniff_delimiter(lines[header_idx])
    header = next(csv.reader([lines[header_idx].lstrip("\ufeff")], delimiter=delim, skipinitialspace=True))
    hline = header_idx + 1

    roles: dict[str, int] = {}
    factors: dict[str, float] = {}
    units: dict[str, str] = {}
    extra_cols: dict[int, str] = {}
    for j, raw in enumerate(header):
        col = j + 1
        m = _HEADER_RE.match(raw)
        if not m or not m.group("name"):
            raise InputFileError(f"{source}: line {hline}, column {col}: cannot read header entry {raw!r}; "
                                 "write 'name [unit]', e.g. 'speed [m/s]'")
        cname, unit = m.group("name"), m.group("unit")
        role = _role_of(cname)
        if role is None:
            extra_cols[j] = raw.strip()
            continue
        if role in roles:
            raise InputFileError(f"{source}: line {hline}, column {col} ({raw.strip()!r}): a second {role} column "
                                 f"(the first is column {roles[role] + 1})")
        qty = COLUMNS[role][0]
        table = UNITS[qty]
        if unit is None:
            if qty == "dimensionless":
                unit = "-"
            else:
                raise InputFileError(
                    f"{source}: line {hline}, column {col} ({raw.strip()!r}): no unit; write e.g. "
                    f"'{cname} [{next(iter(table))}]' (units: {', '.join(k for k in table if k)})")
        key = _unit_key(unit)
        if key not in table:
            raise InputFileError(
                f"{source}: line {hline}, column {col} ({raw.strip()!r}): unit {unit!r} is not a {qty} unit; "
                f"use one of: {', '.join(repr(k) for k in table if k) or '-'}")
        roles[role], factors[role], units[role] = j, table[key], unit

    if "speed" not in roles:
        raise InputFileError(f"{source}: line {hline}: no speed column; the header needs e.g. 'speed [m/s]' "
                             f"(found: {', '.join(h.strip() for h in header)})")
    has_mu = "mu" in roles
    has_forces = "friction_force" in roles and "normal_force" in roles
    if not has_mu and not has_forces:
        half = [r for r in ("friction_force", "normal_force") if r in roles]
        hint = f" (found {half[0].replace('_', ' ')} but not the other)" if half else ""
        raise InputFileError(f"{source}: line {hline}: no friction column; the header needs 'mu [-]' or both "
                             f"'friction force [N]' and 'normal force [N]'{hint}")

    ncol = len(header)
    data: dict[int, list[float]] = {j: [] for j in range(ncol)}
    line_no: list[int] = []
    for i in range(header_idx + 1, len(lines)):
        s = lines[i].strip()
        if not s or s.startswith("#"):
            continue
        row = next(csv.reader([lines[i]], delimiter=delim, skipinitialspace=True))
        if len(row) != ncol:
            raise InputFileError(f"{source}: line {i + 1}: {len(row)} fields, the header has {ncol}")
        for j, cell in enumerate(row):
            c = cell.strip()
            label = header[j].strip()
            if j in extra_cols:
                try:
                    data[j].append(float(c))
                except ValueError:
                    data[j].append(float("nan"))
                continue
            if c == "":
                raise InputFileError(f"{source}: line {i + 1}, column {j + 1} ({label!r}): empty value")
            try:
                x = float(c)
            except ValueError:
                raise InputFileError(f"{source}: line {i + 1}, column {j + 1} ({label!r}): {c!r} is not a number") \
                    from None
            if not math.isfinite(x):
                raise InputFileError(f"{source}: line {i + 1}, column {j + 1} ({label!r}): {c!r} is not finite "
                                     "(NaN/inf are not allowed; drop the row)")
            data[j].append(x)
        line_no.append(i + 1)
    if not line_no:
        raise InputFileError(f"{source}: no data rows after the header (line {hline})")

    def col(role):
        return np.asarray(data[roles[role]], dtype=float) * factors[role]

    speed = col("speed")
    if has_mu:
        mu = col("mu")
    else:
        ff, fn = col("friction_force"), col("normal_force")
        bad = np.flatnonzero(fn == 0)
        if bad.size:
            k = int(bad[0])
            raise InputFileError(f"{source}: line {line_no[k]}, column {roles['normal_force'] + 1} "
                                 f"({header[roles['normal_force']].strip()!r}): normal force 0; μ = F_f/F_n undefined")
        mu = ff / fn
    sigma = col("sigma") if "sigma" in roles else None
    if sigma is not None and np.any(sigma <= 0):
        k = int(np.flatnonzero(sigma <= 0)[0])
        raise InputFileError(f"{source}: line {line_no[k]}, column {roles['sigma'] + 1} "
                             f"({header[roles['sigma']].strip()!r}): uncertainty must be > 0")
    extra = {lbl: np.asarray(data[j]) for j, lbl in extra_cols.items()}
    name = name or Path(source).stem

    if "time" in roles:
        t = col("time")
        d = np.diff(t)
        if np.any(d <= 0):
            k = int(np.flatnonzero(d <= 0)[0]) + 1
            raise InputFileError(
                f"{source}: line {line_no[k]}, column {roles['time'] + 1} ({header[roles['time']].strip()!r}): "
                f"time {data[roles['time']][k]:g} is not after {data[roles['time']][k - 1]:g} on line "
                f"{line_no[k - 1]}; time must increase strictly")
        return TimeSeriesData(speed=speed, mu=mu, sigma=sigma, weight=weight, name=name, source=source, extra=extra,
                              units=units, time=t)
    bad = np.flatnonzero(speed <= 0)
    if bad.size:
        k = int(bad[0])
        raise InputFileError(
            f"{source}: line {line_no[k]}, column {roles['speed'] + 1} ({header[roles['speed']].strip()!r}): speed "
            f"{data[roles['speed']][k]:g} <= 0; a Stribeck table (no time column) needs speeds > 0")
    return StribeckData(speed=speed, mu=mu, sigma=sigma, weight=weight, name=name, source=source, extra=extra,
                        units=units)


def load_rig_data(path, name: str | None = None, weight: float = 1.0) -> RigData:
    """Read a rig-data CSV (Stribeck table or time series, units in the header; see the module docstring).

    Returns a :class:`StribeckData` or :class:`TimeSeriesData` in SI units. Bad files raise
    :class:`~ehl_jax.InputFileError` naming the line and column. The packaged examples are
    ``ehl_jax.fitting.example_path("stribeck")`` and ``example_path("ramp")``.
    """
    p = Path(path)
    try:
        text = p.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise InputFileError(f"{p}: data file not found") from None
    except UnicodeDecodeError as e:
        raise InputFileError(f"{p}: not a UTF-8 text file ({e})") from None
    except OSError as e:
        raise InputFileError(f"{p}: cannot read: {e.strerror or e}") from None
    return parse_rig_csv(text, source=str(p), name=name, weight=weight)


def example_path(which: str = "stribeck") -> Path:
    """Path of a packaged example file: ``"stribeck"`` (a 30-point Stribeck table) or ``"ramp"`` (a ramp
    start-up time series), both generated from the model with noise (see their header comments); ``"design"`` (a
    design specification for ``ehl-jax design``)."""
    files = {"stribeck": "rig_stribeck_example.csv", "ramp": "rig_ramp_example.csv", "design": "design_example.toml"}
    if which not in files:
        raise InputFileError(f"unknown example {which!r}; one of {sorted(files)}")
    return Path(__file__).resolve().parent.parent / "data" / files[which]


def write_rig_csv(path, data: RigData, comment: str = "") -> Path:
    """Write a data set in the loader's format (SI units), with ``comment`` lines (``#``) at the top."""
    from ..io import atomic_write_text

    buf = _io.StringIO()
    for line in comment.splitlines():
        buf.write(f"# {line}\n" if line.strip() else "#\n")
    cols = []
    if isinstance(data, TimeSeriesData):
        cols.append(("time [s]", data.time))
    cols += [("speed [m/s]", data.speed), ("mu [-]", data.mu)]
    if data.sigma is not None:
        cols.append(("sigma [-]", data.sigma))
    buf.write(", ".join(c for c, _ in cols) + "\n")
    for row in zip(*(a for _, a in cols)):
        buf.write(", ".join(f"{x:.8g}" for x in row) + "\n")
    return atomic_write_text(path, buf.getvalue())
