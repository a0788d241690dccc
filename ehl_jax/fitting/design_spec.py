"""Design specifications (TOML) for :func:`~ehl_jax.fitting.design.optimize_design` and ``ehl-jax design``.

The specification (SI units; paths relative to the file)::

    case = "default"                      # a preset or a case TOML: the start of the design
    params = ["radius", "h_rms"]          # the design variables (positive numeric Case fields)
    speeds = "1e-4:3:20"                  # the operating range: LO:HI:N log spaced (m/s), or a list
    objective = "peak_mu"                 # or "mean_mu", or "breakloose" (needs [ramp])
    method = "slsqp"                      # or "penalty"
    max_iter = 30
    cells = 160                           # grid cells (default: ehl_jax.Numerics())
    [start]                               # optional: start values that replace the case's
    radius = 2e-3
    [bounds]                              # required for every param: [lo, hi]
    radius = [1e-3, 8e-3]
    h_rms = [0.3e-6, 3e-6]
    [[constraints]]                       # any number: quantity at a speed, ">=" or "<=" a limit
    quantity = "min_gap"                  # one of mu, min_gap, solid_load_ratio, mu_contact, contact_area_ratio
    speed = 1.0
    op = ">="
    limit = 25e-6
    [ramp]                                # for objective = "breakloose": a start-up from rest
    kinematics = "piecewise:times=0;0.05,speeds=0;0.1"
    t_end = 0.25
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..errors import InputFileError, ParameterError

__all__ = ["DesignSpec", "read_design_spec"]

TOP_KEYS = ("case", "params", "speeds", "objective", "method", "max_iter", "cells", "sharpness", "start", "bounds",
            "constraints", "ramp")
CONSTRAINT_KEYS = ("quantity", "speed", "op", "limit")


@dataclass(frozen=True)
class DesignSpec:
    """A parsed design specification (see the module docstring)."""

    case: object
    params: tuple
    speeds: np.ndarray
    bounds: dict
    constraints: list
    objective: str
    method: str
    max_iter: int
    cells: int | None
    sharpness: float
    ramp: dict | None


def read_design_spec(path) -> DesignSpec:
    """Read a design TOML; every error names the file and the key."""
    from ..case import case_of_spec, read_spec_file
    from ..io import parse_speeds
    from ..kinematics import parse_kinematics
    from .design import Constraint
    from .model import check_params

    path = Path(path)
    data = read_spec_file(path, "design", TOP_KEYS)

    def need(key, kind, what):
        if key not in data:
            raise InputFileError(f"{path}: missing key {key!r} ({what})")
        if not isinstance(data[key], kind):
            raise InputFileError(f"{path}: {key} must be {what}, got {data[key]!r}")
        return data[key]

    case = case_of_spec(data.get("case", "default"), path)
    start = data.get("start", {})
    if not isinstance(start, dict):
        raise InputFileError(f"{path}: [start] must be a table of field = value")
    if start:
        try:
            case = case.replace(**{k: float(v) for k, v in start.items()})
        except (TypeError, ValueError) as e:
            raise InputFileError(f"{path}: [start]: {e}") from None
    params = check_params([str(p) for p in need("params", list, "a list of field names, e.g. [\"radius\"]")])
    sp = need("speeds", (str, list), "LO:HI:N or a list of speeds in m/s")
    try:
        speeds = parse_speeds(sp) if isinstance(sp, str) else np.asarray(sp, dtype=float)
    except (TypeError, ValueError) as e:
        raise InputFileError(f"{path}: speeds: {e}") from None
    raw = need("bounds", dict, "a table name = [lo, hi] for every param")
    bounds = {}
    for k in params:
        b = raw.get(k)
        if not (isinstance(b, list) and len(b) == 2 and all(isinstance(x, (int, float)) for x in b)):
            raise InputFileError(f"{path}: bounds.{k} must be [lo, hi] in SI units, got {b!r}")
        bounds[k] = (float(b[0]), float(b[1]))
    extra = [k for k in raw if k not in params]
    if extra:
        raise InputFileError(f"{path}: bounds.{extra[0]} is not a design param ({', '.join(params)})")
    cons = []
    for i, c in enumerate(data.get("constraints", [])):
        if not isinstance(c, dict) or set(c) != set(CONSTRAINT_KEYS):
            raise InputFileError(f"{path}: constraints[{i}] needs exactly the keys {', '.join(CONSTRAINT_KEYS)}")
        try:
            cons.append(Constraint(str(c["quantity"]), float(c["speed"]), str(c["op"]), float(c["limit"])))
        except ParameterError as e:
            raise InputFileError(f"{path}: constraints[{i}]: {e}") from None
    objective = str(data.get("objective", "peak_mu"))
    if objective not in ("peak_mu", "mean_mu", "breakloose"):
        raise InputFileError(f"{path}: objective must be 'peak_mu', 'mean_mu' or 'breakloose', got {objective!r}")
    ramp = None
    if objective == "breakloose" or "ramp" in data:
        r = data.get("ramp")
        if not isinstance(r, dict) or "kinematics" not in r:
            raise InputFileError(f"{path}: [ramp] with kinematics (and t_end) is needed for objective 'breakloose'")
        kin = parse_kinematics(str(r["kinematics"]))
        t_end = r.get("t_end")
        if t_end is None:
            natural = kin.natural_end()
            if natural is None:
                raise InputFileError(f"{path}: ramp.t_end is needed for {type(kin).__name__} kinematics")
            t_end = natural[0]
        ramp = {"kinematics": kin, "t_end": float(t_end)}
    method = str(data.get("method", "slsqp"))
    max_iter = data.get("max_iter", 30)
    cells = data.get("cells")
    for key, v in (("max_iter", max_iter), ("cells", cells)):
        if v is not None and (isinstance(v, bool) or not isinstance(v, int) or v < 1):
            raise InputFileError(f"{path}: {key} must be a positive integer, got {v!r}")
    sharp = data.get("sharpness", 32.0)
    if isinstance(sharp, bool) or not isinstance(sharp, (int, float)) or not sharp > 1:
        raise InputFileError(f"{path}: sharpness must be a number > 1, got {sharp!r}")
    return DesignSpec(case=case, params=params, speeds=speeds, bounds=bounds, constraints=cons,
                      objective=objective, method=method, max_iter=int(max_iter), cells=cells, sharpness=float(sharp),
                      ramp=ramp)
