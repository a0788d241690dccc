"""Stribeck-curve benchmark: compile time, 60-speed wall time, Newton iterations per speed and the cost
of one gradient of Σμ with respect to (τ1, η, h_rms), at the default grid and 2× and 4× the nodes.
Prints a table and writes stribeck.json."""

import os
import sys
import time

sys.path.insert(0, os.path.dirname(__file__))

import jax  # noqa: E402
import jax.numpy as jnp  # noqa: E402
import numpy as np  # noqa: E402
from _machine import machine, write_json  # noqa: E402

import ehl_jax as ej  # noqa: E402

REPEAT = 5


def bench(factor: int):
    case = ej.Case.preset("default")
    num = ej.Numerics().refined(factor) if factor > 1 else ej.Numerics()
    speeds = np.geomspace(1e-7, 10, 60)
    t0 = time.perf_counter()
    r = ej.stribeck(case, speeds, numerics=num)
    jax.block_until_ready(r.mu)
    first = time.perf_counter() - t0
    walls = []
    for _ in range(REPEAT):  # this VM's speed drifts: min and median of REPEAT runs
        t0 = time.perf_counter()
        r = ej.stribeck(case, speeds, numerics=num)
        jax.block_until_ready(r.mu)
        walls.append(time.perf_counter() - t0)
    wall, wall_med = min(walls), float(np.median(walls))
    its = np.asarray(r.iterations)
    sp = jnp.asarray(speeds)
    f = lambda c: jnp.sum(ej.stribeck(c, sp, numerics=num).mu)  # noqa: E731
    params = ("tau_contact", "viscosity", "h_rms")
    t0 = time.perf_counter()
    ej.value_and_grad(f, case, params, jit=True)  # compiled forward + backward: the backward is not dispatched op by op
    g_first = time.perf_counter() - t0
    gw = []
    for _ in range(max(1, REPEAT // 2)):
        t0 = time.perf_counter()
        _, g = ej.value_and_grad(f, case, params, jit=True)
        jax.block_until_ready(g)
        gw.append(time.perf_counter() - t0)
    g_wall = min(gw)
    return dict(cells=num.n_cells, compile_s=first - wall, wall_s=wall, wall_median_s=wall_med,
                newton_mean=float(its.mean()),
                newton_max=int(its.max()), grad_compile_s=g_first - g_wall, grad_s=g_wall, grad_over_forward=g_wall / wall)


def main():
    m = machine()
    factors = [int(a) for a in sys.argv[1:]] or [1, 2, 4]
    rows = [bench(k) for k in factors]
    print(f"machine: {m['cpu']}, {m['cores']} cores, jax {m['jax']} ({m['backend']}); default preset, 60 speeds "
          f"1e-7…10 m/s, domain ±{ej.Numerics().domain}ℓ")
    print(f"60 speeds: min / median of {REPEAT} runs after compile; grad: min of {max(1, REPEAT // 2)}; compile: first "
          "call minus the fastest (small where JAX's persistent cache already holds the programs)")
    hdr = (f"{'cells':>6} {'compile s':>10} {'60 speeds s':>14} {'Newton/speed':>13} {'max':>4} {'grad s':>8} "
           f"{'grad/fwd':>9}")
    print(hdr)
    for r in rows:
        print(f"{r['cells']:>6} {r['compile_s']:>10.1f} {r['wall_s']:>7.2f}/{r['wall_median_s']:<6.2f} "
              f"{r['newton_mean']:>13.2f} {r['newton_max']:>4} {r['grad_s']:>8.2f} {r['grad_over_forward']:>9.2f}")
    write_json("stribeck.json", {"machine": m, "rows": rows})


if __name__ == "__main__":
    main()
