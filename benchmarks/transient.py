"""Transient benchmark: compile time, wall time, steps and Newton iterations of the seed's Fig. 9 sinus
run (two periods, h_rms = 1 µm) and Fig. 7 ramp run (t0 = 2 ms, the whole 12.3 s history), at the default time
settings and refined (every step halved: ``refine_grid`` of the default run's nodes, so μ is compared at the same
times), and the time of one reverse-mode gradient of mean μ over the Fig. 9 run with respect to (τ1, η, h_rms).

Usage: ``python benchmarks/transient.py [--cells N ...] [--json PATH] [--no-fig7] [--no-grad] [--engine graph|python]``
(default ``--cells 80``; the library default grid is ``ej.Numerics().n_cells`` cells). Prints a table and writes
``transient.json``. "compile" is the first call of a short warm-up run (compile + a few steps).
"""

from __future__ import annotations

import argparse
import os
import sys
import time

sys.path.insert(0, os.path.dirname(__file__))

import jax
import jax.numpy as jnp
import numpy as np
from _machine import machine, write_json

import ehl_jax as ej
from ehl_jax import transient_presets as tp
from ehl_jax.solvers.transient import refine_grid, single_thread_blas

ENGINE = None


def _run(preset, num, **kw):
    p = tp.get(preset)
    case = p.load_case()
    t0 = time.perf_counter()
    r = ej.transient(case, p.kinematics, p.t_end, numerics=num, progress=False, engine=ENGINE, **kw)
    jax.block_until_ready(r.mu)
    return r, time.perf_counter() - t0


def bench_case(preset, num):
    p = tp.get(preset)
    case = p.load_case()
    t0 = time.perf_counter()  # warm-up: compile every jitted piece on a short window
    ej.transient(case, p.kinematics, min(p.t_end, 0.01), numerics=num, progress=False, engine=ENGINE)
    compile_s = time.perf_counter() - t0
    r, wall = _run(preset, num)
    rf, wall_f = _run(preset, num, time_grid=refine_grid(r.time_grid), error_check=False)
    mu, muf = np.asarray(r.mu), np.asarray(rf.mu)[::2]
    change = float(np.max(np.abs(mu - muf)) / np.max(np.abs(mu)))
    est = r.error_estimate["mu_rel"] if r.error_estimate else float("nan")
    return r, [
        dict(case=preset, setting="default", cells=num.n_cells, compile_s=compile_s, wall_s=wall, steps=r.steps,
             newton=r.newton_iterations, newton_per_step=r.newton_iterations / r.steps,
             mu_change_vs_refined=change, error_estimate=est),
        dict(case=preset, setting="refined (dt/2)", cells=num.n_cells, compile_s=float("nan"), wall_s=wall_f,
             steps=rf.steps, newton=rf.newton_iterations, newton_per_step=rf.newton_iterations / rf.steps,
             mu_change_vs_refined=float("nan"), error_estimate=float("nan")),
    ]


def bench_grad(r, num):
    p = tp.get("fig9-sinus-1um")
    case = p.load_case()
    grid, ell = r.time_grid, r.ell

    def mean_mu(c):
        return jnp.mean(ej.transient(c, p.kinematics, p.t_end, numerics=num, time_grid=grid, length_scale=ell,
                                     error_check=False, progress=False, engine=ENGINE).mu)

    params = ("tau_contact", "viscosity", "h_rms")
    t0 = time.perf_counter()
    ej.value_and_grad(mean_mu, case, params)
    first = time.perf_counter() - t0
    t0 = time.perf_counter()
    _, g = ej.value_and_grad(mean_mu, case, params)
    jax.block_until_ready(g)
    wall = time.perf_counter() - t0
    t0 = time.perf_counter()
    jax.block_until_ready(mean_mu(case))
    fwd = time.perf_counter() - t0
    return dict(cells=num.n_cells, steps=r.steps, grad_first_s=first, grad_s=wall, forward_same_grid_s=fwd,
                grad_over_forward=wall / fwd, grad={k: float(v) for k, v in g.items()})


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--cells", type=int, nargs="+", default=[80])
    ap.add_argument("--json", default="transient.json")
    ap.add_argument("--no-fig7", action="store_true")
    ap.add_argument("--no-grad", action="store_true")
    ap.add_argument("--engine", choices=["graph", "python"], default="graph")
    args = ap.parse_args(argv)
    global ENGINE
    ENGINE = args.engine
    m = machine()
    rows, grads = [], []
    with single_thread_blas():
        for n in args.cells:
            num = ej.Numerics(n_cells=n)
            r9, rows9 = bench_case("fig9-sinus-1um", num)
            rows += rows9
            if not args.no_fig7:
                rows += bench_case("fig7-ramp-2ms", num)[1]
            if not args.no_grad:
                grads.append(bench_grad(r9, num))
    d = ej.Numerics()
    print(f"machine: {m['cpu']}, {m['cores']} cores, jax {m['jax']} ({m['backend']}); grid: N cells as listed, "
          f"domain ±{d.domain}ℓ, sinh stretch {d.stretch}; method cn, dt_scale 1, adaptive steps, engine {ENGINE}")
    hdr = (f"{'case':<16} {'setting':<15} {'cells':>5} {'compile s':>9} {'wall s':>7} {'steps':>6} {'Newton':>7} "
           f"{'N/step':>6} {'dmu(dt/2)':>9} {'est':>7}")
    print(hdr)
    for r in rows:
        print(f"{r['case']:<16} {r['setting']:<15} {r['cells']:>5} {r['compile_s']:>9.1f} {r['wall_s']:>7.2f} "
              f"{r['steps']:>6} {r['newton']:>7} {r['newton_per_step']:>6.2f} {r['mu_change_vs_refined']:>9.2%} "
              f"{r['error_estimate']:>7.2%}")
    for g in grads:
        print(f"gradient of mean mu over fig9 (cells {g['cells']}, {g['steps']} steps) w.r.t. tau1, eta, h_rms: "
              f"first call {g['grad_first_s']:.1f} s, then {g['grad_s']:.2f} s = {g['grad_over_forward']:.2f} x the "
              f"forward run on the same grid ({g['forward_same_grid_s']:.2f} s)")
    write_json(args.json, {"machine": m, "engine": ENGINE, "rows": rows, "gradients": grads})


if __name__ == "__main__":
    main()
