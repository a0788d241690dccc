"""Latency benchmark: what a user waits for, from the shell and in a notebook.

Rows (each a fresh process where the row says so; min and median of ``--repeats``):

* ``ehl-jax presets`` (import only), fresh process;
* ``ehl-jax tables default --out D`` (tables cached), fresh process;
* ``ehl-jax stribeck default --out D``, fresh process, warm caches (tables and XLA programs on disk);
* ``ehl-jax stribeck default --out D``, fresh process, cold: an empty cache folder (``EHL_JAX_CACHE``);
* seed Fig. 9 (``fig9-sinus-1um``, two periods) and then the first reverse-mode gradient of its mean μ with respect
  to (τ1, η, h_rms), fresh process, warm caches: the process and the gradient call;
* seed Fig. 9 (``fig9-sinus-1um``, two periods) in one process after its compile (``engine`` python and graph);
* the 60-speed Stribeck curve of ``default`` (1e-6 … 10 m/s) in one process after its compile.

Usage: ``python benchmarks/latency.py [--repeats 3] [--no-cold] [--json PATH]``. Prints a table and writes
``latency.json`` with the machine, the grid (``ej.Numerics().n_cells`` cells) and every timing.
"""

from __future__ import annotations

import argparse
import os
import shutil
import subprocess
import sys
import tempfile
import time

sys.path.insert(0, os.path.dirname(__file__))

from _machine import machine, write_json

HERE = os.path.dirname(os.path.abspath(__file__))
CLI = [sys.executable, "-m", "ehl_jax.cli"]


def _fresh(cmd, env_extra=None, repeats=3, prepare=None):
    times = []
    for _ in range(repeats):
        env = dict(os.environ, **(env_extra or {}))
        if prepare is not None:
            env.update(prepare())
        t0 = time.perf_counter()
        p = subprocess.run(cmd, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
        times.append(time.perf_counter() - t0)
        if p.returncode != 0:
            raise RuntimeError(f"{' '.join(cmd)} failed: {p.stderr[-2000:]}")
    return times


#: a fresh process that runs seed Fig. 9 and then the first reverse-mode gradient of its mean μ (a fitting user's
#: first call); prints the gradient call's seconds
GRADIENT = r"""
import time
import jax, jax.numpy as jnp
import ehl_jax as ej
from ehl_jax import transient_presets as tp
p = tp.get("fig9-sinus-1um")
case = p.load_case()
r = ej.transient(case, p.kinematics, p.t_end, progress=False)
def mean_mu(c):
    return jnp.mean(ej.transient(c, p.kinematics, p.t_end, time_grid=r.time_grid, length_scale=r.ell,
                                 error_check=False, progress=False).mu)
t0 = time.perf_counter()
jax.block_until_ready(ej.value_and_grad(mean_mu, case, ("tau_contact", "viscosity", "h_rms")))
print(time.perf_counter() - t0)
"""


def _fresh_reported(code, repeats=3):
    """(process wall times, the seconds each process printed last)."""
    walls, inner = [], []
    for _ in range(repeats):
        t0 = time.perf_counter()
        p = subprocess.run([sys.executable, "-c", code], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        walls.append(time.perf_counter() - t0)
        if p.returncode != 0:
            raise RuntimeError(f"the gradient script failed: {p.stderr[-2000:]}")
        inner.append(float(p.stdout.strip().splitlines()[-1]))
    return walls, inner


def _in_process(fn, repeats=3):
    fn()  # compile
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return times


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--no-cold", action="store_true", help="skip the cold-cache row (about a minute per repeat)")
    ap.add_argument("--no-fig9", action="store_true")
    ap.add_argument("--json", default="latency.json")
    a = ap.parse_args(argv)
    out = tempfile.mkdtemp(prefix="ehl-latency-")
    rows = []

    def row(what, cache, times):
        rows.append(dict(what=what, cache=cache, min_s=min(times), median_s=sorted(times)[len(times) // 2],
                         times_s=times))
        print(f"{what:<58} {cache:<6} min {min(times):7.2f} s   median {sorted(times)[len(times) // 2]:7.2f} s",
              flush=True)

    # warm the caches of this machine first (tables, XLA programs)
    subprocess.run([*CLI, "stribeck", "default", "--out", out], check=True, stdout=subprocess.DEVNULL,
                   stderr=subprocess.DEVNULL)
    row("ehl-jax presets (fresh process)", "warm", _fresh([*CLI, "presets"], repeats=a.repeats))
    row("ehl-jax tables default --out D (fresh process)", "warm",
        _fresh([*CLI, "tables", "default", "--out", out], repeats=a.repeats))
    row("ehl-jax stribeck default --out D (fresh process)", "warm",
        _fresh([*CLI, "stribeck", "default", "--out", out], repeats=a.repeats))
    if not a.no_cold:
        tmp = []

        def empty_cache():
            d = tempfile.mkdtemp(prefix="ehl-cold-")
            tmp.append(d)
            return {"EHL_JAX_CACHE": d}

        row("ehl-jax stribeck default --out D (fresh process)", "cold",
            _fresh([*CLI, "stribeck", "default", "--out", out], repeats=a.repeats, prepare=empty_cache))
        for d in tmp:
            shutil.rmtree(d, ignore_errors=True)

    if not a.no_fig9:
        subprocess.run([sys.executable, "-c", GRADIENT], check=True, stdout=subprocess.DEVNULL,
                       stderr=subprocess.DEVNULL)  # its programs into the caches
        walls, inner = _fresh_reported(GRADIENT, a.repeats)
        row("Fig. 9 run + first gradient of mean mu (fresh process)", "warm", walls)
        row("  of which the first value_and_grad call", "warm", inner)

    import jax
    import numpy as np

    import ehl_jax as ej
    from ehl_jax import transient_presets as tp
    from ehl_jax.solvers.transient import single_thread_blas

    case = ej.Case.preset("default")
    speeds = np.geomspace(1e-6, 10.0, 60)
    with single_thread_blas():
        row("60-speed Stribeck curve of default, after compile", "proc",
            _in_process(lambda: jax.block_until_ready(ej.stribeck(case, speeds).mu), a.repeats))
        if not a.no_fig9:
            p = tp.get("fig9-sinus-1um")
            c9 = p.load_case()
            for engine in ("python", "graph"):
                row(f"Fig. 9 (fig9-sinus-1um) engine={engine}, after compile", "proc",
                    _in_process(lambda: jax.block_until_ready(
                        ej.transient(c9, p.kinematics, p.t_end, progress=False, engine=engine).mu), a.repeats))
    shutil.rmtree(out, ignore_errors=True)
    payload = dict(machine=machine(), grid_cells=ej.Numerics().n_cells, repeats=a.repeats, rows=rows)
    write_json(a.json, payload)
    print(f"wrote {a.json}")


if __name__ == "__main__":
    main()
