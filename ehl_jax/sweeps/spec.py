"""Sweep specification files (TOML) for ``ehl-jax sweep``.

::

    case = "default"                  # a preset or a case TOML (relative to this file)
    batch = 32                        # cases per compiled batch (default: 1 on a CPU, 32 on an accelerator)
    chunk = 64                        # cases per store write / Dask task (default max(batch, 16))
    [grid]                            # full factorial (or: cases = [{radius = 2e-3}, {radius = 4e-3, h_rms = 1e-6}])
    radius = [2e-3, 4e-3, 8e-3]       # SI units, as the Case fields
    h_rms = [0.3e-6, 1e-6, 3e-6]
    [task]
    kind = "stribeck"                 # or "transient"
    speeds = "1e-6:10:40"             # LO:HI:N log spaced (m/s), or a list
    cells = 160
    # transient: kinematics = "sinus:amplitude=1,frequency=1", t_end = 2.0, times = 201, max_steps = 4096
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..errors import InputFileError, ParameterError

TOP_KEYS = ("case", "batch", "chunk", "grid", "cases", "task")
TASK_KEYS = {"stribeck": ("kind", "speeds", "cells"),
             "transient": ("kind", "kinematics", "t_end", "times", "cells", "max_steps")}


@dataclass(frozen=True)
class SweepSpec:
    base: object
    task: object
    grid: dict | None
    cases: list | None
    batch: int | None
    chunk: int | None


def read_spec(path) -> SweepSpec:
    """Read a sweep TOML; every error names the file and the key."""
    from ..case import case_of_spec, read_spec_file
    from ..line_contact.grid import Numerics
    from ._tasks import StribeckTask, TransientTask

    path = Path(path)
    data = read_spec_file(path, "sweep", TOP_KEYS)
    base = case_of_spec(data.get("case", "default"), path)
    t = data.get("task")
    if not isinstance(t, dict) or t.get("kind") not in TASK_KEYS:
        raise InputFileError(f"{path}: [task] with kind = \"stribeck\" or \"transient\" is required")
    bad = [k for k in t if k not in TASK_KEYS[t["kind"]]]
    if bad:
        raise InputFileError(f"{path}: [task] unknown key {bad[0]!r}; valid: {', '.join(TASK_KEYS[t['kind']])}")
    num = Numerics() if "cells" not in t else Numerics(n_cells=int(t["cells"]))
    try:
        if t["kind"] == "stribeck":
            sp = t.get("speeds", "1e-6:10:40")
            if isinstance(sp, str):
                from ..io import parse_speeds

                sp = parse_speeds(sp, "speeds")
            task = StribeckTask(np.asarray(sp, dtype=float), num)
        else:
            if "kinematics" not in t or "t_end" not in t:
                raise InputFileError(f"{path}: a transient [task] needs kinematics and t_end")
            task = TransientTask(t["kinematics"], float(t["t_end"]), int(t.get("times", 201)), num,
                                 int(t.get("max_steps", 4096)))
    except ParameterError as e:
        raise InputFileError(f"{path}: [task] {e}") from None
    grid, cases = data.get("grid"), data.get("cases")
    batch, chunk = data.get("batch"), data.get("chunk")
    for key, v in (("batch", batch), ("chunk", chunk)):
        if v is not None and (not isinstance(v, int) or v < 1):
            raise InputFileError(f"{path}: {key} must be an integer >= 1, got {v!r}")
    return SweepSpec(base=base, task=task, grid=grid, cases=cases, batch=batch, chunk=chunk)
