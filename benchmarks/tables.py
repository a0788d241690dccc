"""Table build, cached load and interpolant call times. Prints a table and writes tables.json."""

import os
import sys
import tempfile
import time

sys.path.insert(0, os.path.dirname(__file__))
os.environ["EHL_JAX_CACHE"] = tempfile.mkdtemp(prefix="ehl_bench_")

import jax  # noqa: E402
import jax.numpy as jnp  # noqa: E402
from _machine import machine, write_json  # noqa: E402

import ehl_jax as ej  # noqa: E402
from ehl_jax import tabulate  # noqa: E402


def main():
    case = ej.Case.preset("default")
    t0 = time.perf_counter()
    tabulate.table_for(case)
    build = time.perf_counter() - t0
    tabulate._MEMO.clear()
    t0 = time.perf_counter()
    tabulate.table_for(case)
    load = time.perf_counter() - t0
    ct = ej.tables(case)
    gaps = jnp.linspace(0.05e-6, 20e-6, 100_000)

    @jax.jit
    def all_factors(g):
        return ct.p_cont(g) + ct.contact_area_ratio(g) + ct.phi_p(g) + ct.phi_s(g) + ct.phi_f(g) + ct.phi_fs(
            g) + ct.phi_fp(g)

    t0 = time.perf_counter()
    all_factors(gaps).block_until_ready()
    compile_t = time.perf_counter() - t0
    reps = 20
    t0 = time.perf_counter()
    for _ in range(reps):
        all_factors(gaps).block_until_ready()
    per = (time.perf_counter() - t0) / reps
    rows = [
        ("table build (default preset, cold)", f"{build:.3f} s"),
        ("cached load from disk", f"{load * 1e3:.1f} ms"),
        ("jit compile of the 7 interpolants", f"{compile_t:.2f} s"),
        ("7 interpolants on 1e5 gaps (jitted)", f"{per * 1e3:.2f} ms = {per / 1e5 * 1e9:.1f} ns/gap"),
    ]
    m = machine()
    print(f"machine: {m['cpu']}, {m['cores']} cores, jax {m['jax']} ({m['backend']})")
    w = max(len(r[0]) for r in rows)
    for k, v in rows:
        print(f"{k:<{w}}  {v}")
    write_json("tables.json", {"machine": m, "build_s": build, "cached_load_s": load, "compile_s": compile_t,
                               "call_s_per_1e5": per})


if __name__ == "__main__":
    main()
