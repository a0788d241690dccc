"""Where a Newton iteration's time goes: the in-program cost of one residual, one Jacobian factorisation and one
linear solve of the line-contact system, and of the two ways to do the solve's triangular substitutions with the
reduced (N+1)² LU factors (LAPACK's trsm on the whole triangle, as ``jax.lax.linalg.triangular_solve`` calls it,
against the blocked substitution of :func:`ehl_jax.line_contact.linear_solvers._lu_solve_t`).

Each piece runs 100 times inside one ``lax.fori_loop`` (so the time is the compiled program's, without the
per-call dispatch of a jitted function), with one BLAS thread, at the state of the seed Fig. 9 sinus run near its
first speed reversal (t = 0.5 s).

Usage: ``python benchmarks/solver_parts.py [--cells N ...] [--json PATH]`` (default: the library's default grid).
Prints a table and writes ``solver_parts.json``.
"""

from __future__ import annotations

import argparse
import os
import sys
import time

sys.path.insert(0, os.path.dirname(__file__))

import equinox as eqx  # noqa: E402
import jax  # noqa: E402
import jax.numpy as jnp  # noqa: E402
import numpy as np  # noqa: E402
from _machine import machine, write_json  # noqa: E402

import ehl_jax as ej  # noqa: E402
from ehl_jax import transient_presets as tp  # noqa: E402
from ehl_jax.line_contact.elasticity import unit_elastic_operators  # noqa: E402
from ehl_jax.line_contact.linear_solvers import _lu_factors, _lu_solve_t  # noqa: E402
from ehl_jax.line_contact.model import Transient  # noqa: E402
from ehl_jax.solvers.transient import single_thread_blas  # noqa: E402
from ehl_jax.solvers.transient._scheme import _model, _point, _step_linear_solver, _step_residual  # noqa: E402
from ehl_jax.tabulate import table_for  # noqa: E402

LOOP = 100
REPEAT = 5


def _in_loop(fn, *args):
    """µs per call of fn(*args) inside a compiled loop (the first argument is perturbed so nothing is hoisted)."""

    def run(x, *rest):
        def body(i, acc):
            out = fn(x + acc * 1e-300, *rest)
            return acc + 1e-300 * sum(jnp.sum(o) for o in jax.tree_util.tree_leaves(out))

        return jax.lax.fori_loop(0, LOOP, body, jnp.zeros((), x.dtype))

    f = eqx.filter_jit(run)
    jax.block_until_ready(f(*args))
    ts = []
    for _ in range(REPEAT):
        t0 = time.perf_counter()
        jax.block_until_ready(f(*args))
        ts.append((time.perf_counter() - t0) / LOOP * 1e6)
    return min(ts), float(np.median(ts))


def bench(cells: int):
    p = tp.get("fig9-sinus-1um")
    case = p.load_case()
    num = ej.Numerics(n_cells=cells)
    r = ej.transient(case, p.kinematics, 0.5005, numerics=num, progress=False, error_check=False,
                     store_states=True)
    k = int(np.argmin(np.abs(np.asarray(r.t) - 0.5)))
    tab = table_for(case)
    ell = jnp.asarray(r.ell)
    model = _model(case, tab, ell, num, ops=unit_elastic_operators(num))
    y, yp = jnp.asarray(r.states[k]), jnp.asarray(r.states[k - 1])
    v = jnp.asarray(float(r.speed[k]))
    _, g, o, _ = _point(case, tab, ell, yp, jnp.asarray(float(r.speed[k - 1])), num)
    tr = Transient(gap_prev=g, out_prev=o, dt=jnp.asarray(float(r.t[k] - r.t[k - 1])), theta=jnp.asarray(0.5))
    factor, solve = _step_linear_solver(model, y, v, tr)
    f = factor(y)
    n1 = cells + 1
    A = jnp.asarray(np.random.default_rng(0).standard_normal((n1, n1)) + n1 * np.eye(n1))
    f_blk = _lu_factors(A)
    f_lu = dict(lu=jax.lax.linalg.lu(A)[0], iperm=f_blk["iperm"])  # the unblocked path of _lu_solve_t
    b = jnp.asarray(np.random.default_rng(1).standard_normal(n1))
    rows = []
    for what, fn, args in (
        ("residual", lambda y: _step_residual(model, y, v, tr), (y,)),
        ("factorisation (blocks, assembly, LU, panels)", lambda y: _step_linear_solver(model, y, v, tr)[0](y), (y,)),
        ("linear solve (elastic elimination)", lambda y, f: solve(f, y), (y, f)),
        ("LU of the reduced matrix alone", lambda a: jax.lax.linalg.lu(a), (A,)),
        ("triangular solves: trsm on the whole triangles", lambda b, f: _lu_solve_t(f, b), (b, f_lu)),
        ("triangular solves: blocked (the library's)", lambda b, f: _lu_solve_t(f, b), (b, f_blk)),
    ):
        with single_thread_blas():
            lo, med = _in_loop(fn, *args)
        rows.append(dict(cells=cells, what=what, min_us=lo, median_us=med))
    return rows


def main(argv=None):
    ap = argparse.ArgumentParser()
    ap.add_argument("--cells", type=int, nargs="*", default=[ej.Numerics().n_cells])
    ap.add_argument("--json", default="solver_parts.json")
    a = ap.parse_args(argv)
    rows = [row for c in a.cells for row in bench(c)]
    info = machine()
    print(f"machine: {info['cpu']}, {info['cores']} cores, jax {info['jax']} ({info['backend']}), one BLAS thread; "
          f"{LOOP} calls in one compiled loop, min (median) of {REPEAT}")
    print(f"{'cells':>5}  {'piece':48s} {'µs per call':>20}")
    for row in rows:
        print(f"{row['cells']:5d}  {row['what']:48s} {row['min_us']:9.1f} ({row['median_us']:.1f})")
    write_json(a.json, dict(machine=info, rows=rows))


if __name__ == "__main__":
    main()
