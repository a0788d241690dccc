"""Fitting benchmark: a two-parameter fit (τ1, h_rms) to a 30-point Stribeck curve and to a ramp
start-up, each from data of a known case with 2 % noise and a start 2× off; iterations; the cost of one
gradient (forward-mode Jacobian of the residuals, and a reverse-mode gradient of the loss) relative to one
forward run. Prints a table and writes fit.json.

    python benchmarks/fit.py [--cells N] [--skip-ramp]
"""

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
from ehl_jax.fitting import StribeckData, TimeSeriesData, stribeck_jvp
from ehl_jax.fitting.fit import stribeck_path, timeseries_jvp
from ehl_jax.solvers.transient import single_thread_blas
from ehl_jax.tabulate import table_for

PARAMS = ("tau_contact", "h_rms")


def _best(fn, n=3):
    ts = []
    out = None
    for _ in range(n):
        t0 = time.perf_counter()
        out = fn()
        jax.block_until_ready(out)
        ts.append(time.perf_counter() - t0)
    return min(ts), out


def bench_stribeck(num, tab):
    truth = ej.Case.preset("default")
    speeds = np.geomspace(1e-5, 1.0, 30)
    path, _ = stribeck_path(speeds)
    t0 = time.perf_counter()
    vals, _ = stribeck_jvp(truth, speeds, PARAMS, num, tab)
    compile_s = time.perf_counter() - t0
    rng = np.random.default_rng(1)
    data = StribeckData(speed=speeds, mu=vals["mu"] * (1 + 0.02 * rng.standard_normal(30)), name="bench")
    start = truth.replace(tau_contact=2e6, h_rms=2e-6)
    res = ej.fit(start, data, PARAMS, numerics=num, tables=tab, progress=False)
    # costs after compile: a forward run over the same path, the forward-mode Jacobian, a reverse-mode gradient
    sp = jnp.asarray(path)
    ej.stribeck(truth, sp, numerics=num, tables=tab)
    fwd, _ = _best(lambda: ej.stribeck(truth, sp, numerics=num, tables=tab).mu)
    jac, _ = _best(lambda: stribeck_jvp(truth, speeds, PARAMS, num, tab)[1]["mu"])
    mu_d = jnp.asarray(np.interp(path, speeds, data.mu))

    def loss(c):
        return jnp.sum((ej.stribeck(c, sp, numerics=num, tables=tab).mu / mu_d - 1.0) ** 2)

    t0 = time.perf_counter()
    ej.value_and_grad(loss, truth, PARAMS)
    rev_compile = time.perf_counter() - t0
    rev, _ = _best(lambda: ej.value_and_grad(loss, truth, PARAMS)[1]["h_rms"])
    # the same gradient compiled as a whole (jit=True): the backward pass is not dispatched op by op
    t0 = time.perf_counter()
    ej.value_and_grad(loss, truth, PARAMS, jit=True)
    rev_jit_compile = time.perf_counter() - t0
    rev_jit, _ = _best(lambda: ej.value_and_grad(loss, truth, PARAMS, jit=True)[1]["h_rms"])
    err = {k: res.values[k] / float(getattr(truth, k)) - 1 for k in PARAMS}
    return dict(kind="stribeck", points=30, path=int(path.size), compile_s=compile_s, fit_s=res.seconds,
                iterations=res.iterations, evaluations=res.evaluations, forward_s=fwd, jacobian_s=jac,
                jacobian_over_forward=jac / fwd, reverse_grad_s=rev, reverse_over_forward=rev / fwd,
                reverse_compile_s=rev_compile, reverse_jit_s=rev_jit, reverse_jit_over_forward=rev_jit / fwd,
                reverse_jit_compile_s=rev_jit_compile, rel_error=err,
                rel_std_error={k: res.rel_std_errors[k] for k in PARAMS})


def bench_ramp(num, tab):
    truth = ej.Case.preset("default")
    kin = ej.Piecewise([0.0, 0.05], [0.0, 0.1])
    t_end = 0.25
    t0 = time.perf_counter()
    r = ej.transient(truth, kin, t_end, numerics=num, tables=tab, progress=False, error_check=False)
    first = time.perf_counter() - t0
    t = np.arange(0.0, t_end + 1e-12, 0.0025)
    mu = np.interp(t, r.t, np.asarray(r.mu))
    rng = np.random.default_rng(8)
    data = TimeSeriesData(time=t, speed=np.asarray(kin.v(t)), mu=mu * (1 + 0.02 * rng.standard_normal(t.size)),
                          name="ramp")
    start = truth.replace(tau_contact=2e6, h_rms=2e-6)
    t0 = time.perf_counter()
    timeseries_jvp(start, data, PARAMS, num, tab)  # compile the differentiated steps
    compile_jvp = time.perf_counter() - t0
    res = ej.fit(start, data, PARAMS, numerics=num, tables=tab, progress=False)
    tg, ell = r.time_grid, r.ell
    fwd, _ = _best(lambda: ej.transient(truth, kin, t_end, numerics=num, tables=tab, time_grid=tg, length_scale=ell,
                                        progress=False, error_check=False).mu, n=2)
    t0 = time.perf_counter()
    timeseries_jvp(truth, data, PARAMS, num, tab)
    jac = time.perf_counter() - t0
    mu_d = jnp.asarray(np.maximum(np.abs(data.mu), 0.05 * np.abs(data.mu).max()))
    td = jnp.asarray(t)

    def loss(c):
        rr = ej.transient(c, kin, t_end, numerics=num, tables=tab, time_grid=tg, length_scale=ell, progress=False,
                          error_check=False)
        return jnp.sum(((jnp.interp(td, jnp.asarray(rr.t), jnp.asarray(rr.mu)) - jnp.asarray(data.mu)) / mu_d) ** 2)

    t0 = time.perf_counter()
    ej.value_and_grad(loss, truth, PARAMS)
    rev_first = time.perf_counter() - t0
    rev, _ = _best(lambda: ej.value_and_grad(loss, truth, PARAMS)[1]["h_rms"], n=2)
    err = {k: res.values[k] / float(getattr(truth, k)) - 1 for k in PARAMS}
    return dict(kind="ramp start-up", points=int(t.size), steps=int(r.steps), first_run_s=first,
                compile_s=compile_jvp, fit_s=res.seconds, iterations=res.iterations, evaluations=res.evaluations,
                forward_s=fwd, jacobian_s=jac, jacobian_over_forward=jac / fwd, reverse_grad_s=rev,
                reverse_over_forward=rev / fwd, reverse_compile_s=rev_first - rev, rel_error=err,
                rel_std_error={k: res.rel_std_errors[k] for k in PARAMS})


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--cells", type=int, default=96)
    ap.add_argument("--skip-ramp", action="store_true")
    ap.add_argument("--out", default="fit.json")
    a = ap.parse_args()
    m = machine()
    num = ej.Numerics(n_cells=a.cells)
    tab = table_for(ej.Case.preset("default"))
    # one OpenBLAS thread throughout (as ehl_jax.fit and ehl_jax.transient do): the per-speed LUs are small and
    # multi-threaded OpenBLAS spins on a busy CPU (measured 0.3 s vs 26 s for one 32-speed Jacobian)
    with single_thread_blas():
        rows = [bench_stribeck(num, tab)]
        if not a.skip_ramp:
            rows.append(bench_ramp(num, tab))
    print(f"machine: {m['cpu']}, {m['cores']} cores, jax {m['jax']} ({m['backend']}); grid {num.n_cells} cells, "
          f"domain ±{num.domain}ℓ; default preset, fit (tau_contact, h_rms) from 2x off, 2 % noise, LM")
    hdr = (f"{'data':>14} {'pts':>4} {'compile s':>9} {'fit s':>6} {'iters':>5} {'evals':>5} {'fwd s':>6} "
           f"{'jac s':>6} {'jac/fwd':>7} {'rev s':>6} {'rev/fwd':>7} {'rev jit/fwd':>11}  errors (tau, h)")
    print(hdr)
    for r in rows:
        e = r["rel_error"]
        rj = f"{r['reverse_jit_over_forward']:>11.2f}" if "reverse_jit_over_forward" in r else f"{'-':>11}"
        print(f"{r['kind']:>14} {r['points']:>4} {r['compile_s']:>9.1f} {r['fit_s']:>6.1f} {r['iterations']:>5} "
              f"{r['evaluations']:>5} {r['forward_s']:>6.2f} {r['jacobian_s']:>6.2f} {r['jacobian_over_forward']:>7.2f} "
              f"{r['reverse_grad_s']:>6.2f} {r['reverse_over_forward']:>7.2f} {rj}  "
              f"{e['tau_contact']:+.2%}, {e['h_rms']:+.2%}")
    print("compile s: the first differentiated evaluation (JIT compile), excluded from fit s; jac = forward-mode "
          "Jacobian of all residuals (2 tangents in one run) incl. its primal; rev = reverse-mode gradient of the "
          "loss by ej.value_and_grad; rev jit = the same with jit=True (compiled as a whole; Stribeck only: "
          "ej.transient steps in Python)")
    load = os.getloadavg()
    print(f"load average during the run: {load[0]:.1f} (1 min), {load[2]:.1f} (15 min) on {os.cpu_count()} cores")
    write_json(a.out, {"machine": m, "cells": num.n_cells, "rows": rows, "loadavg": load})


if __name__ == "__main__":
    main()
