"""Sweep throughput: Stribeck curves per second against the batch size, through ``ej.sweep``'s batch
program (one compiled ``jax.vmap`` per batch size, sharded over the local devices), after compiling.

Cases: the ``default`` preset with h_rms log spaced over 0.3–3 µm (one spectral shape) at ``--cells`` cells and
``--speeds`` speeds from 1e-6 to 10 m/s. The same script runs on a GPU (``JAX_PLATFORMS=cuda``); with ``--cpu-ref
FILE`` (a JSON of a CPU run) it prints the ratio. Prints a table and writes sweep.json.

    python benchmarks/sweep.py [--sizes 1,2,4,8,16,32] [--cells 320] [--speeds 24] [--repeat 2]
"""

import argparse
import json
import os
import sys
import time

sys.path.insert(0, os.path.dirname(__file__))

import jax  # noqa: E402
import numpy as np  # noqa: E402
from _machine import machine, write_json  # noqa: E402

import ehl_jax as ej  # noqa: E402
from ehl_jax.sweeps import StribeckTask, compute_chunk  # noqa: E402


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--sizes", default="1,2,4,8,16,32")
    ap.add_argument("--cells", type=int, default=320)
    ap.add_argument("--speeds", type=int, default=24)
    ap.add_argument("--repeat", type=int, default=2)
    ap.add_argument("--cpu-ref", default=None, help="sweep.json of a CPU run, for the GPU/CPU ratio")
    ap.add_argument("--out", default="sweep.json")
    args = ap.parse_args()
    sizes = [int(s) for s in args.sizes.split(",")]
    task = StribeckTask(np.geomspace(1e-6, 10.0, args.speeds), ej.Numerics(n_cells=args.cells))
    base = ej.Case.preset("default")
    rows = []
    for b in sizes:
        cases = [base.replace(h_rms=float(h)) for h in np.geomspace(0.3e-6, 3e-6, b)]
        t0 = time.perf_counter()
        r = compute_chunk(task, cases, b)
        first = time.perf_counter() - t0
        walls = []
        for _ in range(args.repeat):
            t0 = time.perf_counter()
            r = compute_chunk(task, cases, b)
            walls.append(time.perf_counter() - t0)
        wall = min(walls)
        rows.append(dict(batch=b, first_s=first, wall_s=wall, curves_per_s=b / wall,
                         alone=int(np.sum(r["alone"])), failed=int(np.sum(r["status"] == 2))))
        print(f"batch {b:4d}: {wall:8.3f} s  {b / wall:8.2f} curves/s  (first call {first:.1f} s; "
              f"{rows[-1]['alone']} solved alone)", flush=True)
    m = machine()
    devs = [str(d) for d in jax.local_devices()]
    print(f"\nmachine: {m['cpu']}, {m['cores']} cores, jax {m['jax']} ({m['backend']}, devices {devs}); "
          f"{args.cells} cells, {args.speeds} speeds")
    print(f"{'batch':>6s}{'wall s':>10s}{'curves/s':>10s}")
    for r in rows:
        print(f"{r['batch']:6d}{r['wall_s']:10.3f}{r['curves_per_s']:10.2f}")
    if args.cpu_ref:
        ref = {r["batch"]: r for r in json.load(open(args.cpu_ref))["rows"]}
        for r in rows:
            if r["batch"] in ref:
                print(f"batch {r['batch']}: {r['curves_per_s'] / ref[r['batch']]['curves_per_s']:.1f}x the CPU")
    write_json(args.out, {"machine": m, "devices": devs, "cells": args.cells, "speeds": args.speeds, "rows": rows})


if __name__ == "__main__":
    main()
