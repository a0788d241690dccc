"""``ehl-jax transient``: friction, contact and film against time for sliding kinematics v(t) (CSV + NPZ + PNG)."""

from __future__ import annotations

import argparse
import math
from pathlib import Path

import numpy as np

from .. import io
from ..errors import ConvergenceError, ParameterError
from . import stribeck as _stribeck
from ._common import (
    EXIT_OK,
    MIN_CELLS,
    Progress,
    _check_cells,
    _numerics,
    _one_line,
    _out_dir,
    _start_outputs,
    load_case,
    preload_plotting,
    prepare_tables,
)

#: columns of ``transient.csv`` (SI units)
TRANSIENT_COLUMNS = (
    "time_s", "speed_m_s", "mu", "mu_contact", "mu_fluid", "solid_load_ratio", "contact_area_ratio", "min_gap_m",
)
_TRANSIENT_SOURCE = {
    "time_s": "t", "speed_m_s": "speed", "mu": "mu", "mu_contact": "mu_contact", "mu_fluid": "mu_fluid",
    "solid_load_ratio": "solid_load_ratio", "contact_area_ratio": "contact_area_ratio", "min_gap_m": "min_gap",
}
#: columns added for a case with a spring drive (``Case.drive = "spring"``): the flat's sliding speed and the
#: spring force over the load (then ``speed_m_s`` is the drive's speed)
DRIVE_COLUMNS = ("sliding_speed_m_s", "mu_drive")
_DRIVE_SOURCE = {"sliding_speed_m_s": "sliding_speed", "mu_drive": "mu_drive"}
DEFAULT_SNAPSHOTS = 8


def _driven(result) -> bool:
    return getattr(result.case, "drive", "prescribed") == "spring"


def transient_columns(result) -> tuple:
    """The columns of ``transient.csv`` for this result: TRANSIENT_COLUMNS, then DRIVE_COLUMNS with a spring drive."""
    return TRANSIENT_COLUMNS + (DRIVE_COLUMNS if _driven(result) else ())


def transient_rows(result) -> dict:
    """The time series of a TransientResult as the columns of :func:`transient_columns` (numpy, SI units)."""
    src = dict(_TRANSIENT_SOURCE, **(_DRIVE_SOURCE if _driven(result) else {}))
    return {col: np.asarray(getattr(result, attr), dtype=float) for col, attr in src.items()}


def resolve_transient(spec: str, kinematics: str | None, t_end: float | None):
    """(case, kinematics, t_end, preset or None, note) from a transient preset name (``ehl-jax presets`` lists them)
    or a case (preset name or TOML) plus ``--kinematics`` and ``--t-end``. Without ``--t-end`` the end is the
    preset's, or the natural end of the kinematics (:meth:`~ehl_jax.kinematics.Kinematics.natural_end`: two periods
    of a sinus, the end of the second ramp, back at rest); ``note`` says which (None when ``--t-end`` is given)."""
    from .. import transient_presets as tp
    from ..kinematics import parse_kinematics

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
    from ..solvers.transient import transient

    prepare_tables(case, say)
    lo, hi = window or (0.0, t_end)
    snaps = np.linspace(lo, hi, DEFAULT_SNAPSHOTS) if snapshots is None else np.asarray(snapshots, dtype=float)
    from .._compile_clock import Stopwatch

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
    from ..kinematics import AccelDecel
    from ..solvers.transient import transient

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
            return _stribeck._solve_stribeck(case, speeds, numerics)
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
    ``<prefix>.png``, with ``steady`` ``<prefix>_stribeck.png``, and for a sinus run of at least one period
    ``<prefix>_angle.png`` (μ and min gap against the stroke angle of the last period); returns the file names
    written."""
    from ..plotting import plot_transient, plot_transient_stribeck

    csv, png = f"{prefix}.csv", f"{prefix}.png"
    npz = "fields.npz" if prefix == "transient" else f"fields_{prefix}.npz"
    io.write_csv(out / csv, transient_columns(result), transient_rows(result))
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
    from ..kinematics import Sinus

    kin = result.kinematics
    if isinstance(kin, Sinus) and float(kin.phase) == 0.0 and \
            float(np.asarray(result.t)[-1]) * float(kin.frequency) >= 1.0 - 1e-9:
        from ..plotting import plot_stroke_angle  # reciprocating: the last period against the stroke angle

        plot_stroke_angle([(case.name, result, float(kin.frequency))], out / f"{prefix}_angle.png",
                          title=title + ", last period")
        files.append(f"{prefix}_angle.png")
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
    """``ehl-jax transient``: transient.csv, fields.npz, the figures and case.json (last) of one run."""
    say = Progress(args.quiet)
    _check_cells(args.cells)
    if not (math.isfinite(args.dt_scale) and args.dt_scale > 0):
        raise ParameterError("--dt-scale", args.dt_scale, "", "a finite number > 0")
    from ..solvers.transient._compiled import _march_exported

    # the march of the last run (its grid and buffers) loads and compiles in the background while this run reads
    # its case and tables and finds its dry start
    _march_exported.prefetch()
    case, kin, t_end, preset, note = resolve_transient(args.case, args.kinematics, args.t_end)
    if note:
        say(note)
    out = _out_dir(args.out)
    num = _numerics(args.cells)
    preload_plotting()
    window = preset.window if (preset is not None and args.t_end is None and not args.kinematics) else None
    result = compute_transient(case, kin, t_end, num, say, method=args.method, dt_scale=args.dt_scale,
                               window=window, progress=not args.quiet)
    from ..kinematics import AccelDecel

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
